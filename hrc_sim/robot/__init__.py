"""YuMi robot skills (see the submodules)."""
