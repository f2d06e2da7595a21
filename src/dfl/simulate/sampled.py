"""A digital loop for any sampled control law, on plants with or without armature inductance.

:func:`simulate_sampled` runs one controller sample at a time in Python (the law:
:class:`~dfl.control.laws.DigitalComputedTorqueLaw` or :class:`~dfl.control.pid.DigitalPIDLaw`)
and integrates the plant between samples with the held voltage in numba:

* ``L = 0`` (the paper's motors): state ``(q, qd)``, :func:`dfl.simulate.kernels.integrate_held`
  (the exponential DOP853 of the digital loop);
* ``L > 0``: state ``(q, qd, i)`` with the armature currents,
  :func:`dfl.simulate.electric.integrate_held_electric` (DOP853 with the current's
  transient after each voltage step integrated exactly).

The loop applies the same measurement, saturation and computation delay to every law:
the law returns its unclipped command ``V_command``; the loop adds the optional
first-order inductance compensation ``(L/R)/Ts (V_command_k - V_command_{k-1})`` (the
command's step is enlarged by the fraction of the sample interval the current needs to
follow it), clips at ``+-V_max`` and pushes the result through the delay line.
"""

from __future__ import annotations

import math
import time as _time
from numbers import Integral

import numpy as np

from .._validation import as_vector, check_scalar
from ..models.plant import Plant
from . import bundles as _b
from . import electric as _el
from . import kernels as _k
from .results import SimulationResult
from .runs import DEFAULT_ATOL, DEFAULT_Q_BOUND, DEFAULT_QD_BOUND, DEFAULT_RTOL, check_plant, diverged, interior_points
from .trajectories import Trajectory, check_limits

__all__ = ["simulate_sampled", "current_series", "current_report", "electric_hold_voltage"]


def current_series(result: SimulationResult) -> np.ndarray:
    """Armature currents of a run at its output points, A, shape (k, n).

    Runs of :func:`simulate_sampled` carry them (``metadata["current_A"]``); for any other
    run on ``L = 0`` motors they are ``(V - kb qd / r) / R`` and need the plant, so this
    helper only reads the recorded ones.
    """
    cur = result.metadata.get("current_A")
    if cur is None:
        raise ValueError("this run has no recorded currents (run it with dfl.simulate.sampled.simulate_sampled)")
    return np.asarray(cur)


def current_report(result: SimulationResult, motors) -> dict:
    """Peak armature current per joint and, with ``motors.I_max``, the share of output points beyond it.

    A run with currents as states (``L > 0``) reports its recorded ones
    (``metadata["current_A"]``); a run on ``L = 0`` motors the algebraic current of the
    paper's model, ``i = (V - (kb/r) qd) / R``, at its output points (exact there: the
    current follows the voltage).

    Parameters
    ----------
    result : SimulationResult
    motors : dfl.models.motors.Motors
        The simulated plant's motors (for ``L = 0``: ``kb``, ``r``, ``R``; ``I_max``).

    Returns
    -------
    dict
        ``current_source`` (``"state"`` or ``"algebraic"``), ``peak_current_A`` (n,),
        ``I_max_A`` (n,) or None, ``over_I_max_fraction`` (n,) in [0, 1] or None. ``I_max`` is
        reported, not enforced: the simulated drive has no current limit.
    """
    if "current_A" in result.metadata:
        cur, source = np.asarray(result.metadata["current_A"]), "state"
    else:
        cur, source = motors.current(result.V, result.qd), "algebraic"
    return {"current_source": source, "I_max_A": None, "over_I_max_fraction": None,
            **_current_figures(cur, motors.I_max, result.q.shape[1])}


def _current_figures(cur, I_max, n: int) -> dict:
    """``peak_current_A`` of the currents ``cur`` (k, n), A, and with ``I_max`` (n,) set, ``I_max_A`` and
    ``over_I_max_fraction`` (the share of the k points beyond it); zeros for k = 0."""
    out = {"peak_current_A": (np.abs(cur).max(axis=0) if cur.shape[0] else np.zeros(n)).tolist()}
    if I_max is not None:
        out["I_max_A"] = np.asarray(I_max).tolist()
        out["over_I_max_fraction"] = (np.mean(np.abs(cur) > I_max[None, :], axis=0) if cur.shape[0]
                                      else np.zeros(n)).tolist()
    return out


def simulate_sampled(plant: Plant, law, trajectory: Trajectory, duration: float, *, x0=None, i0=None,
                     saturate: bool = True, delay_samples: int = 0, compensate_inductance: bool = False,
                     controller_L=None, rtol: float = DEFAULT_RTOL, atol: float = DEFAULT_ATOL,
                     check_joint_limits: bool = True, q_bound: float = DEFAULT_Q_BOUND,
                     qd_bound: float = DEFAULT_QD_BOUND, exact_transient: bool = True,
                     controller_name: str | None = None, points_per_interval: int = 1,
                     record_acceleration: bool = True) -> SimulationResult:
    """Simulate a digital loop of any sampled law on ``plant`` (with its inductance, if any).

    Parameters
    ----------
    plant : Plant
        Simulated plant; ``plant.motors.L > 0`` makes the currents states.
    law : DigitalComputedTorqueLaw or DigitalPIDLaw
        Built with ``delay_samples = 0`` (the loop applies the delay). Its ``V_max`` is used by
        the law itself only (the PID's anti-windup); the loop clips at the plant's ``V_max``.
    trajectory : Trajectory
    duration : float
        Simulated time, s, > 0.
    x0 : array_like, shape (2n,), optional
        Initial ``(q, qd)``; default ``(q_d(0), qd_d(0))``.
    i0 : array_like, shape (n,), optional
        Initial currents, A (``L > 0`` only); default the steady current of the hold
        voltage, ``(V_0 - kb qd_0 / r) / R``.
    saturate : bool
        Clip commands at ``+-V_max`` of the plant.
    delay_samples : int
        Computation delay ``d >= 0`` (before the first delayed command the law's hold
        voltage is applied).
    compensate_inductance : bool
        Add the first-order correction ``(L_c/R_c)/Ts (V_command_k - V_command_{k-1})``.
    controller_L : array_like, shape (n,), optional
        Inductance the compensation assumes, H (default the plant's).
    rtol, atol : float
        Integrator tolerances (per state component; the currents are in A).
    check_joint_limits : bool
    q_bound, qd_bound : float
        Divergence bounds, rad and rad/s.
    exact_transient : bool
        ``L > 0`` only: integrate the current's transient after each voltage step exactly
        (default); False integrates the current directly (for tests).
    controller_name : str, optional
        Recorded as ``method`` (default the law's ``controller.method`` or ``"pid"``).
    points_per_interval : int
        >= 1 output points per sample interval, equally spaced, the first at ``t_k`` (the
        integration restarts at each; 1: the sample instants only).
    record_acceleration : bool
        False: ``qdd`` (and ``tau_l``) NaN at the output points inside the sample intervals
        (as :func:`dfl.simulate.simulate_digital`'s ``record_acceleration``).

    Returns
    -------
    SimulationResult
        ``kind = "digital"``, output at the sample instants (or ``points_per_interval`` per
        interval) and at ``duration``;
        ``metadata["current_A"]`` (k, n) the armature currents at the output points,
        ``metadata["peak_current_A"]`` per joint and, with ``I_max`` set,
        ``metadata["over_I_max_fraction"]``.

    Raises
    ------
    ValueError
        Bad input (before any work).
    SimulationDiverged
        The state blew up; the partial result is attached.
    """
    plant = check_plant("plant", plant)
    n = plant.n
    if not isinstance(trajectory, Trajectory):
        raise ValueError(f"trajectory must be a dfl.simulate.Trajectory, got {type(trajectory).__name__}")
    if trajectory.n_joints != n:
        raise ValueError(f"trajectory has {trajectory.n_joints} joints but the plant has {n}")
    for attr in ("step", "new_state", "hold_voltage", "Ts"):
        if not hasattr(law, attr):
            raise ValueError(f"law must be a sampled control law (DigitalComputedTorqueLaw, DigitalPIDLaw), "
                             f"got {type(law).__name__}")
    if law.n != n:
        raise ValueError(f"law has {law.n} joints but the plant has {n}")
    if getattr(law, "delay_samples", 0) != 0:
        raise ValueError("build the law with delay_samples=0: simulate_sampled applies the delay")
    T = check_scalar("duration", duration, lower=0.0, strict=True, unit="s")
    rtol = check_scalar("rtol", rtol, lower=1e-14, strict=False)
    atol = check_scalar("atol", atol, lower=0.0, strict=True)
    qb = check_scalar("q_bound", q_bound, lower=0.0, strict=True, unit="rad")
    qdb = check_scalar("qd_bound", qd_bound, lower=0.0, strict=True, unit="rad/s")
    if isinstance(delay_samples, bool) or not isinstance(delay_samples, Integral) or delay_samples < 0:
        raise ValueError(f"delay_samples must be an integer >= 0, got {delay_samples!r}")
    d = int(delay_samples)
    if (isinstance(points_per_interval, bool) or not isinstance(points_per_interval, Integral)
            or points_per_interval < 1):
        raise ValueError(f"points_per_interval must be an integer >= 1, got {points_per_interval!r}")
    Nd = int(points_per_interval)
    for name, v in (("saturate", saturate), ("compensate_inductance", compensate_inductance),
                    ("exact_transient", exact_transient), ("record_acceleration", record_acceleration)):
        if not isinstance(v, (bool, np.bool_)):
            raise ValueError(f"{name} must be True or False, got {v!r}")
    m = plant.motors
    Lc = m.L if controller_L is None else np.asarray(controller_L, dtype=float)
    Lc = as_vector("controller_L", Lc, n)
    if np.any(Lc < 0):
        raise ValueError(f"controller_L must be >= 0 H, got {Lc.tolist()}")
    x0 = trajectory.initial_state() if x0 is None else as_vector("x0", x0, 2 * n)
    x0 = np.array(x0, dtype=float)
    if check_joint_limits:
        plant.arm.check_within_limits(x0[:n], "x0[:n] (initial q)")
        check_limits(trajectory, plant.joint_limits, until=T)
    Ts = float(law.Ts)
    K = max(1, int(math.ceil(T / Ts - 1e-9)))
    t_samples = np.arange(K) * Ts
    qd_s, qdd_s, qddd_s = trajectory.evaluate(t_samples)
    Vmax = np.array(m.V_max, dtype=float)
    V_hold, sat_hold = electric_hold_voltage(law, x0, qddd_s[0], Vmax, saturate)
    electric = m.has_inductance
    if i0 is None:
        i_init = m.current(V_hold, x0[n:])
    else:
        if not electric:
            raise ValueError("i0 needs motors with an inductance L > 0 (with L = 0 the current is not a state)")
        i_init = as_vector("i0", i0, n)
    state = law.new_state(x0, qddd_s[0])
    tau_c = Lc / np.asarray(m.R, dtype=float)      # compensation time constants, s

    P = _b.plant_bundle(plant)
    if electric:
        x = np.concatenate([x0, i_init])
        dyn_el = _el.electric_dynamics(P, _el.electric_bundle(m, np.diag(plant.D(x0[:n]))), np.zeros(n),
                                       exact_transient)
        it = _b.integrator(x, rtol, atol, qb, qdb)
    else:
        x = x0.copy()
        dyn = _b.Dynamics(P, np.zeros(n), _b.scratch(n))
        it = _b.integrator(x, rtol, atol)
        IF = _b.exponential_integrator(n)
    stats, info, finfo = it.counters, it.failure, it.failure_time

    names = ("Qm", "Qde", "Es", "Ws", "Vv", "Us", "Vcs", "Vks", "Vas")
    S_arr = {name: np.zeros((K, n)) for name in names}
    Sats = np.zeros((K, n), dtype=bool)
    n_out = K * Nd + 1
    Tout = np.zeros(n_out)
    Xout = np.zeros((n_out, 2 * n))
    Iout = np.zeros((n_out, n))
    QDD = np.zeros((n_out, n))
    Vout = np.zeros((n_out, n))
    SatOut = np.zeros((n_out, n), dtype=bool)
    line = [(V_hold, sat_hold)] * d
    Vc_prev = None
    wall0 = _time.perf_counter()
    method = (controller_name or getattr(getattr(law, "controller", None), "method", None)
              or getattr(law, "method", "law"))
    meta = {"plant": plant.name, "controller_model": getattr(law.model, "name", None), "method": method,
            "engine": "simulate_sampled", "saturate": bool(saturate), "rtol": rtol, "atol": atol,
            "inductance_H": np.asarray(m.L).tolist(), "compensate_inductance": bool(compensate_inductance),
            "exact_transient": bool(exact_transient), "n_samples": K, "points_per_interval": Nd,
            "record_acceleration": bool(record_acceleration), "x0": x0.tolist(),
            "i0_A": np.asarray(i_init).tolist(), "V_hold_V": V_hold.tolist()}
    skip = interior_points(n_out, Nd) & (not record_acceleration)

    def build(o_done, k_done):
        if not electric:   # right-continuous qdd at the output points (the voltage held from t on)
            for o in range(o_done):
                if not skip[o]:
                    QDD[o] = plant.acceleration(Xout[o, :n], Xout[o, n:], Vout[o])
        return _result(plant, trajectory, meta, method, Ts, d, t_samples, S_arr, Sats, Tout, Xout, Iout, QDD, Vout,
                       SatOut, o_done, k_done)

    Va, sat_a = V_hold, sat_hold
    has_L = np.asarray(m.L) > 0.0
    for k in range(K):
        tk = k * Ts
        span = T - tk if (k == K - 1 or (k + 1) * Ts > T) else Ts
        so = law.step(state, x[:n], x[n:2 * n], qd_s[k], qdd_s[k], qddd_s[k])
        Vc = np.array(so.V_command, dtype=float)
        if compensate_inductance:
            Vc_eff = Vc if Vc_prev is None else Vc + (tau_c / Ts) * (Vc - Vc_prev)
            Vc_prev = Vc
            Vc = Vc_eff
        V = np.clip(Vc, -Vmax, Vmax) if saturate else Vc
        sat = np.abs(Vc) > Vmax
        if d == 0:
            Va, sat_a = V, sat
        else:
            line.append((V, sat))
            Va, sat_a = line.pop(0)
        for name, val in (("Qm", so.q_measured), ("Qde", so.qd_estimate), ("Es", so.error),
                          ("Ws", so.compensator_output), ("Vv", so.v), ("Us", so.u), ("Vcs", Vc), ("Vks", V),
                          ("Vas", Va)):
            S_arr[name][k] = val
        Sats[k] = sat
        Va = np.ascontiguousarray(Va, dtype=float)
        sub = span / Nd
        for jj in range(Nd):
            o = k * Nd + jj
            tj = tk + jj * sub
            Tout[o] = tj
            Xout[o] = x[:2 * n]
            Vout[o] = Va
            SatOut[o] = sat_a
            if electric:
                Iout[o] = np.where(has_L, x[2 * n:], m.current(Va, x[n:2 * n]))
                status = _el.integrate_held_electric(tj, sub, dyn_el._replace(V=Va), it)
                QDD[o] = dyn_el.electric_scratch.qdd_start     # qdd at t_j (continuous, as the current is)
            else:
                Iout[o] = m.current(Va, x[n:2 * n])
                status = _k.integrate_held(tj, tj + sub, dyn._replace(V=Va), it, IF)
            if status != 0:
                meta.update(n_rhs_evaluations=int(stats[0]), n_steps=int(stats[1]),
                            n_rejected_steps=int(stats[2]), wall_time_s=_time.perf_counter() - wall0)
                raise diverged("digital", status, float(finfo[0]), int(info[1]), x[:2 * n], n, qb, qdb,
                                build(o + 1, k + 1))
    o = K * Nd
    Tout[o] = T
    Xout[o] = x[:2 * n]
    Vout[o] = Va
    SatOut[o] = sat_a
    if electric:
        Iout[o] = np.where(has_L, x[2 * n:], m.current(Va, x[n:2 * n]))
        QDD[o] = it.work[_b.WORK_F_NEW][n:2 * n]
    else:
        Iout[o] = m.current(Va, x[n:2 * n])
    meta.update(n_rhs_evaluations=int(stats[0]), n_steps=int(stats[1]), n_rejected_steps=int(stats[2]),
                wall_time_s=_time.perf_counter() - wall0)
    return build(n_out, K)


def _result(plant, trajectory, meta, method, Ts, d, t_samples, S_arr, Sats, Tout, Xout, Iout, QDD, Vout, SatOut,
            o_done, k_done) -> SimulationResult:
    """The :class:`SimulationResult` of a digital run with recorded currents (the first ``o_done``
    output points, ``k_done`` samples; ``meta["record_acceleration"]`` False: ``QDD`` <- NaN
    at the :func:`~dfl.simulate.runs.interior_points`)."""
    m = plant.motors
    n = plant.n
    if not meta.get("record_acceleration", True):
        QDD[interior_points(QDD.shape[0], meta["points_per_interval"])] = np.nan
    tt = Tout[:o_done]
    q, qd = Xout[:o_done, :n], Xout[:o_done, n:]
    q_d, qd_d, qdd_d = trajectory.evaluate(tt)
    cur = Iout[:o_done]
    fric = m.coulomb_torque(qd, plant.coulomb_velocity_band) if m.has_coulomb else 0.0
    tau_l = (m.km / m.r)[None, :] * cur - m.reflected_inertia[None, :] * QDD[:o_done] \
        - (m.bm / m.r**2)[None, :] * qd - fric
    ks = slice(0, k_done)
    md = dict(meta)
    md["current_A"] = cur.copy()
    md.update(_current_figures(cur, m.I_max, n))
    return SimulationResult(
        t=tt, q=q, qd=qd, qdd=QDD[:o_done], q_d=q_d, qd_d=qd_d, qdd_d=qdd_d, error=q_d - q, V=Vout[:o_done],
        u=Vout[:o_done] * m.voltage_gain[None, :], tau_l=tau_l, saturated=SatOut[:o_done], kind="digital",
        Ts=Ts, method=method, delay_samples=d, t_samples=t_samples[ks], q_measured_samples=S_arr["Qm"][ks],
        qd_estimate_samples=S_arr["Qde"][ks], error_samples=S_arr["Es"][ks],
        compensator_output_samples=S_arr["Ws"][ks], v_samples=S_arr["Vv"][ks], u_samples=S_arr["Us"][ks],
        V_command_samples=S_arr["Vcs"][ks], V_samples=S_arr["Vks"][ks], V_applied_samples=S_arr["Vas"][ks],
        saturated_samples=Sats[ks], metadata=md)


def electric_hold_voltage(law, x0, qdd_d0, V_max, saturate: bool) -> tuple[np.ndarray, np.ndarray]:
    """The hold voltage of :func:`simulate_digital_electric` and :func:`simulate_sampled` (V, (n,))
    and its saturation flags (n,).

    ``law.hold_voltage`` at ``x0 = (q0, qd0)`` (2n,) and ``qdd_d0`` (n,, rad/s^2), clipped to
    ``+-V_max`` (n,, V) when ``saturate``; flagged where the law's voltage is beyond ``V_max``
    (clipped or not: the rule of :func:`dfl.control.laws.saturate`, which the rigid-current
    loop of ``simulate_digital`` applies to its hold voltage). The initial currents are the
    steady ones of this voltage (``Motors.current``). ``dfl sweep``'s law carries ``V_max``, so
    its own ``hold_voltage`` already gives these.
    """
    n = np.asarray(qdd_d0).shape[0]
    V_hold, law_flags = law.hold_voltage(x0[:n], x0[n:], qdd_d0)   # a law with its own V_max clipped already
    flags = (np.abs(V_hold) > V_max) | np.asarray(law_flags, dtype=bool)
    return (np.clip(V_hold, -V_max, V_max) if saturate else V_hold), flags


def simulate_digital_electric(plant: Plant, controller, controller_plant: Plant, trajectory: Trajectory,
                              duration: float, *, x0, delay_samples: int, quantization, velocity: str,
                              saturate: bool, rtol: float, atol: float, q_bound: float, qd_bound: float,
                              points_per_interval: int = 1, exact_transient: bool = True,
                              record_acceleration: bool = True) -> SimulationResult:
    """The digital computed-torque loop on motors with inductance, compiled (no Python per sample).

    :func:`dfl.simulate.electric.digital_run_electric`: the loop of ``simulate_digital`` with
    the plant state ``(q, qd, i)``; the same run as :func:`simulate_sampled` with the
    :class:`~dfl.control.laws.DigitalComputedTorqueLaw` (to round-off). Arguments are
    checked by :func:`dfl.simulate.simulate_digital`, which calls this with ``plant.motors.L > 0``.
    """
    from ..control.laws import DigitalComputedTorqueLaw

    n = plant.n
    m = plant.motors
    T = float(duration)
    d = int(delay_samples)
    Nd = int(points_per_interval)
    x0 = np.array(x0, dtype=float)
    Ts = float(controller.Ts)
    K = max(1, int(math.ceil(T / Ts - 1e-9)))
    t_samples = np.arange(K) * Ts
    qd_s, qdd_s, qddd_s = trajectory.evaluate(t_samples)
    Vmax = np.array(m.V_max, dtype=float)
    law = DigitalComputedTorqueLaw(controller=controller, model=controller_plant, quantization=quantization,
                                   velocity=velocity)
    V_hold, sat_hold = electric_hold_voltage(law, x0, qddd_s[0], Vmax, saturate)
    i_init = m.current(V_hold, x0[n:])
    x = np.concatenate([x0, i_init])
    num = np.ascontiguousarray(controller.num, dtype=float)
    den = np.ascontiguousarray(controller.den, dtype=float)
    mm = num.shape[1]
    loop = _b.DigitalLoop(
        n_samples=K, Ts=Ts, t_end=T, model=_b.controller_model(controller_plant), num=num, den=den,
        q_desired=qd_s, qd_desired=qdd_s, qdd_desired=qddd_s, delay=d,
        q_resolution=np.zeros(n) if quantization is None else np.array(quantization, dtype=float),
        velocity_mode=0 if velocity == "sampled" else 1, V_max=Vmax, saturate=bool(saturate),
        points_per_interval=Nd, reuse_plant_factor=False)
    Lb = max(d, 1)
    ctrl = _b.ControllerState(errors=np.zeros((n, mm)), outputs=np.zeros((n, max(mm - 1, 1))),
                              q_previous=law.measure(x0[:n]), qd_initial=x0[n:].copy(),
                              V_line=np.tile(V_hold, (Lb, 1)), saturated_line=np.tile(sat_hold, (Lb, 1)),
                              index_line=np.full(Lb, -1, dtype=np.int64))
    dyn = _el.electric_dynamics(_b.plant_bundle(plant), _el.electric_bundle(m, np.diag(plant.D(x0[:n]))),
                                V_hold.copy(), exact_transient)
    it = _b.integrator(x, rtol, atol, q_bound, qd_bound)
    stats, info, finfo = it.counters, it.failure, it.failure_time
    rec = _b.sample_record(K, n)
    S_arr = {"Qm": rec.q_measured, "Qde": rec.qd_estimate, "Es": rec.error, "Ws": rec.compensator_output,
             "Vv": rec.v, "Us": rec.u, "Vcs": rec.V_command, "Vks": rec.V, "Vas": rec.V_applied}
    Sats, Aidx = rec.saturated, rec.applied_index
    n_out = K * Nd + 1
    out = _b.DigitalOutput(np.zeros(n_out), np.zeros((n_out, 2 * n)), np.zeros((n_out, n)), np.zeros((n_out, n)),
                           np.zeros(n_out, dtype=np.int64))
    Tout, Xout, QDD, Vout, Oidx = out
    Iout = np.zeros((n_out, n))
    wall0 = _time.perf_counter()
    status = _el.digital_run_electric(loop, ctrl, dyn, it, rec, out, Iout)
    method = controller.method
    meta = {"plant": plant.name, "controller_model": controller_plant.name, "method": method,
            "engine": "electric.digital_run_electric", "saturate": bool(saturate), "rtol": rtol, "atol": atol,
            "inductance_H": np.asarray(m.L).tolist(), "compensate_inductance": False,
            "exact_transient": bool(exact_transient), "n_samples": K, "points_per_interval": Nd,
            "record_acceleration": bool(record_acceleration), "x0": x0.tolist(),
            "i0_A": np.asarray(i_init).tolist(), "V_hold_V": V_hold.tolist(),
            "n_rhs_evaluations": int(stats[0]), "n_steps": int(stats[1]), "n_rejected_steps": int(stats[2]),
            "wall_time_s": _time.perf_counter() - wall0}

    def sat_out(o_done):
        app = Aidx[Oidx[:o_done]]
        return np.where((app >= 0)[:, None], Sats[np.maximum(app, 0)], sat_hold[None, :])

    if status != 0:
        o_done, k_done = int(info[3]), int(info[2]) + 1
        partial = _result(plant, trajectory, meta, method, Ts, d, t_samples, S_arr, Sats, Tout, Xout, Iout, QDD,
                          Vout, sat_out(o_done), o_done, k_done)
        raise diverged("digital", status, float(finfo[0]), int(info[1]), x[:2 * n], n, q_bound, qd_bound, partial)
    return _result(plant, trajectory, meta, method, Ts, d, t_samples, S_arr, Sats, Tout, Xout, Iout, QDD, Vout,
                   sat_out(n_out), n_out, K)


def simulate_continuous_electric(plant: Plant, gains, trajectory: Trajectory, t_out, *, controller_plant: Plant,
                                 x0, saturate: bool, rtol: float, atol: float, q_bound: float, qd_bound: float,
                                 meta: dict) -> SimulationResult:
    """The continuous computed-torque loop on motors with inductance (compiled).

    :func:`dfl.simulate.electric.continuous_run_electric`; called by
    :func:`dfl.simulate.simulate_continuous` (which checks the arguments) when
    ``plant.motors.L > 0``. The initial currents are the steady currents of the law's first
    voltage, ``(V(0) - kb qd_0 / r) / R``. The result carries ``metadata["current_A"]``.
    """

    n = plant.n
    m = plant.motors
    Vmax = np.array(m.V_max, dtype=float)
    Kp = np.array(gains.Kp, dtype=float)
    Kd = np.array(gains.Kd, dtype=float)
    # the law's voltage at t = 0 (its current is the steady one)
    from ..control.laws import ComputedTorqueLaw

    law = ComputedTorqueLaw(gains=gains, model=controller_plant, V_max=Vmax if saturate else None, V_max_flag=Vmax)
    qdes, qddes, qdddes = trajectory.evaluate(np.array([0.0]))
    V0 = law(x0[:n], x0[n:], qdes[0], qddes[0], qdddes[0]).V
    i_init = m.current(V0, x0[n:])
    x = np.concatenate([np.asarray(x0, dtype=float), i_init])
    k = t_out.size
    out = _b.ContinuousOutput(t_out, np.zeros((k, 2 * n)), np.zeros((k, n)), np.zeros((k, n)), np.zeros((k, n)))
    _, X, QDD, Vo, Vco = out
    Iout = np.zeros((k, n))
    claw = _b.ContinuousLaw(_b.controller_model(controller_plant), trajectory.kernel_spec(), Kp, Kd, Vmax,
                            bool(saturate))
    dyn = _el.electric_dynamics(_b.plant_bundle(plant), _el.electric_bundle(m, np.diag(plant.D(np.asarray(x0)[:n]))),
                                np.zeros(n))
    it = _b.integrator(x, rtol, atol, q_bound, qd_bound)
    stats, info, finfo = it.counters, it.failure, it.failure_time
    wall0 = _time.perf_counter()
    status = _el.continuous_run_electric(claw, dyn, it, out, Iout)
    md = dict(meta)
    md.update(engine="electric.continuous_run_electric", inductance_H=np.asarray(m.L).tolist(),
              i0_A=np.asarray(i_init).tolist(), n_rhs_evaluations=int(stats[0]), n_steps=int(stats[1]),
              n_rejected_steps=int(stats[2]), wall_time_s=_time.perf_counter() - wall0)

    def build(kk):
        tt = t_out[:kk]
        q, qd = X[:kk, :n], X[:kk, n:]
        q_d, qd_d, qdd_d = trajectory.evaluate(tt)
        cur = Iout[:kk]
        fric = m.coulomb_torque(qd, plant.coulomb_velocity_band) if m.has_coulomb else 0.0
        tau_l = (m.km / m.r)[None, :] * cur - m.reflected_inertia[None, :] * QDD[:kk] \
            - (m.bm / m.r**2)[None, :] * qd - fric
        mdk = dict(md)
        mdk["current_A"] = cur.copy()
        mdk.update(_current_figures(cur, m.I_max, n))
        return SimulationResult(t=tt, q=q, qd=qd, qdd=QDD[:kk], q_d=q_d, qd_d=qd_d, qdd_d=qdd_d, error=q_d - q,
                                V=Vo[:kk], u=Vo[:kk] * m.voltage_gain[None, :], tau_l=tau_l,
                                saturated=np.abs(Vco[:kk]) > Vmax[None, :], kind="continuous", metadata=mdk)

    if status != 0:
        raise diverged("continuous", status, float(finfo[0]), int(info[1]), x[:2 * n], n, q_bound, qd_bound,
                        build(int(info[3])))
    return build(k)
