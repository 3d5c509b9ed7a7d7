"""Vectorised rotation-matrix helpers (numpy only) shared by the BVH code and the generator.

Arrays have any leading batch dimensions; angles are radians. Products go through
:func:`matmul`, :func:`apply` and :func:`norm`, never BLAS, so a seed writes the same bytes on
every CPU (docs/design.md §6). Euler conventions follow BVH: ``euler_to_matrix(a, "ZYX") =
Rz(a0) @ Ry(a1) @ Rx(a2)``, the file's channel order composed left to right.
"""

from __future__ import annotations

import numpy as np

_AXIS = {"X": 0, "Y": 1, "Z": 2}


def matmul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``a @ b`` for (stacks of) matrices, broadcast like ``@``: the products of the inner
    index summed in its order by numpy's elementwise loops (no BLAS), the same bits on every
    CPU, and the bits of ``einsum("...ij,...jk->...ik")``, which calls no BLAS either. Each
    entry of the result is one sum over whole stacks (the matrix axes moved first), 1.2-4x the
    speed of broadcasting over the small matrix axes; returned C-contiguous."""
    a, b = np.asarray(a), np.asarray(b)
    lhs, rhs = np.moveaxis(a, (-2, -1), (0, 1)), np.moveaxis(b, (-2, -1), (0, 1))
    rows, inner, cols = lhs.shape[0], lhs.shape[1], rhs.shape[1]
    if rhs.shape[0] != inner:
        raise ValueError(f"matmul: shapes {a.shape} and {b.shape} do not chain")
    out = np.empty((rows, cols) + np.broadcast_shapes(lhs.shape[2:], rhs.shape[2:]),
                   dtype=np.result_type(a, b))
    for i in range(rows):
        for k in range(cols):
            entry = out[i, k, ...]  # a view, 0-d for single matrices
            np.multiply(lhs[i, 0], rhs[0, k], out=entry)
            for j in range(1, inner):
                entry += lhs[i, j] * rhs[j, k]
    return np.ascontiguousarray(np.moveaxis(out, (0, 1), (-2, -1)))


def apply(m: np.ndarray, v: np.ndarray) -> np.ndarray:
    """``m @ v`` for matrices (..., n, k) and vectors (..., k), without BLAS (as :func:`matmul`)."""
    return np.einsum("...ij,...j->...i", m, v)


def norm(v: np.ndarray) -> np.ndarray:
    """Euclidean length along the last axis, without BLAS (a 1-D ``np.linalg.norm`` is a BLAS
    dot product); a 1-D vector gives a 0-d array."""
    v = np.asarray(v, dtype=np.float64)
    return np.sqrt(np.sum(v * v, axis=-1))


def axis_rotation(axis: int, angle: np.ndarray) -> np.ndarray:
    """Rotation matrices (..., 3, 3) about coordinate axis ``axis`` (0 = x, 1 = y, 2 = z)."""
    angle = np.asarray(angle, dtype=np.float64)
    c, s = np.cos(angle), np.sin(angle)
    out = np.zeros(angle.shape + (3, 3))
    i, j = [(1, 2), (2, 0), (0, 1)][axis]
    out[..., axis, axis] = 1.0
    out[..., i, i] = c
    out[..., j, j] = c
    out[..., i, j] = -s
    out[..., j, i] = s
    return out


def rot_x(angle: np.ndarray) -> np.ndarray:
    """Rotation about x by ``angle`` (radians)."""
    return axis_rotation(0, angle)


def rot_y(angle: np.ndarray) -> np.ndarray:
    """Rotation about y by ``angle`` (radians)."""
    return axis_rotation(1, angle)


def rot_z(angle: np.ndarray) -> np.ndarray:
    """Rotation about z by ``angle`` (radians)."""
    return axis_rotation(2, angle)


def euler_to_matrix(angles: np.ndarray, order: str) -> np.ndarray:
    """Matrices (..., 3, 3) from angles (..., 3): ``R_order[0] @ R_order[1] @ R_order[2]``.

    ``order`` is three letters from "XYZ" (e.g. "ZYX", "ZXY"); repeated axes are allowed.
    """
    angles = np.asarray(angles, dtype=np.float64)
    r = axis_rotation(_AXIS[order[0]], angles[..., 0])
    for n in (1, 2):
        r = matmul(r, axis_rotation(_AXIS[order[n]], angles[..., n]))
    return r


def matrix_to_euler(r: np.ndarray, order: str) -> np.ndarray:
    """Inverse of :func:`euler_to_matrix` for Tait-Bryan orders (three distinct axes).

    Returns angles (..., 3) with the middle angle in [-pi/2, pi/2]. At gimbal lock (middle angle
    at +-90 degrees) the last angle is set to 0 and the first carries the whole rotation.
    """
    i, j, k = (_AXIS[c] for c in order)
    if len({i, j, k}) != 3:
        raise ValueError(f"matrix_to_euler needs three distinct axes, got {order!r}")
    s = 1.0 if (i, j, k) in ((0, 1, 2), (1, 2, 0), (2, 0, 1)) else -1.0
    r = np.asarray(r, dtype=np.float64)
    b = np.arcsin(np.clip(s * r[..., i, k], -1.0, 1.0))
    a = np.arctan2(-s * r[..., j, k], r[..., k, k])
    c = np.arctan2(-s * r[..., i, j], r[..., i, i])
    lock = np.abs(np.cos(b)) < 1e-7
    if np.any(lock):
        a = np.where(lock, np.arctan2(s * r[..., k, j], r[..., j, j]), a)
        c = np.where(lock, 0.0, c)
    return np.stack([a, b, c], axis=-1)


def rotvec_to_matrix(v: np.ndarray) -> np.ndarray:
    """Rodrigues: rotation vectors (..., 3) (axis times angle, radians) to matrices (..., 3, 3)."""
    v = np.asarray(v, dtype=np.float64)
    theta = norm(v)
    safe = np.where(theta < 1e-12, 1.0, theta)
    k = v / safe[..., None]
    kx, ky, kz = k[..., 0], k[..., 1], k[..., 2]
    zero = np.zeros_like(kx)
    kmat = np.stack(
        [np.stack([zero, -kz, ky], -1), np.stack([kz, zero, -kx], -1),
         np.stack([-ky, kx, zero], -1)], -2)
    s = np.sin(theta)[..., None, None]
    c = (1.0 - np.cos(theta))[..., None, None]
    return np.eye(3) + s * kmat + c * matmul(kmat, kmat)


def normalize(v: np.ndarray, eps: float = 1e-12) -> np.ndarray:
    """Unit vectors along the last axis (zero vectors stay zero)."""
    n = norm(v)[..., None]
    return v / np.maximum(n, eps)


def frame_from_axes(u: np.ndarray, w: np.ndarray) -> np.ndarray:
    """Right-handed frames (..., 3, 3) with columns (u, w', u x w'), w' = w made orthogonal to u.

    ``u`` and ``w`` need not be unit length; ``w`` must not be parallel to ``u``.
    """
    u = normalize(u)
    w = normalize(w - np.sum(w * u, axis=-1, keepdims=True) * u)
    return np.stack([u, w, np.cross(u, w)], axis=-1)


def aligning_rotation(u0: np.ndarray, w0: np.ndarray, u: np.ndarray, w: np.ndarray) -> np.ndarray:
    """The rotation taking direction u0 to u and the plane (u0, w0) onto the plane (u, w)."""
    return matmul(frame_from_axes(u, w), np.swapaxes(frame_from_axes(u0, w0), -1, -2))
