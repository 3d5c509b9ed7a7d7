"""A per-frame channel store that motion actions append to, one chunk at a time.

Each channel has a fixed per-frame shape; an action extends the timeline by n frames, giving
arrays for the channels it drives, and every other channel holds its last value. Channels added
later (an object that enters the plan) are back-filled with their initial value.
"""

from __future__ import annotations

import numpy as np


class Timeline:
    """Channels of equal length, built by :meth:`extend`."""

    def __init__(self, fps: float) -> None:
        self.fps = float(fps)
        self.n = 0
        self._chunks: dict[str, list[np.ndarray]] = {}
        self.last: dict[str, np.ndarray] = {}

    def add(self, name: str, initial: np.ndarray | float) -> None:
        """Declare channel ``name`` whose value so far (and until driven) is ``initial``."""
        value = np.array(initial, dtype=np.float64)
        self.last[name] = value
        self._chunks[name] = [np.broadcast_to(value, (self.n,) + value.shape).copy()]

    def extend(self, n: int, values: dict[str, np.ndarray | float] | None = None) -> None:
        """Append n frames: channels in ``values`` take those (n, ...) arrays or constants."""
        if n <= 0:
            return
        values = values or {}
        unknown = set(values) - set(self.last)
        if unknown:
            raise KeyError(f"undeclared timeline channels {sorted(unknown)}")
        for name, last in self.last.items():
            v = values.get(name, last)
            arr = np.broadcast_to(np.asarray(v, dtype=np.float64), (n,) + last.shape).copy()
            self._chunks[name].append(arr)
            self.last[name] = arr[-1].copy()
        self.n += n

    def frames(self, seconds: float) -> int:
        """Number of frames (at least 2) lasting about ``seconds``."""
        return max(2, int(round(seconds * self.fps)))

    def __getitem__(self, name: str) -> np.ndarray:
        chunks = self._chunks[name]
        if len(chunks) > 1:
            self._chunks[name] = [np.concatenate(chunks)]
        return self._chunks[name][0]

    def __contains__(self, name: str) -> bool:
        return name in self.last
