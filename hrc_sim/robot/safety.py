"""The safety monitor: robot-person separation, contacts and their force, after every physics step.

:class:`SafetyMonitor` measures the distance between YuMi's collision geoms and the person's
(a broad phase per suit frame, exact distances of the few closest pairs per step), counts the
contacts with ISO/TS 15066 Annex A's transient force of each, checks the separation against the
protective separation distance of speed and separation monitoring, and sums a run into
:class:`SafetyFigures`. The models and why: docs/design.md §18; constants: docs/facts.md §13.
"""

from __future__ import annotations

import dataclasses
import math

import mujoco
import numpy as np

from hrc_sim.assets.yumi import ROOT_BODY, SIDES, TCP_SITES
from hrc_sim.human.playback.person import person_geoms
from hrc_sim.robot.pfl import REGIONS, TRANSIENT_LIMIT_N, permissible_speed

HUMAN_SPEED = 1.6
"""v_h, m/s: the person's approach speed. ISO 13855's K = 1600 mm/s ([13855]; the value the
issue names for ISO/TS 15066). Confirmed as ISO 13855's walking-speed constant; *not* confirmed
here that ISO/TS 15066 prescribes it for SSM (its text was not readable). Note that ISO 13855
takes K = 2000 mm/s for distances up to 500 mm ([13855]), which is where this cell's separations
mostly lie: with 2.0 m/s, S_p would grow by 0.4 (T_r + T_s) m, about 0.04-0.1 m."""
REACTION_TIME_S = 0.1
"""T_r, s: detection of the person's position plus the robot controller's response (the
reaction time of [MN17]'s S_h and S_r terms). Our assumption (a 100 Hz body tracker, one frame
of latency, and a safety controller cycle of a few ms), not a measured YuMi figure and not a
value of the standard (which leaves it to the system)."""
STOP_DECEL = 11.0
"""a_s, m/s^2: braking at YuMi's maximum TCP acceleration (ABB datasheet, docs/facts.md section
11: 11 m/s^2), so T_s = v_r / a_s (0.14 s from 1.5 m/s) and S_s = v_r^2 / (2 a_s). Not a value
of the standard: ISO/TS 15066 takes the robot's measured stopping time and distance (ISO 10218-1
Annex B's stopping data); constant deceleration at the top acceleration is our stand-in."""
INTRUSION_C = 0.0
"""C, m: the intrusion distance ([13855], [VEO]): how far a body part can reach past the
sensing before it is detected (an arm past a light curtain). Here the separation is measured to
every geom of the person's body, arms and hands included, so nothing reaches past it: 0. A real
cell with a coarser sensor adds ISO 13855's C for that sensor's detection capability."""
SENSOR_UNCERTAINTY = 0.06
"""Z_d, m: the position uncertainty of the person ([VEO], [MN17]: the sensing system's
measurement uncertainty). Our value: the retargeted body is the measurement, and the
retargeting is within 6 cm at its worst (max error on the real CMU clips)."""
ROBOT_UNCERTAINTY = 0.003
"""Z_r, m: the robot's position uncertainty ([VEO], [MN17]). Our value: ABB's repeatability
(0.02 mm, docs/facts.md) plus the servo tracking, which the executor holds within 0.005 rad
(SETTLE_JOINT_TOL) at YuMi's 0.56 m reach, about 3 mm."""
BANDS_M = (0.5, 0.2)
"""The separations whose time below is reported, m."""
_BAND0, _BAND1 = BANDS_M  # nested: the second is inside the first
HORIZON_M = 1.0
"""Above this the separation is not computed exactly (it exceeds every band and the protective
distance at YuMi's top TCP speed, about 0.68 m)."""
PAIR_SLACK = 0.03
"""m: a geom pair stays a candidate until the next suit frame if its distance at the frame is
within this of the closest pair's (3 m/s of relative surface motion over the 10 ms frame)."""
MAX_EXACT = 5
"""Exact distances taken per suit frame: the pairs with the smallest sphere bounds."""
APART_SLACK = 1e-9
"""m: what the rounding of the bounds (about 1e-15 m) may take off a pair kept beyond the
horizon without its bounds (see :meth:`SafetyMonitor._still_apart`)."""
STILL_RAD_S = 1e-3
"""rad/s (or m/s for the fingers): every robot joint slower than this in a step counts as still
(at YuMi's 0.56 m reach, under 6 um per suit frame): the step reuses the last distances."""
STILL_M_S = 1e-3
"""m/s: a TCP slower than this is still (the reuse above needs both)."""
STILL_CONTACT_M_S = 0.02
"""m/s: a contact whose robot geom moves slower than this at its first step is the person's
walking into a still robot (counted apart from contacts while the robot moves)."""

_SITE = mujoco.mjtObj.mjOBJ_SITE
_MAX, _MIN, _SUM = np.maximum.reduce, np.minimum.reduce, np.add.reduce

BODY_REGIONS: dict[str, str] = {
    "head": "skull", "lowerneck": "neck", "upperneck": "neck", "lclavicle": "back",
    "rclavicle": "back", "upperback": "back", "thorax": "chest", "lowerback": "abdomen",
    "root_geom": "pelvis", "lhipjoint": "pelvis", "rhipjoint": "pelvis",
    "lhumerus": "upper_arm", "rhumerus": "upper_arm", "lradius": "lower_arm",
    "rradius": "lower_arm", "lwrist": "lower_arm", "rwrist": "lower_arm",
    "lfemur_upper": "thigh", "rfemur_upper": "thigh", "lfemur": "thigh", "rfemur": "thigh",
    "ltibia": "lower_leg", "rtibia": "lower_leg"}
"""The person's geoms (dm_control humanoid names, without the ``human/`` prefix) -> region; the
hands, fingers and thumbs are ``hand``, the feet and toes ``lower_leg`` (Table A.3 has no foot)."""


def region_of(geom_name: str) -> str:
    """The ISO/TS 15066 body region of a person geom (``human/lfinger0`` -> ``hand``)."""
    name = geom_name.rsplit("/", 1)[-1]
    if name in BODY_REGIONS:
        return BODY_REGIONS[name]
    if name[1:].startswith(("hand", "finger", "thumb")):
        return "hand"
    if name[1:].startswith(("foot", "toes")):
        return "lower_leg"
    raise KeyError(f"person geom {geom_name!r} has no ISO/TS 15066 body region")


def transient_force(v_rel: float, region: str, robot_mass: float) -> float:
    """ISO/TS 15066 Annex A transient contact force (N): ``v_rel sqrt(k mu)``."""
    m_h, k_n_mm = REGIONS[region]
    mu = 1.0 / (1.0 / m_h + 1.0 / robot_mass)
    return v_rel * math.sqrt(k_n_mm * 1e3 * mu)


def robot_geoms(model: mujoco.MjModel) -> np.ndarray:
    """Ids of YuMi's collision geoms (its primitives; the visual meshes collide with nothing)."""
    root = model.body(ROOT_BODY).id
    mine = model.body_rootid[model.geom_bodyid] == root
    return np.flatnonzero(mine & ((model.geom_contype != 0) | (model.geom_conaffinity != 0)))


def arm_masses(model: mujoco.MjModel, geoms: np.ndarray) -> np.ndarray:
    """ISO/TS 15066 effective robot mass m_R = M / 2 (eq. A.5, no payload) per robot geom: M is
    the moving mass of the arm the geom belongs to (its links, gripper and fingers); a geom of
    the fixed body counts the heavier arm."""
    side_mass = {}
    for s in SIDES:
        bodies = [b for b in range(model.nbody)
                  if model.body(b).name.endswith(f"_{s}") and model.body(b).name.startswith(
                      ("yumi_link", "gripper")) or model.body(b).name.startswith(f"gripper_{s}")]
        side_mass[s] = float(model.body_mass[bodies].sum())
    if not any(side_mass.values()):  # a robot without YuMi's arm bodies: all of its mass
        root = model.body(ROOT_BODY).id
        side_mass = dict.fromkeys(SIDES, float(model.body_mass[model.body_rootid == root].sum()))
    out = []
    for g in geoms:
        name = model.body(int(model.geom_bodyid[g])).name
        side = next((s for s in SIDES if name.endswith(f"_{s}") or f"gripper_{s}" in name), None)
        out.append((side_mass[side] if side else max(side_mass.values())) / 2.0)
    return np.array(out)


def _as_slice(ids: np.ndarray) -> slice | np.ndarray:
    """``ids`` as a slice when they are consecutive (indexing by it gives a view, no copy)."""
    if len(ids) and bool((np.diff(ids) == 1).all()):
        return slice(int(ids[0]), int(ids[-1]) + 1)
    return ids


def protective_distance(v_robot: float) -> float:
    """ISO/TS 15066 protective separation distance S_p (m) at robot TCP speed ``v_robot`` (m/s)."""
    t_stop = v_robot / STOP_DECEL
    return (HUMAN_SPEED * (REACTION_TIME_S + t_stop) + v_robot * REACTION_TIME_S
            + v_robot * v_robot / (2.0 * STOP_DECEL) + INTRUSION_C + SENSOR_UNCERTAINTY
            + ROBOT_UNCERTAINTY)


@dataclasses.dataclass(frozen=True)
class SafetyFigures:
    """What one run did near the person.

    Attributes:
        min_separation_m: smallest robot-person distance (negative: penetration while touching;
            at most :data:`HORIZON_M` when they never came closer).
        below_0_5_s, below_0_2_s: time with the separation below 0.5 m and 0.2 m.
        contact_steps: physics steps with a robot-person contact (separation <= 0).
        contacts: separate contacts (runs of consecutive contact steps).
        peak_contact_force_n: the largest ISO/TS 15066 Annex A transient force of a contact
            step (0: none).
        ssm_violations: times the separation fell below the protective distance S_p.
        ssm_violation_s: time spent below it.
        max_tcp_speed_m_s: the fastest TCP speed seen while within :data:`HORIZON_M`.
        sim_s: the time checked.
        still_contacts: contacts of the person into a still robot (the robot geom slower than
            :data:`STILL_CONTACT_M_S` as they began); ``contacts - still_contacts`` happened
            while the robot moved.
        contacts_over_force_limit, contacts_over_speed_limit: contacts while the robot moved
            whose peak Annex A force passed the region's transient limit, or whose robot geom
            was faster than the region's permissible speed (:mod:`hrc_sim.robot.pfl`).
        peak_force_ratio: the largest peak force of a contact while moving over its region's
            limit (0: none); ``still_peak_force_n`` the same force of the still contacts.
        holds, hold_s: the safety layer's holds for the person and their seconds
            (:mod:`hrc_sim.robot.guard`; 0 without the layer).
    """

    min_separation_m: float
    below_0_5_s: float
    below_0_2_s: float
    contact_steps: int
    contacts: int
    peak_contact_force_n: float
    ssm_violations: int
    ssm_violation_s: float
    max_tcp_speed_m_s: float
    sim_s: float
    still_contacts: int = 0
    contacts_over_force_limit: int = 0
    contacts_over_speed_limit: int = 0
    peak_force_ratio: float = 0.0
    still_peak_force_n: float = 0.0
    holds: int = 0
    hold_s: float = 0.0

    def as_dict(self) -> dict[str, float | int]:
        return {k: (round(v, 5) if isinstance(v, float) else v)
                for k, v in dataclasses.asdict(self).items()}


class SafetyMonitor:
    """Checks the robot against the person after every physics step (see the module docstring).

    Args:
        model, data: the closed-loop scene (the person as :mod:`hrc_sim.human.playback.person`
        builds
            it, and YuMi).

    Attributes:
        separation_m: the separation after the last step (m; :data:`HORIZON_M` when farther).
        protective_m: S_p at the last step's TCP speed (m; None while farther than the horizon).
        in_contact: the last step had a robot-person contact; ``contact_force_n`` its Annex A
            force and ``contact_region`` the body region touched.
    """

    def __init__(self, model: mujoco.MjModel, data: mujoco.MjData) -> None:
        self.model, self.data = model, data
        self.robot = robot_geoms(model)
        self.person = person_geoms(model)
        self._person_rows = _as_slice(self.person)  # a view of geom_xpos where contiguous
        self._radii = model.geom_rbound[self.robot][:, None] + model.geom_rbound[self.person]
        self._robot_mass = dict(zip(self.robot.tolist(), arm_masses(model, self.robot),
                                    strict=True))
        self._region = {int(g): region_of(model.geom(int(g)).name or model.body(
            int(model.geom_bodyid[g])).name) for g in self.person}
        self._slot = {int(g): i for i, g in enumerate(self.person)}
        self.robot_mass, self.region = self._robot_mass, self._region  # for the safety layer
        root = model.body(ROOT_BODY).id
        self._robot_dofs = _as_slice(np.flatnonzero(model.body_rootid[model.dof_bodyid] == root))
        self._has_dofs = bool(np.any(model.body_rootid[model.dof_bodyid] == root))
        self._tcp = [model.site(TCP_SITES[s]).id for s in SIDES]
        self._dt = float(model.opt.timestep)
        self._vel = np.zeros(6)
        # views of data's arrays (its buffers stay put for its lifetime)
        self._xpos = data.geom_xpos
        self._both = np.concatenate([self.robot, self.person])
        self._robot_ids, self._person_ids = self.robot.tolist(), self.person.tolist()
        self._robot_qvel = data.qvel[self._robot_dofs]
        if not isinstance(self._robot_dofs, slice):  # a copy: take it at every check
            self._robot_qvel = None
        self._columns = np.arange(len(self.person))
        self._apart_bounds = np.full(len(self.robot) * len(self.person), HORIZON_M)
        self.reset()

    def reset(self) -> None:
        """Start a new run's figures (and a new broad phase)."""
        self._cands: list[tuple[int, int]] = []
        self.bounds = np.full(len(self.robot) * len(self.person), HORIZON_M)
        self._apart: tuple[np.ndarray, float] | None = None  # see _still_apart
        self._nearest_of: np.ndarray | None = None  # the bounds that ``_nearest`` is of
        self._frame_due = True
        self._p_pos: np.ndarray | None = None  # the person's geom centres at the last frame
        self._p_time = math.nan
        # the person's geom velocities from the last two frames, as (newer, older, dt): taken
        # only at a contact (see _relative_speed)
        self._p_motion: tuple[np.ndarray, np.ndarray, float] | None = None
        self._pair = (-1, -1)
        self.separation_m = HORIZON_M
        self.protective_m: float | None = None
        self.in_contact = False
        self.contact_force_n = 0.0
        self.contact_region: str | None = None
        self._min = HORIZON_M
        self._below = [0.0 for _ in BANDS_M]
        self._contact_steps = self._contacts = self._violations = 0
        self._peak = self._violation_s = self._vmax = self._sim = 0.0
        self._violating = False
        self._still = False
        self._open: list | None = None  # the contact now: [still, force, F/F_max, v/v_max]
        self._tally = [0, 0, 0, 0.0, 0.0]  # still, over force, over speed, ratio, still peak

    @property
    def candidates(self) -> list[tuple[int, int]]:
        """The (robot geom, person geom) pairs closest since the last suit frame."""
        return self._cands

    @property
    def frame_time(self) -> float:
        """When the person's pose was last taken (the last suit frame, s)."""
        return self._p_time

    def person_speed(self, g_person: int) -> float:
        """The speed of a person geom over its last two suit frames (m/s; 0 before)."""
        if self._p_motion is None:
            return 0.0
        new, old, dt = self._p_motion
        i = self._slot[g_person]
        v = new[i] - old[i]
        return math.sqrt(v.dot(v)) / dt  # np.linalg.norm's value, without its overhead

    @property
    def nearest(self) -> tuple[np.ndarray, np.ndarray]:
        """Per person geom (in :attr:`person`'s order), at the last suit frame: the row of
        the robot geom with the smallest sphere bound (an index into :attr:`robot`) and that
        bound (the column minima of :attr:`bounds`; taken once per frame, for the layer)."""
        if self._nearest_of is not self.bounds:
            bounds = self.bounds.reshape(len(self.robot), len(self.person))
            rows = bounds.argmin(axis=0)
            self._nearest, self._nearest_of = (rows, bounds[rows, self._columns]), self.bounds
        return self._nearest

    def person_moved(self) -> None:
        """The person's pose was written: the next check starts with a broad phase."""
        self._frame_due = True

    def _broad_phase(self) -> None:
        """Candidate pairs until the next suit frame (see the module docstring)."""
        d = self.data
        nr = len(self.robot)
        both = self._xpos[self._both]  # the robot's geom centres, then the person's
        rob, pos = both[:nr], both[nr:]
        t = float(d.time) - self._dt  # the positions are those the last step started from
        if self._p_pos is not None and t > self._p_time + 1e-9:
            self._p_motion = (pos, self._p_pos, t - self._p_time)
        self._p_pos, self._p_time = pos, t
        self._frame_due = False
        if self._still_apart(both):
            self.bounds, self._cands = self._apart_bounds, []
            return
        # |c_r - c_p|^2 = |c_r|^2 + |c_p|^2 - 2 c_r.c_p; the factor -2 goes into the (3 x
        # person) operand (exact: a power of two), the sums happen in place
        norms = _SUM(both * both, 1)
        sq = np.add.outer(norms[:nr], norms[nr:])
        sq += rob @ (-2.0 * pos.T)
        np.maximum(sq, 0.0, out=sq)
        np.sqrt(sq, out=sq)
        sq -= self._radii
        self.bounds = flat = sq.ravel()  # (robot x person) lower bounds, this frame
        self._apart = None
        if not flat.size:
            self._cands = []
            return
        low = float(_MIN(flat))
        if low >= HORIZON_M:  # no pair within the horizon
            self._apart, self._cands = (both, low), []
            return
        order = (flat.argpartition(MAX_EXACT - 1)[:MAX_EXACT] if flat.size > MAX_EXACT
                 else np.arange(flat.size))
        n_p, m = len(self.person), self.model
        robot, person, geom_distance = self._robot_ids, self._person_ids, mujoco.mj_geomDistance
        pairs, dist = [], []
        for k, bound in zip(order.tolist(), flat[order].tolist(), strict=True):
            if bound < HORIZON_M:
                a, b = robot[k // n_p], person[k % n_p]
                pairs.append((a, b))
                dist.append(geom_distance(m, d, a, b, HORIZON_M, None))
        if not pairs:
            self._cands = []
            return
        best = min(dist)
        self._cands = [p for p, x in zip(pairs, dist, strict=True) if x < best + PAIR_SLACK
                       and x < HORIZON_M]

    def _still_apart(self, both: np.ndarray) -> bool:
        """Every pair is still beyond the horizon, by the last bounds taken beyond it: no
        bound fell by more than the farthest move of a robot geom plus that of a person
        geom since then (``both``: the geom centres now, as the broad phase gathers them)."""
        if self._apart is None:
            return False
        then, low = self._apart
        moved = then - both
        moved *= moved
        moved = _SUM(moved, 1)
        nr = len(self.robot)
        fall = math.sqrt(float(_MAX(moved[:nr]))) + math.sqrt(float(_MAX(moved[nr:])))
        return low - fall >= HORIZON_M + APART_SLACK

    def _separation(self) -> float:
        """The exact separation (at most the horizon) and, in ``_pair``, the closest pair."""
        if self._frame_due:
            self._broad_phase()
        best = HORIZON_M
        m, d, geom_distance = self.model, self.data, mujoco.mj_geomDistance
        for pair in self._cands:
            dist = geom_distance(m, d, pair[0], pair[1], best, None)
            if dist < best:
                best, self._pair = dist, pair
        return best

    def _tcp_speed(self) -> float:
        """The faster TCP's linear speed (m/s), as ``mj_objectVelocity`` gives it."""
        m, d, vel, velocity = self.model, self.data, self._vel, mujoco.mj_objectVelocity
        v = 0.0
        for s in self._tcp:
            velocity(m, d, _SITE, s, vel, 0)
            _, _, _, x, y, z = vel.tolist()
            v = max(v, math.sqrt(x ** 2 + y ** 2 + z ** 2))
        return v

    def _relative_speed(self, g_robot: int, g_person: int) -> float:
        mujoco.mj_objectVelocity(self.model, self.data, mujoco.mjtObj.mjOBJ_GEOM, g_robot,
                                 self._vel, 0)
        p_vel = np.zeros(3)
        if self._p_motion is not None:
            new, old, dt = self._p_motion
            i = self._slot[g_person]
            p_vel = (new[i] - old[i]) / dt
        return float(np.linalg.norm(self._vel[3:] - p_vel))

    def _robot_still(self) -> bool:
        """No robot joint moved measurably in the last step (the person moves only at frames,
        so then every distance is the last step's)."""
        if not self._has_dofs:
            return True
        v = self._robot_qvel if self._robot_qvel is not None else self.data.qvel[self._robot_dofs]
        return _MAX(v) < STILL_RAD_S and -_MIN(v) < STILL_RAD_S  # |v| < STILL_RAD_S throughout

    def update(self) -> None:
        """Check the state of the last physics step (call right after ``mj_step``: the
        positions in ``data`` are then those the step started from)."""
        dt = self._dt
        self._sim += dt
        if not self._frame_due and not self._cands:
            sep, v = self.separation_m, 0.0  # nothing within the horizon until the next frame
            self._still = True
        elif not self._frame_due and self._still and self._robot_still():
            sep, v = self.separation_m, 0.0  # nothing moved: the same distances
        else:
            sep = self.separation_m = self._separation()
            v = self._tcp_speed() if sep < HORIZON_M else 0.0
            self._still = v < STILL_M_S
        if sep >= HORIZON_M:
            self.protective_m, self.in_contact, self._violating = None, False, False
            self._end_contact()
            return
        if sep < self._min:
            self._min = sep
        if sep < _BAND0:
            below = self._below
            below[0] += dt
            if sep < _BAND1:
                below[1] += dt
        if v > self._vmax:
            self._vmax = v
        sp = self.protective_m = protective_distance(v)
        inside = sep < sp
        if inside:
            self._violation_s += dt
            self._violations += not self._violating
        self._violating = inside
        touching = sep <= 0.0
        if touching:
            g_r, g_p = self._pair
            region = self._region[g_p]
            force = transient_force(self._relative_speed(g_r, g_p), region,
                                    self._robot_mass[g_r])
            self._contact_steps += 1
            self._contacts += not self.in_contact
            self._peak = max(self._peak, force)
            self.contact_force_n, self.contact_region = force, region
            self._note_contact(region, force, g_r)
        elif self.in_contact:
            self._end_contact()
        self.in_contact = touching

    def _note_contact(self, region: str, force: float, g_robot: int) -> None:
        """One contact step (``_vel`` holds the robot geom's velocity): its force and speed
        over the limits of the region touched now."""
        v = float(np.linalg.norm(self._vel[3:]))
        f_ratio = force / TRANSIENT_LIMIT_N[region]
        v_ratio = v / permissible_speed(region, self._robot_mass[g_robot])
        c = self._open
        if c is None:
            self._open = [v < STILL_CONTACT_M_S, force, f_ratio, v_ratio]
        else:
            c[1], c[2], c[3] = max(c[1], force), max(c[2], f_ratio), max(c[3], v_ratio)

    def _end_contact(self) -> None:
        if self._open is not None:
            self._tally = self._counted(self._open)
            self._open = None

    def _counted(self, c: list) -> list:
        """The tally with contact ``c`` counted in (see :class:`SafetyFigures`)."""
        still, over_f, over_v, ratio, still_peak = self._tally
        is_still, force, f_ratio, v_ratio = c
        if is_still:
            return [still + 1, over_f, over_v, ratio, max(still_peak, force)]
        return [still, over_f + (f_ratio > 1.0), over_v + (v_ratio > 1.0), max(ratio, f_ratio),
                still_peak]

    def figures(self) -> SafetyFigures:
        """The run's figures so far."""
        return SafetyFigures(self._min, self._below[0], self._below[1], self._contact_steps,
                             self._contacts, self._peak, self._violations, self._violation_s,
                             self._vmax, self._sim,
                             *(self._tally if self._open is None else self._counted(self._open)))
