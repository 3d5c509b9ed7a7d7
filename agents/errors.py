"""Exception classes of the learning package: one per failure kind, all ``ValueError`` s."""

from __future__ import annotations


class AgentsError(ValueError):
    """Base class of every error raised by ``agents`` on bad input."""


class GraphError(AgentsError):
    """A skeleton description (``parents``, center joint) does not describe a tree."""


class ShapeError(AgentsError):
    """A tensor or array has the wrong shape or dtype for the module it was given to."""


class CheckpointError(AgentsError):
    """A checkpoint file is missing, corrupt, or holds something other than what was asked for."""
