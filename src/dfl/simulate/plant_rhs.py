"""The plant's right-hand side in numba: applied torque, forward dynamics, ``D(q)`` and its
factor, the controller's model torque, the desired trajectory and the continuous law.

Plant, state ``x = (q, qd)``::

    (M(q) + diag(Jr)) qdd = gain V - (c(q,qd) + g(q)) - Dm qd - tau_coulomb(qd)

solved at every right-hand-side evaluation (:func:`_rhs`, :func:`plant_acceleration`) by the
O(n) Articulated-Body Algorithm with ``Jr`` as joint armature
(:func:`dfl.models.compiled._aba_core`; False if the matrix is not positive definite, which
the loops report as :data:`~dfl.simulate.loop_status.STATUS_NOT_PD`). The digital loop also
factors ``D(q_k)`` by CRBA + Cholesky once per sample (:func:`_plant_factor`) for the
voltage restart, the controller-model reuse and the exponential integrator.

``P`` a :class:`~dfl.simulate.bundles.PlantBundle`, ``C`` a
:class:`~dfl.simulate.bundles.ControllerModel`, ``dyn`` a
:class:`~dfl.simulate.bundles.Dynamics`, ``law`` None (the plant under the held voltage) or
a :class:`~dfl.simulate.bundles.ContinuousLaw` (see :mod:`dfl.simulate.kernels`).

One of the simulation kernels' modules: use it through :mod:`dfl.simulate.kernels`, whose
import drops this module's numba cache when a file it inlines changed.
"""

from __future__ import annotations

import numba
import numpy as np

from .._numba_cache import configure as _configure_numba_cache
from .._numba_cache import njit_borrowed
from ..models.compiled import (
    ChainArgs,
    _aba_core,
    _crba_core,
    _is_serial,
    _joint_rotations,
    _rnea_core,
    _zero_unrelated,
)

_configure_numba_cache()   # before the @njit(cache=True) decorators below (compiled.py ran it too)

__all__ = ["plant_acceleration"]


@numba.njit(cache=True, inline="always")
def _chain(A):
    """The chain of a plant or controller bundle as one :class:`~dfl.models.compiled.ChainArgs`.

    :class:`PlantBundle` and :class:`ControllerModel` are different types, and numba
    compiles a function once per argument type: passing ``_chain(P)`` and ``_chain(C)``
    lets both share one compiled :func:`_bias_and_inertia` (its ~1 s compile is paid once).
    """
    return ChainArgs(A.parent, A.placement_rotation, A.placement_translation, A.axis, A.mass, A.com,
                     A.inertia_com, A.gravity, A.work)


@njit_borrowed
def _bias_and_inertia(A, q, qd, b, M):
    """``b <- c(q, qd) + g(q)`` and ``M <- M(q)`` (rigid arm) sharing one set of joint rotations.

    ``A``: a :class:`~dfl.models.compiled.ChainArgs`. This is ``bias_kernel`` followed by
    ``mass_matrix_kernel`` without recomputing the rotations (and without their shape
    checks: the engine builds every array).
    """
    work = A.work
    _joint_rotations(A.placement_rotation, A.axis, q, work)
    _rnea_core(A.parent, A.placement_translation, A.axis, A.mass, A.com, A.inertia_com, A.gravity, work, q, qd, q,
               True, False, b)
    _inertia_from_rotations(A, M)


@numba.njit(cache=True, inline="always")
def _inertia_from_rotations(A, M):
    """``M <- M(q)`` (rigid arm) by CRBA, the joint rotations for ``q`` already in ``A.work[:, 0:9]``.

    The CRBA writes every workspace column it reads besides the rotations, so ``M`` does not
    depend on what ran before (an RNEA or not).
    """
    if not _is_serial(A.parent):
        _zero_unrelated(A.parent, M, 0)
    _crba_core(A.parent, A.placement_translation, A.axis, A.mass, A.com, A.inertia_com, A.work, M, 0)


@njit_borrowed
def _chol_apply(L, b):
    """Solve ``L L^T y = b`` in place with the factor in L's lower triangle (from _plant_factor)."""
    n = b.shape[0]
    for i in range(n):
        s = b[i]
        for k in range(i):
            s -= L[i, k] * b[k]
        b[i] = s / L[i, i]
    for i in range(n - 1, -1, -1):
        s = b[i]
        for k in range(i + 1, n):
            s -= L[k, i] * b[k]
        b[i] = s / L[i, i]


@numba.njit(cache=True, inline="always")
def _coulomb_friction(pos, neg, band, w):
    """Coulomb friction torque [N m] of one joint at velocity ``w`` [rad/s]: ``pos`` (``w >= 0``) or
    ``-neg`` times ``tanh(w / band)``, or times ``sign(w)`` when ``band`` is 0 (the compiled form of
    :meth:`dfl.models.motors.Motors.coulomb_torque`, with the levels reflected to the joint)."""
    if pos == 0.0 and neg == 0.0:
        return 0.0
    level = pos if w >= 0.0 else -neg
    if band > 0.0:
        s = np.tanh(w / band)
    elif w > 0.0:
        s = 1.0
    elif w < 0.0:
        s = -1.0
    else:
        s = 0.0
    return level * s


@numba.njit(cache=True, inline="always")
def _joint_torque(P, qd, V, out):
    """``out <- gain V - Dm qd - tau_coulomb(qd)`` [N m], the plant's applied joint torque."""
    n = qd.shape[0]
    Dm = P.reflected_damping
    gain = P.voltage_gain
    cpos = P.coulomb_pos
    cneg = P.coulomb_neg
    band = P.coulomb_band
    for i in range(n):
        out[i] = gain[i] * V[i] - Dm[i] * qd[i] - _coulomb_friction(cpos[i], cneg[i], band, qd[i])


@numba.njit(cache=True, inline="always")
def plant_acceleration(P, q, qd, V, out):
    """Joint accelerations of the plant under voltages V; returns False if D(q) is not PD.

    ``P`` a :class:`PlantBundle`; ``q``, ``qd``, ``V`` (n,) contiguous; ``out`` (n,) <- qdd
    [rad/s^2]. One O(n) Articulated-Body pass with the reflected rotor inertia as armature:
    ``qdd = D(q)^-1 (gain V - Dm qd - tau_coulomb - c - g)``, ``D = M + diag(Jr)``.
    """
    _joint_torque(P, qd, V, out)
    work = P.work
    _joint_rotations(P.placement_rotation, P.axis, q, work)
    return _aba_core(P.parent, P.placement_translation, P.mass, P.com, P.inertia_com, P.gravity, work,
                     P.reflected_inertia, qd, out, out)


@njit_borrowed
def _plant_factor(P, q, qd, M, b, ddiag):
    """``D(q) = M(q) + diag(Jr)`` at ``(q, qd)`` by CRBA, factored in place; returns False if not PD.

    ``M`` (n, n) <- upper triangle of ``D(q)`` and, below (diagonal included), its lower
    Cholesky factor; ``ddiag`` (n,) <- the diagonal of ``D(q)``; ``b`` (n,) <- ``c(q, qd) +
    g(q)`` (rigid arm). The loops pass ``Scratch.inertia``, ``.bias``, ``.inertia_diagonal``.
    """
    _bias_and_inertia(_chain(P), q, qd, b, M)
    return _factor_inertia(P.reflected_inertia, M, ddiag)


@njit_borrowed
def _plant_inertia_factor(P, q, M, ddiag):
    """:func:`_plant_factor` without ``c + g`` (its RNEA): ``M``, ``ddiag`` as there, the same bits.

    For the loops that only need ``D(q)`` (the restart, the exponential integrator), not the
    bias (``loop.reuse_plant_factor`` False); ``Scratch.bias`` is left alone.
    """
    A = _chain(P)
    _joint_rotations(A.placement_rotation, A.axis, q, A.work)
    _inertia_from_rotations(A, M)
    return _factor_inertia(P.reflected_inertia, M, ddiag)


@numba.njit(cache=True, inline="always")
def _factor_inertia(Jr, M, ddiag):
    """``D = M + diag(Jr)`` into ``M``'s upper triangle, its lower Cholesky factor below (diagonal
    included), ``ddiag`` <- ``diag(D)``; returns False if ``D`` is not positive definite."""
    n = Jr.shape[0]
    for i in range(n):
        M[i, i] += Jr[i]
        ddiag[i] = M[i, i]
    for j in range(n):
        d = M[j, j]
        for k in range(j):
            d -= M[j, k] * M[j, k]
        if not (d > 0.0):
            return False
        d = np.sqrt(d)
        M[j, j] = d
        for i in range(j + 1, n):
            s = M[i, j]
            for k in range(j):
                s -= M[i, k] * M[j, k]
            M[i, j] = s / d
    return True


@njit_borrowed
def _model_torque(C, q, qd, v, M, b, out):
    """Controller's ``u = (M(q) + diag(Jr)) v + c + g + Dm qd`` [N m] into out.

    ``C`` a :class:`ControllerModel`; ``M`` (n, n), ``b`` (n,) scratch.
    """
    n = q.shape[0]
    _bias_and_inertia(_chain(C), q, qd, b, M)
    Jr = C.reflected_inertia
    Dm = C.reflected_damping
    for i in range(n):
        s = b[i] + Dm[i] * qd[i] + Jr[i] * v[i]
        for j in range(n):
            s += M[i, j] * v[j]
        out[i] = s


@njit_borrowed
def _traj_eval(T, t, q, qd, qdd):
    """Desired position/velocity/acceleration at time t of a :class:`TrajectorySpec`."""
    n = q.shape[0]
    if T.kind == 1:
        amp = T.amplitude
        om = T.omega
        off = T.offset
        ph = T.phase
        for j in range(n):
            a = om[j] * t + ph[j]
            s = np.sin(a)
            c = np.cos(a)
            q[j] = off[j] + amp[j] * s
            qd[j] = amp[j] * om[j] * c
            qdd[j] = -amp[j] * om[j] * om[j] * s
        return
    br = T.breaks
    cf = T.coefficients
    m = cf.shape[0]
    ncoef = cf.shape[1]
    if t < br[0]:
        for j in range(n):
            q[j] = cf[0, 0, j]
            qd[j] = 0.0
            qdd[j] = 0.0
        return
    hold = t > br[m]
    # segment index: largest i with br[i] <= t, clipped to [0, m-1]
    lo = 0
    hi = m  # br[hi] > t or hi == m
    while hi - lo > 1:
        mid = (lo + hi) // 2
        if br[mid] <= t:
            lo = mid
        else:
            hi = mid
    i = lo
    tau = (br[m] - br[m - 1]) if hold else (t - br[i])
    if hold:
        i = m - 1
    for j in range(n):
        a = 0.0
        ad = 0.0
        add = 0.0
        for p in range(ncoef - 1, -1, -1):
            a = a * tau + cf[i, p, j]
        for p in range(ncoef - 1, 0, -1):
            ad = ad * tau + p * cf[i, p, j]
        for p in range(ncoef - 1, 1, -1):
            add = add * tau + p * (p - 1) * cf[i, p, j]
        q[j] = a
        if hold:
            qd[j] = 0.0
            qdd[j] = 0.0
        else:
            qd[j] = ad
            qdd[j] = add


@njit_borrowed
def _continuous_law(t, q, qd, law, S, V, Vc):
    """Continuous computed-torque law (a :class:`ContinuousLaw`): V (applied) and Vc (unclipped) at (t, q, qd)."""
    n = q.shape[0]
    qdes = S.q_desired
    qddes = S.qd_desired
    qdddes = S.qdd_desired
    v = S.v
    u = S.u
    Kp = law.Kp
    Kd = law.Kd
    Vmax = law.V_max
    _traj_eval(law.trajectory, t, qdes, qddes, qdddes)
    for i in range(n):
        v[i] = qdddes[i] + Kd[i] * (qddes[i] - qd[i]) + Kp[i] * (qdes[i] - q[i])
    _model_torque(law.model, q, qd, v, S.model_inertia, S.model_bias, u)
    gc = law.model.voltage_gain
    for i in range(n):
        vc = u[i] / gc[i]
        Vc[i] = vc
        if law.saturate:
            if vc > Vmax[i]:
                vc = Vmax[i]
            elif vc < -Vmax[i]:
                vc = -Vmax[i]
        V[i] = vc


@njit_borrowed
def _rhs(t, x, dyn, law, out):
    """dx/dt into out; returns False if D(q) is not positive definite.

    ``dyn`` a :class:`Dynamics`. ``law`` None: the plant under the held voltage ``dyn.V``
    (the digital loop). Then the branch below is removed at compile time and this function
    is small enough for LLVM to inline it into the integrator's stages. ``law`` a
    :class:`ContinuousLaw`: the continuous computed-torque law sets ``dyn.V`` at ``(t, x)``
    first.
    """
    n = x.shape[0] // 2
    S = dyn.scratch
    q = S.q
    qd = S.qd
    for i in range(n):
        q[i] = x[i]
        qd[i] = x[n + i]
    if law is not None:
        _continuous_law(t, q, qd, law, S, dyn.V, S.V_command)
    acc = S.qdd
    ok = plant_acceleration(dyn.plant, q, qd, dyn.V, acc)
    for i in range(n):
        out[i] = qd[i]
        out[n + i] = acc[i]
    return ok
