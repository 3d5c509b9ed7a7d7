"""Tests of hrc_sim.util, the plumbing: one file per module."""
