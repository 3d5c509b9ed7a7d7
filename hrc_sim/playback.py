"""``python -m hrc_sim.playback``: the door to :mod:`hrc_sim.app.playback`."""

if __name__ == "__main__":
    from hrc_sim.app.playback import main

    raise SystemExit(main())
