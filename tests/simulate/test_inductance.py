"""The plant with armature inductance: L -> 0 limit, energy balance, drive loop, bad input."""

from __future__ import annotations

import numpy as np
import pytest

import dfl
from dfl.control.laws import DigitalComputedTorqueLaw
from dfl.design.discretize import discretize_pd
from dfl.design.drive_loop import drive_loop_matrix, drive_loop_matrix_inductance
from dfl.design.gains import lqr_gains
from dfl.simulate import bundles
from dfl.simulate import electric as el
from dfl.simulate import quintic, simulate_digital
from dfl.simulate.engine import _plant_bundle
from dfl.simulate.sampled import simulate_sampled

N = 6
GAINS = lqr_gains(1e6, 1.0, N)


@pytest.fixture(scope="module")
def puma():
    return dfl.puma560()


def with_tau(plant, tau_s):
    """The plant with L = R * tau (electrical time constant tau, s)."""
    return plant.with_motors(plant.motors.replace(L=plant.motors.R * tau_s))


def test_motors_inductance_fields_and_errors(puma):
    m = puma.motors
    assert not m.has_inductance and np.all(m.L == 0) and m.I_max is None
    m2 = m.replace(L=2e-3, I_max=8.0)
    assert m2.has_inductance and np.allclose(m2.electrical_time_constant, 2e-3 / m.R)
    with pytest.raises(ValueError, match=r"L\[2\].*>= 0"):
        m.replace(L=[1e-3, 1e-3, -1e-3, 1e-3, 1e-3, 1e-3])
    with pytest.raises(ValueError, match=r"I_max.*> 0"):
        m.replace(I_max=0.0)


def test_sampled_loop_without_inductance_equals_the_compiled_loop(puma):
    """The generic sampled loop on L = 0 reproduces simulate_digital (same integrator) to round-off."""
    traj = quintic(0.0, 0.7, 1.0, n_joints=N)
    Dz = discretize_pd(GAINS, 0.01, "backward")
    ref = simulate_digital(puma, Dz, GAINS, traj, 0.6)
    run = simulate_sampled(puma, DigitalComputedTorqueLaw(controller=Dz, model=puma), traj, 0.6)
    assert np.abs(run.q - ref.q).max() < 1e-12
    assert np.abs(run.V_applied_samples - ref.V_applied_samples).max() < 1e-9
    assert np.abs(run.tau_l - ref.tau_l).max() < 1e-8


def test_inductance_plant_converges_to_the_plant_without(puma):
    """max |q_L - q_0| shrinks with L (first order in L/R) and the currents follow V - kb qd/r."""
    traj = quintic(0.0, 0.7, 1.0, n_joints=N)
    Dz = discretize_pd(GAINS, 0.01, "backward")
    law = DigitalComputedTorqueLaw(controller=Dz, model=puma)
    ref = simulate_sampled(puma, law, traj, 0.5)
    diffs = []
    for tau in (1e-3, 1e-4, 1e-5):
        run = simulate_sampled(with_tau(puma, tau), law, traj, 0.5)
        diffs.append(np.abs(run.q - ref.q).max())
    # first order in tau: measured 6.1e-5, 6.6e-6, 6.7e-7 rad; each factor 10 in L must shrink it >= 6x
    assert diffs[0] > 6 * diffs[1] > 36 * diffs[2]
    assert diffs[2] < 1e-6


def test_energy_balance_with_inductance(puma):
    """Electrical energy in = copper loss + friction loss + change of mechanical + magnetic energy.

    Two held-voltage intervals of 10 ms (L/R = 1 ms) from a moving state, each sampled
    every 20 us; the power integrals by the composite Simpson rule (error ~ (20 us)^4 f'''').
    """
    plant = with_tau(puma, 1e-3)
    m = plant.motors
    assert np.allclose(m.kb, m.km)       # the balance needs kb = km (SI), as for a PM DC motor
    n = N
    P = _plant_bundle(plant)
    x0q = np.array([0.1, 0.5, -0.4, 0.3, 0.2, -0.1])
    x = np.concatenate([x0q, np.full(n, 0.4), np.full(n, 0.5)])
    E = el.electric_bundle(m, np.diag(plant.D(x0q)))
    it = bundles.integrator(x, 1e-12, 1e-14, 1e3, 1e4)          # x integrated in place
    dt, steps = 2e-5, 500
    E0 = plant.energy(x[:n], x[n:2 * n]) + plant.magnetic_energy(x[2 * n:])
    e_in = loss = 0.0
    for V in (np.array([10.0, 25.0, -5.0, 3.0, 2.0, -1.0]), np.array([-8.0, 30.0, 4.0, -2.0, 1.0, 0.5])):
        vals = np.zeros((steps + 1, 2))
        for s in range(steps + 1):
            i, qd = x[2 * n:], x[n:2 * n]
            vals[s] = (V @ i, m.R @ i**2 + (m.bm / m.r**2) @ qd**2)
            if s < steps:
                status = el.integrate_held_electric(s * dt, dt, el.electric_dynamics(P, E, V), it)
                assert status == 0
        w = np.ones(steps + 1)
        w[1:-1:2], w[2:-1:2] = 4.0, 2.0
        e_in += dt / 3 * w @ vals[:, 0]
        loss += dt / 3 * w @ vals[:, 1]
    E1 = plant.energy(x[:n], x[n:2 * n]) + plant.magnetic_energy(x[2 * n:])
    assert abs(e_in) > 1.0
    # measured 6e-10 relative (Simpson's rule and the tolerances); 5e-9 leaves a margin of 8
    assert abs(e_in - loss - (E1 - E0)) < 5e-9 * abs(e_in)


def _one_sample_map(plant, Dz, pose, z):
    """Simulated one-sample map of the digital loop (backward D(z), no delay, sampled velocity).

    ``z = (q, qd, i, e_{k-1})``; the law holds the pose ``pose``.
    """
    n = plant.n
    law = DigitalComputedTorqueLaw(controller=Dz, model=plant.with_motors(plant.motors.replace(L=0.0)))
    traj = quintic(pose, pose, 1.0, n_joints=n)
    state = law.new_state(np.concatenate([pose, np.zeros(n)]), np.zeros(n))
    state.compensator._e[:, 0] = z[3 * n:]           # e_{k-1} (shifted to column 1 by update)
    q, qd = z[:n], z[n:2 * n]
    so = law.step(state, q, qd, pose, np.zeros(n), np.zeros(n))
    x = np.array(z[:3 * n], dtype=float)
    P = _plant_bundle(plant)
    E = el.electric_bundle(plant.motors, np.diag(plant.D(pose)))
    status = el.integrate_held_electric(0.0, Dz.Ts, el.electric_dynamics(P, E, np.ascontiguousarray(so.V)),
                                        bundles.integrator(x, 1e-13, 1e-15, 1e3, 1e4))
    assert status == 0
    del traj
    return np.concatenate([x, so.error])


def test_drive_loop_with_inductance_is_the_jacobian_of_the_simulated_map(puma):
    """drive_loop_matrix_inductance = d(one simulated sample)/d(state) at rest, by central differences."""
    plant = with_tau(puma, 1e-3)
    n = N
    pose = np.full(n, 0.7)
    Dz = discretize_pd(GAINS, 0.01, "backward")
    V0 = plant.voltage_from_u(plant.arm.gravity(pose))
    z0 = np.concatenate([pose, np.zeros(n), plant.motors.current(V0, np.zeros(n)), np.zeros(n)])
    h = np.concatenate([np.full(n, 1e-6), np.full(n, 1e-5), np.full(n, 1e-4), np.full(n, 1e-6)])
    J = np.column_stack([(_one_sample_map(plant, Dz, pose, z0 + h[c] * e) - _one_sample_map(plant, Dz, pose,
                                                                                          z0 - h[c] * e)) / (2 * h[c])
                         for c, e in enumerate(np.eye(4 * n))])
    Acl, nL = drive_loop_matrix_inductance(Dz, plant, pose)
    assert nL == n and Acl.shape == (4 * n, 4 * n)
    # the plant block (q, qd, i) -> (q, qd, i) does not depend on the compensator's realization
    blk = slice(0, 3 * n)
    scale = np.abs(Acl[blk, blk]).max(axis=1, keepdims=True)
    # measured 2e-11 relative (central differences at rtol 1e-13)
    assert np.abs(J[blk, blk] - Acl[blk, blk]).max() / scale.max() < 1e-8
    assert (np.abs(J[blk, blk] - Acl[blk, blk]) <= 1e-8 * scale + 1e-10).all()
    # and the spectra agree (the compensator state e_{k-1} vs its tf2ss realization)
    ev_fd = np.sort_complex(np.linalg.eigvals(J))
    ev = np.sort_complex(np.linalg.eigvals(Acl))
    assert np.abs(ev_fd - ev).max() < 1e-7       # measured 4e-9


def test_drive_loop_with_zero_inductance_is_the_old_one(puma):
    pose = np.full(N, 0.7)
    for method in ("tustin", "backward"):
        Dz = discretize_pd(GAINS, 0.01, method)
        A0 = drive_loop_matrix(Dz, puma.D(pose), np.diag(puma.motors.reflected_damping), None, 1, "backward_difference")
        A1, nL = drive_loop_matrix_inductance(Dz, puma, pose, delay_samples=1, velocity="backward_difference",
                                              include_gravity=False)
        assert nL == 0
        assert np.abs(A0 - A1).max() < 1e-10 * np.abs(A0).max()


def test_reference_derivative_matches_the_kernel(puma):
    plant = with_tau(puma, 1e-3)
    x = np.concatenate([np.linspace(-0.3, 0.4, N), np.linspace(0.2, -0.5, N), np.linspace(1.0, -2.0, N)])
    V = np.linspace(-10, 20, N)
    ref = plant.electric_state_derivative(x, V)
    out = np.zeros(3 * N)
    assert el.rhs_electric(x, el.electric_dynamics(_plant_bundle(plant), el.electric_bundle(plant.motors, np.ones(N)),
                                                   V), out)
    assert np.abs(out - ref).max() < 1e-9 * np.abs(ref).max()


def test_study_rejects_bad_inductance_and_current_limit(tmp_path):
    from dfl.study import StudyError, load_study

    base = (tmp_path / "s.toml")
    for key, value, msg in (("L", "-1e-3", r"motors\.L.*>= 0"), ("I_max", "0.0", r"motors\.I_max.*> 0")):
        base.write_text(f"""[robot]\nbuiltin = "puma560"\n[motors]\nJm = 2e-4\nkb = 0.2\nkm = 0.2\nR = 2.0\n"""
                        f"""gear_ratio = 60\nV_max = 40\n{key} = {value}\n""")
        with pytest.raises(StudyError, match=msg):
            load_study(base)
    assert not list(tmp_path.glob("out*"))


def test_controller_is_the_papers_unless_compensate_inductance(puma):
    """Without the option the command is the paper's law; with it the step of each command is
    enlarged by (L/R)/Ts (the first-order correction of the current's lag)."""
    tau, Ts = 3e-3, 0.01
    plant = with_tau(puma, tau)
    traj = quintic(0.0, 0.7, 1.0, n_joints=N)
    Dz = discretize_pd(GAINS, Ts, "backward")
    law = DigitalComputedTorqueLaw(controller=Dz, model=puma)
    plain = simulate_sampled(plant, law, traj, 0.5)
    comp = simulate_sampled(plant, law, traj, 0.5, compensate_inductance=True)
    for run in (plain, comp):
        Vlaw = run.u_samples / puma.motors.voltage_gain[None, :]
        expected = Vlaw.copy()
        if run is comp:
            expected[1:] += (tau / Ts) * np.diff(Vlaw, axis=0)
        assert np.abs(run.V_command_samples - expected).max() < 1e-9 * np.abs(expected).max()
    assert comp.metadata["compensate_inductance"] and not plain.metadata["compensate_inductance"]
    with pytest.raises(ValueError, match="i0 needs motors with an inductance"):
        simulate_sampled(puma, law, traj, 0.1, i0=np.zeros(N))


def test_simulate_digital_carries_the_currents(puma):
    """simulate_digital with L > 0: the compiled loop (electric.digital_run_electric) is the sampled-law
    loop with the same law to round-off; the reference backend is that loop itself."""
    plant = with_tau(puma, 1e-3)
    traj = quintic(0.0, 0.7, 1.0, n_joints=N)
    Dz = discretize_pd(GAINS, 0.01, "backward")
    run = simulate_digital(plant, Dz, GAINS, traj, 0.3, controller_plant=puma, output="dense", points_per_interval=4)
    ref = simulate_sampled(plant, DigitalComputedTorqueLaw(controller=Dz, model=puma), traj, 0.3,
                           points_per_interval=4)
    assert run.t.size == 30 * 4 + 1 and np.allclose(run.t, ref.t, rtol=0, atol=1e-15)
    assert run.metadata["engine"] == "electric.digital_run_electric"
    assert run.metadata["n_steps"] == ref.metadata["n_steps"]
    # the same integrator on the same voltages: round-off only (measured 4e-16 rad, 3e-13 A)
    assert np.abs(run.q - ref.q).max() < 1e-13
    assert np.abs(run.metadata["current_A"] - ref.metadata["current_A"]).max() < 1e-10
    assert np.abs(run.V_applied_samples - ref.V_applied_samples).max() < 1e-9
    assert np.abs(run.qdd - ref.qdd).max() < 1e-9 and np.abs(run.tau_l - ref.tau_l).max() < 1e-9
    assert run.metadata["current_A"].shape == (121, N)
    rr = simulate_digital(plant, Dz, GAINS, traj, 0.3, controller_plant=puma, backend="reference")
    assert rr.metadata["engine"] == "simulate_sampled"
    assert np.abs(rr.q - run.q[::4]).max() < 1e-12
    # with delay, encoder and backward-difference velocity as well
    kw = dict(controller_plant=puma, delay_samples=1, encoder_counts=4096, velocity="backward_difference")
    a = simulate_digital(plant, Dz, GAINS, traj, 0.3, **kw)
    b = simulate_digital(plant, Dz, GAINS, traj, 0.3, backend="reference", **kw)
    assert np.abs(a.q - b.q).max() < 1e-12 and np.abs(a.V_applied_samples - b.V_applied_samples).max() < 1e-8
    assert (a.saturated == b.saturated).all()
    # restarting at the dense points changes the L = 0 run by no more than the tolerances
    dense0 = simulate_digital(puma, Dz, GAINS, traj, 0.3, output="dense", points_per_interval=4)
    samp0 = simulate_sampled(puma, DigitalComputedTorqueLaw(controller=Dz, model=puma), traj, 0.3,
                             points_per_interval=4)
    assert np.abs(dense0.q - samp0.q).max() < 1e-11


def _radau_continuous(plant, model, traj, T, x0, t_eval):
    """The continuous FL loop on the plant with currents by scipy's Radau at rtol 1e-12 (the reference)."""
    from scipy.integrate import solve_ivp

    from dfl.control.laws import ComputedTorqueLaw

    law = ComputedTorqueLaw(gains=GAINS, model=model)
    n = plant.n

    def rhs(t, x):
        qd_, qdd_, qddd_ = traj.evaluate(np.array([t]))
        return plant.electric_state_derivative(x, law(x[:n], x[n:2 * n], qd_[0], qdd_[0], qddd_[0]).V)

    sol = solve_ivp(rhs, (0.0, T), x0, method="Radau", rtol=1e-12, atol=1e-14, t_eval=t_eval)
    assert sol.status == 0
    return sol.y.T


@pytest.mark.parametrize("tau", [1e-4, 1e-3])
def test_continuous_loop_with_inductance_against_radau(puma, tau):
    """simulate_continuous with L > 0 carries the currents; against Radau at rtol 1e-12 (0.15 s of the move)."""
    from dfl.simulate import simulate_continuous

    plant = with_tau(puma, tau)
    traj = quintic(0.0, 0.7, 1.0, n_joints=N)
    run = simulate_continuous(plant, GAINS, traj, 0.15, controller_plant=puma)
    assert run.metadata["engine"] == "electric.continuous_run_electric"
    cur = run.metadata["current_A"]
    ref = _radau_continuous(plant, puma, traj, 0.15, np.concatenate([run.q[0], run.qd[0], cur[0]]), run.t)
    # measured (0.3 s): q 3e-15 / 7e-15 rad, qd 2.5e-11 / 2e-13 rad/s, i 6e-8 / 4e-11 A at 0.1 / 1 ms
    assert np.abs(ref[:, :N] - run.q).max() < 1e-12
    assert np.abs(ref[:, N:2 * N] - run.qd).max() < 1e-9
    assert np.abs(ref[:, 2 * N:] - cur).max() < 1e-6
    # the current lags the law's voltage: not the algebraic (V - kb qd / r) / R
    m = plant.motors
    alg = (run.V - (m.kb / m.r)[None, :] * run.qd) / m.R[None, :]
    assert np.abs(alg - cur).max() > 1e-6
    with pytest.raises(ValueError, match=r"motors.L > 0.*compiled"):
        simulate_continuous(plant, GAINS, traj, 0.1, backend="reference")


@pytest.mark.parametrize("tau", [1e-4, 1e-3, 3e-3])
def test_held_interval_with_inductance_against_radau(puma, tau):
    """One held-voltage interval (10 ms, voltage step at t = 0, moving state) against Radau at rtol 1e-12;
    the error shrinks with rtol (the step control works through the exact transient)."""
    from scipy.integrate import solve_ivp

    plant = with_tau(puma, tau)
    n = N
    P = _plant_bundle(plant)
    q0 = np.array([0.1, 0.5, -0.4, 0.3, 0.2, -0.1])
    x0 = np.concatenate([q0, np.full(n, 0.4), np.full(n, 0.5)])
    V = np.array([10.0, 25.0, -5.0, 3.0, 2.0, -1.0])
    E = el.electric_bundle(plant.motors, np.diag(plant.D(q0)))
    sol = solve_ivp(lambda t, x: plant.electric_state_derivative(x, V), (0.0, 0.01), x0, method="Radau",
                    rtol=1e-12, atol=1e-14)
    ref = sol.y[:, -1]
    errs = []
    for rtol in (1e-6, 1e-8, 1e-10):
        x = x0.copy()
        status = el.integrate_held_electric(0.0, 0.01, el.electric_dynamics(P, E, V),
                                            bundles.integrator(x, rtol, rtol * 1e-2, 1e3, 1e4))
        assert status == 0
        errs.append(max(np.abs(x[:n] - ref[:n]).max(), np.abs(x[n:2 * n] - ref[n:2 * n]).max()))
    # measured (max over q, qd) at rtol 1e-6 / 1e-10: 3.4e-8 / 5.3e-12 (0.1 ms), 4.6e-9 / 7.7e-13 (1 ms),
    # 5.4e-9 / 2.4e-12 (3 ms)
    assert errs[2] < 5e-11
    assert errs[0] > 100 * errs[2] and errs[0] > errs[1] > errs[2]


def test_a_clipped_hold_voltage_is_flagged_as_saturated_on_every_path(puma):
    """With a delay the voltage held before the first command is the law's at the initial state; clipped to
    V_max it is a saturated sample. The rigid-current loop flagged it; the loop with currents and the
    sampled-law loop clipped it and flagged it only if still beyond V_max after clipping (never)."""
    Dz = discretize_pd(GAINS, 0.01, "backward")
    traj = quintic(np.zeros(N), np.zeros(N), 1.0, n_joints=N)
    x0 = np.zeros(2 * N)
    x0[N + 1] = 3.0                    # 3 rad/s on joint 2: its back-EMF alone needs more than V_max
    from dfl.control.laws import DigitalComputedTorqueLaw

    law = DigitalComputedTorqueLaw(controller=Dz, model=puma)
    V_law, _ = law.hold_voltage(x0[:N], x0[N:], np.zeros(N))
    assert abs(V_law[1]) > puma.motors.V_max[1]
    runs = {"rigid": simulate_digital(puma, Dz, GAINS, traj, 0.03, x0=x0, delay_samples=1, check_joint_limits=False),
            "currents": simulate_digital(with_tau(puma, 1e-3), Dz, GAINS, traj, 0.03, x0=x0, delay_samples=1,
                                         check_joint_limits=False),
            "sampled": simulate_sampled(with_tau(puma, 1e-3),
                                        DigitalComputedTorqueLaw(controller=Dz, model=puma), traj,
                                        0.03, x0=x0, delay_samples=1, check_joint_limits=False)}
    for name, r in runs.items():
        # the output point at t = 0 carries the held voltage (the first command applies from t = Ts)
        assert r.t[0] == 0.0 and abs(r.V[0, 1]) == pytest.approx(puma.motors.V_max[1], rel=1e-15), name
        assert r.saturated[0, 1] and not r.saturated[0, 0], name
