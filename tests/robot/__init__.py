"""Tests of hrc_sim.robot: skills, planner, executor, episodes; the safety layer at the top."""
