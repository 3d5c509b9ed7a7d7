"""Tests of hrc_sim.human: the humanoid, its IK and retargeting; mocap and playback below."""
