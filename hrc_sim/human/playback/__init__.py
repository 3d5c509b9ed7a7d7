"""Play a session's human motion in the packaging scene: the humanoid, what it carries, the scanner.

A session (``session_XXXX.bvh`` + ``.json``) becomes MuJoCo physics of the cell in which the
person moves and carries the boxes, sheets and tape, and the scanner reads the boxes, so that a
behaviour tree or the physics referee can consume the events with their times. One job per
module: ``motion`` (the retargeted motion, cached), ``person`` (the humanoid as mocap bodies),
``poses``, ``carry`` (the carry plan), ``scanner`` (sensors and events), ``player``
(:class:`ScenePlayer`). How and why: docs/design.md §11.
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
