"""Tests of hrc_sim.cell, the cell's layout and scene."""
