"""hrc_sim.human.mocap.export: a generated session re-exported under another rig, rest pose,
frame rate and room frame maps back onto the suit joints (the recordings: conftest.py)."""

from __future__ import annotations

import numpy as np

from hrc_sim.human.mocap import ROKOKO21, read_bvh
from hrc_sim.human.mocap.suit import resample, suit_frames


def test_reexported_recording_maps_back_onto_the_suit_joints(recordings) -> None:
    for path, _, place, truth in recordings:
        clip = read_bvh(path)
        assert clip.skeleton.names != ROKOKO21.names
        frames = resample(place.apply(suit_frames(clip)), clip.fps)
        n = min(len(frames), len(truth))
        err = np.linalg.norm(frames[:n] - truth[:n], axis=-1)
        # the rest pose and the renaming are exact; only the resampling costs (cm on fast moves)
        assert np.median(err) < 1e-3 and err.max() < 0.05, (path.name, err.max())
