"""The error of :mod:`hrc_sim.human.playback`."""


class PlaybackError(ValueError):
    """A session that cannot be played (bad slice, a missing object, hands that never reach)."""
