"""``python -m hrc_sim.render``: the door to :mod:`hrc_sim.app.render` (the command's home)."""

if __name__ == "__main__":
    from hrc_sim.app.render import main

    raise SystemExit(main())
