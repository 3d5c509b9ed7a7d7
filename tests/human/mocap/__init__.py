"""Tests of hrc_sim.human.mocap: one file per module."""
