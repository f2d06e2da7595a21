"""Closed-loop simulation: exactness against analytic and linear references, the sampled-data
mechanics (ZOH, saturation, quantization, delay), mismatch, divergence, compiled vs reference."""

import math

import control
import numpy as np
import pytest
import scipy.linalg

import dfl
from dfl.design.discretize import DiscreteController, discretize_pd
from dfl.design.gains import gains_direct, lqr_gains
from dfl.models.plant import Plant
from dfl.simulate import (
    SimulationDiverged,
    double_integrator_plant,
    mismatched_plant,
    quintic,
    simulate_continuous,
    simulate_digital,
    sinusoid,
    via_points,
)


# ------------------------------------------------------------------ continuous: analytic error
def test_continuous_error_follows_the_linear_error_dynamics(puma, gains):
    """Exact model, no saturation: e'' + Kd e' + Kp e = 0 exactly; the run matches the analytic
    solution from a non-zero initial error. The integrator (rtol 1e-10) contributes ~1e-10 rad,
    hence the 1e-7 bound has a wide margin while a wrong law (e.g. a missing h or D) gives
    errors of order 1e-2."""
    traj = via_points(np.outer([0.0, 0.5, 0.2], np.ones(6)), [0.6, 0.6], continuity="c2")
    e0 = np.array([0.05, -0.04, 0.03, 0.02, -0.05, 0.04])      # rad
    ed0 = np.array([-0.2, 0.1, 0.3, -0.1, 0.2, 0.0])           # rad/s
    qd0, qdd0, _ = traj.evaluate(np.array([0.0]))
    x0 = np.concatenate([qd0[0] - e0, qdd0[0] - ed0])
    res = simulate_continuous(puma, gains, traj, 1.2, x0=x0, output_dt=2e-3)
    wn = math.sqrt(gains.Kp[0])
    zeta = gains.Kd[0] / (2 * wn)
    wd = wn * math.sqrt(1 - zeta**2)
    t = res.t[:, None]
    e_exact = np.exp(-zeta * wn * t) * (e0 * np.cos(wd * t) + (ed0 + zeta * wn * e0) / wd * np.sin(wd * t))
    assert np.abs(res.error - e_exact).max() <= 1e-7
    assert np.abs(res.error).max() > 0.04          # the test really starts from an error


def test_continuous_compiled_matches_reference(puma, gains):
    traj = sinusoid(0.2, 0.8, offset=0.3, n_joints=6)
    x0 = np.concatenate([np.full(6, 0.32), np.zeros(6)])
    mism = mismatched_plant(puma, payload_kg=3.0)
    kw = dict(x0=x0, controller_plant=mism, saturate=True, output_dt=5e-3)
    a = simulate_continuous(puma, gains, traj, 0.5, **kw)
    b = simulate_continuous(puma, gains, traj, 0.5, backend="reference", **kw)
    assert np.abs(a.q - b.q).max() <= 1e-9
    np.testing.assert_allclose(a.V, b.V, atol=1e-6)


def test_continuous_paper_scenario_sanity(paper_continuous, puma):
    s = paper_continuous.summary()
    assert np.all(s.max_abs_error_rad < 1e-12)           # zero initial error, exact model
    assert np.all(s.max_abs_voltage_V < puma.motors.V_max)
    assert np.all(s.max_abs_load_torque_Nm[3:] < 0.1)    # wrist load torques ~ 0 (paper Fig. 10)


# ------------------------------------------------------------------ digital: exact linear loop
def python_control_loop(ctrl: DiscreteController, joint, t, r, a, x0):
    """q at the samples of ZOH(1/s^2) in feedback with D(z), built with python-control.

    e_k = r_k - q_k, w = D(z) e (controller at rest before k = 0), v_k = a_k + w_k held."""
    Ts = ctrl.Ts
    G = control.c2d(control.ss([[0, 1], [0, 0]], [[0], [1]], [[1, 0]], [[0]]), Ts, "zoh")
    Dz = control.ss(ctrl.tf(joint))
    Ad, Bd, Cd = np.asarray(G.A), np.asarray(G.B), np.asarray(G.C)
    Ac, Bc, Cc, Dc = (np.asarray(M) for M in (Dz.A, Dz.B, Dz.C, Dz.D))
    nc = Ac.shape[0]
    A = np.block([[Ad - Bd @ Dc @ Cd, Bd @ Cc], [-Bc @ Cd, Ac]])
    B = np.block([[Bd @ Dc, Bd], [Bc, np.zeros((nc, 1))]])
    C = np.hstack([Cd, np.zeros((1, nc))])
    sys = control.ss(A, B, C, np.zeros((1, 2)), Ts)
    resp = control.forced_response(sys, T=t, U=np.vstack([r, a]), X0=np.concatenate([x0, np.zeros(nc)]))
    return np.asarray(resp.outputs).ravel()


@pytest.mark.parametrize("method", ["tustin", "backward", "filtered_tustin"])
def test_digital_loop_on_double_integrators_equals_python_control(method):
    """On a plant of pure double integrators (D = I, h = 0: the sampled loop is then exactly
    ZOH(1/s^2) with D(z)), the engine equals the discrete-time linear loop at the samples. The
    integrator is exact for constant acceleration, so only rounding remains (~1e-15)."""
    plant = double_integrator_plant(2)
    g = gains_direct([1000.0, 400.0], [44.72, 30.0], n_joints=2)
    ctrl = discretize_pd(g, 0.01, method)
    traj = quintic([0.0, 0.1], [0.5, -0.3], 0.4, hold_until=1.0)
    x0 = np.array([0.02, 0.08, 0.1, -0.3])
    res = simulate_digital(plant, ctrl, g, traj, 1.0, x0=x0)
    K = res.t_samples.size
    qd, _, qdd = traj.evaluate(res.t_samples)
    for j in range(2):
        ref = python_control_loop(ctrl, j, res.t_samples, qd[:, j], qdd[:, j], x0[[j, j + 2]])
        assert np.abs(res.q[:K, j] - ref).max() <= 1e-9


def test_zoh_holds_the_voltage_between_samples():
    """Dense output inside each interval: V is the held value, and on the double-integrator
    plant the motion is exactly quadratic with qdd = V."""
    plant = double_integrator_plant(2)
    g = gains_direct(1000.0, 44.72, n_joints=2)
    ctrl = discretize_pd(g, 0.01, "tustin")
    traj = quintic(0.0, 0.3, 0.3, n_joints=2, hold_until=0.5)
    res = simulate_digital(plant, ctrl, g, traj, 0.5, output="dense", points_per_interval=5,
                           x0=[0.01, 0.0, 0.0, 0.0])
    k = np.floor(res.t[:-1] / 0.01 + 1e-9).astype(int)
    np.testing.assert_array_equal(res.V[:-1], res.V_applied_samples[k])
    np.testing.assert_allclose(res.qdd[:-1], res.V[:-1], atol=1e-12)
    # q inside interval k = q_k + qd_k tau + V_k tau^2 / 2
    tau = (res.t[:-1] - k * 0.01)[:, None]
    q_pred = res.q_measured_samples[k] + res.qd_estimate_samples[k] * tau + 0.5 * res.V_applied_samples[k] * tau**2
    assert np.abs(res.q[:-1] - q_pred).max() <= 1e-12


def test_zoh_on_the_arm(paper_digital):
    res = paper_digital
    k = np.minimum(np.floor(res.t / res.Ts + 1e-9).astype(int), res.t_samples.size - 1)
    np.testing.assert_array_equal(res.V, res.V_applied_samples[k])
    np.testing.assert_array_equal(res.V_applied_samples, res.V_samples)     # no delay
    # the controller's command is the law of its samples
    np.testing.assert_allclose(res.v_samples, res.qdd_d[::4][:-1] + res.compensator_output_samples, atol=1e-9)


# ------------------------------------------------------------------ the paper's scenario
def test_paper_digital_scenario(paper_digital, puma):
    s = paper_digital.summary()
    assert np.all(s.max_abs_error_rad < 0.008)                 # paper: under about 0.008 rad
    assert np.all(s.max_abs_voltage_V <= puma.motors.V_max)
    assert np.all(s.saturated_fraction == 0.0)
    assert np.all(s.max_abs_load_torque_Nm[3:] < 0.5)          # wrist ~ 0
    # Tustin's pole at z = -1: the compensator output alternates in sign from sample to sample
    w = paper_digital.compensator_output_samples[150:200, 1]
    d = np.diff(w)
    assert np.mean(np.sign(d[1:]) != np.sign(d[:-1])) > 0.9


def test_tustin_hidden_mode_is_unstable_on_the_motor_plant(puma, gains, tustin):
    """With the motors' back-EMF damping in h(q, qd) the inter-sample plant is not a double
    integrator, the ZOH zero is no longer at -1 and Tustin's pole at z = -1 is not cancelled:
    the coupled linearization (D, Dm frozen at q = 0.7, sampled velocity in h) has a real pole
    at about -1.049. The simulation at hold from a tiny perturbation grows at that rate."""
    q = np.full(6, 0.7)
    D = puma.D(q)
    Dm = np.diag(puma.motors.reflected_damping)
    Ts, n = 0.01, 6
    A = np.zeros((12, 12))
    A[:6, 6:] = np.eye(6)
    A[6:, 6:] = -np.linalg.solve(D, Dm)
    B = np.zeros((12, 12))
    B[6:, :6] = np.eye(6)
    B[6:, 6:] = np.linalg.solve(D, Dm)          # inputs: v_k and the sampled qd_k used in h
    E = scipy.linalg.expm(np.block([[A, B], [np.zeros((12, 24))]]) * Ts)
    Phi, Gam = E[:12, :12], E[:12, 12:]
    b0, b1 = tustin.num[0]
    a1 = tustin.den[0, 1]
    W = np.hstack([-b0 * np.eye(n), np.zeros((n, n)), b1 * np.eye(n), -a1 * np.eye(n)])   # w_k (e = -q)
    Acl = np.zeros((24, 24))
    Acl[:12] = Gam[:, :6] @ W
    Acl[:12, :12] += Phi
    Acl[:12, 6:12] += Gam[:, 6:]
    Acl[12:18, :6] = -np.eye(n)
    Acl[18:] = W
    rho = np.abs(np.linalg.eigvals(Acl)).max()
    assert 1.04 < rho < 1.06
    hold = quintic(q, q, 1.0, hold_until=2.0)
    x0 = np.concatenate([q + 1e-9 * np.arange(1, 7), np.zeros(6)])
    res = simulate_digital(puma, tustin, gains, hold, 2.0, x0=x0, saturate=False)
    nrm = np.linalg.norm(res.error_samples, axis=1)
    k = np.arange(80, 200)
    growth = math.exp(np.polyfit(k, np.log(nrm[80:200]), 1)[0])
    assert 1.03 < growth <= rho + 2e-3


# ------------------------------------------------------------------ saturation, quantization, delay
def test_saturation_is_never_exceeded(puma, gains, tustin, paper_traj):
    weak = puma.with_motors(puma.motors.replace(V_max=12.0))
    res = simulate_digital(weak, tustin, gains, paper_traj, 1.2, output="dense", points_per_interval=3)
    assert np.abs(res.V).max() <= 12.0
    assert np.abs(res.V_samples).max() <= 12.0
    s = res.summary()
    assert s.saturated_fraction[1] > 0.05                  # joint 2 needs up to 36 V
    sat = res.saturated_samples
    np.testing.assert_allclose(np.abs(res.V_samples[sat]), 12.0)
    assert np.all(np.abs(res.V_command_samples[sat]) > 12.0)
    assert not np.any(sat[:, 3:])                          # the wrist needs < 12 V
    np.testing.assert_allclose(s.saturated_fraction, sat.mean(axis=0))


def test_quantization_changes_the_measurement_by_at_most_one_count(puma, gains, tustin, paper_traj):
    counts = 1000.0
    res = simulate_digital(puma, tustin, gains, paper_traj, 1.0, encoder_counts=counts)
    K = res.t_samples.size
    q_true = res.q[:K]
    step = 2 * np.pi * puma.motors.r / counts               # joint-side resolution
    np.testing.assert_allclose(res.metadata["encoder_resolution_rad"], step)
    diff = q_true - res.q_measured_samples
    # reading = step * floor(q / step): below the true angle by less than one count (one
    # count exactly, up to rounding, where q is -1e-22 instead of 0 at rest)
    assert np.all(diff >= 0) and np.all(diff <= step * (1 + 1e-12))
    ratio = res.q_measured_samples / step
    np.testing.assert_allclose(ratio, np.round(ratio), atol=1e-6)    # whole counts
    exact = simulate_digital(puma, tustin, gains, paper_traj, 1.0)
    assert np.abs(res.q - exact.q).max() > 1e-6                      # it does act


def test_delay_applies_the_command_d_samples_later(puma, gains, tustin, paper_traj):
    res = simulate_digital(puma, tustin, gains, paper_traj, 0.5, delay_samples=2)
    np.testing.assert_array_equal(res.V_applied_samples[2:], res.V_samples[:-2])
    hold = np.array(res.metadata["V_hold_V"])
    np.testing.assert_allclose(res.V_applied_samples[:2], np.vstack([hold, hold]))
    # holding voltage = gravity compensation at the start (zero error, qdd_d(0) = 0)
    np.testing.assert_allclose(hold, puma.voltage_from_u(puma.h(np.zeros(6), np.zeros(6))), atol=1e-9)


def test_backward_difference_velocity(puma, gains, tustin, paper_traj):
    res = simulate_digital(puma, tustin, gains, paper_traj, 0.5, velocity="backward_difference")
    qm = res.q_measured_samples
    np.testing.assert_allclose(res.qd_estimate_samples[1:], np.diff(qm, axis=0) / 0.01, rtol=1e-12)
    np.testing.assert_allclose(res.qd_estimate_samples[0], 0.0)


# ------------------------------------------------------------------ mismatch
def test_mismatched_plant_builds_the_perturbation(puma):
    heavy = mismatched_plant(puma, mass_scale=1.2, payload_kg=2.0, motor_scale={"km": 0.9})
    np.testing.assert_allclose(heavy.arm.link_masses()[:5], 1.2 * puma.arm.link_masses()[:5])
    assert heavy.arm.link_masses()[5] == pytest.approx(1.2 * 0.09 + 2.0)
    np.testing.assert_allclose(heavy.motors.km, 0.9 * puma.motors.km)
    np.testing.assert_allclose(puma.arm.link_masses()[1], 17.4)      # original untouched
    q = np.full(6, 0.3)
    assert np.all(np.diag(heavy.D(q)) >= np.diag(puma.D(q)) - 1e-12)
    with pytest.raises(ValueError, match="motor_scale key 'Kt'"):
        mismatched_plant(puma, motor_scale={"Kt": 2})
    with pytest.raises(ValueError, match="payload_kg must be >= 0 kg"):
        mismatched_plant(puma, payload_kg=-1)
    with pytest.raises(ValueError, match=r"mass_scale\[0\] must be > 0"):
        mismatched_plant(puma, mass_scale=0.0)


def test_unknown_payload_increases_the_error(puma, gains, tustin, paper_traj, paper_digital):
    """The controller keeps the nominal model; the real arm carries more."""
    base = paper_digital.summary().max_abs_error_rad
    errs = []
    for payload in (2.5, 5.0):
        heavy = mismatched_plant(puma, payload_kg=payload, payload_com=(0, 0, 0.1))
        r = simulate_digital(heavy, tustin, gains, paper_traj, 2.0, controller_plant=puma, output="dense",
                             points_per_interval=4)
        errs.append(r.summary().max_abs_error_rad)
    assert np.all(errs[0][:3] > base[:3]) and np.all(errs[1][:3] > errs[0][:3])
    assert errs[1][1] > 2 * base[1]


def test_model_mismatch_matches_reference(puma, gains, tustin, paper_traj):
    real = mismatched_plant(puma, mass_scale=1.3, motor_scale={"km": 0.9, "R": 1.1})
    coul = Plant(real.arm, dfl.puma560(coulomb=True).motors, coulomb_velocity_band=0.05)
    for plant, kw in ((real, dict(delay_samples=1)),
                      (coul, dict(velocity="backward_difference", output="dense", points_per_interval=3))):
        a = simulate_digital(plant, tustin, gains, paper_traj, 0.4, controller_plant=puma, **kw)
        b = simulate_digital(plant, tustin, gains, paper_traj, 0.4, controller_plant=puma, backend="reference", **kw)
        assert np.abs(a.q - b.q).max() <= 1e-9
        np.testing.assert_allclose(a.tau_l, b.tau_l, atol=1e-6)
        np.testing.assert_array_equal(a.saturated_samples, b.saturated_samples)


# ------------------------------------------------------------------ accuracy and the reference path
def test_compiled_equals_pinocchio_path_and_integrator_accuracy(paper_digital, paper_reference):
    """The compiled loop (numba dynamics, DOP853 at the default rtol 1e-10 / atol 1e-12) against
    the slow reference (pinocchio Plant.state_derivative, scipy DOP853 at rtol = atol = 1e-12,
    same held voltages and controller) over the paper's 2 s scenario: <= 1e-9 rad."""
    a, b = paper_digital, paper_reference
    np.testing.assert_array_equal(a.t, b.t)
    assert np.abs(a.q - b.q).max() <= 1e-9
    assert np.abs(a.qd - b.qd).max() <= 1e-7
    np.testing.assert_allclose(a.V_samples, b.V_samples, atol=1e-5)   # 9944 V/rad gain on e
    np.testing.assert_allclose(a.tau_l, b.tau_l, atol=1e-5)


@pytest.mark.parametrize("use_if", [False, True])
def test_integrator_alone_against_scipy(puma, use_if):
    """The numba integrator with a held voltage (plain DOP853, and the exponential variant with
    the damping taken out), against solve_ivp(DOP853, rtol = atol = 1e-13) on
    Plant.state_derivative, over 0.3 s (30 sample intervals' worth) from a moving state."""
    from scipy.integrate import solve_ivp

    from dfl.simulate import bundles, engine, kernels

    P = engine._plant_bundle(puma)
    S = engine._scratch(6)
    x = np.concatenate([np.full(6, 0.3), np.full(6, 0.5)])
    V = np.array([10.0, 25.0, 5.0, 2.0, -2.0, 1.0])
    ref = solve_ivp(lambda t, y: puma.state_derivative(y, V), (0, 0.3), x, method="DOP853", rtol=1e-13,
                    atol=1e-13).y[:, -1]
    out = x.copy()
    st = kernels.integrate_held(0.0, 0.3, bundles.Dynamics(P, V, S), bundles.integrator(out, 1e-10, 1e-12),
                                bundles.exponential_integrator(6, use_if))
    assert st == 0
    assert np.abs(out[:6] - ref[:6]).max() <= 1e-10
    assert np.abs(out[6:] - ref[6:]).max() <= 1e-9


@pytest.mark.parametrize("proposal, steps", [(0.95, 1), (0.9, 1), (0.6, 2)])
def test_restart_tries_the_whole_interval_when_the_proposal_is_close(puma, proposal, steps):
    """After a voltage jump the first step is the one proposed after the previous interval's
    first step, or the whole interval when that proposal is >= 0.9 of it (a predicted scaled
    error <= 1): one 10 ms step instead of two for a smooth held-voltage interval."""
    from dfl.simulate import bundles, engine, kernels

    P = engine._plant_bundle(puma)
    x = np.concatenate([np.full(6, 0.3), np.full(6, 0.1)])
    V = np.array([1.0, 2.5, 0.5, 0.2, -0.2, 0.1])
    stats = np.zeros(3, np.int64)
    hstate = np.array([0.0, proposal * 0.01])
    out = x.copy()
    it = bundles.integrator(out, 1e-10, 1e-12)._replace(step_proposals=hstate, counters=stats)
    st = kernels.integrate_held(0.0, 0.01, bundles.Dynamics(P, V, engine._scratch(6)), it,
                                bundles.exponential_integrator(6, True))
    assert st == 0
    assert stats[1] == steps and stats[2] == 0


@pytest.mark.parametrize("integrator", ["dop853", "exponential"])
def test_both_integrators_against_the_reference(puma, tustin, gains, paper_traj, paper_reference, integrator):
    res = simulate_digital(puma, tustin, gains, paper_traj, 2.0, output="dense", points_per_interval=4,
                           integrator=integrator)
    assert np.abs(res.q - paper_reference.q).max() <= 1e-9
    assert res.metadata["integrator"] == f"{integrator} (numba)"


# ------------------------------------------------------------------ divergence
def test_diverging_design_raises_with_time_and_joint(puma, gains, paper_traj):
    """Tustin at Ts = 0.05 s (10x slower than the loop needs: open-loop poles give a closed-loop
    pole near z = -1.5) without saturation blows up within 2 s."""
    ctrl = discretize_pd(gains, 0.05, "tustin")
    with pytest.raises(SimulationDiverged) as info:
        simulate_digital(puma, ctrl, gains, paper_traj, 2.0, saturate=False)
    err = info.value
    assert isinstance(err, RuntimeError)
    assert 0.2 < err.time < 2.0 and 1 <= err.joint <= 6
    assert f"t = {err.time:.6g} s" in str(err) and f"joint {err.joint}" in str(err)
    part = err.partial_result
    assert part is not None and part.t[-1] <= err.time and part.t.size >= 2
    assert np.all(np.isfinite(part.q))
    with pytest.raises(SimulationDiverged, match="joint") as ref:
        simulate_digital(puma, ctrl, gains, paper_traj, 2.0, saturate=False, backend="reference", qd_bound=100.0)
    assert ref.value.time <= err.time


def test_continuous_divergence_is_reported(puma, gains, paper_traj):
    """The bound check of the continuous loop: the paper's move peaks at 1.3125 rad/s on every
    joint at t = 0.5 s; a 1 rad/s bound is crossed at t = 0.3 s (quintic velocity 1.875*0.7*s)."""
    for backend in ("compiled", "reference"):
        with pytest.raises(SimulationDiverged, match=r"t = 0.3\d* s, joint \d: \|qd\| exceeded the velocity "
                                                     r"bound 1 rad/s") as info:
            simulate_continuous(puma, gains, paper_traj, 2.0, qd_bound=1.0, backend=backend)
        part = info.value.partial_result
        assert part.t[-1] <= info.value.time < 0.35
        assert np.abs(part.qd).max() <= 1.0


# ------------------------------------------------------------------ options, progress, input checks
def test_progress_callback(puma, gains, tustin, paper_traj):
    seen = []
    simulate_digital(puma, tustin, gains, paper_traj, 0.5, progress=seen.append)
    assert seen and seen[-1] == 1.0 and np.all(np.diff(seen) > 0)
    seen = []
    simulate_continuous(puma, gains, paper_traj, 0.2, progress=seen.append)
    assert seen[-1] == 1.0 and np.all(np.diff(seen) > 0)


def test_output_grids(puma, gains, tustin, paper_traj):
    r = simulate_digital(puma, tustin, gains, paper_traj, 0.1)
    np.testing.assert_allclose(r.t, np.append(np.arange(10) * 0.01, 0.1), atol=1e-15)
    r = simulate_digital(puma, tustin, gains, paper_traj, 0.105, output="dense", points_per_interval=2)
    assert r.t_samples.size == 11 and r.t[-1] == 0.105 and r.t.size == 23
    assert r.t[-2] == pytest.approx(0.1025)                  # the last interval is 5 ms long
    c = simulate_continuous(puma, gains, paper_traj, 0.1, output_dt=0.01)
    np.testing.assert_allclose(c.t, np.linspace(0, 0.1, 11))


@pytest.mark.parametrize("kwargs, match", [
    (dict(duration=0.0), "duration must be > 0 s"),
    (dict(duration=float("nan")), "duration must be a finite number"),
    (dict(delay_samples=-1), "delay_samples must be an integer >= 0"),
    (dict(delay_samples=1.5), "delay_samples must be an integer >= 0"),
    (dict(velocity="kalman"), "velocity must be one of"),
    (dict(output="all"), "output must be one of"),
    (dict(output="dense", points_per_interval=0), "points_per_interval must be an integer >= 1"),
    (dict(encoder_counts=0), r"encoder_counts\[0\] must be > 0"),
    (dict(x0=np.zeros(6)), r"x0 must have shape \(12,\)"),
    (dict(x0=np.full(12, np.nan)), r"x0\[0\] must be finite"),
    (dict(x0=np.concatenate([np.full(6, 3.5), np.zeros(6)])), r"x0\[:n\] \(initial q\)\[0\] = 3.5 rad is outside"),
    (dict(rtol=0.0), "rtol must be >= 1e-14"),
    (dict(atol=-1.0), "atol must be > 0"),
    (dict(backend="gpu"), "backend must be one of"),
    (dict(q_bound=0.0), "q_bound must be > 0 rad"),
    (dict(saturate="yes"), "saturate must be True or False"),
    (dict(integrator="rk4"), "integrator must be one of"),
])
def test_digital_input_errors(puma, gains, tustin, paper_traj, kwargs, match):
    args = dict(duration=0.5)
    args.update(kwargs)
    duration = args.pop("duration")
    with pytest.raises(ValueError, match=match):
        simulate_digital(puma, tustin, gains, paper_traj, duration, **args)


def test_shape_and_type_errors(puma, gains, tustin, paper_traj):
    with pytest.raises(ValueError, match="trajectory has 2 joints but the plant has 6"):
        simulate_digital(puma, tustin, gains, quintic(0, 0.5, 1.0, n_joints=2), 1.0)
    with pytest.raises(ValueError, match="controller has 2 joints but the plant has 6"):
        simulate_digital(puma, discretize_pd(lqr_gains(1e6, 1.0, 2), 0.01), gains, paper_traj, 1.0)
    with pytest.raises(ValueError, match="controller must be a dfl.design.DiscreteController"):
        simulate_digital(puma, "tustin", gains, paper_traj, 1.0)
    with pytest.raises(ValueError, match="gains has 2 joints but the plant has 6"):
        simulate_continuous(puma, lqr_gains(1e6, 1.0, 2), paper_traj, 1.0)
    with pytest.raises(ValueError, match="controller_plant has 2 joints but the plant has 6"):
        simulate_digital(puma, tustin, gains, paper_traj, 1.0, controller_plant=double_integrator_plant(2))
    with pytest.raises(ValueError, match="plant must be a dfl Plant"):
        simulate_digital(object(), tustin, gains, paper_traj, 1.0)
    with pytest.raises(ValueError, match="trajectory must be a dfl.simulate.Trajectory"):
        simulate_continuous(puma, gains, np.zeros((10, 6)), 1.0)
    with pytest.raises(ValueError, match="output_dt must be > 0 s"):
        simulate_continuous(puma, gains, paper_traj, 1.0, output_dt=0.0)


def test_sampling_period_must_be_positive(gains):
    for Ts in (0.0, -0.01, float("inf")):
        with pytest.raises(ValueError, match="Ts must be a finite number > 0 s"):
            discretize_pd(gains, Ts, "tustin")


def test_trajectory_outside_the_joint_limits_is_refused(puma, gains, tustin):
    # joint 3's upper limit is 0.785 rad (45 deg)
    far = quintic(np.zeros(6), np.full(6, 1.0), 1.0, hold_until=2.0)
    with pytest.raises(ValueError, match=r"joint 3 has q_d = 0.78\d* rad at t = 0.\d+ s, outside"):
        simulate_digital(puma, tustin, gains, far, 2.0)
    with pytest.raises(ValueError, match="joint 3"):
        simulate_continuous(puma, gains, far, 2.0)
    # callers may opt out
    r = simulate_digital(puma, tustin, gains, far, 0.05, check_joint_limits=False)
    assert r.t[-1] == 0.05
