"""``python -m hrc_sim.train``: the door to :mod:`hrc_sim.app.train` (the command's home)."""

if __name__ == "__main__":
    from hrc_sim.app.train import main

    raise SystemExit(main())
