"""The kernels' workspace and what every rigid-body kernel shares: joint rotations, force transform, checks.

A workspace is a float64 array of shape ``(n, WORK_COLUMNS + n)``, one row per joint;
its layout (below, and the ABA's in :mod:`~dfl.models.rigid_body.aba`) is the contract
between the kernels, which overwrite it on every call. :func:`_joint_rotations` fills
columns ``0:9`` with each joint's rotation in its parent, which every algorithm then
reads; :func:`_force_to_parent` carries a spatial force to the parent's frame.
"""

from __future__ import annotations

import numba
import numpy as np

from ..._numba_cache import njit_borrowed

__all__ = ["WORK_COLUMNS", "make_workspace"]

#: Per-joint scratch columns used by the kernels (the ABA uses 62); the workspace
#: has shape ``(n, WORK_COLUMNS + n)`` (the trailing ``n`` columns hold ``M`` for
#: the forward dynamics).
WORK_COLUMNS = 64


def make_workspace(n: int) -> np.ndarray:
    """Scratch array for the kernels of an ``n``-joint chain, shape ``(n, WORK_COLUMNS + n)``."""
    n = int(n)
    if n < 1:
        raise ValueError(f"n must be >= 1, got {n}")
    return np.zeros((n, WORK_COLUMNS + n), dtype=np.float64)


# ---------------------------------------------------------------------- #
# Workspace layout, row i (joint i):
#   [0:9]   R_i, rotation of frame i in frame parent(i) (row-major)
#   RNEA:  [9:12] omega_i, [12:15] omegadot_i, [15:18] a_i (classical linear
#          acceleration of frame origin, gravity folded in), [18:21] f_i,
#          [21:24] n_i (moment about the frame origin), all in frame i
#   CRBA:  [9:18] composite rotational inertia about origin i, [18:21]
#          composite first moment (mass * com), [21] composite mass
#   FD:    [WORK_COLUMNS:WORK_COLUMNS+n] row i of M
# ---------------------------------------------------------------------- #

_W_OM = 9
_W_OMD = 12
_W_ACC = 15
_W_F = 18
_W_N = 21
_W_IC = 9
_W_H = 18
_W_M = 21


@njit_borrowed
def _joint_rotations(placement_rotation, axis, q, work):
    """work[i, 0:9] <- placement_rotation[i] @ exp(axis_i q_i) for all joints."""
    n = q.shape[0]
    for i in range(n):
        x = axis[i, 0]
        y = axis[i, 1]
        z = axis[i, 2]
        c = np.cos(q[i])
        s = np.sin(q[i])
        if x == 0.0 and y == 0.0 and z == 1.0:
            # z axis (every joint of kernel_args()): R = P Rz(q) mixes two columns only
            for r in range(3):
                p0 = placement_rotation[i, r, 0]
                p1 = placement_rotation[i, r, 1]
                work[i, 3 * r + 0] = p0 * c + p1 * s
                work[i, 3 * r + 1] = p1 * c - p0 * s
                work[i, 3 * r + 2] = placement_rotation[i, r, 2]
            continue
        v = 1.0 - c
        e00 = c + v * x * x
        e01 = v * x * y - s * z
        e02 = v * x * z + s * y
        e10 = v * x * y + s * z
        e11 = c + v * y * y
        e12 = v * y * z - s * x
        e20 = v * x * z - s * y
        e21 = v * y * z + s * x
        e22 = c + v * z * z
        for r in range(3):
            p0 = placement_rotation[i, r, 0]
            p1 = placement_rotation[i, r, 1]
            p2 = placement_rotation[i, r, 2]
            work[i, 3 * r + 0] = p0 * e00 + p1 * e10 + p2 * e20
            work[i, 3 * r + 1] = p0 * e01 + p1 * e11 + p2 * e21
            work[i, 3 * r + 2] = p0 * e02 + p1 * e12 + p2 * e22


@numba.njit(cache=True)
def _check_work(n, work):
    if work.ndim != 2 or work.shape[0] < n or work.shape[1] < WORK_COLUMNS + n:
        raise ValueError("work must have shape (n, WORK_COLUMNS + n); use ChainParameters.workspace()")


@numba.njit(cache=True)
def _check_vec(n, v):
    if v.shape[0] != n:
        raise ValueError("q, qd, qdd, tau and out must have shape (n,)")


@numba.njit(cache=True, inline="always")
def _force_to_parent(work, i, placement_translation, fx, fy, fz, nx, ny, nz):
    """A spatial force at joint ``i``'s frame (force f, moment n), expressed in its parent's frame.

    ``f_p = R f``, ``n_p = R n + t x f_p`` with the rotation ``R`` (rows in ``work[i, 0:9]``)
    and translation ``t`` of joint ``i`` in its parent. Returns ``(Fx, Fy, Fz, Nx, Ny, Nz)``.
    """
    r00 = work[i, 0]
    r01 = work[i, 1]
    r02 = work[i, 2]
    r10 = work[i, 3]
    r11 = work[i, 4]
    r12 = work[i, 5]
    r20 = work[i, 6]
    r21 = work[i, 7]
    r22 = work[i, 8]
    tx = placement_translation[i, 0]
    ty = placement_translation[i, 1]
    tz = placement_translation[i, 2]
    Fx = r00 * fx + r01 * fy + r02 * fz
    Fy = r10 * fx + r11 * fy + r12 * fz
    Fz = r20 * fx + r21 * fy + r22 * fz
    Nx = r00 * nx + r01 * ny + r02 * nz + (ty * Fz - tz * Fy)
    Ny = r10 * nx + r11 * ny + r12 * nz + (tz * Fx - tx * Fz)
    Nz = r20 * nx + r21 * ny + r22 * nz + (tx * Fy - ty * Fx)
    return Fx, Fy, Fz, Nx, Ny, Nz

