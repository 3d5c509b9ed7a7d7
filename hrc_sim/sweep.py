"""``python -m hrc_sim.sweep``: the door to :mod:`hrc_sim.app.sweep` (the command's home)."""

if __name__ == "__main__":
    from hrc_sim.app.sweep import main

    raise SystemExit(main())
