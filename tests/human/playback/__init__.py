"""Tests of hrc_sim.human.playback: one file per module."""
