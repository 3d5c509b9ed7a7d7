"""Play a session's human motion in the packaging scene: the humanoid, what it carries, the scanner.

One job: turn a session (``session_XXXX.bvh`` + ``.json``) into MuJoCo physics of the packaging
cell in which the person moves, carries the boxes, sheets and tape, and the barcode scanner reads
the boxes, so that a behaviour tree or a physics referee can consume the events with their times.

The humanoid is kinematic. The retargeted ``qpos`` (:func:`hrc_sim.human.retarget.retarget_clip`,
cached per BVH content) is posed at every suit frame, interpolated at the clip time (joints
linearly, the root quaternion by normalised lerp), on *mocap* bodies: each body of the humanoid is
a mocap body of the scene (:mod:`hrc_sim.human.playback.person`), so the person has no degrees of
freedom in the physics, is never pushed and never falls. Its geoms neither collide nor are
collided with (``contype = conaffinity = 0``), so it never pushes the robot or a prop: it is the
person's body for the eye, for keypoint checks and for the robot-person separation
(:mod:`hrc_sim.robot.safety`), not a force. The retargeted root poses are in the clip's
world frame (the layout's).

Carrying is kinematic too, following the **suit's** hands (the clip's wrist joints, which the
humanoid's wrists track within the retargeting error): while held, an object's free joint is set
every substep to a pose fixed relative to a hand frame (the pose it had relative to that frame
at the grasp) with the velocity of that motion, and its geoms do not collide. The hand frame of
a box is the midpoint of the two wrists with the yaw across them; that of a sheet or the tape is
the grasping wrist with the yaw of the hips. Why kinematic and not a mocap body with a weld:
the person's hands are data, not a controller, so a weld would only add constraint-solver lag
and softness (a lagging box arrives late: the scanner read would miss the annotated time), and
the weld's reaction would need a body to act on. Over the last ``place_blend_s`` before a
placement the carried pose is blended (minimum jerk) into the resting pose: a box to its
position (L or R) on the table top, flat, its yaw snapped to a quarter turn; a sheet onto the
box's floor; the tape back onto its table. The blend absorbs what the suit's hands are off the
object (see ``place_error`` in :class:`Carry`) so that the
object arrives at rest, at zero speed, and is then handed to the physics: a box and the tape rest
on their tables under gravity and contacts; a sheet is laid into the box and from then on
follows the box (kinematically, without collisions: our sheet is a rigid plate wider than the
box, a real one crumples).

When the person grasps and lets go (the annotation gives phases, not carry intervals):

* a box of a ``box`` phase (type ``truth.box_type``) is grasped when the wrists' midpoint
  arrives at the box in its storage (within ``grasp_eps`` of its closest approach in the phase
  where the hands stop);
  it is put down at the phase's ``event_s`` (the annotated moment it rests at its position);
* a sheet of a ``bubble`` phase: grasped by the wrist that comes closest to the top sheet of the
  stack, on arrival; laid into the box at ``event_s``;
* the tape of a ``wrap`` phase: grasped on the hand's arrival at the roll (the annotated event is
  the moment it leaves the table: :class:`TapePicked` is reported when the carried tape is
  ``lift_tol`` above its table); put back when that hand next arrives where it took the roll.

Without a robot to hand a packed box away, the box and its sheets go back to the storage and the
sheet stack when the person puts the tape back after wrapping (the storage holds a fresh box of
each type, the stack fresh sheets); a session with more bubble phases than the scene has sheets
gets extra sheets stacked on top of the scene's one.

Events (:class:`PlaybackEvent`): ``barcode_read`` by the :class:`Scanner` from the physics state
(a released box resting flat on the table top within tolerance of ``pos_L``/``pos_R`` and
steady), ``sheet_placed`` when a sheet is laid into a box, ``tape_picked`` when the tape leaves
its table. Times are physics times in clip seconds. Rendering is never done in :meth:`step`;
:meth:`ScenePlayer.render` draws the current state on request.

``python -m hrc_sim.playback SESSION.bvh [--start S] [--seconds S]`` plays a session and prints
the events beside the annotated times.

The package, one job per module: :mod:`~hrc_sim.human.playback.motion` (the retargeted motion,
cached),
:mod:`~hrc_sim.human.playback.person` (the humanoid as mocap bodies, posed kinematically),
:mod:`~hrc_sim.human.playback.poses` (quaternion helpers),
:mod:`~hrc_sim.human.playback.carry` (the carry plan), :mod:`~hrc_sim.human.playback.scanner` (the
sensors
and their events), :mod:`~hrc_sim.human.playback.player` (:class:`ScenePlayer`, with
:meth:`~ScenePlayer.rewind` for a closed loop that replays phases).
"""

from hrc_sim.human.playback.carry import Carry, CarryPlanner, Handoff, PlaybackConfig
from hrc_sim.human.playback.errors import PlaybackError
from hrc_sim.human.playback.motion import CACHE_VERSION, cached_retarget, suit_keypoints
from hrc_sim.human.playback.person import HUMAN_PREFIX, HumanPlayback
from hrc_sim.human.playback.player import ScenePlayer, annotated_events
from hrc_sim.human.playback.scanner import PlaybackEvent, Scanner, ScannerConfig

__all__ = ["CACHE_VERSION", "HUMAN_PREFIX", "Carry", "CarryPlanner", "Handoff", "HumanPlayback",
           "PlaybackConfig", "PlaybackError", "PlaybackEvent", "Scanner", "ScannerConfig",
           "ScenePlayer", "annotated_events", "cached_retarget", "suit_keypoints"]
