"""numba integrator of the plant with armature inductance: state ``x = (q, qd, i)``.

With ``L > 0`` the armature current ``i`` (A) of each motor is a state (method of
:mod:`dfl.models.motors`)::

    D(q) qdd = (km/r) i - (bm/r^2) qd - c(q, qd) - g(q) - tau_coulomb(qd)
    L di/dt  = V - R i - (kb/r) qd

``x`` has shape ``(3n,)``: joint angles (rad), joint velocities (rad/s), armature
currents (A). A joint with ``L = 0`` has no current state: its current is the
algebraic ``(V - (kb/r) qd) / R`` and its slot in ``x`` only records that value.

Integrator
----------
The Dormand-Prince 8(5,3) pair of :mod:`dfl.simulate.kernels` (same tableau, error norm
and step-size controller as ``scipy.integrate.solve_ivp(method="DOP853")``) on the whole
state. At the start of each held-voltage interval the current is split as
``i = i~ + a exp(-(R/L)(t - t0))``, ``a`` the jump between the current and the new
quasi-static current ``(V - (kb/r) qd)/R``: the transient that the voltage step starts is
integrated exactly and the pair integrates ``i~`` (same equation). The pair stays explicit:
its step is bounded by its stability limit on the remaining stiff mode (about ``6 L/R``),
so runs with small ``L/R`` take more steps (``docs/simulation.md``, "Armature inductance",
has the measured cost and why an integrating factor does not help here).

Error norm: the joint angles and velocities as in scipy (per component, ``atol + rtol |y|``).
A current error is counted by the velocity error it causes: an error ``di`` in a current
relaxes within ``L/R`` and moves the joint velocity by ``(km/r)(L/R)/D_jj di``; that product
is compared with the velocity's tolerance, so the motion keeps the tolerances' meaning. On
the PUMA 560 at rtol 1e-10 (paper's motion, 2 s, against rtol 1e-12) the velocities are
within 1.3e-11 / 2.6e-10 rad/s and the currents within 4.7e-10 / 3.5e-7 A for
``L/R`` = 1 / 0.1 ms.

Loops: :func:`digital_run_electric` is the digital computed-torque loop of
``simulate_digital`` (:func:`dfl.simulate.kernels.digital_run`'s sample, compiled) on this
plant; :func:`continuous_run_electric` the continuous computed-torque loop of
``simulate_continuous`` (the law evaluated at every stage, no transient split: the voltage
is continuous). Both use the pair, error norm and step control above.

Bundles: ``P`` is the plant bundle of :mod:`dfl.simulate.kernels` (15 entries);
``E = (L, R, kb/r, km/r, bm/r^2, w)`` (H, ohm, V*s/rad, N*m/A, N*m*s/rad, rad/s/A; joint side),
each (n,), see :func:`electric_bundle`.
"""

from __future__ import annotations

import numba
import numpy as np

from ..models.compiled import _aba_core, _joint_rotations
from .bundles import ContinuousLaw
from .kernels import (
    _A,
    _continuous_law,
    _model_torque,
    _B,
    _C,
    _E3,
    _E5,
    _MAX_STEPS_PER_INTERVAL,
    _NST,
    _SAFETY,
    _accepted_factor,
    _rejected_factor,
    STATUS_MAX_STEPS,
    STATUS_NONFINITE,
    STATUS_NOT_PD,
    STATUS_OK,
    STATUS_Q_BOUND,
    STATUS_QD_BOUND,
    STATUS_STEP_UNDERFLOW,
)

__all__ = ["rhs_electric", "integrate_held_electric", "electric_bundle", "electric_scratch", "digital_run_electric",
           "continuous_run_electric"]

_EPS = np.finfo(np.float64).eps


def electric_bundle(motors, inertia_diagonal) -> tuple:
    """``E = (L, R, kb/r, km/r, bm/r^2, w)`` of a :class:`~dfl.models.motors.Motors`, each (n,).

    ``w = (km/r)(L/R) / D_jj`` (rad/s per A) weighs the currents' error estimate (see
    :func:`integrate_held_electric`); ``inertia_diagonal`` is ``diag D(q)`` at a
    representative pose, kg*m^2.
    """
    m = motors
    Djj = np.asarray(inertia_diagonal, dtype=float)
    w = (m.km / m.r) * (m.L / m.R) / Djj
    return (np.array(m.L, dtype=float), np.array(m.R, dtype=float), np.array(m.kb / m.r, dtype=float),
            np.array(m.km / m.r, dtype=float), np.array(m.bm / m.r**2, dtype=float), np.array(w, dtype=float))


def electric_scratch(n: int) -> tuple:
    """Work arrays of :func:`integrate_held_electric` for ``n`` joints."""
    return (np.zeros((_NST + 1, 3 * n)), np.zeros((6, 3 * n)), np.zeros(3 * n), np.zeros(n), np.zeros(n),
            np.zeros(n), np.zeros(n), np.zeros(n))


@numba.njit(cache=True)
def rhs_electric(x, P, E, V, tr, tau, out):
    """``dx/dt`` of ``x = (q, qd, i)`` under held voltages ``V`` into ``out`` (3n,).

    The current of joint ``j`` is ``x[2n + j] + tr[j]`` (``tr`` (n,): an exactly known
    transient, see :func:`integrate_held_electric`; zeros for the plain state). The
    derivative reported for the slot is that of ``x[2n + j]``: the transient's own
    derivative ``lam tr`` is taken out. ``tau`` (n,) is scratch. Returns False if ``D(q)``
    is not positive definite. For a joint with ``L = 0`` the current is algebraic and its
    derivative is reported as 0.
    """
    n = V.shape[0]
    Lh, R, kbr, kmr, bmr = E[0], E[1], E[2], E[3], E[4]
    cpos = P[12]
    cneg = P[13]
    band = P[14]
    for j in range(n):
        qd = x[n + j]
        if Lh[j] > 0.0:
            cur = x[2 * n + j] + tr[j]
            # d/dt of the slot: (V - R i - kb' qd)/L - (-R/L) tr
            out[2 * n + j] = (V[j] - R[j] * cur - kbr[j] * qd + R[j] * tr[j]) / Lh[j]
        else:
            cur = (V[j] - kbr[j] * qd) / R[j]
            out[2 * n + j] = 0.0
        fr = 0.0
        if cpos[j] != 0.0 or cneg[j] != 0.0:
            level = cpos[j] if qd >= 0.0 else -cneg[j]
            if band > 0.0:
                s = np.tanh(qd / band)
            elif qd > 0.0:
                s = 1.0
            elif qd < 0.0:
                s = -1.0
            else:
                s = 0.0
            fr = level * s
        tau[j] = kmr[j] * cur - bmr[j] * qd - fr
        out[j] = qd
    work = P[8]
    q = x[:n]
    qdv = x[n:2 * n]
    _joint_rotations(P[1], P[3], q, work)
    acc = out[n:2 * n]
    return _aba_core(P[0], P[2], P[4], P[5], P[6], P[7], work, P[9], qdv, tau, acc)


@numba.njit(cache=True)
def _transient(a, lam, t, tr):
    """``tr <- a exp(lam t)`` (the exactly integrated part of the currents)."""
    for j in range(a.shape[0]):
        tr[j] = a[j] * np.exp(lam[j] * t) if a[j] != 0.0 else 0.0


@numba.njit(cache=True)
def _step(x, f, t, h, P, E, V, a, lam, tr, rtol, atol, K, W, tau, ok_out):
    """One DOP853 step of size h from x (derivative f) at local time t; returns the error norm.

    ``W`` rows: 0 stage state, 1 new state, 2 f at the new state, 3 unused,
    4 5th-order error, 5 3rd-order error. ``ok_out[0]`` <- 0 if D(q) stopped being PD.
    """
    n3 = x.shape[0]
    ytmp = W[0]
    xnew = W[1]
    fnew = W[2]
    e5 = W[4]
    e3 = W[5]
    ok = True
    for i in range(n3):
        K[0, i] = f[i]
    for s in range(1, _NST):
        for i in range(n3):
            acc = 0.0
            for j in range(s):
                c = _A[s, j]
                if c != 0.0:
                    acc += c * K[j, i]
            ytmp[i] = x[i] + h * acc
        _transient(a, lam, t + _C[s] * h, tr)
        if not rhs_electric(ytmp, P, E, V, tr, tau, K[s]):
            ok = False
    for i in range(n3):
        acc = 0.0
        a5 = 0.0
        a3 = 0.0
        for j in range(_NST):
            acc += _B[j] * K[j, i]
            a5 += _E5[j] * K[j, i]
            a3 += _E3[j] * K[j, i]
        xnew[i] = x[i] + h * acc
        e5[i] = a5
        e3[i] = a3
    for i in range(n3):
        if not np.isfinite(xnew[i]):
            ok_out[0] = 1 if ok else 0
            return np.inf
    _transient(a, lam, t + h, tr)
    if not rhs_electric(xnew, P, E, V, tr, tau, fnew):
        ok = False
    ok_out[0] = 1 if ok else 0
    err5 = 0.0
    err3 = 0.0
    nn = n3 // 3
    wcur = E[5]
    for i in range(n3):
        if i < 2 * nn:
            sc = atol + max(abs(x[i]), abs(xnew[i])) * rtol
            e = e5[i] / sc
            b = e3[i] / sc
        else:
            # a current error counts by the velocity error it causes: it relaxes within L/R and
            # moves the joint velocity by (km/r)(L/R)/D_jj per ampere (wcur, rad/s/A)
            j = i - 2 * nn
            sc = atol + max(abs(x[nn + j]), abs(xnew[nn + j])) * rtol
            e = wcur[j] * e5[i] / sc
            b = wcur[j] * e3[i] / sc
        err5 += e * e
        err3 += b * b
    if not (np.isfinite(err5) and np.isfinite(err3)):
        return np.inf
    if err5 == 0.0 and err3 == 0.0:
        return 0.0
    return abs(h) * err5 / np.sqrt((err5 + 0.01 * err3) * n3)


@numba.njit(cache=True)
def integrate_held_electric(x, V, t0, span, P, E, exact_transient, rtol, atol, qb, qdb, hstate, Wk, stats, info,
                            finfo):
    """Advance ``x = (q, qd, i)`` (3n,) from ``t0`` to ``t0 + span`` with held voltages V.

    With ``exact_transient`` (the default of the engine) the current is split as
    ``i = i~ + a exp(-(R/L)(t - t0))`` with ``a = i(t0) - (V - (kb/r) qd(t0))/R``: the
    transient that the voltage step at ``t0`` starts is integrated exactly, and the RK
    pair integrates ``i~``, which starts at the quasi-static current and follows the slow
    motion (same equation, same tolerances). Without it the pair integrates ``i`` itself.
    On return ``x`` holds the true current.

    ``hstate`` (2,): ``[0]`` the step proposed at the end of the last call, ``[1]`` the step
    proposed after the first step of the last call (tried first: the voltage just jumped);
    <= 0: none yet (then ``min(span, 0.1 min(L/R))``). ``Wk`` = :func:`electric_scratch`.
    ``stats`` (3,) int: right-hand-side evaluations, steps, rejected steps (accumulated).
    Returns the status of :mod:`dfl.simulate.kernels` (``info = [status, joint]``,
    ``finfo[0]`` the time on failure); ``Wk[7]`` holds the accelerations at ``t0`` and
    ``Wk[2][n:2n]`` those at the end.
    """
    K, W, f, tau, lam, a, tr, qdd0 = Wk
    n3 = x.shape[0]
    n = n3 // 3
    Lh, R, kbr = E[0], E[1], E[2]
    tmin = 1e300
    for j in range(n):
        a[j] = 0.0
        tr[j] = 0.0
        if Lh[j] > 0.0:
            lam[j] = -R[j] / Lh[j]
            tmin = min(tmin, Lh[j] / R[j])
        else:
            lam[j] = 0.0
            x[2 * n + j] = (V[j] - kbr[j] * x[n + j]) / R[j]
    if not rhs_electric(x, P, E, V, tr, tau, f):
        info[0] = STATUS_NOT_PD
        info[1] = -1
        finfo[0] = t0
        return STATUS_NOT_PD
    stats[0] += 1
    for j in range(n):
        qdd0[j] = f[n + j]
    if exact_transient:
        for j in range(n):
            if Lh[j] > 0.0:
                a[j] = x[2 * n + j] - (V[j] - kbr[j] * x[n + j]) / R[j]
                x[2 * n + j] -= a[j]
                # the slot's derivative: that of i minus the transient's, lam a
                f[2 * n + j] -= lam[j] * a[j]
    if span <= 0.0:
        for j in range(n):
            x[2 * n + j] += a[j]
        return STATUS_OK
    h = hstate[1] if hstate[1] > 0.0 else min(span, 0.1 * tmin)
    if h >= _SAFETY * span:
        h = span
    min_step = 10.0 * _EPS * max(abs(t0), abs(t0 + span))
    tloc = 0.0
    first = True
    steps = 0
    okv = np.ones(1, dtype=np.int64)
    xnew = W[1]
    fnew = W[2]
    while tloc < span:
        remaining = span - tloc
        clipped = h >= remaining
        h_try = remaining if clipped else h
        rejected = False
        while True:
            if h_try < min_step:
                info[0] = STATUS_STEP_UNDERFLOW
                info[1] = -1
                finfo[0] = t0 + tloc
                return STATUS_STEP_UNDERFLOW
            err = _step(x, f, tloc, h_try, P, E, V, a, lam, tr, rtol, atol, K, W, tau, okv)
            stats[0] += _NST
            if okv[0] == 0:
                info[0] = STATUS_NOT_PD
                info[1] = -1
                finfo[0] = t0 + tloc
                return STATUS_NOT_PD
            if err < 1.0:
                h_next = h_try * _accepted_factor(err, rejected)
                break
            h_try *= _rejected_factor(err)
            clipped = False
            rejected = True
            stats[2] += 1
        stats[1] += 1
        steps += 1
        tloc = span if clipped else tloc + h_try
        for i in range(n3):
            x[i] = xnew[i]
            f[i] = fnew[i]
        for j in range(n):
            if not (np.isfinite(x[j]) and np.isfinite(x[n + j])):
                info[0] = STATUS_NONFINITE
                info[1] = j
                finfo[0] = t0 + tloc
                return STATUS_NONFINITE
            if abs(x[j]) > qb:
                info[0] = STATUS_Q_BOUND
                info[1] = j
                finfo[0] = t0 + tloc
                return STATUS_Q_BOUND
            if abs(x[n + j]) > qdb:
                info[0] = STATUS_QD_BOUND
                info[1] = j
                finfo[0] = t0 + tloc
                return STATUS_QD_BOUND
        if first:
            hstate[1] = h_next
            first = False
        h = max(h_next, h) if clipped else h_next
        if steps > _MAX_STEPS_PER_INTERVAL:
            info[0] = STATUS_MAX_STEPS
            info[1] = -1
            finfo[0] = t0 + tloc
            return STATUS_MAX_STEPS
    hstate[0] = h
    _transient(a, lam, span, tr)
    for j in range(n):
        x[2 * n + j] += tr[j]
    return STATUS_OK


@numba.njit(cache=True)
def digital_run_electric(n_samples, Ts, t_end, P, C, E, num, den, qd_s, qdd_s, qddd_s, delay, qres, vel_mode,
                         Vmax, sat_on, rtol, atol, qb, qdb, n_dense, exact_transient,
                         x, hstate, Ec, Wc, qprev, qd0, Vline, Sline, Iline, S, Wk, Vh,
                         Qm, Qde, Es, Ws, Vv, Us, Vcs, Vks, Vas, Sats, Aidx,
                         Tout, Xout, Iout, QDDout, Vout, Oidx, stats, info, finfo):
    """The digital computed-torque loop of :func:`dfl.simulate.kernels.digital_run` on the plant with currents.

    Same sample (measurement, ``D(z)`` in direct form I, inner loop with the controller's
    model ``C``, saturation, delay line; arguments as there) with the plant ``x = (q, qd, i)``
    (3n,) integrated by :func:`integrate_held_electric` between samples (``E`` the electric
    bundle, ``Wk`` its scratch). ``Ec``/``Wc``: the compensator's past errors/outputs.
    Records ``(q, qd)`` in ``Xout``, the currents in ``Iout`` and ``qdd`` (just after each
    output point, the voltage held from there) in ``QDDout``. Returns the status (0 ok); on
    failure ``info = [status, joint, sample, n_output_done]``, ``finfo[0]`` the time.
    """
    n = qd_s.shape[1]
    m = num.shape[1]
    v = S[2]
    u = S[3]
    qm = S[4]
    qde = S[5]
    Lh, R, kbr = E[0], E[1], E[2]
    for k in range(n_samples):
        tk = k * Ts
        span = Ts
        if k == n_samples - 1 or (k + 1) * Ts > t_end:
            span = t_end - tk
        for i in range(n):
            if qres[i] > 0.0:
                qm[i] = qres[i] * np.floor(x[i] / qres[i])
            else:
                qm[i] = x[i]
            if vel_mode == 0:
                qde[i] = x[n + i]
            elif k == 0:
                qde[i] = qd0[i]
            else:
                qde[i] = (qm[i] - qprev[i]) / Ts
        for i in range(n):
            e = qd_s[k, i] - qm[i]
            for j in range(m - 1, 0, -1):
                Ec[i, j] = Ec[i, j - 1]
            Ec[i, 0] = e
            w = 0.0
            for j in range(m):
                w += num[i, j] * Ec[i, j]
            for j in range(1, m):
                w -= den[i, j] * Wc[i, j - 1]
            if m > 1:
                for j in range(m - 2, 0, -1):
                    Wc[i, j] = Wc[i, j - 1]
                Wc[i, 0] = w
            v[i] = qddd_s[k, i] + w
            Qm[k, i] = qm[i]
            Qde[k, i] = qde[i]
            Es[k, i] = e
            Ws[k, i] = w
            Vv[k, i] = v[i]
            qprev[i] = qm[i]
        _model_torque(C, qm, qde, v, S[11], S[12], u)
        gc = C[11]
        for i in range(n):
            Us[k, i] = u[i]
            vc = u[i] / gc[i]
            Vcs[k, i] = vc
            sat = abs(vc) > Vmax[i]
            if sat_on:
                if vc > Vmax[i]:
                    vc = Vmax[i]
                elif vc < -Vmax[i]:
                    vc = -Vmax[i]
            Vks[k, i] = vc
            Sats[k, i] = sat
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
        sub = span / n_dense
        for j in range(n_dense):
            o = k * n_dense + j
            tj = tk + j * sub
            Tout[o] = tj
            Oidx[o] = k
            for i in range(2 * n):
                Xout[o, i] = x[i]
            for i in range(n):
                Vout[o, i] = Vh[i]
                Iout[o, i] = x[2 * n + i] if Lh[i] > 0.0 else (Vh[i] - kbr[i] * x[n + i]) / R[i]
            st = integrate_held_electric(x, Vh, tj, sub, P, E, exact_transient, rtol, atol, qb, qdb, hstate, Wk,
                                         stats, info, finfo)
            for i in range(n):
                QDDout[o, i] = Wk[7][i]
            if st != STATUS_OK:
                info[2] = k
                info[3] = o + 1
                return st
    o = n_samples * n_dense
    Tout[o] = t_end
    Oidx[o] = n_samples - 1
    for i in range(2 * n):
        Xout[o, i] = x[i]
    for i in range(n):
        Vout[o, i] = Vh[i]
        Iout[o, i] = x[2 * n + i] if Lh[i] > 0.0 else (Vh[i] - kbr[i] * x[n + i]) / R[i]
        QDDout[o, i] = Wk[2][n + i]
    info[0] = STATUS_OK
    info[2] = n_samples
    info[3] = n_samples * n_dense + 1
    return STATUS_OK


@numba.njit(cache=True)
def _rhs_law(t, x, P, E, C, Tr, Kp, Kd, Vmax, sat_on, S, V, Vc, tr, tau, out):
    """``dx/dt`` of ``x = (q, qd, i)`` under the continuous computed-torque law (V, Vc set at (t, q, qd))."""
    n = V.shape[0]
    q = S[8]
    qd = S[9]
    for i in range(n):
        q[i] = x[i]
        qd[i] = x[n + i]
    _continuous_law(t, q, qd, ContinuousLaw(C, Tr, Kp, Kd, Vmax, sat_on), S, V, Vc)
    return rhs_electric(x, P, E, V, tr, tau, out)


@numba.njit(cache=True)
def continuous_run_electric(t_out, P, E, C, Tr, Kp, Kd, Vmax, sat_on, rtol, atol, qb, qdb, x, hstate, S, Wk, V, Vc,
                            Xout, Iout, QDDout, Vout, Vcout, stats, info, finfo):
    """The continuous computed-torque loop on the plant with currents, ``x = (q, qd, i)`` (3n,).

    The DOP853 pair of :func:`integrate_held_electric` (same error norm and step control)
    with the law's voltage evaluated at every stage (it is continuous in time: no
    transient split); output at ``t_out``. Returns the status; on failure
    ``info = [status, joint, -, n_output_done]``, ``finfo[0]`` the time.
    """
    K, W, f, tau, lam, a, tr, qdd0 = Wk
    n3 = x.shape[0]
    n = n3 // 3
    Lh, R, kbr = E[0], E[1], E[2]
    tmin = 1e300
    for j in range(n):
        tr[j] = 0.0
        if Lh[j] > 0.0:
            tmin = min(tmin, Lh[j] / R[j])
    xnew = W[1]
    fnew = W[2]
    ytmp = W[0]
    e5 = W[4]
    e3 = W[5]
    wcur = E[5]
    for o in range(t_out.shape[0]):
        if o == 0:
            if not _rhs_law(t_out[0], x, P, E, C, Tr, Kp, Kd, Vmax, sat_on, S, V, Vc, tr, tau, f):
                info[0] = STATUS_NOT_PD
                info[1] = -1
                info[3] = 0
                finfo[0] = t_out[0]
                return STATUS_NOT_PD
            stats[0] += 1
        else:
            t0 = t_out[o - 1]
            span = t_out[o] - t0
            h = hstate[0] if hstate[0] > 0.0 else min(span, 0.1 * tmin)
            min_step = 10.0 * _EPS * max(abs(t0), abs(t0 + span))
            tloc = 0.0
            steps = 0
            while tloc < span:
                remaining = span - tloc
                clipped = h >= remaining
                h_try = remaining if clipped else h
                rejected = False
                while True:
                    if h_try < min_step:
                        info[0] = STATUS_STEP_UNDERFLOW
                        info[1] = -1
                        info[3] = o
                        finfo[0] = t0 + tloc
                        return STATUS_STEP_UNDERFLOW
                    ok = True
                    for i in range(n3):
                        K[0, i] = f[i]
                    for s in range(1, _NST):
                        for i in range(n3):
                            acc = 0.0
                            for j in range(s):
                                c = _A[s, j]
                                if c != 0.0:
                                    acc += c * K[j, i]
                            ytmp[i] = x[i] + h_try * acc
                        if not _rhs_law(t0 + tloc + _C[s] * h_try, ytmp, P, E, C, Tr, Kp, Kd, Vmax, sat_on, S, V,
                                        Vc, tr, tau, K[s]):
                            ok = False
                    finite = True
                    for i in range(n3):
                        acc = 0.0
                        a5 = 0.0
                        a3 = 0.0
                        for j in range(_NST):
                            acc += _B[j] * K[j, i]
                            a5 += _E5[j] * K[j, i]
                            a3 += _E3[j] * K[j, i]
                        xnew[i] = x[i] + h_try * acc
                        e5[i] = a5
                        e3[i] = a3
                        if not np.isfinite(xnew[i]):
                            finite = False
                    stats[0] += _NST
                    err = np.inf
                    if finite:
                        if not _rhs_law(t0 + tloc + h_try, xnew, P, E, C, Tr, Kp, Kd, Vmax, sat_on, S, V, Vc, tr,
                                        tau, fnew):
                            ok = False
                        err5 = 0.0
                        err3 = 0.0
                        for i in range(n3):
                            if i < 2 * n:
                                sc = atol + max(abs(x[i]), abs(xnew[i])) * rtol
                                ee = e5[i] / sc
                                bb = e3[i] / sc
                            else:
                                j = i - 2 * n
                                sc = atol + max(abs(x[n + j]), abs(xnew[n + j])) * rtol
                                ee = wcur[j] * e5[i] / sc
                                bb = wcur[j] * e3[i] / sc
                            err5 += ee * ee
                            err3 += bb * bb
                        if np.isfinite(err5) and np.isfinite(err3):
                            if err5 == 0.0 and err3 == 0.0:
                                err = 0.0
                            else:
                                err = abs(h_try) * err5 / np.sqrt((err5 + 0.01 * err3) * n3)
                    if not ok:
                        info[0] = STATUS_NOT_PD
                        info[1] = -1
                        info[3] = o
                        finfo[0] = t0 + tloc
                        return STATUS_NOT_PD
                    if err < 1.0:
                        h_next = h_try * _accepted_factor(err, rejected)
                        break
                    h_try *= _rejected_factor(err)
                    clipped = False
                    rejected = True
                    stats[2] += 1
                stats[1] += 1
                steps += 1
                tloc = span if clipped else tloc + h_try
                for i in range(n3):
                    x[i] = xnew[i]
                    f[i] = fnew[i]
                for j in range(n):
                    bad = 0
                    if not (np.isfinite(x[j]) and np.isfinite(x[n + j])):
                        bad = STATUS_NONFINITE
                    elif abs(x[j]) > qb:
                        bad = STATUS_Q_BOUND
                    elif abs(x[n + j]) > qdb:
                        bad = STATUS_QD_BOUND
                    if bad != 0:
                        info[0] = bad
                        info[1] = j
                        info[3] = o
                        finfo[0] = t0 + tloc
                        return bad
                h = max(h_next, h) if clipped else h_next
                if steps > _MAX_STEPS_PER_INTERVAL:
                    info[0] = STATUS_MAX_STEPS
                    info[1] = -1
                    info[3] = o
                    finfo[0] = t0 + tloc
                    return STATUS_MAX_STEPS
            hstate[0] = h
        # V, Vc and f: the last evaluation was at (t_out[o], x) (the accepted step's end)
        for i in range(2 * n):
            Xout[o, i] = x[i]
        for i in range(n):
            Iout[o, i] = x[2 * n + i] if Lh[i] > 0.0 else (V[i] - kbr[i] * x[n + i]) / R[i]
            QDDout[o, i] = f[n + i]
            Vout[o, i] = V[i]
            Vcout[o, i] = Vc[i]
    info[0] = STATUS_OK
    info[3] = t_out.shape[0]
    return STATUS_OK


def _drop_stale_cache() -> None:
    """Delete this module's numba cache when the simulation kernels or the rigid-body kernels
    it compiles against changed (:func:`dfl._numba_cache.drop_stale_cache`)."""

    from .._numba_cache import drop_stale_cache
    from . import kernels as _kernels

    drop_stale_cache(digital_run_electric, "electric", _kernels.SOURCES)


_drop_stale_cache()
