"""The reference backend: readable and slow, to check the compiled one.

The pinocchio-based :class:`~dfl.models.plant.Plant` (``Plant.state_derivative``), the
Python laws of :mod:`dfl.control.laws`, and ``scipy.integrate.solve_ivp(method="DOP853")``
(between samples in the digital loop). Digital runs on motors with an armature
inductance go to :func:`dfl.simulate.sampled.simulate_sampled`.
"""

from __future__ import annotations

import time as _time

import numpy as np

from ..control.laws import ComputedTorqueLaw, DigitalComputedTorqueLaw
from . import loop_status as _status
from .results import SimulationResult
from .runs import ContinuousRun, DigitalRun, digital_records, digital_result, diverged, post_process

__all__ = ["run_digital", "run_continuous"]

_PROGRESS_CHUNKS = 50


def run_digital(run: DigitalRun) -> SimulationResult:
    """The digital loop of ``run``: the Python law at the samples, solve_ivp between them."""
    from scipy.integrate import solve_ivp

    plant, n, K, N, T, Ts = run.plant, run.n, run.K, run.N, run.duration, run.Ts
    progress = run.progress
    if plant.motors.has_inductance:
        # the armature currents are states: the sampled-law loop of dfl.simulate.sampled
        from .sampled import simulate_sampled

        law = DigitalComputedTorqueLaw(controller=run.controller, model=run.controller_plant,
                                       quantization=run.quantization, velocity=run.velocity)
        res = simulate_sampled(plant, law, run.trajectory, T, x0=run.x0, saturate=run.saturate,
                               delay_samples=run.delay_samples, rtol=run.rtol, atol=run.atol,
                               check_joint_limits=False, q_bound=run.q_bound, qd_bound=run.qd_bound,
                               points_per_interval=N, record_acceleration=run.record_acceleration)
        gains = run.gains
        res.metadata.update({"backend": "reference (armature inductance: dfl.simulate.sampled)",
                             "Kp": None if gains is None else np.asarray(gains.Kp).tolist(),
                             "Kd": None if gains is None else np.asarray(gains.Kd).tolist()})
        if progress is not None:
            progress(1.0)
        return res
    wall0 = _time.perf_counter()
    meta = run.meta
    qb, qdb = run.q_bound, run.qd_bound
    law = run.law
    rec, out = digital_records(run)
    state = law.new_state(run.x0, run.qdd_d[0])
    x = run.x0.copy()
    nfev = 0
    o = 0
    for k in range(K):
        tk = k * Ts
        # as in kernels.digital_run: Ts unless the last interval is a partial one
        span = T - tk if ((k + 1) * Ts > T or (k == K - 1 and (k + 1) * Ts != T)) else Ts
        tk1 = tk + span
        so = law.step(state, x[:n], x[n:], run.q_d[k], run.qd_d[k], run.qdd_d[k])
        for name, val in (("q_measured", so.q_measured), ("qd_estimate", so.qd_estimate), ("error", so.error),
                          ("compensator_output", so.compensator_output), ("v", so.v), ("u", so.u),
                          ("V_command", so.V_command), ("V", so.V), ("V_applied", so.V_applied)):
            getattr(rec, name)[k] = val
        rec.saturated[k] = so.saturated
        rec.applied_index[k] = so.applied_index
        Va = so.V_applied
        sub = tk + np.arange(N) * (span / N)
        out.t[o], out.x[o], out.qdd[o], out.V[o], out.sample[o] = tk, x, plant.acceleration(x[:n], x[n:], Va), Va, k
        o += 1

        def rhs(t, y, Va=Va):
            return plant.state_derivative(y, Va)

        t_eval = np.append(sub[1:], tk1)
        try:
            sol = solve_ivp(rhs, (tk, tk1), x, method="DOP853", rtol=run.rtol, atol=run.atol, t_eval=t_eval)
            ok = sol.status == 0
        except ValueError:
            ok, sol = False, None
        nfev += 0 if sol is None else sol.nfev
        if ok:
            Y = sol.y.T
            bad = ~np.all(np.isfinite(Y), axis=1) | (np.max(np.abs(Y[:, :n]), axis=1) > qb) | (
                np.max(np.abs(Y[:, n:]), axis=1) > qdb)
        if not ok or np.any(bad):
            i = int(np.argmax(bad)) if ok else 0
            xl = Y[i] if ok else x
            t_fail = float(t_eval[i]) if ok else tk
            if not np.all(np.isfinite(xl)):
                status, joint = _status.STATUS_NONFINITE, int(np.argmax(~np.isfinite(xl)) % n)
            elif np.max(np.abs(xl[:n])) > qb:
                status, joint = _status.STATUS_Q_BOUND, int(np.argmax(np.abs(xl[:n])))
            elif np.max(np.abs(xl[n:])) > qdb:
                status, joint = _status.STATUS_QD_BOUND, int(np.argmax(np.abs(xl[n:])))
            else:
                status, joint = _status.STATUS_STEP_UNDERFLOW, -1
            meta.update(n_rhs_evaluations=nfev, wall_time_s=_time.perf_counter() - wall0)
            raise diverged("digital", status, t_fail, joint, xl, n, qb, qdb, digital_result(run, rec, out, o, k + 1,
                                                                                             meta))
        for i in range(N - 1):   # the interior points (interior_points)
            x = Y[i]
            qdd = plant.acceleration(x[:n], x[n:], Va) if run.record_acceleration else np.nan
            out.t[o], out.x[o], out.qdd[o], out.V[o], out.sample[o] = sub[i + 1], x, qdd, Va, k
            o += 1
        x = Y[-1].copy()
        if progress is not None and (k + 1) % max(1, K // _PROGRESS_CHUNKS) == 0:
            progress((k + 1) / K)
    out.t[o], out.x[o], out.qdd[o], out.V[o], out.sample[o] = T, x, plant.acceleration(x[:n], x[n:], Va), Va, K - 1
    if progress is not None:
        progress(1.0)
    meta.update(n_rhs_evaluations=nfev, n_steps=None, n_rejected_steps=None, wall_time_s=_time.perf_counter() - wall0)
    return digital_result(run, rec, out, run.n_out, K, meta)


def run_continuous(run: ContinuousRun) -> SimulationResult:
    """The continuous loop of ``run``: the Python law inside ``solve_ivp``'s right-hand side."""
    from scipy.integrate import solve_ivp

    wall0 = _time.perf_counter()
    plant, trajectory, meta = run.plant, run.trajectory, run.meta
    n = plant.n
    qb, qdb, T, x0, t_out, Vmax = run.q_bound, run.qd_bound, run.duration, run.x0, run.t_out, run.V_max
    n_pts = t_out.size
    law = ComputedTorqueLaw(gains=run.gains, model=run.controller_plant, V_max=Vmax if run.saturate else None,
                            V_max_flag=Vmax)
    nfev = [0]

    def rhs(t, x):
        nfev[0] += 1
        q, qd = x[:n], x[n:]
        qdes, qddes, qdddes = trajectory.evaluate(np.array([t]))
        out = law(q, qd, qdes[0], qddes[0], qdddes[0])
        return plant.state_derivative(x, out.V)

    def event_factory():
        def ev(t, x):
            if not np.all(np.isfinite(x)):
                return -1.0
            return min(qb - np.max(np.abs(x[:n])), qdb - np.max(np.abs(x[n:])))
        setattr(ev, "terminal", True)  # solve_ivp reads the event's attribute; mypy has no function attributes
        return ev

    sol = solve_ivp(rhs, (0.0, T), x0, method="DOP853", rtol=run.rtol, atol=run.atol, t_eval=t_out,
                    events=event_factory())
    k = sol.t.size
    X = sol.y.T
    Vo = np.zeros((k, n))
    Vco = np.zeros((k, n))
    QDD = np.zeros((k, n))
    qdes, qddes, qdddes = trajectory.evaluate(sol.t)
    for i in range(k):
        out = law(X[i, :n], X[i, n:], qdes[i], qddes[i], qdddes[i])
        Vo[i], Vco[i] = out.V, out.V_command
        QDD[i] = plant.acceleration(X[i, :n], X[i, n:], out.V)
    if run.progress is not None:
        run.progress(1.0)
    meta.update(n_rhs_evaluations=nfev[0], n_steps=None, n_rejected_steps=None,
                wall_time_s=_time.perf_counter() - wall0)
    q, qd = X[:, :n], X[:, n:]
    q_d, qd_d, qdd_d, err, u, tau_l = post_process(plant, trajectory, sol.t, q, qd, QDD, Vo)
    res = SimulationResult(t=sol.t, q=q, qd=qd, qdd=QDD, q_d=q_d, qd_d=qd_d, qdd_d=qdd_d, error=err, V=Vo, u=u,
                           tau_l=tau_l, saturated=np.abs(Vco) > Vmax[None, :], kind="continuous", metadata=meta)
    if sol.status != 0 or k < n_pts:
        t_fail = float(sol.t_events[0][0]) if sol.t_events and len(sol.t_events[0]) else float(sol.t[-1] if k else 0)
        xl = sol.y_events[0][0] if sol.t_events and len(sol.t_events[0]) else (X[-1] if k else x0)
        if not np.all(np.isfinite(xl)):
            status, joint = _status.STATUS_NONFINITE, int(np.argmax(~np.isfinite(xl)) % n)
        elif qb - np.max(np.abs(xl[:n])) < qdb - np.max(np.abs(xl[n:])):   # the event sits on a bound
            status, joint = _status.STATUS_Q_BOUND, int(np.argmax(np.abs(xl[:n])))
        else:
            status, joint = _status.STATUS_QD_BOUND, int(np.argmax(np.abs(xl[n:])))
        raise diverged("continuous", status, t_fail, joint, xl, n, qb, qdb, res)
    return res
