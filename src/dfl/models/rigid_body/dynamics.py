"""The public rigid-body kernels: inverse dynamics, bias, gravity, mass matrix, forward dynamics.

Each ``*_kernel`` takes the nine arrays of :meth:`dfl.models.compiled.ChainParameters.kernel_args`
followed by its inputs and a preallocated output (see :mod:`dfl.models.compiled` for
the calls, units and shapes), checks the shapes of what changes per call and runs the
algorithms of :mod:`~dfl.models.rigid_body.rnea`, :mod:`~dfl.models.rigid_body.crba`
and :mod:`~dfl.models.rigid_body.aba`. ``rnea``, ``mass_matrix``, ``bias``,
``gravity`` and ``forward_dynamics`` are aliases of the dispatchers.
"""

from __future__ import annotations

import numba
import numpy as np

from .aba import _aba_core
from .crba import _crba_core, _is_serial, _zero_unrelated
from .rnea import _rnea_core
from .workspace import WORK_COLUMNS, _check_vec, _check_work, _joint_rotations

__all__ = ["rnea_kernel", "mass_matrix_kernel", "bias_kernel", "gravity_kernel", "forward_dynamics_kernel",
           "aba_kernel", "rnea", "mass_matrix", "bias", "gravity", "forward_dynamics"]


@numba.njit(cache=True)
def rnea_kernel(parent, placement_rotation, placement_translation, axis, mass, com, inertia_com,
                gravity, work, q, qd, qdd, out):
    """Inverse dynamics: out (n,) <- M(q) qdd + C(q, qd) qd + g(q)  [N m]."""
    n = parent.shape[0]
    _check_work(n, work)
    _check_vec(n, q)
    _check_vec(n, qd)
    _check_vec(n, qdd)
    _check_vec(n, out)
    _joint_rotations(placement_rotation, axis, q, work)
    _rnea_core(parent, placement_translation, axis, mass, com, inertia_com, gravity,
               work, q, qd, qdd, True, True, out)


@numba.njit(cache=True)
def bias_kernel(parent, placement_rotation, placement_translation, axis, mass, com, inertia_com,
                gravity, work, q, qd, out):
    """Nonlinear effects: out (n,) <- C(q, qd) qd + g(q)  [N m]."""
    n = parent.shape[0]
    _check_work(n, work)
    _check_vec(n, q)
    _check_vec(n, qd)
    _check_vec(n, out)
    _joint_rotations(placement_rotation, axis, q, work)
    _rnea_core(parent, placement_translation, axis, mass, com, inertia_com, gravity,
               work, q, qd, q, True, False, out)


@numba.njit(cache=True)
def gravity_kernel(parent, placement_rotation, placement_translation, axis, mass, com, inertia_com,
                   gravity, work, q, out):
    """Generalized gravity: out (n,) <- g(q)  [N m]."""
    n = parent.shape[0]
    _check_work(n, work)
    _check_vec(n, q)
    _check_vec(n, out)
    _joint_rotations(placement_rotation, axis, q, work)
    _rnea_core(parent, placement_translation, axis, mass, com, inertia_com, gravity,
               work, q, q, q, False, False, out)


@numba.njit(cache=True)
def mass_matrix_kernel(parent, placement_rotation, placement_translation, axis, mass, com,
                       inertia_com, gravity, work, q, out):
    """Joint-space inertia matrix: out (n, n) <- M(q), full and symmetric  [kg m^2]."""
    n = parent.shape[0]
    _check_work(n, work)
    _check_vec(n, q)
    if out.ndim != 2 or out.shape[0] != n or out.shape[1] != n:
        raise ValueError("out must have shape (n, n)")
    _joint_rotations(placement_rotation, axis, q, work)
    if not _is_serial(parent):
        _zero_unrelated(parent, out, 0)
    _crba_core(parent, placement_translation, axis, mass, com, inertia_com, work, out, 0)


@numba.njit(cache=True)
def forward_dynamics_kernel(parent, placement_rotation, placement_translation, axis, mass, com,
                            inertia_com, gravity, work, q, qd, tau, out):
    """Forward dynamics: out (n,) <- M(q)^-1 (tau - C(q, qd) qd - g(q))  [rad/s^2].

    Uses CRBA + in-place Cholesky in the workspace; raises ValueError if M(q)
    is not positive definite.
    """
    n = parent.shape[0]
    _check_work(n, work)
    _check_vec(n, q)
    _check_vec(n, qd)
    _check_vec(n, tau)
    _check_vec(n, out)
    _joint_rotations(placement_rotation, axis, q, work)
    _rnea_core(parent, placement_translation, axis, mass, com, inertia_com, gravity,
               work, q, qd, q, True, False, out)
    for i in range(n):
        out[i] = tau[i] - out[i]
    off = WORK_COLUMNS
    if not _is_serial(parent):
        _zero_unrelated(parent, work, off)
    _crba_core(parent, placement_translation, axis, mass, com, inertia_com, work, work, off)
    # Cholesky M = L L^T, L stored in the lower triangle of the M block
    for j in range(n):
        d = work[j, off + j]
        for k in range(j):
            d -= work[j, off + k] * work[j, off + k]
        if not (d > 0.0):
            raise ValueError("forward_dynamics_kernel: mass matrix is not positive definite")
        d = np.sqrt(d)
        work[j, off + j] = d
        for i in range(j + 1, n):
            s = work[i, off + j]
            for k in range(j):
                s -= work[i, off + k] * work[j, off + k]
            work[i, off + j] = s / d
    # L y = b
    for i in range(n):
        s = out[i]
        for k in range(i):
            s -= work[i, off + k] * out[k]
        out[i] = s / work[i, off + i]
    # L^T x = y
    for i in range(n - 1, -1, -1):
        s = out[i]
        for k in range(i + 1, n):
            s -= work[k, off + i] * out[k]
        out[i] = s / work[i, off + i]


@numba.njit(cache=True)
def aba_kernel(parent, placement_rotation, placement_translation, axis, mass, com, inertia_com,
               gravity, work, armature, q, qd, tau, out):
    """Forward dynamics with joint armature by the O(n) Articulated-Body Algorithm:
    out (n,) <- (M(q) + diag(armature))^-1 (tau - C(q, qd) qd - g(q))  [rad/s^2].

    ``armature`` (n,) [kg m^2] is added on the joint-space diagonal exactly like
    pinocchio's ``model.armature`` (e.g. reflected rotor inertia ``Jm/r^2``).
    Raises ValueError if an articulated pivot is not positive (D not positive definite).
    """
    n = parent.shape[0]
    _check_work(n, work)
    _check_vec(n, q)
    _check_vec(n, qd)
    _check_vec(n, tau)
    _check_vec(n, out)
    _check_vec(n, armature)
    for i in range(n):
        if axis[i, 0] != 0.0 or axis[i, 1] != 0.0 or axis[i, 2] != 1.0:
            raise ValueError("aba_kernel: every joint axis must be e_z; pass ChainParameters.kernel_args()")
    _joint_rotations(placement_rotation, axis, q, work)
    if not _aba_core(parent, placement_translation, mass, com, inertia_com, gravity,
                     work, armature, qd, tau, out):
        raise ValueError("aba_kernel: M(q) + diag(armature) is not positive definite")


# Short aliases (same dispatchers).
rnea = rnea_kernel
mass_matrix = mass_matrix_kernel
bias = bias_kernel
gravity = gravity_kernel
forward_dynamics = forward_dynamics_kernel

