"""Padding variable-length episodes into (B, T_max, ...) arrays with a validity mask."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np


def pad_sequences(
    seqs: Sequence[np.ndarray], length: int | None = None, fill: float = 0.0
) -> tuple[np.ndarray, np.ndarray]:
    """Stack sequences of shape (T_b, ...) into (B, T_max, ...), padding at the end.

    Padding at the end keeps a causal LSTM's outputs on the valid steps unchanged, so no packing
    is needed: losses just multiply by the mask.

    Returns:
        (padded array, mask) where mask is float32 (B, T_max), 1 on real steps, 0 on padding.
    """
    if not seqs:
        raise ValueError("pad_sequences: no sequences given")
    t_max = max(len(s) for s in seqs) if length is None else length
    tail = seqs[0].shape[1:]
    out = np.full((len(seqs), t_max, *tail), fill, dtype=seqs[0].dtype)
    mask = np.zeros((len(seqs), t_max), dtype=np.float32)
    for b, s in enumerate(seqs):
        n = min(len(s), t_max)
        out[b, :n] = s[:n]
        mask[b, :n] = 1.0
    return out, mask
