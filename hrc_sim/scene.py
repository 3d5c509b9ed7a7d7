"""``python -m hrc_sim.scene``: the door to :mod:`hrc_sim.app.scene`."""

if __name__ == "__main__":
    from hrc_sim.app.scene import main

    raise SystemExit(main())
