"""The work cell: where tables, bins, items and the scanner stand (:mod:`.layout`) and the MuJoCo
scene built from it around YuMi and the humanoid (:mod:`.scene`)."""
