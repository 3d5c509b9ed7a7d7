"""``python -m hrc_sim.baselines``: the door to :mod:`hrc_sim.app.baselines`."""

if __name__ == "__main__":
    from hrc_sim.app.baselines import main

    raise SystemExit(main())
