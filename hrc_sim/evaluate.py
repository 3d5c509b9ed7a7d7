"""``python -m hrc_sim.evaluate``: the door to :mod:`hrc_sim.app.evaluate` (the command's home)."""

if __name__ == "__main__":
    from hrc_sim.app.evaluate import main

    raise SystemExit(main())
