"""``python -m hrc_sim.retarget``: the door to :mod:`hrc_sim.app.retarget`."""

if __name__ == "__main__":
    from hrc_sim.app.retarget import main

    raise SystemExit(main())
