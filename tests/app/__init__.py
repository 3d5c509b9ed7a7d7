"""Tests of hrc_sim.app, the commands: one file per module, bad input in test_<cmd>_errors.py."""
