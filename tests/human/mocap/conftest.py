"""Fixtures of the mocap tests: a lab's own recordings, where the truth is known.

Generated sessions re-exported under another rig, rest pose, frame rate and room frame
(:func:`hrc_sim.human.mocap.export.reexport`), their annotations dropped, to be annotated again
(test_annotate.py). Three sessions here; 20 in ``benchmarks/studies/annotate_accuracy.py``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from hrc_sim.human.mocap import generate_session, write_bvh
from hrc_sim.human.mocap.export import reexport
from hrc_sim.human.mocap.rigs import RIGS
from hrc_sim.human.mocap.suit import Placement

RIG = {r.key: r for r in RIGS}
CASES = [  # session index, rig, namespace prefix, frame rate, placement
    (1, "mixamo", "mixamorig:", 60.0, Placement((2.1, -1.4), 217.0)),
    (3, "xsens_mvn", "", 120.0, Placement((-0.8, 2.6), 73.0)),
    (4, "perception_neuron", "", 50.0, Placement((1.0, 1.0), 305.0)),
]


@pytest.fixture(scope="module")
def recordings(tmp_path_factory) -> list[tuple[Path, dict, Placement, np.ndarray]]:
    """The three sessions, re-exported into one folder, without annotations."""
    out = tmp_path_factory.mktemp("recordings")
    recs = []
    for i, key, prefix, fps, place in CASES:
        s = generate_session(i)
        path = out / f"rec_{i}.bvh"
        write_bvh(reexport(s.clip, RIG[key], fps, place, seed=i, prefix=prefix), path)
        recs.append((path, s.annotation, place, s.clip.positions()))
    return recs
