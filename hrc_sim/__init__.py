"""hrc_sim: a physics-grounded benchmark for proactive human-robot collaboration."""

__version__ = "0.1.0"
