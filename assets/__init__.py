"""Model assets shipped with hrc_sim (MJCF files and their constants)."""
