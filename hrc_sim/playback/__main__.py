"""``python -m hrc_sim.playback``: see :mod:`hrc_sim.playback.cli`."""

from hrc_sim.playback.cli import main

raise SystemExit(main())
