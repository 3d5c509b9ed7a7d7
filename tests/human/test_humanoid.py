"""hrc_sim.human.humanoid: the CMU humanoid's sites, body shape, joint ranges, and attaching it to a
scene."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from hrc_sim.human.humanoid import (
    SEGMENTS,
    BodyShape,
    attach_humanoid,
    humanoid_model,
    keypoint_sites,
    rest_keypoints,
)


def test_humanoid_has_a_site_per_keypoint_and_a_free_root() -> None:
    model = humanoid_model()
    assert model.nu == 0 and model.jnt_type[0] == mujoco.mjtJoint.mjJNT_FREE
    for kp, site in keypoint_sites().items():
        assert model.site(site).id >= 0, kp
    rest = rest_keypoints()
    assert rest["head"][2] > rest["chest"][2] > rest["pelvis"][2] > rest["l_knee"][2]
    assert rest["l_hip"][1] > 0 > rest["r_hip"][1]  # faces +x, left is +y
    np.testing.assert_allclose(rest["pelvis"], (rest["l_hip"] + rest["r_hip"]) / 2, atol=1e-9)


@pytest.mark.parametrize("segment", sorted(SEGMENTS))
def test_body_shape_scales_each_segment_exactly(segment: str) -> None:
    model = humanoid_model(BodyShape(segments=((segment, 1.3),)))
    data = mujoco.MjData(model)
    mujoco.mj_kinematics(model, data)
    ref = rest_keypoints()

    def point(p: str | tuple[str, ...], source: dict) -> np.ndarray:
        return np.mean([source[n] for n in ((p,) if isinstance(p, str) else p)], axis=0)

    got = {k: data.site(s).xpos for k, s in keypoint_sites().items()}
    seg = SEGMENTS[segment]
    before = np.linalg.norm(point(seg.a, ref) - point(seg.b, ref))
    after = np.linalg.norm(point(seg.a, got) - point(seg.b, got))
    assert after == pytest.approx(1.3 * before, rel=1e-9)


def test_right_humerus_range_is_the_mirror_of_the_left() -> None:
    model = humanoid_model()
    lo, hi = model.joint("lhumerusrz").range
    np.testing.assert_allclose(model.joint("rhumerusrz").range, (-hi, -lo), atol=1e-4)


def test_attaches_into_a_scene_spec() -> None:
    spec = mujoco.MjSpec()
    frame = spec.worldbody.add_frame(pos=[1.0, 2.0, 0.0])
    attach_humanoid(spec, frame, BodyShape.uniform(1.1))
    model = spec.compile()
    data = mujoco.MjData(model)
    mujoco.mj_kinematics(model, data)
    assert model.joint("human/root").type == mujoco.mjtJoint.mjJNT_FREE
    assert data.site("human/kp_pelvis").xpos[:2] == pytest.approx([1.0 + 0.035 * 1.1, 2.0],
                                                                  abs=0.01)
