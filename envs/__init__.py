"""Gymnasium environments of hrc_sim; importing this package registers them."""

from gymnasium.envs.registration import register, registry

if "hrc_sim/Packaging-v0" not in registry:
    register(id="hrc_sim/Packaging-v0", entry_point="hrc_sim.envs.packaging:PackagingEnv")
