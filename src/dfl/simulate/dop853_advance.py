"""Integration over an interval in numba: step-size control, friction kinks, dense output, divergence checks.

:func:`_advance` integrates the plant (or the continuous loop) over one interval with the
steps of :mod:`dfl.simulate.dop853_step`, and the step-size controller of
``scipy.integrate.solve_ivp(method="DOP853")`` (safety 0.9, factor limits 0.2 .. 10,
exponent -1/8, initial step by Hairer's rule, :func:`_initial_step`). The digital loop
restarts the integration at every sample instant (the held voltage jumps there): the first
step of an interval is tried with the size the controller proposed after the first step of
the previous interval. Output points inside an interval come from the pair's dense output
(Hairer's 7th-order interpolant, :func:`_dense_prepare` / :func:`_dense_state`: three more
evaluations in a step that holds one), not from steps ending there. A step that would cross
the slope jump of an asymmetric Coulomb friction at zero velocity ends on it instead
(:func:`_kink_landing`). :func:`_check_state` is the loops' divergence check (status codes
of :mod:`dfl.simulate.loop_status`).

``dyn`` a :class:`~dfl.simulate.bundles.Dynamics`, ``law`` None or a
:class:`~dfl.simulate.bundles.ContinuousLaw`, ``it`` an
:class:`~dfl.simulate.bundles.Integrator`, ``IF`` None or an
:class:`~dfl.simulate.bundles.ExponentialIntegrator` (see :mod:`dfl.simulate.kernels`).
One of the simulation kernels' modules: use it through :mod:`dfl.simulate.kernels`, whose
import drops this module's numba cache when a file it inlines changed.
"""

from __future__ import annotations

import numba
import numpy as np

from .._numba_cache import configure as _configure_numba_cache
from .._numba_cache import njit_borrowed
from ._dop853_tableau import _A_EXTRA, _B, _C_EXTRA, _D, _NST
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
from .dop853_step import _dop853_step, _if_stage, _if_state, _phi_row, _stage_input
from .loop_status import (
    STATUS_MAX_STEPS,
    STATUS_NONFINITE,
    STATUS_NOT_PD,
    STATUS_OK,
    STATUS_Q_BOUND,
    STATUS_QD_BOUND,
    STATUS_STEP_UNDERFLOW,
)
from .plant_rhs import _rhs

_configure_numba_cache()   # before the @njit(cache=True) decorators below (compiled.py ran it too)

__all__: list[str] = []

_MAX_STEPS_PER_INTERVAL = 200000
_SAFETY = 0.9
_MIN_FACTOR = 0.2
_MAX_FACTOR = 10.0
_ERROR_EXPONENT = -1.0 / 8.0
_EPS = np.finfo(np.float64).eps
#: A friction kink predicted within this fraction of a step is crossed, not landed on (_kink_landing).
_KINK_MIN_FRACTION = 1e-6
#: Longest step of the exponential variant, as ``|lam| h``: its stages scale by
#: ``exp(|lam| tau)``, which overflows past 709.78 (and ``exp(lam tau)`` underflows to 0).
_EXP_STEP_LIMIT = 700.0


@numba.njit(cache=True, inline="always")
def _fail(info, finfo, status, t):
    """Record a failed integration: ``info[0] = status``, no joint named (``info[1] = -1``), the
    failure time ``finfo[0] = t`` [s]; returns ``status``."""
    info[0] = status
    info[1] = -1
    finfo[0] = t
    return status


@njit_borrowed
def _rms_scaled(a, y, rtol, atol):
    s = 0.0
    for i in range(a.shape[0]):
        v = a[i] / (atol + abs(y[i]) * rtol)
        s += v * v
    return np.sqrt(s / a.shape[0])


@njit_borrowed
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



@njit_borrowed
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


@njit_borrowed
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


@njit_borrowed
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


@njit_borrowed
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


@numba.njit(cache=True, inline="always")
def _integrate(t0, span, restart, dyn, law, IF, it):
    """Advance ``it.x`` from t0 to t0 + span (``it.f`` = f(t0, x) on entry, f at the end on exit). Returns status.

    :func:`_advance` without dense output.
    """
    return _advance(t0, span, restart, dyn, law, IF, it, None)


@numba.njit(cache=True, inline="always")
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

    ``dense``: None, or ``(n_dense, out, o0, F, tab, record_acceleration)``: record the
    state and the plant's acceleration at the ``n_dense - 1`` points ``tau = j span /
    n_dense`` (``j = 1 .. n_dense - 1``) in rows ``o0 + j`` of ``out.x`` and ``out.qdd``
    (``out`` a :class:`DigitalOutput`) from the integrator's dense output
    (:func:`_dense_prepare`, scratch ``F`` (7, 2n) and ``tab`` (4, 4, n)) and one
    right-hand-side evaluation each, or, ``record_acceleration`` False, ``qdd`` NaN there
    and no evaluation; the steps are the same as without. ``it.failure[3]`` <- ``o0 + j +
    1`` after each point.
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
    h_stiff = np.inf   # the exponential variant's longest step (_EXP_STEP_LIMIT)
    if IF is not None and IF.enabled:
        for i in range(IF.lam.shape[0]):
            if IF.lam[i] < 0.0:
                h_stiff = min(h_stiff, _EXP_STEP_LIMIT / -IF.lam[i])
    steps = 0
    j_out = 1
    while tau < span:
        remaining = span - tau
        clipped = h >= remaining
        h_try = remaining if clipped else h
        if h_try > h_stiff:
            h_try = h_stiff
            clipped = False
        h_land = _kink_landing(dyn.plant, x, f, h_try, min_step)
        cut = h_land < h_try
        if cut:
            h_try = h_land
            clipped = False
        rejected = False
        while True:
            if h_try < min_step:
                return _fail(info, finfo, STATUS_STEP_UNDERFLOW, t0 + tau)
            err, ok = _dop853_step(t0 + tau, h_try, dyn, law, IF, it)
            if not ok:
                return _fail(info, finfo, STATUS_NOT_PD, t0 + tau)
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
                    return _fail(info, finfo, STATUS_NOT_PD, t0 + tau)
                while j_out < n_dense and j_out * sub <= tau_new:
                    o = dense[2] + j_out
                    y = out.x[o]
                    _dense_state((j_out * sub - tau) / h_try, h_try, dyn, IF, it, dense[3], dense[4], y)
                    if dense[5]:
                        fo = it.work[WORK_ERROR_5]
                        ok = _rhs(t0 + j_out * sub, y, dyn, law, fo)
                        stats[0] += 1
                        if not ok:
                            return _fail(info, finfo, STATUS_NOT_PD, t0 + j_out * sub)
                        for i in range(n):
                            out.qdd[o, i] = fo[n + i]
                    else:
                        # no evaluation, so no check of D(q) > 0 at this point either; none is
                        # needed: the point is recorded, never integrated from (the steps and
                        # their stages are the same either way), and D(q) = M(q) + diag(Jr) was
                        # checked at every stage of the step around it (its 12 and the dense
                        # output's 3, _dop853_step, _dense_prepare) and at each sample instant.
                        # M(q) is positive semidefinite at every q, so D(q) >= min(Jr) I > 0
                        # everywhere when the rotors have inertia (for a DH arm,
                        # Arm.inertia_bounds bounds it for every q: Plant._check_invertible):
                        # a point between stages that passed cannot fail the check alone.
                        for i in range(n):
                            out.qdd[o, i] = np.nan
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
            return _fail(info, finfo, STATUS_MAX_STEPS, t0 + tau)
    hstate[0] = h
    return STATUS_OK

