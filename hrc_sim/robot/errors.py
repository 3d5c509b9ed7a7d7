"""The robot skills' exception classes: one per failure kind, all ``ValueError`` subclasses."""

from __future__ import annotations


class RobotError(ValueError):
    """Base class of the robot skills' errors."""


class IKUnreachable(RobotError):
    """The IK could not bring a TCP to a waypoint within tolerance (out of reach or blocked)."""
