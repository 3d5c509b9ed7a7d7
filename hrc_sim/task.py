"""``python -m hrc_sim.task``: the door to :mod:`hrc_sim.app.task`."""

if __name__ == "__main__":
    from hrc_sim.app.task import main

    raise SystemExit(main())
