"""``python -m hrc_sim.mocap``: the door to :mod:`hrc_sim.app.mocap`."""

if __name__ == "__main__":
    from hrc_sim.app.mocap import main

    raise SystemExit(main())
