"""The compiled backend: the whole loop in numba (:mod:`dfl.simulate.kernels`).

Rigid-body dynamics from :mod:`dfl.models.compiled`, an adaptive DOP853 integrator
restarted at each sample instant (the voltage is discontinuous there). Motors with an
armature inductance run the loops of :mod:`dfl.simulate.electric` instead (through
:mod:`dfl.simulate.sampled`).
"""

from __future__ import annotations

import math
import time as _time

import numpy as np

from . import bundles as _b
from . import kernels as _k
from .results import SimulationDiverged, SimulationResult
from .runs import ContinuousRun, DigitalRun, digital_records, digital_result, diverged, post_process

__all__ = ["run_digital", "run_digital_horizons", "run_continuous"]

_PROGRESS_CHUNKS = 50


def _gains_meta(gains) -> dict:
    return {"Kp": None if gains is None else np.asarray(gains.Kp).tolist(),
            "Kd": None if gains is None else np.asarray(gains.Kd).tolist()}


def run_digital(run: DigitalRun) -> SimulationResult:
    """The digital loop of ``run`` by :func:`dfl.simulate.kernels.digital_run` (in chunks with a progress callback)."""
    plant = run.plant
    if plant.motors.has_inductance:
        # the armature currents are states: the compiled loop of dfl.simulate.electric
        from .sampled import simulate_digital_electric

        res = simulate_digital_electric(plant, run.controller, run.controller_plant, run.trajectory, run.duration,
                                        x0=run.x0, delay_samples=run.delay_samples, quantization=run.quantization,
                                        velocity=run.velocity, saturate=run.saturate, rtol=run.rtol,
                                        atol=run.atol, q_bound=run.q_bound, qd_bound=run.qd_bound,
                                        points_per_interval=run.N, record_acceleration=run.record_acceleration)
        res.metadata.update({"backend": "compiled (armature inductance: dfl.simulate.electric)",
                             **_gains_meta(run.gains)})
        if run.progress is not None:
            run.progress(1.0)
        return res
    (outcome,) = run_digital_horizons(run, [run])
    if isinstance(outcome, SimulationDiverged):
        raise outcome
    return outcome


def run_digital_horizons(run: DigitalRun, runs) -> list:
    """The digital loop of ``run`` (motors without inductance) and, on the way, the shorter ``runs``.

    ``runs``: :class:`DigitalRun` of the same loop at durations up to ``run.duration``,
    shortest first, each but ``run`` itself ending on a sample instant (``K Ts ==
    duration``): its samples are the first of ``run``'s (:func:`dfl.simulate.kernels.digital_run`),
    its end point the state at its last sample interval's end. Returns, per entry of
    ``runs``, its :class:`SimulationResult` or :class:`SimulationDiverged` (not raised), the
    same as running it alone.
    """
    wall0 = _time.perf_counter()
    plant, n, K = run.plant, run.n, run.K
    cp = run.controller_plant
    qres = run.quantization
    d = run.delay_samples
    num = np.ascontiguousarray(run.controller.num, dtype=float)
    den = np.ascontiguousarray(run.controller.den, dtype=float)
    m = num.shape[1]
    loop = _b.DigitalLoop(
        n_samples=K, Ts=run.Ts, t_end=run.duration, model=_b.controller_model(cp), num=num, den=den,
        q_desired=run.q_d, qd_desired=run.qd_d, qdd_desired=run.qdd_d, delay=d,
        q_resolution=np.zeros(n) if qres is None else np.array(qres, dtype=float),
        velocity_mode=0 if run.velocity == "sampled" else 1, V_max=run.V_max, saturate=run.saturate,
        points_per_interval=run.N,
        # the controller may reuse the plant's last evaluation when it sees exactly the plant
        reuse_plant_factor=cp is plant and qres is None and run.velocity == "sampled",
        record_acceleration=run.record_acceleration)
    L = max(d, 1)
    ctrl = _b.ControllerState(errors=np.zeros((n, m)), outputs=np.zeros((n, max(m - 1, 1))),
                              q_previous=run.law.measure(run.x0[:n]),
                              qd_initial=run.x0[n:].copy(), V_line=np.tile(run.V_hold, (L, 1)),
                              saturated_line=np.tile(run.sat_hold, (L, 1)),
                              index_line=np.full(L, -1, dtype=np.int64))
    dyn = _b.Dynamics(_b.plant_bundle(plant), np.zeros(n), _b.scratch(n))
    it = _b.integrator(run.x0.copy(), run.rtol, run.atol, run.q_bound, run.qd_bound)
    IF = _b.exponential_integrator(n, run.integrator == "exponential")
    rec, out = digital_records(run)
    chunk = K if run.progress is None else max(1, math.ceil(K / _PROGRESS_CHUNKS))
    ends = sorted({*range(chunk, K, chunk), *(r.K for r in runs if r.K < K), K})
    outcomes: list = [None] * len(runs)
    stats, info = it.counters, it.failure
    k0 = 0
    for k1 in ends:
        status = _k.digital_run(k0, k1, loop, ctrl, dyn, it, IF, rec, out)
        for i, r in enumerate(runs):
            if outcomes[i] is not None or (status == 0 and r.K > k1):
                continue
            meta = dict(r.meta, n_rhs_evaluations=int(stats[0]), n_steps=int(stats[1]),
                        n_rejected_steps=int(stats[2]), wall_time_s=_time.perf_counter() - wall0)
            if status != 0:
                partial = digital_result(r, rec, out, int(info[3]), int(info[2]) + 1, meta)
                outcomes[i] = diverged("digital", status, float(it.failure_time[0]), int(info[1]), it.x, n,
                                       r.q_bound, r.qd_bound, partial)
            elif r.K < K:
                # its end point: the state at t_end and its derivative and voltage before the next sample
                o = r.K * r.N
                end = _b.DigitalOutput(out.t[:o + 1].copy(), out.x[:o + 1].copy(), out.qdd[:o + 1].copy(),
                                       out.V[:o + 1].copy(), out.sample[:o + 1].copy())
                end.t[o], end.x[o], end.qdd[o], end.V[o], end.sample[o] = r.duration, it.x, it.f[n:], dyn.V, r.K - 1
                outcomes[i] = digital_result(r, rec, end, r.n_out, r.K, meta)
            else:
                outcomes[i] = digital_result(r, rec, out, r.n_out, r.K, meta)
        if status != 0:
            break
        if run.progress is not None:
            run.progress(k1 / K)
        k0 = k1
    return outcomes


def run_continuous(run: ContinuousRun) -> SimulationResult:
    """The continuous loop of ``run`` by :func:`dfl.simulate.kernels.continuous_run`."""
    plant = run.plant
    n = plant.n
    meta = run.meta
    if plant.motors.has_inductance:
        # the armature currents are states: dfl.simulate.electric.continuous_run_electric
        from .sampled import simulate_continuous_electric

        res = simulate_continuous_electric(plant, run.gains, run.trajectory, run.t_out,
                                           controller_plant=run.controller_plant, x0=run.x0,
                                           saturate=run.saturate, rtol=run.rtol, atol=run.atol,
                                           q_bound=run.q_bound, qd_bound=run.qd_bound, meta=meta)
        if run.progress is not None:
            run.progress(1.0)
        return res
    wall0 = _time.perf_counter()
    t_out = run.t_out
    n_pts = t_out.size
    law = _b.ContinuousLaw(_b.controller_model(run.controller_plant), run.trajectory.kernel_spec(), run.Kp, run.Kd,
                           run.V_max, run.saturate)
    dyn = _b.Dynamics(_b.plant_bundle(plant), np.zeros(n), _b.scratch(n))
    it = _b.integrator(run.x0.copy(), run.rtol, run.atol, run.q_bound, run.qd_bound)
    out = _b.ContinuousOutput(t_out, np.zeros((n_pts, 2 * n)), np.zeros((n_pts, n)), np.zeros((n_pts, n)),
                              np.zeros((n_pts, n)))
    chunk = n_pts if run.progress is None else max(1, math.ceil(n_pts / _PROGRESS_CHUNKS))
    status = 0
    done = 0
    for i0 in range(0, n_pts, chunk):
        i1 = min(n_pts, i0 + chunk)
        status = _k.continuous_run(i0, i1, law, dyn, it, out)
        done = int(it.failure[3])
        if status != 0:
            break
        if run.progress is not None:
            run.progress(i1 / n_pts)
    stats = it.counters
    meta.update(n_rhs_evaluations=int(stats[0]), n_steps=int(stats[1]), n_rejected_steps=int(stats[2]))
    meta["wall_time_s"] = _time.perf_counter() - wall0

    def build(k):
        tt = t_out[:k]
        X, QDD, Vo = out.x, out.qdd, out.V
        q, qd = X[:k, :n], X[:k, n:]
        q_d, qd_d, qdd_d, err, u, tau_l = post_process(plant, run.trajectory, tt, q, qd, QDD[:k], Vo[:k])
        return SimulationResult(t=tt, q=q, qd=qd, qdd=QDD[:k], q_d=q_d, qd_d=qd_d, qdd_d=qdd_d, error=err,
                                V=Vo[:k], u=u, tau_l=tau_l, saturated=np.abs(out.V_command[:k]) > run.V_max[None, :],
                                kind="continuous", metadata=dict(meta))

    if status != 0:
        raise diverged("continuous", status, float(it.failure_time[0]), int(it.failure[1]), it.x, n, run.q_bound,
                       run.qd_bound, build(done))
    return build(n_pts)
