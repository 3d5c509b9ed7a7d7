"""Tests of hrc_sim.assets (assets/): the YuMi model and its meshes."""
