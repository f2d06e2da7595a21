"""numba hot loops of the simulator: plant dynamics, control laws, DOP853 integrators.

Everything here is ``@numba.njit(cache=True)`` and allocation-free inside the
loops; :mod:`dfl.simulate.engine` builds the arrays once and calls
:func:`digital_run` / :func:`continuous_run` (in chunks when a progress callback
is given).

Argument bundles
----------------
Named tuples of :mod:`dfl.simulate.bundles`, built there in Python (numba compiles a
field read as a tuple index). ``P`` a :class:`~dfl.simulate.bundles.PlantBundle`
(chain, motors reflected to the joints, Coulomb friction), ``C`` a
:class:`~dfl.simulate.bundles.ControllerModel`, ``dyn`` a
:class:`~dfl.simulate.bundles.Dynamics` (plant, applied voltage, scratch), ``it`` an
:class:`~dfl.simulate.bundles.Integrator` (state, tolerances, buffers, counters), ``IF``
an :class:`~dfl.simulate.bundles.ExponentialIntegrator`; the loops' own bundles
(:class:`~dfl.simulate.bundles.DigitalLoop`, ``ControllerState``, ``SampleRecord``,
``DigitalOutput``, ``ContinuousLaw``, ``ContinuousOutput``) are described at
:func:`digital_run` and :func:`continuous_run`.

``law`` (the integrator's right-hand side) and ``IF`` stay separate arguments: ``law =
None`` in the digital loop (the plant under the held voltage; numba removes the law's
branch at compile time, so the stages' right-hand side is small and inlined), a
:class:`~dfl.simulate.bundles.ContinuousLaw` in the continuous loop; likewise ``IF =
None`` (the continuous loop) leaves the exponential integrator's code out. numba prunes
such branches on arguments only, not on fields of a tuple.

Plant, state ``x = (q, qd)``::

    (M(q) + diag(Jr)) qdd = gain V - (c(q,qd) + g(q)) - Dm qd - tau_coulomb(qd)

solved at every right-hand-side evaluation by the O(n) Articulated-Body Algorithm with
``Jr`` as joint armature (:func:`dfl.models.compiled._aba_core`; status
:data:`STATUS_NOT_PD` if the matrix is not positive definite). The digital loop also
factors ``D(q_k)`` by CRBA + Cholesky once per sample (:func:`_plant_factor`) for the
voltage restart, the controller-model reuse and the exponential integrator.

Integrator
----------
Dormand & Prince's explicit Runge-Kutta 8(5,3) ("DOP853", Hairer, Norsett &
Wanner, *Solving ODEs I*, §II.10) with the coefficients, error estimator
(combined 5th/3rd order) and step-size controller of
``scipy.integrate.solve_ivp(method="DOP853")`` (safety 0.9, factor limits
0.2 .. 10, exponent -1/8, initial step by Hairer's rule). ``rtol`` and
``atol`` act per state component as in scipy. The digital loop restarts the
integration at every sample instant (the held voltage jumps there): the
derivative is updated with the new voltage (one Cholesky solve), and the first
step of an interval is tried with the size the controller proposed after the first
step of the previous interval. Output points inside an interval come from the pair's
dense output (Hairer's 7th-order interpolant: three more evaluations in a step that
holds one), not from steps ending there. A step that would cross the slope jump of an
asymmetric Coulomb friction at zero velocity ends on it instead (:func:`_kink_landing`).

Optionally (``IF.enabled``, the digital loop's default "exponential" integrator) the
same pair is applied after taking the motors' linear velocity damping out exactly
(Lawson-type exponential Runge-Kutta, see :func:`_dop853_step`); the error
estimate is mapped back to ``(q, qd)``, so the tolerances keep their meaning.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from .._numba_cache import configure as _configure_numba_cache
from ..models.compiled import (
    ChainArgs,
    _aba_core,
    _crba_core,
    _is_serial,
    _joint_rotations,
    _rnea_core,
    _zero_unrelated,
)
from ._dop853_tableau import _A, _A_EXTRA, _B, _C, _C_EXTRA, _D, _E3, _E5, _NST
from .bundles import (
    WORK_ERROR_3,
    WORK_ERROR_5,
    WORK_F_NEW,
    WORK_STAGE_INPUT,
    WORK_STAGE_STATE,
    WORK_V_NEW,
    WORK_V_START,
    WORK_X_NEW,
)

_configure_numba_cache()   # before the @njit(cache=True) decorators below (compiled.py ran it too)

__all__ = [
    "STATUS_OK",
    "STATUS_NONFINITE",
    "STATUS_Q_BOUND",
    "STATUS_QD_BOUND",
    "STATUS_STEP_UNDERFLOW",
    "STATUS_NOT_PD",
    "STATUS_MAX_STEPS",
    "STATUS_TEXT",
    "digital_run",
    "continuous_run",
    "plant_acceleration",
    "integrate_held",
]

STATUS_OK = 0
STATUS_NONFINITE = 1
STATUS_Q_BOUND = 2
STATUS_QD_BOUND = 3
STATUS_STEP_UNDERFLOW = 4
STATUS_NOT_PD = 5
STATUS_MAX_STEPS = 6

#: Human-readable reason per status code.
STATUS_TEXT = {
    STATUS_OK: "ok",
    STATUS_NONFINITE: "the state became NaN or infinite",
    STATUS_Q_BOUND: "|q| exceeded the position bound",
    STATUS_QD_BOUND: "|qd| exceeded the velocity bound",
    STATUS_STEP_UNDERFLOW: "the integrator step size underflowed (the solution is blowing up or is too stiff)",
    STATUS_NOT_PD: "the inertia matrix D(q) is not positive definite",
    STATUS_MAX_STEPS: "too many integrator steps in one interval",
}


_MAX_STEPS_PER_INTERVAL = 200000
#: Joint motion (rad) after which the digital loop rebuilds the exponential integrator's L.
IF_REFRESH_RAD = 0.1
_SAFETY = 0.9
_MIN_FACTOR = 0.2
_MAX_FACTOR = 10.0
_ERROR_EXPONENT = -1.0 / 8.0
_EPS = np.finfo(np.float64).eps
#: A friction kink predicted within this fraction of a step is crossed, not landed on (_kink_landing).
_KINK_MIN_FRACTION = 1e-6


# --------------------------------------------------------------------------- dynamics
@numba.njit(cache=True, inline="always")
def _chain(A):
    """The chain of a plant or controller bundle as one :class:`~dfl.models.compiled.ChainArgs`.

    :class:`PlantBundle` and :class:`ControllerModel` are different types, and numba
    compiles a function once per argument type: passing ``_chain(P)`` and ``_chain(C)``
    lets both share one compiled :func:`_bias_and_inertia` (its ~1 s compile is paid once).
    """
    return ChainArgs(A.parent, A.placement_rotation, A.placement_translation, A.axis, A.mass, A.com,
                     A.inertia_com, A.gravity, A.work)


@numba.njit(cache=True)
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


@numba.njit(cache=True)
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
def _joint_torque(P, qd, V, out):
    """``out <- gain V - Dm qd - tau_coulomb(qd)`` [N m], the plant's applied joint torque."""
    n = qd.shape[0]
    Dm = P.reflected_damping
    gain = P.voltage_gain
    cpos = P.coulomb_pos
    cneg = P.coulomb_neg
    band = P.coulomb_band
    for i in range(n):
        fr = 0.0
        if cpos[i] != 0.0 or cneg[i] != 0.0:
            w = qd[i]
            level = cpos[i] if w >= 0.0 else -cneg[i]
            if band > 0.0:
                s = np.tanh(w / band)
            elif w > 0.0:
                s = 1.0
            elif w < 0.0:
                s = -1.0
            else:
                s = 0.0
            fr = level * s
        out[i] = gain[i] * V[i] - Dm[i] * qd[i] - fr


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


@numba.njit(cache=True)
def _plant_factor(P, q, qd, M, b, ddiag):
    """``D(q) = M(q) + diag(Jr)`` at ``(q, qd)`` by CRBA, factored in place; returns False if not PD.

    ``M`` (n, n) <- upper triangle of ``D(q)`` and, below (diagonal included), its lower
    Cholesky factor; ``ddiag`` (n,) <- the diagonal of ``D(q)``; ``b`` (n,) <- ``c(q, qd) +
    g(q)`` (rigid arm). The loops pass ``Scratch.inertia``, ``.bias``, ``.inertia_diagonal``.
    """
    _bias_and_inertia(_chain(P), q, qd, b, M)
    return _factor_inertia(P.reflected_inertia, M, ddiag)


@numba.njit(cache=True)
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


@numba.njit(cache=True)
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


@numba.njit(cache=True)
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


@numba.njit(cache=True)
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


@numba.njit(cache=True)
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

# --------------------------------------------------------------------------- integrator
@numba.njit(cache=True)
def _rms_scaled(a, y, rtol, atol):
    s = 0.0
    for i in range(a.shape[0]):
        v = a[i] / (atol + abs(y[i]) * rtol)
        s += v * v
    return np.sqrt(s / a.shape[0])


@numba.njit(cache=True)
def _initial_step(t0, interval, dyn, law, it):
    """Hairer's starting step (scipy.integrate._ivp.common.select_initial_step, order 7) from ``(t0, it.x)``."""
    x = it.x
    f = it.f
    rtol = it.rtol
    atol = it.atol
    ytmp = it.work[WORK_STAGE_INPUT]
    f1 = it.stages[1]
    d0 = _rms_scaled(x, x, rtol, atol)
    d1 = _rms_scaled(f, x, rtol, atol)
    if d0 < 1e-5 or d1 < 1e-5:
        h0 = 1e-6
    else:
        h0 = 0.01 * d0 / d1
    if h0 > interval:
        h0 = interval
    for i in range(x.shape[0]):
        ytmp[i] = x[i] + h0 * f[i]
    _rhs(t0 + h0, ytmp, dyn, law, f1)
    it.counters[0] += 1
    s = 0.0
    for i in range(x.shape[0]):
        v = (f1[i] - f[i]) / (atol + abs(x[i]) * rtol)
        s += v * v
    d2 = np.sqrt(s / x.shape[0]) / h0
    if d1 <= 1e-15 and d2 <= 1e-15:
        h1 = max(1e-6, h0 * 1e-3)
    else:
        h1 = (0.01 / max(d1, d2)) ** (1.0 / 8.0)
    return min(100.0 * h0, h1, interval)


@numba.njit(cache=True)
def _phis(lam, tau):
    """``(exp(x), (exp(x) - 1)/lam, (exp(x) - 1 - x)/lam^2)`` with ``x = lam tau``.

    Series for ``|x| < 1e-3`` (relative error < 1e-13); otherwise direct formulas, whose
    cancellation error (about ``1e-16 / x^2`` relative in the third) stays below 1e-10
    relative and only multiplies a small correction.
    """
    x = lam * tau
    if abs(x) < 1e-3:
        return (1.0 + x * (1.0 + x * (0.5 + x / 6.0)),
                tau * (1.0 + x * (0.5 + x * (1.0 / 6.0 + x / 24.0))),
                tau * tau * (0.5 + x * (1.0 / 6.0 + x * (1.0 / 24.0 + x / 120.0))))
    em1 = math.expm1(x)
    return em1 + 1.0, em1 / lam, (em1 - x) / (lam * lam)


@numba.njit(cache=True, inline="always")
def _phi_row(lam, tau, tb):
    """``tb (4, n) <- (exp(lam tau), psi1, psi2, exp(-lam tau))``: one node's row of the phi table."""
    for i in range(lam.shape[0]):
        e, p1, p2 = _phis(lam[i], tau)
        tb[0, i] = e
        tb[1, i] = p1
        tb[2, i] = p2
        tb[3, i] = 1.0 / e


@numba.njit(cache=True)
def _phi_table(lam, h, tab):
    """``tab[s] = (exp(lam tau), psi1, psi2, exp(-lam tau))`` at the 12 stage nodes ``tau = c_s h``
    and (``s = 12``) at ``tau = h``; shape (13, 4, n)."""
    for s in range(_NST + 1):
        _phi_row(lam, h if s == _NST else _C[s] * h, tab[s])


@numba.njit(cache=True, inline="always")
def _if_state(v, cz, tb, Tm, y):
    """True state ``y = (q, qd)`` from the RK variables ``v = (v_q, v_z)`` at a node.

    Exact flow of the frozen affine part: ``z = e v_z + psi1 c_z``,
    ``q = v_q + Tm (psi1 v_z + psi2 c_z)``, ``qd = Tm z`` (``c_z = cz[:n]``, ``tb`` the node's
    row of the phi table). Leaves ``z`` in ``cz[3n:4n]``.
    """
    n = Tm.shape[0]
    for i in range(n):
        cz[n + i] = tb[1, i] * v[n + i] + tb[2, i] * cz[i]
        cz[3 * n + i] = tb[0, i] * v[n + i] + tb[1, i] * cz[i]
    for i in range(n):
        a = 0.0
        b = 0.0
        for j in range(n):
            a += Tm[i, j] * cz[n + j]
            b += Tm[i, j] * cz[3 * n + j]
        y[i] = v[i] + a
        y[n + i] = b


@numba.njit(cache=True, inline="always")
def _if_stage(f, cz, lam, tb, Tm, Ti, out):
    """RK stage value ``G = exp(-L tau) R`` from the true derivative ``f`` at the node.

    ``R_z = Tinv qdd - lam z - c_z`` (``z`` in ``cz[3n:4n]``); ``G_z = exp(-lam tau) R_z``,
    ``G_q = Tm (-psi1 exp(-lam tau)) R_z``. ``out`` may alias ``f``.
    """
    n = lam.shape[0]
    for i in range(n):
        a = 0.0
        for j in range(n):
            a += Ti[i, j] * f[n + j]
        r = a - lam[i] * cz[3 * n + i] - cz[i]
        cz[n + i] = tb[3, i] * r
        cz[2 * n + i] = -tb[1, i] * tb[3, i] * r
    for i in range(n):
        a = 0.0
        for j in range(n):
            a += Tm[i, j] * cz[2 * n + j]
        out[i] = a
        out[n + i] = cz[n + i]


@numba.njit(cache=True, inline="always")
def _stage_input(a_row, rows, K, v, h, y):
    """``y = v + h sum_(j < rows) a_row[j] K[j]``, a stage's input state (zero coefficients
    skipped; the loop over the state innermost, vectorised)."""
    n2 = v.shape[0]
    for i in range(n2):
        y[i] = 0.0
    for j in range(rows):
        a = a_row[j]
        if a != 0.0:
            for i in range(n2):
                y[i] += a * K[j, i]
    for i in range(n2):
        y[i] = v[i] + h * y[i]


@numba.njit(cache=True)
def _dop853_step(t, h, dyn, law, IF, it):
    """One DOP853 step of size h from ``(t, x)`` with derivative ``f = f(t, x)`` (``it.x``, ``it.f``).

    ``it`` an :class:`Integrator`; the new state goes to its row ``WORK_X_NEW``, its
    derivative to ``WORK_F_NEW``. Without integrating factor (``IF`` None or not
    ``IF.enabled``) this is scipy's DOP853 step (``G = f``).

    With it, the step is an exponential (Lawson-type, affine) Runge-Kutta step built on
    the DOP853 tableau: write ``f(y) = L y + c + R(y)`` with the linear velocity damping
    ``L = [[0, I], [0, B]]``, ``B = -D(q_ref)^-1 Dm = Tm diag(lam) Tm^-1`` (frozen, see
    :func:`_damping_modes`) and ``c = f(x) - L x`` (frozen for the step, so ``R(x) = 0``).
    The affine part is integrated exactly (``exp``/phi functions in the modal
    coordinates ``z = Tm^-1 qd``); the RK pair integrates the transformed remainder
    ``v' = exp(-L tau) R(y)``, with every stage evaluated at the true state. For any
    frozen ``L`` the order of DOP853 is kept; the remainder (Coriolis, gravity and
    ``D(q)`` changes) is small and slow, so steps are longer. The new state and the
    error estimate are mapped back to ``(q, qd)``: rtol/atol keep their meaning.

    ``IF`` an :class:`ExponentialIntegrator`: ``phi_table`` (13, 4, n) the phi functions at
    the nodes for the step ``phi_key[0]`` (valid if ``phi_key[1] == 1``; rebuilt when h
    changes). ``dyn.scratch.exponential_work`` (4n,) holds ``c_z`` and scratch. Returns the
    scaled error norm (inf if the new state is not finite) and whether D(q) stayed
    positive definite.
    """
    x = it.x
    f = it.f
    K = it.stages
    rtol = it.rtol
    atol = it.atol
    n2 = x.shape[0]
    n = n2 // 2
    W = it.work
    ytmp = W[WORK_STAGE_INPUT]
    xnew = W[WORK_X_NEW]
    fnew = W[WORK_F_NEW]
    ex = W[WORK_ERROR_5]
    ys = W[WORK_STAGE_STATE]
    xv = W[WORK_V_START]
    xnv = W[WORK_V_NEW]
    cz = dyn.scratch.exponential_work
    er = W[WORK_ERROR_3]
    ok = True
    if IF is not None and IF.enabled:
        lam = IF.lam
        Ti = IF.modes_inverse
        tab = IF.phi_table
        key = IF.phi_key
        if key[1] != 1.0 or key[0] != h:
            _phi_table(lam, h, tab)
            key[0] = h
            key[1] = 1.0
        # RK variables at the start: (q, z), z = Tinv qd; c_z = Tinv qdd - lam z; K[0] = 0
        for i in range(n):
            xv[i] = x[i]
            a = 0.0
            b = 0.0
            for j in range(n):
                a += Ti[i, j] * x[n + j]
                b += Ti[i, j] * f[n + j]
            xv[n + i] = a
            cz[i] = b - lam[i] * a
        for i in range(n2):
            K[0, i] = 0.0
    else:
        for i in range(n2):
            xv[i] = x[i]
            K[0, i] = f[i]
    for s in range(1, _NST):
        tau = _C[s] * h
        _stage_input(_A[s], s, K, xv, h, ytmp)
        if IF is not None and IF.enabled:
            _if_state(ytmp, cz, IF.phi_table[s], IF.modes, ys)
            if not _rhs(t + tau, ys, dyn, law, K[s]):
                ok = False
            _if_stage(K[s], cz, IF.lam, IF.phi_table[s], IF.modes, IF.modes_inverse, K[s])
        else:
            if not _rhs(t + tau, ytmp, dyn, law, K[s]):
                ok = False
    for i in range(n2):
        xnv[i] = 0.0
    for j in range(_NST):
        bj = _B[j]
        if bj != 0.0:
            for i in range(n2):
                xnv[i] += bj * K[j, i]
    for i in range(n2):
        xnv[i] = xv[i] + h * xnv[i]
    if IF is not None and IF.enabled:
        _if_state(xnv, cz, IF.phi_table[_NST], IF.modes, xnew)
    else:
        for i in range(n2):
            xnew[i] = xnv[i]
    finite = True
    for i in range(n2):
        if not np.isfinite(xnew[i]):
            finite = False
    it.counters[0] += _NST
    if not finite:
        return np.inf, ok
    if not _rhs(t + h, xnew, dyn, law, fnew):
        ok = False
    # error estimates (E3[12] = E5[12] = 0: the stage at the new point is not needed)
    for i in range(n2):
        xv[i] = 0.0
        xnv[i] = 0.0
    for j in range(_NST):
        c5 = _E5[j]
        c3 = _E3[j]
        if c5 != 0.0 or c3 != 0.0:
            for i in range(n2):
                xv[i] += c5 * K[j, i]
                xnv[i] += c3 * K[j, i]
    if IF is not None and IF.enabled:
        # the error is linear in v: map it with the linear part exp(L h) only
        Tm = IF.modes
        tb = IF.phi_table[_NST]
        for i in range(n):
            e = tb[0, i]
            p1 = tb[1, i]
            ys[i] = p1 * xv[n + i]
            ys[n + i] = e * xv[n + i]
            ytmp[i] = p1 * xnv[n + i]
            ytmp[n + i] = e * xnv[n + i]
        for i in range(n):
            a5 = 0.0
            b5 = 0.0
            a3 = 0.0
            b3 = 0.0
            for j in range(n):
                a5 += Tm[i, j] * ys[j]
                b5 += Tm[i, j] * ys[n + j]
                a3 += Tm[i, j] * ytmp[j]
                b3 += Tm[i, j] * ytmp[n + j]
            ex[i] = xv[i] + a5
            ex[n + i] = b5
            er[i] = xnv[i] + a3
            er[n + i] = b3
        for i in range(n2):
            xv[i] = ex[i]
            xnv[i] = er[i]
    err5 = 0.0
    err3 = 0.0
    for i in range(n2):
        sc = atol + max(abs(x[i]), abs(xnew[i])) * rtol
        e5 = xv[i] / sc
        e3 = xnv[i] / sc
        err5 += e5 * e5
        err3 += e3 * e3
    if not (np.isfinite(err5) and np.isfinite(err3)):
        return np.inf, ok
    if err5 == 0.0 and err3 == 0.0:
        return 0.0, ok
    denom = err5 + 0.01 * err3
    return abs(h) * err5 / np.sqrt(denom * n2), ok


@numba.njit(cache=True)
def _damping_modes(Lc, Dm, IF):
    """Modal decomposition of the velocity damping ``B = -D^-1 Dm`` into ``IF.lam``, ``IF.modes``
    (``Tm``) and ``IF.modes_inverse`` (``Tinv``) of an :class:`ExponentialIntegrator`.

    ``IF.q_ref`` is not touched, the phi table is invalidated (``phi_key[1] = 0``).
    ``Lc``: lower Cholesky factor of ``D`` (lower triangle, as left by :func:`_plant_factor`
    in ``Scratch.inertia``). With ``A = L^-1 diag(sqrt(Dm))`` and ``A A^T = Y diag(mu) Y^T``:
    ``B = -Tm diag(mu) Tm^-1``, ``Tm = L^-T Y``, ``Tm^-1 = Y^T L^T``, ``lam = -mu <= 0``.
    """
    n = Dm.shape[0]
    work = np.empty((n, n))
    lam = IF.lam
    Tm = IF.modes
    Ti = IF.modes_inverse
    # work <- L^-1 diag(sqrt(Dm)), column by column (forward substitution)
    for c in range(n):
        for i in range(n):
            s = np.sqrt(Dm[c]) if i == c else 0.0
            for k in range(i):
                s -= Lc[i, k] * work[k, c]
            work[i, c] = s / Lc[i, i]
    Cm = np.empty((n, n))
    for i in range(n):
        for j in range(n):
            s = 0.0
            for k in range(n):
                s += work[i, k] * work[j, k]
            Cm[i, j] = s
    IF.phi_key[1] = 0.0
    mu, Y = np.linalg.eigh(Cm)
    for i in range(n):
        lam[i] = -mu[i] if mu[i] > 0.0 else 0.0
    # Tm = L^-T Y (back substitution with L^T), Tinv = Y^T L^T
    for c in range(n):
        for i in range(n - 1, -1, -1):
            s = Y[i, c]
            for k in range(i + 1, n):
                s -= Lc[k, i] * Tm[k, c]
            Tm[i, c] = s / Lc[i, i]
    for i in range(n):
        for j in range(n):
            s = 0.0
            for k in range(j + 1):
                s += Y[k, i] * Lc[j, k]
            Ti[i, j] = s


@numba.njit(cache=True)
def _check_state(x, qb, qdb, info):
    """Divergence checks; sets info[0] (status) and info[1] (0-based joint)."""
    n = x.shape[0] // 2
    for i in range(n):
        if not (np.isfinite(x[i]) and np.isfinite(x[n + i])):
            info[0] = STATUS_NONFINITE
            info[1] = i
            return False
    for i in range(n):
        if abs(x[i]) > qb:
            info[0] = STATUS_Q_BOUND
            info[1] = i
            return False
    for i in range(n):
        if abs(x[n + i]) > qdb:
            info[0] = STATUS_QD_BOUND
            info[1] = i
            return False
    return True


@numba.njit(cache=True, inline="always")
def _accepted_factor(err, rejected):
    """Next-step factor after an accepted step (``err < 1``): scipy's DOP853 controller
    (safety 0.9, exponent -1/8, at most x10), with no growth right after a rejection."""
    factor = _MAX_FACTOR if err == 0.0 else min(_MAX_FACTOR, _SAFETY * err ** _ERROR_EXPONENT)
    return min(1.0, factor) if rejected else factor


@numba.njit(cache=True, inline="always")
def _rejected_factor(err):
    """Factor on a rejected step (``err >= 1``, or not finite): at least x0.2."""
    factor = _SAFETY * err ** _ERROR_EXPONENT if np.isfinite(err) else _MIN_FACTOR
    return max(_MIN_FACTOR, factor)


@numba.njit(cache=True)
def _kink_landing(P, x, f, h, h_min):
    """The step ``h`` from ``(x, f)``, cut short to end where a joint velocity reaches zero.

    With Coulomb levels that differ by direction (``coulomb_pos != -coulomb_neg``) the
    smoothed friction ``level(qd) tanh(qd / band)`` is continuous at ``qd = 0`` but its slope
    jumps there (from ``-coulomb_neg / band`` to ``coulomb_pos / band``). A step across that
    kink has an error of the first order in its length, which the step-size controller
    (built for the 8th order) answers with rejection after rejection, down to ~1e-7 s: in a
    limit cycle that reverses every joint velocity in every sample interval, most of the
    integrator's work. A velocity ``w`` heading to zero with acceleration ``a`` (``w a < 0``)
    reaches it after about ``-w / a``; the step ends there instead, and the next one starts
    on the kink or a little before it (its crossing is predicted again, ever closer, until
    it falls within the first ``_KINK_MIN_FRACTION`` of the step, where its error is
    negligible). Crossings closer than ``h_min`` (s) are left alone too, and so is the sign
    function (``band = 0``: a jump, not a kink). Only step sizes change; the error control
    accepts or rejects as before. ``P`` a :class:`PlantBundle`. Returns the step, s (``<= h``).
    """
    band = P.coulomb_band
    if not (band > 0.0):
        return h
    n = x.shape[0] // 2
    cpos = P.coulomb_pos
    cneg = P.coulomb_neg
    out = h
    for i in range(n):
        if cpos[i] != -cneg[i]:
            w = x[n + i]
            a = f[n + i]
            if w * a < 0.0:
                t_cross = -w / a
                if t_cross < out and t_cross > _KINK_MIN_FRACTION * h and t_cross > h_min:
                    out = t_cross
    return out


@numba.njit(cache=True)
def _dense_prepare(t, h, dyn, law, IF, it, F, tab):
    """Interpolation coefficients of the step just accepted from ``(t, it.x)`` of size ``h``.

    Hairer's dense output of DOP853 (as scipy's ``DOP853._dense_output_impl``), called
    right after :func:`_dop853_step` (``it.stages[:12]`` its stages, ``it.work[WORK_F_NEW]``
    f at the new point): ``stages[12]`` <- the stage at the new point, ``stages[13:16]`` <-
    the three extra stages, ``F`` (7, 2n) <- the coefficients of the interpolating
    polynomial, ``it.work[WORK_V_START]`` <- the integration variables at the start. The
    polynomial is in the integration variables: ``(q, qd)``, or for the exponential variant
    the RK variables ``(v_q, v_z)``, whose extra stages are evaluated and mapped like the
    others (their phi functions in ``tab[0:3]``, ``tab`` (4, 4, n)); :func:`_dense_state`
    maps a point back.
    Three right-hand-side evaluations; returns False if D(q) was not positive definite at
    one of them.
    """
    x = it.x
    K = it.stages
    n2 = x.shape[0]
    n = n2 // 2
    W = it.work
    ytmp = W[WORK_STAGE_INPUT]
    ys = W[WORK_STAGE_STATE]
    v0 = W[WORK_V_START]
    dv = W[WORK_V_NEW]
    fnew = W[WORK_F_NEW]
    cz = dyn.scratch.exponential_work
    ok = True
    if IF is not None and IF.enabled:
        Ti = IF.modes_inverse
        for i in range(n):
            v0[i] = x[i]
            a = 0.0
            for j in range(n):
                a += Ti[i, j] * x[n + j]
            v0[n + i] = a
    else:
        for i in range(n2):
            v0[i] = x[i]
    for i in range(n2):
        dv[i] = 0.0
    for j in range(_NST):
        bj = _B[j]
        if bj != 0.0:
            for i in range(n2):
                dv[i] += bj * K[j, i]
    for i in range(n2):
        dv[i] = h * dv[i]
    # the stage at the new point (the exponential variant: G there, from z_new and f_new)
    if IF is not None and IF.enabled:
        for i in range(n2):
            ytmp[i] = v0[i] + dv[i]
        _if_state(ytmp, cz, IF.phi_table[_NST], IF.modes, ys)
        _if_stage(fnew, cz, IF.lam, IF.phi_table[_NST], IF.modes, IF.modes_inverse, K[_NST])
    else:
        for i in range(n2):
            K[_NST, i] = fnew[i]
    for s in range(3):
        row = _NST + 1 + s
        tau = _C_EXTRA[s] * h
        _stage_input(_A_EXTRA[s], row, K, v0, h, ytmp)
        if IF is not None and IF.enabled:
            _phi_row(IF.lam, tau, tab[s])
            _if_state(ytmp, cz, tab[s], IF.modes, ys)
            if not _rhs(t + tau, ys, dyn, law, K[row]):
                ok = False
            _if_stage(K[row], cz, IF.lam, tab[s], IF.modes, IF.modes_inverse, K[row])
        else:
            if not _rhs(t + tau, ytmp, dyn, law, K[row]):
                ok = False
    it.counters[0] += 3
    for i in range(n2):
        F[0, i] = dv[i]
        F[1, i] = h * K[0, i] - dv[i]
        F[2, i] = 2.0 * dv[i] - h * (K[_NST, i] + K[0, i])
    for r in range(4):
        for i in range(n2):
            F[3 + r, i] = 0.0
        for j in range(_NST + 4):
            d = _D[r, j]
            if d != 0.0:
                for i in range(n2):
                    F[3 + r, i] += d * K[j, i]
        for i in range(n2):
            F[3 + r, i] = h * F[3 + r, i]
    return ok


@numba.njit(cache=True)
def _dense_state(theta, h, dyn, IF, it, F, tab, y):
    """``y`` (2n,) <- the state at ``t + theta h`` (``0 < theta <= 1``) of the step that
    :func:`_dense_prepare` prepared (scipy's ``Dop853DenseOutput``; the exponential variant
    maps the interpolated RK variables with the phi functions at ``theta h``, in ``tab[3]``)."""
    n2 = y.shape[0]
    v0 = it.work[WORK_V_START]
    vt = it.work[WORK_ERROR_3]
    for i in range(n2):
        acc = 0.0
        for r in range(6, -1, -1):
            acc += F[r, i]
            acc *= theta if r % 2 == 0 else 1.0 - theta
        vt[i] = v0[i] + acc
    if IF is not None and IF.enabled:
        _phi_row(IF.lam, theta * h, tab[3])
        _if_state(vt, dyn.scratch.exponential_work, tab[3], IF.modes, y)
    else:
        for i in range(n2):
            y[i] = vt[i]


@numba.njit(cache=True)
def _integrate(t0, span, restart, dyn, law, IF, it):
    """Advance ``it.x`` from t0 to t0 + span (``it.f`` = f(t0, x) on entry, f at the end on exit). Returns status.

    :func:`_advance` without dense output.
    """
    return _advance(t0, span, restart, dyn, law, IF, it, None)


@numba.njit(cache=True)
def _advance(t0, span, restart, dyn, law, IF, it, dense):
    """Advance ``it.x`` from t0 to t0 + span (``it.f`` = f(t0, x) on entry, f at the end on exit). Returns status.

    Steps are taken in the local time ``tau`` in ``[0, span]``, so a step covering the
    whole interval is exactly ``span`` long (the exponential variant then reuses its phi
    table from one sample interval to the next).

    ``IF``: exponential variant (see :func:`_dop853_step`). ``hstate = it.step_proposals``
    (2,): ``[0]`` the proposed next step,
    ``[1]`` the proposed first step after a restart (<= 0: none yet; Hairer's rule is used
    when neither exists). ``restart``: ``x`` starts a new sample interval (the held
    voltage just jumped): the first step is tried with ``hstate[1]``, the size that the
    error controller proposed after the first step of the previous interval, rather than
    the (usually longer) step that ended it; this avoids most step rejections. When that
    proposal is at least ``_SAFETY * span`` (the controller predicts a scaled error <= 1
    for the whole interval), the whole interval is tried in one step: on the PUMA 560 at
    Ts = 0.01 s this takes one step per interval instead of 1.23 on average. A step that
    would cross a Coulomb friction kink is cut to end on it (:func:`_kink_landing`); a
    step cut short, there or at the end of the interval, keeps the previous proposal if
    that is larger.

    ``dense``: None, or ``(n_dense, out, o0, F, tab)``: record the state and the plant's
    acceleration at the ``n_dense - 1`` points ``tau = j span / n_dense`` (``j = 1 ..
    n_dense - 1``) in rows ``o0 + j`` of ``out.x`` and ``out.qdd`` (``out`` a
    :class:`DigitalOutput`) from the integrator's dense output (:func:`_dense_prepare`,
    scratch ``F`` (7, 2n) and ``tab`` (4, 4, n)) and one right-hand-side evaluation each;
    the steps are the same as without. ``it.failure[3]`` <- ``o0 + j + 1`` after each point.
    """
    x = it.x
    f = it.f
    hstate = it.step_proposals
    stats = it.counters
    info = it.failure
    finfo = it.failure_time
    n2 = x.shape[0]
    n = n2 // 2
    xnew = it.work[WORK_X_NEW]
    fnew = it.work[WORK_F_NEW]
    tau = 0.0
    if span <= 0.0:
        return STATUS_OK
    h = hstate[0]
    first = restart
    if restart and hstate[1] > 0.0:
        h = hstate[1]
        if h >= _SAFETY * span:
            h = span
    if h <= 0.0:
        h = _initial_step(t0, span, dyn, law, it)
    min_step = 10.0 * _EPS * max(abs(t0), abs(t0 + span))
    steps = 0
    j_out = 1
    while tau < span:
        remaining = span - tau
        clipped = h >= remaining
        h_try = remaining if clipped else h
        h_land = _kink_landing(dyn.plant, x, f, h_try, min_step)
        cut = h_land < h_try
        if cut:
            h_try = h_land
            clipped = False
        rejected = False
        while True:
            if h_try < min_step:
                info[0] = STATUS_STEP_UNDERFLOW
                info[1] = -1
                finfo[0] = t0 + tau
                return STATUS_STEP_UNDERFLOW
            err, ok = _dop853_step(t0 + tau, h_try, dyn, law, IF, it)
            if not ok:
                info[0] = STATUS_NOT_PD
                info[1] = -1
                finfo[0] = t0 + tau
                return STATUS_NOT_PD
            if err < 1.0:
                h_next = h_try * _accepted_factor(err, rejected)
                break
            h_try *= _rejected_factor(err)
            clipped = False
            cut = False
            rejected = True
            stats[2] += 1
        stats[1] += 1
        steps += 1
        tau_new = span if clipped else tau + h_try
        good = _check_state(xnew, it.q_bound, it.qd_bound, info)
        if dense is not None and good:
            n_dense = dense[0]
            out = dense[1]
            sub = span / n_dense
            if j_out < n_dense and j_out * sub <= tau_new:
                if not _dense_prepare(t0 + tau, h_try, dyn, law, IF, it, dense[3], dense[4]):
                    info[0] = STATUS_NOT_PD
                    info[1] = -1
                    finfo[0] = t0 + tau
                    return STATUS_NOT_PD
                while j_out < n_dense and j_out * sub <= tau_new:
                    o = dense[2] + j_out
                    y = out.x[o]
                    _dense_state((j_out * sub - tau) / h_try, h_try, dyn, IF, it, dense[3], dense[4], y)
                    fo = it.work[WORK_ERROR_5]
                    ok = _rhs(t0 + j_out * sub, y, dyn, law, fo)
                    stats[0] += 1
                    if not ok:
                        info[0] = STATUS_NOT_PD
                        info[1] = -1
                        finfo[0] = t0 + j_out * sub
                        return STATUS_NOT_PD
                    for i in range(n):
                        out.qdd[o, i] = fo[n + i]
                    info[3] = o + 1
                    j_out += 1
        tau = tau_new
        for i in range(n2):
            x[i] = xnew[i]
            f[i] = fnew[i]
        if not good:
            finfo[0] = t0 + tau
            return info[0]
        if first:
            hstate[1] = h_next
            first = False
        # a step cut short (to land on t1 or on a friction kink) keeps the previous proposal if that is larger
        h = max(h_next, h) if (clipped or cut) else h_next
        if steps > _MAX_STEPS_PER_INTERVAL:
            info[0] = STATUS_MAX_STEPS
            info[1] = -1
            finfo[0] = t0 + tau
            return STATUS_MAX_STEPS
    hstate[0] = h
    return STATUS_OK


# --------------------------------------------------------------------------- digital loop
@numba.njit(cache=True)
def digital_run(k0, k1, loop, ctrl, dyn, it, IF, rec, out):
    """Run controller samples ``k0 <= k < k1`` of a digital computed-torque loop.

    Sample ``k`` (time ``t_k = k Ts``): measure, run ``D(z)`` and the inner loop with the
    controller's model ``loop.model``, push the command through the delay line, then
    integrate the plant ``dyn.plant`` with the applied (held) voltage ``dyn.V`` to
    ``min(t_{k+1}, t_end)``, recording ``loop.points_per_interval`` equally spaced output
    points per interval (the first at ``t_k``, the others from the integrator's dense
    output: the steps do not depend on the number of points). The final output point
    (``t_end``) is recorded when ``k1 == loop.n_samples``. Every interval but a partial
    last one is exactly ``Ts`` long, so the first samples of a run are, to the last bit,
    those of any shorter run that ends on a sample instant.

    Parameters
    ----------
    k0, k1 : int
        The samples to run.
    loop : DigitalLoop
        What the samples share (controller, trajectory at the samples, delay, options).
    ctrl : ControllerState
        Compensator memory and delay line (initialised with the hold voltage, index -1),
        carried between calls.
    dyn : Dynamics
        Plant, held voltage ``V`` (carried) and scratch (the plant's last evaluation is
        carried in it).
    it : Integrator
        Plant state ``x`` (2n,), its derivative ``f``, step proposals, counters (carried).
    IF : ExponentialIntegrator
        The exponential variant (``IF.enabled``) or plain DOP853.
    rec : SampleRecord
        Per-sample records (K, n).
    out : DigitalOutput
        Output points (K * points_per_interval + 1,).

    Returns the status (0 ok); on failure ``it.failure = [status, joint, sample,
    n_output_done]`` and ``it.failure_time[0]`` the time.

    Two evaluations per sample are saved from the last (FSAL) plant evaluation at
    ``x(t_k)``: the restart (same state, new voltage: ``qdd`` changes by
    ``D^-1 gain (V_new - V_old)``, solved with the Cholesky factor still in
    ``Scratch.inertia``), and, when ``loop.reuse_plant_factor`` is True (controller model
    identical to the plant, exact position and sampled velocity), the controller's
    ``D(q_k)`` and ``c + g`` (then equal to the plant's).
    """
    q_des = loop.q_desired
    Ts = loop.Ts
    t_end = loop.t_end
    n_samples = loop.n_samples
    n_dense = loop.points_per_interval
    P = dyn.plant
    S = dyn.scratch
    Vh = dyn.V
    x = it.x
    f = it.f
    info = it.failure
    finfo = it.failure_time
    n = q_des.shape[1]
    M = S.inertia
    b = S.bias
    q = S.q
    qd = S.qd
    Vold = S.V_previous
    # scratch of the dense output: its polynomial and the phi functions at its nodes
    F_dense = np.zeros((7, 2 * n))
    phi_dense = np.zeros((4, 4, n))
    for k in range(k0, k1):
        tk = k * Ts
        # exactly Ts for every full interval, the last one too when t_end is a sample instant
        # (then a run is, sample for sample, the beginning of any longer one)
        span = Ts
        if (k + 1) * Ts > t_end or (k == n_samples - 1 and (k + 1) * Ts != t_end):
            span = t_end - tk
        # ---- D(q_k) (upper triangle + Cholesky factor in S.inertia, diagonal in
        # S.inertia_diagonal) and c + g in S.bias at x(t_k): the integrator's evaluations use
        # the ABA, which leaves them alone; the restart, the reuse branch and the exponential
        # integrator need them
        for i in range(n):
            q[i] = x[i]
            qd[i] = x[n + i]
        if loop.reuse_plant_factor:
            pd = _plant_factor(P, q, qd, M, b, S.inertia_diagonal)
        else:
            pd = _plant_inertia_factor(P, q, M, S.inertia_diagonal)
        if not pd:
            info[0] = STATUS_NOT_PD
            info[1] = -1
            info[2] = k
            info[3] = k * n_dense
            finfo[0] = tk
            return STATUS_NOT_PD
        _controller_sample(k, x, loop, ctrl, S, rec, Vh)
        # ---- plant over [t_k, t_k+1] with the held voltage
        if k > 0:
            dq = S.qdd
            gp = P.voltage_gain
            for i in range(n):
                dq[i] = gp[i] * (Vh[i] - Vold[i])
            _chol_apply(M, dq)
            for i in range(n):
                f[n + i] += dq[i]
        else:
            _rhs(tk, x, dyn, None, f)
            it.counters[0] += 1
        if IF.enabled:
            # exponential integrator: the motor damping -D(q)^-1 Dm from the Cholesky factor of
            # D(q_k) in S.inertia, refreshed when q moved by more than IF_REFRESH_RAD since the
            # last refresh (any frozen L keeps the method exact to its order; a closer L only
            # makes the steps longer)
            qref = IF.q_ref
            refresh = qref[n] == 0.0
            for i in range(n):
                if abs(x[i] - qref[i]) > IF_REFRESH_RAD:
                    refresh = True
            if refresh:
                _damping_modes(M, P.reflected_damping, IF)
                for i in range(n):
                    qref[i] = x[i]
                qref[n] = 1.0
        # output points t_k + j span / n_dense: x(t_k), then the integrator's dense output (one
        # integration over the interval, the same steps for any n_dense)
        sub = span / n_dense
        o0 = k * n_dense
        for j in range(n_dense):
            _record_output(out, o0 + j, tk + j * sub, x, f, Vh, k)
        info[3] = o0 + 1
        st = _advance(tk, span, True, dyn, None, IF, it, (n_dense, out, o0, F_dense, phi_dense))
        if st != STATUS_OK:
            info[2] = k
            return st
        if k == n_samples - 1:
            _record_output(out, n_samples * n_dense, t_end, x, f, Vh, k)
    info[0] = STATUS_OK
    info[2] = k1
    info[3] = k1 * n_dense + (1 if k1 == n_samples else 0)
    return STATUS_OK


@numba.njit(cache=True)
def _controller_sample(k, x, loop, ctrl, S, rec, Vh):
    """Sample ``k`` of the digital controller: measure ``x``, run ``D(z)`` and the inner loop,
    saturate, push the command through the delay line; ``Vh`` (n,) <- the applied voltage.

    Shared by :func:`digital_run` and :func:`dfl.simulate.electric.digital_run_electric`.
    ``x`` the plant state at ``t_k`` (its first ``2n`` entries ``(q, qd)``); ``loop`` a
    :class:`DigitalLoop`, ``ctrl`` a :class:`ControllerState` (updated), ``S`` a
    :class:`Scratch` (``S.inertia``, ``.inertia_diagonal``, ``.bias``: the plant's ``D(q_k)``
    and ``c + g`` when ``loop.reuse_plant_factor``; ``S.V_previous`` <- the voltage held
    before), ``rec`` a :class:`SampleRecord` (row ``k`` written).
    """
    q_des = loop.q_desired
    qdd_des = loop.qdd_desired
    num = loop.num
    den = loop.den
    qres = loop.q_resolution
    Vmax = loop.V_max
    Ts = loop.Ts
    delay = loop.delay
    C = loop.model
    E = ctrl.errors
    W = ctrl.outputs
    qprev = ctrl.q_previous
    Vline = ctrl.V_line
    Sline = ctrl.saturated_line
    Iline = ctrl.index_line
    qd0 = ctrl.qd_initial
    n = q_des.shape[1]
    m = num.shape[1]
    M = S.inertia
    b = S.bias
    v = S.v
    u = S.u
    qm = S.q_measured
    qde = S.qd_estimate
    velocity_mode = loop.velocity_mode
    Qm = rec.q_measured
    Qde = rec.qd_estimate
    Es = rec.error
    Ws = rec.compensator_output
    Vv = rec.v
    Us = rec.u
    Vcs = rec.V_command
    Vks = rec.V
    Sats = rec.saturated
    Vas = rec.V_applied
    Aidx = rec.applied_index
    # ---- measurement
    for i in range(n):
        if qres[i] > 0.0:
            qm[i] = qres[i] * np.floor(x[i] / qres[i])
        else:
            qm[i] = x[i]
        if velocity_mode == 0:
            qde[i] = x[n + i]
        elif k == 0:
            qde[i] = qd0[i]
        else:
            qde[i] = (qm[i] - qprev[i]) / Ts
    # ---- compensator D(z) on e_k (direct form I)
    for i in range(n):
        e = q_des[k, i] - qm[i]
        for j in range(m - 1, 0, -1):
            E[i, j] = E[i, j - 1]
        E[i, 0] = e
        w = 0.0
        for j in range(m):
            w += num[i, j] * E[i, j]
        for j in range(1, m):
            w -= den[i, j] * W[i, j - 1]
        if m > 1:
            for j in range(m - 2, 0, -1):
                W[i, j] = W[i, j - 1]
            W[i, 0] = w
        v[i] = qdd_des[k, i] + w
        Qm[k, i] = qm[i]
        Qde[k, i] = qde[i]
        Es[k, i] = e
        Ws[k, i] = w
        Vv[k, i] = v[i]
        qprev[i] = qm[i]
    # ---- inner loop with the controller's model
    if loop.reuse_plant_factor and k > 0:
        Dd = S.inertia_diagonal
        Dmc = C.reflected_damping
        for i in range(n):
            acc = b[i] + Dmc[i] * qde[i]
            for j in range(n):
                if i == j:
                    acc += Dd[i] * v[j]
                elif i < j:
                    acc += M[i, j] * v[j]
                else:
                    acc += M[j, i] * v[j]
            u[i] = acc
    else:
        _model_torque(C, qm, qde, v, S.model_inertia, S.model_bias, u)
    gc = C.voltage_gain
    for i in range(n):
        Us[k, i] = u[i]
        vc = u[i] / gc[i]
        Vcs[k, i] = vc
        sat = abs(vc) > Vmax[i]
        if loop.saturate:
            if vc > Vmax[i]:
                vc = Vmax[i]
            elif vc < -Vmax[i]:
                vc = -Vmax[i]
        Vks[k, i] = vc
        Sats[k, i] = sat
    # ---- delay line
    Vold = S.V_previous
    for i in range(n):
        Vold[i] = Vh[i]
    if delay == 0:
        for i in range(n):
            Vh[i] = Vks[k, i]
        Aidx[k] = k
    else:
        slot = k % delay
        Aidx[k] = Iline[slot]
        for i in range(n):
            Vh[i] = Vline[slot, i]
            Vline[slot, i] = Vks[k, i]
            Sline[slot, i] = Sats[k, i]
        Iline[slot] = k
    for i in range(n):
        Vas[k, i] = Vh[i]


@numba.njit(cache=True, inline="always")
def _record_output(out, o, t, x, f, V, k):
    """Output point ``o`` of the digital loop: time, state, ``qdd`` (from ``f``), held voltage, sample."""
    n = V.shape[0]
    X = out.x
    QDD = out.qdd
    Vo = out.V
    out.t[o] = t
    for i in range(2 * n):
        X[o, i] = x[i]
    for i in range(n):
        QDD[o, i] = f[n + i]
        Vo[o, i] = V[i]
    out.sample[o] = k


# --------------------------------------------------------------------------- continuous loop
@numba.njit(cache=True)
def continuous_run(i0, i1, law, dyn, it, out):
    """Integrate the continuous computed-torque loop through output points ``i0 <= i < i1``.

    ``law`` a :class:`ContinuousLaw`, ``dyn`` a :class:`Dynamics` (``dyn.V`` the applied
    voltage, set by the law), ``it`` an :class:`Integrator`: ``it.x`` holds the state at
    ``out.t[i0]`` on entry (at ``out.t[i1-1]`` on exit); ``it.f`` its derivative
    (recomputed at ``i0 == 0``). Records state, acceleration, applied and unclipped
    voltage at each output point of ``out`` (a :class:`ContinuousOutput`). Returns the
    status; on failure ``it.failure = [status, joint, -, n_output_done]``,
    ``it.failure_time[0]`` the time.
    """
    x = it.x
    f = it.f
    info = it.failure
    S = dyn.scratch
    Vh = dyn.V
    t_out = out.t
    n = x.shape[0] // 2
    for o in range(i0, i1):
        if o == 0:
            _rhs(t_out[0], x, dyn, law, f)
            it.counters[0] += 1
            if not _check_state(x, it.q_bound, it.qd_bound, info):
                it.failure_time[0] = t_out[0]
                info[3] = 0
                return info[0]
        else:
            # IF None: the exponential integrator's code is left out of this loop at compile time
            st = _integrate(t_out[o - 1], t_out[o] - t_out[o - 1], False, dyn, law, None, it)
            if st != STATUS_OK:
                info[3] = o
                return st
        for i in range(n):
            S.q[i] = x[i]
            S.qd[i] = x[n + i]
        Vc = out.V_command[o]
        _continuous_law(t_out[o], S.q, S.qd, law, S, Vh, Vc)
        for i in range(2 * n):
            out.x[o, i] = x[i]
        for i in range(n):
            out.qdd[o, i] = f[n + i]
            out.V[o, i] = Vh[i]
    info[0] = STATUS_OK
    info[3] = i1
    return STATUS_OK


# --------------------------------------------------------------------------- held-voltage utility
@numba.njit(cache=True)
def integrate_held(t0, t1, dyn, it, IF):
    """Integrate the plant with the constant voltages ``dyn.V`` from t0 to t1 (``it.x`` updated in place).

    The integrator alone, for tests, benchmarks and :func:`dfl.simulate.sampled.simulate_sampled`;
    ``IF.enabled``: the exponential variant with ``L`` from ``D(q(t0))``. The first step is
    tried with ``it.step_proposals[1]`` (a restart). Returns the status.
    """
    x = it.x
    S = dyn.scratch
    _rhs(t0, x, dyn, None, it.f)
    it.counters[0] += 1
    if IF.enabled:
        n = x.shape[0] // 2
        for i in range(n):
            S.q[i] = x[i]
            S.qd[i] = x[n + i]
        if not _plant_inertia_factor(dyn.plant, S.q, S.inertia, S.inertia_diagonal):
            it.failure[0] = STATUS_NOT_PD
            it.failure[1] = -1
            it.failure_time[0] = t0
            return STATUS_NOT_PD
        _damping_modes(S.inertia, dyn.plant.reflected_damping, IF)
    return _integrate(t0, t1 - t0, True, dyn, None, IF, it)


# --------------------------------------------------------------------------- cache consistency
def _sources() -> tuple:
    from pathlib import Path

    from ..models import compiled
    from . import _dop853_tableau, bundles

    return (Path(__file__), Path(_dop853_tableau.__file__), Path(bundles.__file__), *compiled.SOURCES)


#: The source files the compiled kernels depend on: this module, the DOP853 tableau (compiled
#: in as constants), the bundles (the machine code reads their fields by position and the
#: ``WORK_*`` rows as constants) and the rigid-body code (:data:`dfl.models.compiled.SOURCES`).
#: A change of any drops the numba cache of every module that compiles against the kernels.
SOURCES = _sources()


def _drop_stale_cache() -> None:
    """Delete this module's numba cache when one of :data:`SOURCES` changed since it was
    written (:func:`dfl._numba_cache.drop_stale_cache`)."""
    from .._numba_cache import drop_stale_cache

    drop_stale_cache(digital_run, "kernels", SOURCES)


_drop_stale_cache()
