"""``python -m hrc_sim.measure``: the door to :mod:`hrc_sim.app.measure`."""

if __name__ == "__main__":
    from hrc_sim.app.measure import main

    raise SystemExit(main())
