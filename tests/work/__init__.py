"""Tests of hrc_sim.work, the task: the task model, the behavior tree, the reward models."""
