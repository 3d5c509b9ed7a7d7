"""Tests of hrc_sim.agents (agents/), one file per module."""
