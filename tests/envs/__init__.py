"""Tests of hrc_sim.envs (envs/), one file per module."""
