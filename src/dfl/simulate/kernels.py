"""numba hot loops of the simulator: the digital and the continuous computed-torque loops.

Everything in the simulation kernels is ``@numba.njit(cache=True)`` and allocation-free
inside the loops, and every kernel that allocates nothing is compiled without numba's
reference counting (:func:`~dfl._numba_cache.njit_borrowed`);
:mod:`dfl.simulate.engine` builds the arrays once and calls :func:`digital_run` /
:func:`continuous_run` (in chunks when a progress callback is given).
This module holds the loops (:func:`digital_run` with the controller's sample
:func:`_controller_sample`, :func:`continuous_run`, :func:`integrate_held`) and is the
facade of the kernels: every name of the modules below is importable from here.

* :mod:`~dfl.simulate.loop_status` -- the status codes ``STATUS_*`` and ``STATUS_TEXT``;
* :mod:`~dfl.simulate.plant_rhs` -- the plant's right-hand side (joint torque, ABA
  acceleration, ``D(q)`` factor), the controller's model torque, the desired trajectory,
  the continuous law;
* :mod:`~dfl.simulate.dop853_step` -- one step of the DOP853 pair, plain or exponential
  (the damping modes and phi functions of the exponential variant);
* :mod:`~dfl.simulate.dop853_advance` -- integration over an interval: step-size control,
  friction kinks, dense output, divergence checks.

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

Cache consistency
-----------------
numba checks a cached function against its own source file only, and these modules call
(and inline) each other's code, the DOP853 tableau, the bundles and the rigid-body
kernels: importing this module deletes the numba cache of each kernel module when a file
of :data:`SOURCES` changed (:func:`_drop_stale_cache`), and the modules that compile
against the kernels (:mod:`dfl.simulate.electric`, :mod:`dfl.sweep.batch`) check
:data:`SOURCES` too.
"""

from __future__ import annotations

from pathlib import Path

import numba
import numpy as np

from .._numba_cache import configure as _configure_numba_cache
from .._numba_cache import njit_borrowed

# The kernels' names that lived here before the split, still importable from this module.
from ..models.compiled import (  # noqa: F401
    ChainArgs,
    _aba_core,
    _crba_core,
    _is_serial,
    _joint_rotations,
    _rnea_core,
    _zero_unrelated,
)
from . import dop853_advance, dop853_step, loop_status, plant_rhs
from ._dop853_tableau import _A, _A_EXTRA, _B, _C, _C_EXTRA, _D, _E3, _E5, _NST  # noqa: F401
from .bundles import (  # noqa: F401
    WORK_ERROR_3,
    WORK_ERROR_5,
    WORK_F_NEW,
    WORK_STAGE_INPUT,
    WORK_STAGE_STATE,
    WORK_V_NEW,
    WORK_V_START,
    WORK_X_NEW,
)
from .dop853_advance import (  # noqa: F401
    _EPS,
    _ERROR_EXPONENT,
    _KINK_MIN_FRACTION,
    _MAX_FACTOR,
    _MAX_STEPS_PER_INTERVAL,
    _MIN_FACTOR,
    _SAFETY,
    _accepted_factor,
    _advance,
    _check_state,
    _dense_prepare,
    _dense_state,
    _initial_step,
    _integrate,
    _kink_landing,
    _rejected_factor,
    _rms_scaled,
)
from .dop853_step import (  # noqa: F401
    _damping_modes,
    _dop853_step,
    _if_stage,
    _if_state,
    _phi_row,
    _phi_table,
    _phis,
    _stage_input,
)
from .loop_status import (  # noqa: F401
    STATUS_MAX_STEPS,
    STATUS_NONFINITE,
    STATUS_NOT_PD,
    STATUS_OK,
    STATUS_Q_BOUND,
    STATUS_QD_BOUND,
    STATUS_STEP_UNDERFLOW,
    STATUS_TEXT,
)
from .plant_rhs import (  # noqa: F401
    _bias_and_inertia,
    _chain,
    _chol_apply,
    _continuous_law,
    _factor_inertia,
    _inertia_from_rotations,
    _joint_torque,
    _model_torque,
    _plant_factor,
    _plant_inertia_factor,
    _rhs,
    _traj_eval,
    plant_acceleration,
)

_configure_numba_cache()   # before the @njit(cache=True) decorators below (the modules above ran it too)

__all__ = [
    *loop_status.__all__,
    "digital_run",
    "continuous_run",
    "plant_acceleration",
    "integrate_held",
]

#: Joint motion (rad) after which the digital loop rebuilds the exponential integrator's L.
IF_REFRESH_RAD = 0.1


@njit_borrowed
def digital_run(k0, k1, loop, ctrl, dyn, it, IF, rec, out):
    """Run controller samples ``k0 <= k < k1`` of a digital computed-torque loop.

    Sample ``k`` (time ``t_k = k Ts``): measure, run ``D(z)`` and the inner loop with the
    controller's model ``loop.model``, push the command through the delay line, then
    integrate the plant ``dyn.plant`` with the applied (held) voltage ``dyn.V`` to
    ``min(t_{k+1}, t_end)``, recording ``loop.points_per_interval`` equally spaced output
    points per interval (the first at ``t_k``, the others from the integrator's dense
    output: the steps do not depend on the number of points; ``loop.record_acceleration``
    False: ``qdd`` NaN at the latter, not evaluated). The final output point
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

    Compiled without reference counting (:func:`~dfl._numba_cache.njit_borrowed`): the
    dense output's scratch is ``dyn.scratch.dense_polynomial`` and ``.dense_phi``. (A
    wrapper that allocated it and called the samples cost a compiled module of its own,
    which linked and generated machine code for the whole loop again: ~3.8 s of CPU of a
    cold compile.)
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
    F_dense = S.dense_polynomial
    phi_dense = S.dense_phi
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
        st = _advance(tk, span, True, dyn, None, IF, it,
                      (n_dense, out, o0, F_dense, phi_dense, loop.record_acceleration))
        if st != STATUS_OK:
            info[2] = k
            return st
        if k == n_samples - 1:
            _record_output(out, n_samples * n_dense, t_end, x, f, Vh, k)
    info[0] = STATUS_OK
    info[2] = k1
    info[3] = k1 * n_dense + (1 if k1 == n_samples else 0)
    return STATUS_OK


@njit_borrowed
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
@njit_borrowed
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
@njit_borrowed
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
def _sources() -> tuple[Path, ...]:
    from ..models import compiled
    from . import _dop853_tableau, bundles, loop_status

    return (Path(__file__), Path(loop_status.__file__), Path(plant_rhs.__file__), Path(dop853_step.__file__),
            Path(dop853_advance.__file__), Path(_dop853_tableau.__file__), Path(bundles.__file__), *compiled.SOURCES)


#: The source files the compiled kernels depend on: the kernels' modules (this one,
#: :mod:`~dfl.simulate.loop_status`, :mod:`~dfl.simulate.plant_rhs`,
#: :mod:`~dfl.simulate.dop853_step`, :mod:`~dfl.simulate.dop853_advance`: they inline each
#: other's code and constants), the DOP853 tableau (compiled in as constants), the bundles (the
#: machine code reads their fields by position and the ``WORK_*`` rows as constants) and the
#: rigid-body code (:data:`dfl.models.compiled.SOURCES`). A change of any drops the numba cache
#: of every module that compiles against the kernels.
SOURCES = _sources()


def _drop_stale_cache() -> None:
    """Delete the numba cache of each kernel module with compiled code (this one,
    :mod:`~dfl.simulate.plant_rhs`, :mod:`~dfl.simulate.dop853_step`,
    :mod:`~dfl.simulate.dop853_advance`) when one of :data:`SOURCES` changed since it was
    written (:func:`dfl._numba_cache.drop_stale_cache`; ``loop_status`` has no compiled code)."""
    from .._numba_cache import drop_stale_cache

    for stem, dispatcher in (("kernels", digital_run), ("plant_rhs", plant_rhs._rhs),
                             ("dop853_step", dop853_step._dop853_step), ("dop853_advance", dop853_advance._advance)):
        drop_stale_cache(dispatcher, stem, SOURCES)


_drop_stale_cache()
