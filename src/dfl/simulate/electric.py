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

Bundles (:mod:`dfl.simulate.bundles`): ``dyn`` an :class:`~dfl.simulate.bundles.ElectricDynamics`
(the rigid plant, its :class:`~dfl.simulate.bundles.ElectricBundle` from :func:`electric_bundle`,
the voltage, the scratch), ``it`` an :class:`~dfl.simulate.bundles.Integrator` on the ``(3n,)``
state; the digital loop's ``loop``, ``ctrl``, ``rec``, ``out`` and the continuous loop's ``law``,
``out`` are those of :mod:`dfl.simulate.kernels`, the currents at the output points go to
``currents`` (k, n), A. The controller's sample is :func:`dfl.simulate.kernels._controller_sample`,
the one of the rigid loop.
"""

from __future__ import annotations

import numba
import numpy as np

from .._numba_cache import njit_borrowed
from ..models.compiled import _aba_core, _joint_rotations
from ._dop853_tableau import _A, _B, _C, _E3, _E5, _NST
from .bundles import (
    WORK_F_NEW,
    WORK_STAGE_INPUT,
    WORK_V_NEW,
    WORK_V_START,
    WORK_X_NEW,
    ElectricBundle,
    ElectricDynamics,
    ElectricScratch,
    scratch,
)
from .dop853_advance import _MAX_STEPS_PER_INTERVAL, _SAFETY, _accepted_factor, _fail, _rejected_factor
from .kernels import _controller_sample, _record_output
from .loop_status import (
    STATUS_MAX_STEPS,
    STATUS_NONFINITE,
    STATUS_NOT_PD,
    STATUS_OK,
    STATUS_Q_BOUND,
    STATUS_QD_BOUND,
    STATUS_STEP_UNDERFLOW,
)
from .plant_rhs import _continuous_law, _coulomb_friction

__all__ = ["rhs_electric", "integrate_held_electric", "electric_bundle", "electric_scratch", "electric_dynamics",
           "digital_run_electric", "continuous_run_electric"]

_EPS = np.finfo(np.float64).eps


def electric_bundle(motors, inertia_diagonal) -> ElectricBundle:
    """The :class:`~dfl.simulate.bundles.ElectricBundle` ``(L, R, kb/r, km/r, bm/r^2, w)`` of a
    :class:`~dfl.models.motors.Motors`, each (n,).

    ``w = (km/r)(L/R) / D_jj`` (rad/s per A) weighs the currents' error estimate (see
    :func:`integrate_held_electric`); ``inertia_diagonal`` is ``diag D(q)`` at a
    representative pose, kg*m^2.
    """
    m = motors
    Djj = np.asarray(inertia_diagonal, dtype=float)
    w = (m.km / m.r) * (m.L / m.R) / Djj
    return ElectricBundle(np.array(m.L, dtype=float), np.array(m.R, dtype=float), np.array(m.kb / m.r, dtype=float),
                          np.array(m.km / m.r, dtype=float), np.array(m.bm / m.r**2, dtype=float),
                          np.array(w, dtype=float))


def electric_scratch(n: int) -> ElectricScratch:
    """Zeroed :class:`~dfl.simulate.bundles.ElectricScratch` for ``n`` joints."""
    return ElectricScratch(*(np.zeros(n) for _ in ElectricScratch._fields))


def electric_dynamics(plant, electric: ElectricBundle, V, exact_transient: bool = True) -> ElectricDynamics:
    """An :class:`~dfl.simulate.bundles.ElectricDynamics` on the plant bundle ``plant`` with the
    voltage array ``V`` (n,; used in place, not copied) and fresh scratch."""
    n = V.shape[0]
    return ElectricDynamics(plant, electric, V, scratch(n), electric_scratch(n), bool(exact_transient))


@njit_borrowed
def rhs_electric(x, dyn, out):
    """``dx/dt`` of ``x = (q, qd, i)`` under the voltages ``dyn.V`` into ``out`` (3n,).

    The current of joint ``j`` is ``x[2n + j] + tr[j]`` (``tr = dyn.electric_scratch.transient``
    (n,): an exactly known transient, see :func:`integrate_held_electric`; zeros for the plain
    state). The derivative reported for the slot is that of ``x[2n + j]``: the transient's
    own derivative ``lam tr`` is taken out. Returns False if ``D(q)`` is not positive
    definite. For a joint with ``L = 0`` the current is algebraic and its derivative is
    reported as 0.
    """
    P = dyn.plant
    E = dyn.electric
    V = dyn.V
    tr = dyn.electric_scratch.transient
    tau = dyn.electric_scratch.torque
    n = V.shape[0]
    Lh = E.inductance
    R = E.resistance
    kbr = E.back_emf
    kmr = E.torque_gain
    bmr = E.viscous
    cpos = P.coulomb_pos
    cneg = P.coulomb_neg
    band = P.coulomb_band
    for j in range(n):
        qd = x[n + j]
        if Lh[j] > 0.0:
            cur = x[2 * n + j] + tr[j]
            # d/dt of the slot: (V - R i - kb' qd)/L - (-R/L) tr
            out[2 * n + j] = (V[j] - R[j] * cur - kbr[j] * qd + R[j] * tr[j]) / Lh[j]
        else:
            cur = (V[j] - kbr[j] * qd) / R[j]
            out[2 * n + j] = 0.0
        tau[j] = kmr[j] * cur - bmr[j] * qd - _coulomb_friction(cpos[j], cneg[j], band, qd)
        out[j] = qd
    work = P.work
    q = x[:n]
    qdv = x[n:2 * n]
    _joint_rotations(P.placement_rotation, P.axis, q, work)
    acc = out[n:2 * n]
    return _aba_core(P.parent, P.placement_translation, P.mass, P.com, P.inertia_com, P.gravity, work,
                     P.reflected_inertia, qdv, tau, acc)


@njit_borrowed
def _transient(a, lam, t, tr):
    """``tr <- a exp(lam t)`` (the exactly integrated part of the currents)."""
    for j in range(a.shape[0]):
        tr[j] = a[j] * np.exp(lam[j] * t) if a[j] != 0.0 else 0.0


@njit_borrowed
def _rhs(t, x, dyn, law, out):
    """``dx/dt`` at time ``t``: :func:`rhs_electric`, with the continuous computed-torque law
    (a :class:`~dfl.simulate.bundles.ContinuousLaw`) setting ``dyn.V`` and
    ``dyn.scratch.V_command`` at ``(t, q, qd)`` first unless ``law`` is None (removed at compile time)."""
    if law is not None:
        S = dyn.scratch
        n = dyn.V.shape[0]
        q = S.q
        qd = S.qd
        for i in range(n):
            q[i] = x[i]
            qd[i] = x[n + i]
        _continuous_law(t, q, qd, law, S, dyn.V, S.V_command)
    return rhs_electric(x, dyn, out)


@njit_borrowed
def _step(t, tloc, h, dyn, law, it):
    """One DOP853 step of size h from ``(it.x, it.f)``; returns the error norm and whether ``D(q)`` stayed PD.

    ``t`` the time at the start of the step (the law's), ``tloc`` the same in the local time
    of a held interval (the transient's: ``law`` None). The new state goes to the integrator's
    row ``WORK_X_NEW``, its derivative to ``WORK_F_NEW``; ``WORK_V_START`` / ``WORK_V_NEW``
    get the 5th- / 3rd-order error estimates.
    """
    x = it.x
    f = it.f
    K = it.stages
    W = it.work
    rtol = it.rtol
    atol = it.atol
    ytmp = W[WORK_STAGE_INPUT]
    xnew = W[WORK_X_NEW]
    fnew = W[WORK_F_NEW]
    e5 = W[WORK_V_START]
    e3 = W[WORK_V_NEW]
    es = dyn.electric_scratch
    n3 = x.shape[0]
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
        if law is None:
            _transient(es.amplitude, es.rate, tloc + _C[s] * h, es.transient)
        if not _rhs(t + _C[s] * h, ytmp, dyn, law, K[s]):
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
    it.counters[0] += _NST
    for i in range(n3):
        if not np.isfinite(xnew[i]):
            return np.inf, ok
    if law is None:
        _transient(es.amplitude, es.rate, tloc + h, es.transient)
    if not _rhs(t + h, xnew, dyn, law, fnew):
        ok = False
    err5 = 0.0
    err3 = 0.0
    nn = n3 // 3
    wcur = dyn.electric.current_weight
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
        return np.inf, ok
    if err5 == 0.0 and err3 == 0.0:
        return 0.0, ok
    return abs(h) * err5 / np.sqrt((err5 + 0.01 * err3) * n3), ok


@numba.njit(cache=True, inline="always")
def _advance(t0, span, restart, dyn, law, it):
    """Advance ``it.x`` (derivative ``it.f``) from ``t0`` to ``t0 + span`` (> 0) by steps of :func:`_step`.

    ``it.step_proposals``: ``[0]`` the step proposed at the end of the last call, ``[1]`` the
    one proposed after the first step of the last ``restart`` call. ``restart`` (the held
    voltage just jumped): the first step is ``[1]`` (the whole interval if that is at least
    ``_SAFETY span``); otherwise ``[0]``; <= 0: none yet, then ``min(span, 0.1 min(L/R))``.
    Returns the status (``it.failure[:2] = [status, joint]``, ``it.failure_time[0]`` the time
    on failure).
    """
    x = it.x
    f = it.f
    hstate = it.step_proposals
    stats = it.counters
    info = it.failure
    finfo = it.failure_time
    xnew = it.work[WORK_X_NEW]
    fnew = it.work[WORK_F_NEW]
    E = dyn.electric
    n3 = x.shape[0]
    n = n3 // 3
    tmin = 1e300
    for j in range(n):
        if E.inductance[j] > 0.0:
            tmin = min(tmin, E.inductance[j] / E.resistance[j])
    proposal = hstate[1] if restart else hstate[0]
    h = proposal if proposal > 0.0 else min(span, 0.1 * tmin)
    if restart and h >= _SAFETY * span:
        h = span
    min_step = 10.0 * _EPS * max(abs(t0), abs(t0 + span))
    tloc = 0.0
    first = restart
    steps = 0
    while tloc < span:
        remaining = span - tloc
        clipped = h >= remaining
        h_try = remaining if clipped else h
        rejected = False
        while True:
            if h_try < min_step:
                return _fail(info, finfo, STATUS_STEP_UNDERFLOW, t0 + tloc)
            err, ok = _step(t0 + tloc, tloc, h_try, dyn, law, it)
            if not ok:
                return _fail(info, finfo, STATUS_NOT_PD, t0 + tloc)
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
            bad = STATUS_OK
            if not (np.isfinite(x[j]) and np.isfinite(x[n + j])):
                bad = STATUS_NONFINITE
            elif abs(x[j]) > it.q_bound:
                bad = STATUS_Q_BOUND
            elif abs(x[n + j]) > it.qd_bound:
                bad = STATUS_QD_BOUND
            if bad != STATUS_OK:
                info[0] = bad
                info[1] = j
                finfo[0] = t0 + tloc
                return bad
        if first:
            hstate[1] = h_next
            first = False
        h = max(h_next, h) if clipped else h_next
        if steps > _MAX_STEPS_PER_INTERVAL:
            return _fail(info, finfo, STATUS_MAX_STEPS, t0 + tloc)
    hstate[0] = h
    return STATUS_OK


@njit_borrowed
def integrate_held_electric(t0, span, dyn, it):
    """Advance ``it.x = (q, qd, i)`` (3n,) from ``t0`` to ``t0 + span`` with the held voltages ``dyn.V``.

    With ``dyn.exact_transient`` (the default of the engine) the current is split as
    ``i = i~ + a exp(-(R/L)(t - t0))`` with ``a = i(t0) - (V - (kb/r) qd(t0))/R``: the
    transient that the voltage step at ``t0`` starts is integrated exactly, and the RK
    pair integrates ``i~``, which starts at the quasi-static current and follows the slow
    motion (same equation, same tolerances). Without it the pair integrates ``i`` itself.
    On return ``it.x`` holds the true current.

    ``dyn`` an :class:`~dfl.simulate.bundles.ElectricDynamics`, ``it`` an
    :class:`~dfl.simulate.bundles.Integrator` on the (3n,) state: the first step is the one
    proposed after the first step of the last call (the voltage just jumped), see
    :func:`_advance`; ``it.counters``: right-hand-side evaluations, steps, rejected steps
    (accumulated). Returns the status of :mod:`dfl.simulate.kernels` (``it.failure[:2] =
    [status, joint]``, ``it.failure_time[0]`` the time on failure);
    ``dyn.electric_scratch.qdd_start`` holds the accelerations at ``t0`` and the integrator's
    row ``WORK_F_NEW`` (``[n:2n]``) those at the end.
    """
    x = it.x
    f = it.f
    es = dyn.electric_scratch
    lam = es.rate
    a = es.amplitude
    tr = es.transient
    qdd0 = es.qdd_start
    E = dyn.electric
    V = dyn.V
    Lh = E.inductance
    R = E.resistance
    kbr = E.back_emf
    n = V.shape[0]
    for j in range(n):
        a[j] = 0.0
        tr[j] = 0.0
        if Lh[j] > 0.0:
            lam[j] = -R[j] / Lh[j]
        else:
            lam[j] = 0.0
            x[2 * n + j] = (V[j] - kbr[j] * x[n + j]) / R[j]
    if not rhs_electric(x, dyn, f):
        it.failure[0] = STATUS_NOT_PD
        it.failure[1] = -1
        it.failure_time[0] = t0
        return STATUS_NOT_PD
    it.counters[0] += 1
    for j in range(n):
        qdd0[j] = f[n + j]
    if dyn.exact_transient:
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
    st = _advance(t0, span, True, dyn, None, it)
    if st != STATUS_OK:
        return st
    _transient(a, lam, span, tr)
    for j in range(n):
        x[2 * n + j] += tr[j]
    return STATUS_OK


@numba.njit(cache=True, inline="always")
def _record_currents(currents, o, x, dyn):
    """``currents[o]`` <- the armature currents of ``x`` (the algebraic one where ``L = 0``), A."""
    E = dyn.electric
    V = dyn.V
    n = V.shape[0]
    for i in range(n):
        currents[o, i] = x[2 * n + i] if E.inductance[i] > 0.0 else (V[i] - E.back_emf[i] * x[n + i]) / E.resistance[i]


@njit_borrowed
def digital_run_electric(loop, ctrl, dyn, it, rec, out, currents):
    """The digital computed-torque loop of :func:`dfl.simulate.kernels.digital_run` on the plant with currents.

    The same sample (:func:`dfl.simulate.kernels._controller_sample`; ``loop``, ``ctrl``,
    ``rec``, ``out`` as there, ``loop.reuse_plant_factor`` False) with the plant
    ``it.x = (q, qd, i)`` (3n,) integrated by :func:`integrate_held_electric` between the
    samples (``dyn`` an :class:`~dfl.simulate.bundles.ElectricDynamics`, ``dyn.V`` the held
    voltage). Records ``(q, qd)`` in ``out.x``, the currents in ``currents`` (k, n) and
    ``qdd`` (just after each output point, the voltage held from there) in ``out.qdd``.
    Returns the status (0 ok); on failure ``it.failure = [status, joint, sample,
    n_output_done]``, ``it.failure_time[0]`` the time.
    """
    n_samples = loop.n_samples
    Ts = loop.Ts
    t_end = loop.t_end
    n_dense = loop.points_per_interval
    x = it.x
    f = it.f
    info = it.failure
    Vh = dyn.V
    qdd0 = dyn.electric_scratch.qdd_start
    QDD = out.qdd
    n = Vh.shape[0]
    for k in range(n_samples):
        tk = k * Ts
        span = Ts
        if k == n_samples - 1 or (k + 1) * Ts > t_end:
            span = t_end - tk
        _controller_sample(k, x, loop, ctrl, dyn.scratch, rec, Vh)
        sub = span / n_dense
        for j in range(n_dense):
            o = k * n_dense + j
            tj = tk + j * sub
            _record_output(out, o, tj, x, f, Vh, k)
            _record_currents(currents, o, x, dyn)
            st = integrate_held_electric(tj, sub, dyn, it)
            for i in range(n):
                QDD[o, i] = qdd0[i]           # qdd at t_j with the voltage held from there
            if st != STATUS_OK:
                info[2] = k
                info[3] = o + 1
                return st
    o = n_samples * n_dense
    _record_output(out, o, t_end, x, it.work[WORK_F_NEW], Vh, n_samples - 1)
    _record_currents(currents, o, x, dyn)
    info[0] = STATUS_OK
    info[2] = n_samples
    info[3] = n_samples * n_dense + 1
    return STATUS_OK


@njit_borrowed
def continuous_run_electric(law, dyn, it, out, currents):
    """The continuous computed-torque loop on the plant with currents, ``it.x = (q, qd, i)`` (3n,).

    The DOP853 pair of :func:`integrate_held_electric` (same error norm and step control)
    with the law (a :class:`~dfl.simulate.bundles.ContinuousLaw`) evaluated at every stage
    (its voltage is continuous in time: no transient split); output at ``out.t`` (a
    :class:`~dfl.simulate.bundles.ContinuousOutput`; currents in ``currents`` (k, n), A).
    Returns the status; on failure ``it.failure = [status, joint, -, n_output_done]``,
    ``it.failure_time[0]`` the time.
    """
    x = it.x
    f = it.f
    info = it.failure
    t_out = out.t
    V = dyn.V
    Vc = dyn.scratch.V_command
    n = V.shape[0]
    dyn.electric_scratch.transient[:] = 0.0
    for o in range(t_out.shape[0]):
        if o == 0:
            if not _rhs(t_out[0], x, dyn, law, f):
                info[0] = STATUS_NOT_PD
                info[1] = -1
                info[3] = 0
                it.failure_time[0] = t_out[0]
                return STATUS_NOT_PD
            it.counters[0] += 1
        else:
            st = _advance(t_out[o - 1], t_out[o] - t_out[o - 1], False, dyn, law, it)
            if st != STATUS_OK:
                info[3] = o
                return st
        # V, Vc and f: the last evaluation was at (t_out[o], x) (the accepted step's end)
        for i in range(2 * n):
            out.x[o, i] = x[i]
        _record_currents(currents, o, x, dyn)
        for i in range(n):
            out.qdd[o, i] = f[n + i]
            out.V[o, i] = V[i]
            out.V_command[o, i] = Vc[i]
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
