"""``python -m hrc_sim.compare``: the door to :mod:`hrc_sim.app.compare`."""

if __name__ == "__main__":
    from hrc_sim.app.compare import main

    raise SystemExit(main())
