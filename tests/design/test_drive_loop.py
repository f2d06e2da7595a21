"""The digital loop on the linearized electrically driven arm (dfl.design.drive_loop)."""

import numpy as np
import pytest

import dfl
from dfl.design import analyze_drive_loop, analyze_loop, discretize_pd, drive_loop_matrix, lqr_gains
from dfl.design.drive_loop import analyze_drive_loops

PLANT = dfl.puma560()
GAINS1 = lqr_gains(n_joints=1)
POSE = np.full(6, 0.7)


@pytest.mark.parametrize("method", ["tustin", "prewarp", "backward", "filtered_tustin"])
@pytest.mark.parametrize("delay", [0, 1, 2])
@pytest.mark.parametrize("velocity", ["sampled", "backward_difference"])
def test_without_motor_damping_it_is_the_double_integrator_loop(method, delay, velocity):
    """B = 0, G = 0: the closed-loop poles are those of the unreduced loop D(z) G(z) z^-d (second algorithm)."""
    c = discretize_pd(GAINS1, 0.01, method=method, prewarp=20.0 if method == "prewarp" else None)
    A = drive_loop_matrix(c, [[2.5]], [0.0], None, delay, velocity)
    ours = np.sort_complex(np.linalg.eigvals(A))
    ours = ours[np.abs(ours) > 1e-9]  # the velocity and buffer states add poles at z = 0
    ref = np.sort_complex(analyze_loop(c, delay_samples=delay).poles)
    ref = ref[np.abs(ref) > 1e-9]
    assert ours.shape == ref.shape
    # a double root at z = 1 splits by sqrt(eps) in any eigen-solver; the loop's roots are simple
    assert np.max(np.abs(ours - ref)) < 1e-9


def test_single_joint_closed_form_zero_of_the_held_voltage_plant():
    """One joint, D qdd + b qd = u held: the ZOH zero moves from -1 to -(gamma T - beta)/beta (derived by hand)."""
    D, b, T = 4.0, 300.0, 0.01
    a = b / D
    gamma = (1 - np.exp(-a * T)) / a
    beta = T / a - gamma / a
    zero = -(gamma * T - beta) / beta
    assert -1 < zero < 0
    # With D(z) = 1 (pure gain 1e-12, i.e. open loop) the loop's poles are the plant's own:
    # z = 1 (position) and z = 1 (velocity with the damping cancelled at the samples).
    c = discretize_pd(lqr_gains(n_joints=1), T, method="tustin")
    poles = np.linalg.eigvals(drive_loop_matrix(c, [[D]], [b], None, 0, "sampled"))
    # The Tustin pole at -1 no longer cancels: one real pole beyond -1.
    assert np.min(np.real(poles)) < -1.0


def test_paper_design_is_unstable_on_the_puma560_and_others_are_not():
    d = dfl.design.run_design()
    res = {(a.method, a.delay_samples): a for a in analyze_drive_loops(d, PLANT, POSE)}
    assert not res[("tustin", 0)].stable and not res[("prewarp", 0)].stable
    assert res[("tustin", 0)].max_pole_magnitude == pytest.approx(1.0494, abs=5e-4)
    assert np.real(res[("tustin", 0)].dominant_pole) < -1
    for m in ("backward", "filtered_tustin"):
        for delay in (0, 1):
            assert res[(m, delay)].stable
    # the motors' damping at the joints, D^-1 B, is 34-84 1/s: comparable to 1/Ts = 100 1/s
    assert 30 < res[("tustin", 0)].electrical_poles_rad_s.min() < res[("tustin", 0)].electrical_poles_rad_s.max() < 90


def _one_step_jacobian(plant, controller, pose, h=1e-7, model=None):
    """Finite-difference Jacobian of the true nonlinear sampled-data loop (scipy DOP853, own controller code);
    the law cancels with ``model`` (default the plant) and the loop runs on ``plant``."""
    from scipy.integrate import solve_ivp

    n = plant.n
    law = plant if model is None else model
    num, den = controller.num[0], controller.den[0]  # first order: (b0 z + b1) / (z + a1), same for every joint

    def step(s):
        q, qd, w_prev, e_prev = s[:n], s[n:2 * n], s[2 * n:3 * n], s[3 * n:]
        e = pose - q
        w = -den[1] * w_prev + num[0] * e + num[1] * e_prev
        V = law.voltage_from_u(law.D(q) @ w + law.h(q, qd))
        x = solve_ivp(lambda t, y: plant.state_derivative(y, V), (0, controller.Ts), s[:2 * n],
                      method="DOP853", rtol=1e-12, atol=1e-14).y[:, -1]
        return np.concatenate([x, w, e])

    s0 = np.concatenate([pose, np.zeros(3 * n)])
    return np.column_stack([(step(s0 + h * e) - step(s0 - h * e)) / (2 * h) for e in np.eye(4 * n)])


def test_linear_model_equals_jacobian_of_the_nonlinear_loop():
    """Independent check: eigenvalues of the finite-difference one-step map of the real loop (PUMA 560)."""
    c = discretize_pd(lqr_gains(), 0.01)
    J = _one_step_jacobian(PLANT, c, POSE)
    ref = np.sort(np.abs(np.linalg.eigvals(J)))[-12:]
    ours = np.sort(np.abs(analyze_drive_loop(c, PLANT, POSE).poles))[-12:]
    # central differences with h = 1e-7 rad on an O(1) map: error ~1e-7 relative (round-off / h)
    assert np.allclose(ours, ref, atol=2e-5)


def test_single_joint_growth_equals_simulation():
    """One joint with motor damping: the Tustin loop's alternating voltage grows at exactly max |z| per sample."""
    from dfl.simulate import simulate_digital
    from dfl.simulate.trajectories import quintic

    arm = dfl.Arm.from_dh([dfl.DHJoint(0.5, 0, 0)], [dfl.LinkInertia(2.0, (-0.25, 0, 0), (0.01, 0.04, 0.04))],
                          gravity=(0, 0, 0))
    motors = dfl.Motors(Jm=[2e-4], bm=[1e-3], kb=[0.228], km=[0.228], R=[2.1], r=[0.01], V_max=[1e6])
    plant = dfl.Plant(arm, motors)
    c = discretize_pd(GAINS1, 0.01)
    r = simulate_digital(plant, c, GAINS1, quintic([0.3], [0.3], 1.0, 1), 2.0, x0=[0.3 + 1e-6, 0.0],
                         saturate=False)
    V = r.V_samples[:, 0]
    alt = np.abs(V[2:] - 2 * V[1:-1] + V[:-2]) / 4
    rate = np.exp(np.polyfit(np.arange(98), np.log(alt[100:198]), 1)[0])
    predicted = analyze_drive_loop(c, plant, [0.3]).max_pole_magnitude
    assert predicted > 1.05
    # one real mode dominates: the fitted rate equals it to the integrator's accuracy
    assert rate == pytest.approx(predicted, rel=1e-8)


def test_puma_simulation_shows_the_growing_mode():
    from dfl.study import builtin_study_path, load_study

    r = load_study(builtin_study_path("puma560")).simulate_digital(duration=1.9)
    V = r.V_samples
    alt = np.abs(V[2:] - 2 * V[1:-1] + V[:-2]) / 4
    # holding from 1 s on, the alternating part of joint 2's voltage grows by > 20x in 0.8 s
    assert alt[185, 1] > 20 * alt[105, 1]


def test_delay_and_velocity_options_and_errors():
    c = discretize_pd(lqr_gains(), 0.01)
    a = analyze_drive_loop(c, PLANT, POSE, delay_samples=1, velocity="backward_difference")
    assert a.delay_samples == 1 and a.velocity == "backward_difference"
    with pytest.raises(ValueError, match="delay_samples must be an integer >= 0"):
        analyze_drive_loop(c, PLANT, POSE, delay_samples=-1)
    with pytest.raises(ValueError, match="velocity must be one of"):
        analyze_drive_loop(c, PLANT, POSE, velocity="tacho")
    with pytest.raises(ValueError, match=r"pose must have shape \(6,\)"):
        analyze_drive_loop(c, PLANT, np.zeros(5))
    with pytest.raises(ValueError, match="controller has 1 joints but the plant has 6"):
        analyze_drive_loop(discretize_pd(GAINS1, 0.01), PLANT, POSE)


# ------------------------------------------ backward-difference velocity, with damping
PENDULUM = dfl.Plant(
    dfl.Arm.from_dh([dfl.DHJoint(0.5, 0, 0)], [dfl.LinkInertia(2.0, (-0.25, 0, 0), (0.01, 0.04, 0.04))],
                    gravity=(0, -9.81, 0)),
    dfl.Motors(Jm=[2e-4], bm=[1e-3], kb=[0.228], km=[0.228], R=[2.1], r=[0.01], V_max=[1e6]))


def _simulate_nonlinear_loop(plant, c, pose, delay, steps, dq0):
    """The real sampled-data loop on the nonlinear plant (scipy DOP853, own controller code): the
    controller estimates qd_k = (q_k - q_(k-1))/Ts, computes V_k = R km^-1 r (D(q_k) v_k + h(q_k, qd_k))
    with v_k = D(z) e, e = pose - q, and the amplifier applies V_(k-d) on [t_k, t_(k+1))."""
    from scipy.integrate import solve_ivp

    num, den = np.trim_zeros(c.num[0], "f"), c.den[0]
    Ts = c.Ts
    x = np.concatenate([pose + dq0, np.zeros(1)])
    q_prev = x[:1].copy()
    e_hist, w_hist = [np.zeros(1)] * 3, [np.zeros(1)] * 3
    hold = plant.voltage_from_u(plant.h(pose, np.zeros(1)))
    buf = [hold] * delay
    qs = []
    for _ in range(steps):
        q, qd_est = x[:1], (x[:1] - q_prev) / Ts
        qs.append(q[0])
        e_hist = [pose - q] + e_hist[:2]
        # D(z) = num/den: w_k = (sum num_i e_(k-i) - sum_(i>=1) den_i w_(k-i)) / den_0
        w = (sum(num[i] * e_hist[i + len(den) - len(num)] for i in range(len(num)))
             - sum(den[i] * w_hist[i - 1] for i in range(1, len(den)))) / den[0]
        w_hist = [w] + w_hist[:2]
        V = plant.voltage_from_u(plant.D(q) @ w + plant.h(q, qd_est))
        buf.append(V)
        Vk = buf.pop(0)
        q_prev = q.copy()
        x = solve_ivp(lambda t, y: plant.state_derivative(y, Vk), (0, Ts), x, method="DOP853",
                      rtol=1e-12, atol=1e-15).y[:, -1]
    return np.array(qs)


@pytest.mark.parametrize("method", ["tustin", "backward"])
@pytest.mark.parametrize("delay", [0, 1])
def test_backward_difference_velocity_with_damping_equals_the_nonlinear_loop(method, delay):
    """Motor damping b/D = 52 1/s and gravity, backward-difference velocity: the linear model's free
    response is the small-amplitude response of the simulated nonlinear loop (second algorithm)."""
    pose = np.array([0.7])
    c = discretize_pd(GAINS1, 0.01, method=method)
    a = analyze_drive_loop(c, PENDULUM, pose, delay_samples=delay, velocity="backward_difference")
    B = PENDULUM.motors.reflected_damping[0]
    assert B / PENDULUM.D(pose)[0, 0] > 50  # the damping is not negligible at Ts = 0.01 s
    dq0 = 1e-6
    K = 40
    q_sim = _simulate_nonlinear_loop(PENDULUM, c, pose, delay, K, dq0) - pose[0]
    G = (PENDULUM.arm.gravity(pose + 1e-6) - PENDULUM.arm.gravity(pose - 1e-6))[0] / 2e-6
    A = drive_loop_matrix(c, PENDULUM.D(pose), [B], [[G]], delay, "backward_difference")
    np.testing.assert_allclose(np.sort_complex(np.linalg.eigvals(A)), np.sort_complex(a.poles), atol=1e-12)
    x = np.zeros(A.shape[0])
    x[0] = dq0
    x[-1] = dq0  # previous sample: the estimate starts at zero velocity, as in the simulation
    q_lin = []
    for _ in range(K):
        q_lin.append(x[0])
        x = A @ x
    # the nonlinear terms are O(dq0) = 1e-6 relative, and the controller cancels most of them at the
    # samples (observed 2e-9 dq0); 1e-7 dq0 is 50x that and 1e6x below the effect of B below
    np.testing.assert_allclose(q_sim, q_lin, rtol=0, atol=1e-7 * dq0)
    assert np.max(np.abs(np.diff(q_lin))) > 0.1 * dq0  # it moves
    # and it is not the undamped loop's response: the damping changes q_k by far more than the tolerance
    A0 = drive_loop_matrix(c, PENDULUM.D(pose), [0.0], [[G]], delay, "backward_difference")
    x0 = np.zeros(A.shape[0])
    x0[0] = x0[-1] = dq0
    q0 = []
    for _ in range(K):
        q0.append(x0[0])
        x0 = A0 @ x0
    assert np.max(np.abs(np.array(q0) - q_lin)) > 1e-2 * dq0


def test_format_drive_loop_table():
    c = discretize_pd(lqr_gains(), 0.01)
    a0 = analyze_drive_loop(c, PLANT, POSE)
    a1 = analyze_drive_loop(discretize_pd(lqr_gains(), 0.005, "backward"), PLANT, POSE, delay_samples=1)
    text = dfl.design.drive_loop.format_drive_loop_table([a0, a1])
    lines = text.splitlines()
    assert len(lines) == 4
    assert lines[0].startswith("  linearized at rest at q = [0.7, 0.7, 0.7, 0.7, 0.7, 0.7] rad; velocity: sampled;")
    elec = ", ".join(f"{x:.3g}" for x in a0.electrical_poles_rad_s)
    assert lines[0].endswith(f"motor damping D^-1 B has eigenvalues [{elec}] 1/s")
    assert lines[1].split() == ["method", "Ts", "[s]", "d", "max|z|", "verdict"]
    assert lines[2] == f"  {'tustin':<16s} {0.01:>7.4g} {0:>2d} {a0.max_pole_magnitude:>8.4f}  {a0.verdict}"
    assert lines[3].split()[:4] == ["backward", "0.005", "1", f"{a1.max_pole_magnitude:.4f}"]
    assert lines[2].split()[3] == "1.0494" and "unstable" in lines[2]
    assert a1.verdict.startswith("asymptotically stable") and lines[3].endswith(a1.verdict)
    assert dfl.design.drive_loop.format_drive_loop_table([]) == ""


def test_compensator_state_space():
    from dfl.design.drive_loop import _compensator_ss

    with pytest.raises(ValueError, match="must be proper"):
        _compensator_ss([1.0, 2.0, 3.0], [1.0, 1.0])
    # a static gain has no state; D(z) = (2z + 1)/(z + 0.5) has one, with C (zI - A)^-1 B + D = D(z)
    A, B, Cm, Dm = _compensator_ss([0.0, 3.0], [2.0])
    assert A.shape == (0, 0) and Dm[0, 0] == 1.5
    A, B, Cm, Dm = _compensator_ss([2.0, 1.0], [1.0, 0.5])
    z = 0.3 + 0.4j
    val = (Cm @ np.linalg.solve(z * np.eye(1) - A, B) + Dm)[0, 0]
    assert val == pytest.approx((2 * z + 1) / (z + 0.5), rel=1e-14)


def test_drive_loop_matrix_input_checks():
    c = discretize_pd(GAINS1, 0.01)
    with pytest.raises(ValueError, match=r"inertia must have shape \(1, 1\)"):
        drive_loop_matrix(c, [[1.0, 0.0]], [0.0])
    with pytest.raises(ValueError, match=r"damping must have shape \(1,\) or \(1, 1\)"):
        drive_loop_matrix(c, [[1.0]], [0.0, 1.0])
    for d in (-1, 0.5, True):
        with pytest.raises(ValueError, match="delay_samples must be an integer >= 0"):
            drive_loop_matrix(c, [[1.0]], [0.0], None, d)
    # state size: (q, qd) + 1 compensator state + 3n per delay + n previous q
    assert drive_loop_matrix(c, [[1.0]], [0.0], None, 2, "backward_difference").shape == (2 + 1 + 6 + 1,) * 2
    # a full damping matrix equals its diagonal when diagonal
    np.testing.assert_array_equal(drive_loop_matrix(c, [[2.0]], [[3.0]]), drive_loop_matrix(c, [[2.0]], [3.0]))
    # a static controller (no compensator state): the loop has just (q, qd)
    static = dfl.design.DiscreteController(num=[[1000.0]], den=[[1.0]], Ts=0.01, method="backward")
    assert drive_loop_matrix(static, [[1.0]], [0.0]).shape == (2, 2)


# ------------------------------------------ with armature inductance: model, checks, PID with delay
def test_voltage_model_with_some_inductances_is_the_jacobian_of_the_plant():
    """_plant_voltage_model with L > 0 on joints 1, 3, 5 only: A and Bv equal central differences of
    Plant.electric_state_derivative (which keeps the algebraic current of the L = 0 joints) at the
    equilibrium that holds the pose."""
    from dfl.design.drive_loop import _plant_voltage_model

    m = PLANT.motors
    plant = PLANT.with_motors(m.replace(L=m.R * np.array([1e-3, 0, 2e-3, 0, 5e-4, 0])))
    n, idx = 6, np.array([0, 2, 4])
    A, Bv, nL = _plant_voltage_model(plant, POSE)
    assert nL == 3 and A.shape == (15, 15) and Bv.shape == (15, 6)
    V0 = plant.voltage_from_u(plant.arm.gravity(POSE))      # holds the pose: qdd = 0, di = 0
    x0 = np.concatenate([POSE, np.zeros(n), m.current(V0, np.zeros(n))])
    cols = np.concatenate([np.arange(2 * n), 2 * n + idx])   # (q, qd, i_L): the L = 0 slots are ignored
    rows = cols                                             # d/dt of (q, qd, i_L)

    def f(x, V):
        return plant.electric_state_derivative(x, V)[rows]

    assert np.abs(f(x0, V0)).max() < 1e-9                  # an equilibrium indeed
    steps = np.concatenate([np.full(n, 1e-6), np.full(n, 1e-5), np.full(3, 1e-4)])
    J = np.column_stack([(f(x0 + h * np.eye(3 * n)[c], V0) - f(x0 - h * np.eye(3 * n)[c], V0)) / (2 * h)
                         for c, h in zip(cols, steps)])
    JV = np.column_stack([(f(x0, V0 + 1e-4 * e) - f(x0, V0 - 1e-4 * e)) / 2e-4 for e in np.eye(n)])
    # central differences of a smooth map (truncation O(h^2), rounding ~1e-16 |f| / h): measured 3e-12 of a
    # row's largest entry for A, 1e-12 for Bv
    scale = np.maximum(np.abs(A).max(axis=1, keepdims=True), 1.0)
    assert (np.abs(J - A) <= 1e-9 * scale).all()
    scale_v = np.maximum(np.abs(Bv).max(axis=1, keepdims=True), 1e-3)
    assert (np.abs(JV - Bv) <= 1e-9 * scale_v).all()
    # the L = 0 joints feel their back-EMF as damping, the L > 0 ones through their current
    assert A[n + 1, n + 1] < -plant.motors.bm[1] / plant.motors.r[1] ** 2 / plant.D(POSE)[1, 1] * 1.5
    assert np.count_nonzero(Bv[2 * n:]) == 3


def test_drive_loop_matrix_inductance_input_checks():
    from dfl.design.drive_loop import drive_loop_matrix_inductance

    c = discretize_pd(lqr_gains(n_joints=6), 0.01)
    with pytest.raises(ValueError, match="the controller has 1 joints but the plant has 6"):
        drive_loop_matrix_inductance(discretize_pd(GAINS1, 0.01), PLANT, POSE)
    for d in (-1, 0.5, True):
        with pytest.raises(ValueError, match="delay_samples must be an integer >= 0"):
            drive_loop_matrix_inductance(c, PLANT, POSE, delay_samples=d)
    with pytest.raises(ValueError, match="velocity must be one of"):
        drive_loop_matrix_inductance(c, PLANT, POSE, velocity="estimated")
    # delay 0 is allowed and gives (q, qd) + 6 compensator states; no current state without L
    Acl, nL = drive_loop_matrix_inductance(c, PLANT, POSE, delay_samples=0)
    assert nL == 0 and Acl.shape == (18, 18)


# one joint about a vertical axis (no gravity torque), L = 2 mH
ONE_L = dfl.Plant(
    dfl.Arm.from_dh([dfl.DHJoint(0.5, 0, 0)], [dfl.LinkInertia(2.0, (-0.25, 0, 0), (0.01, 0.04, 0.04))]),
    dfl.Motors(Jm=[2e-4], bm=[1e-3], kb=[0.2], km=[0.2], R=[2.0], r=[0.01], V_max=[40.0], L=[2e-3]))


@pytest.mark.parametrize("delay", [0, 1, 2])
def test_pid_loop_matrix_poles_are_the_roots_of_the_characteristic_polynomial(delay):
    """Poles of pid_loop_matrix = roots of den_P(z) den_C(z) z^d + num_P(z) num_C(z), with P(z) the ZOH
    discretization (scipy) of the hand-written V -> q model of one joint with inductance and
    C(z) = Kp + Ki Ts z/(z-1) + Kd (z-1)/(Ts z) on e = -q."""
    from scipy.optimize import linear_sum_assignment
    from scipy.signal import cont2discrete, ss2tf

    from dfl.control.pid import PIDGains
    from dfl.design.drive_loop import pid_loop_matrix

    Ts, m = 0.01, ONE_L.motors
    D = ONE_L.D([0.0])[0, 0]
    r, km, kb, bm, R, L = (float(np.asarray(v)[0]) for v in (m.r, m.km, m.kb, m.bm, m.R, m.L))
    A = np.array([[0, 1, 0], [0, -bm / r**2 / D, km / r / D], [0, -kb / (r * L), -R / L]])
    Ad, Bd, Cd, Dd, _ = cont2discrete((A, np.array([[0], [0], [1 / L]]), np.array([[1.0, 0, 0]]), [[0.0]]), Ts)
    numP, denP = ss2tf(Ad, Bd, Cd, Dd)
    numP = np.trim_zeros(numP[0], "f")
    Kp, Ki, Kd = 300.0, 2000.0, 4.0
    numC = np.polyadd(np.polyadd(Kp * np.array([1.0, -1.0, 0.0]), Ki * Ts * np.array([1.0, 0.0, 0.0])),
                      Kd / Ts * np.array([1.0, -2.0, 1.0]))
    denC = np.array([1.0, -1.0, 0.0])
    char = np.polyadd(np.polymul(np.polymul(denP, denC), np.r_[1.0, np.zeros(delay)]), np.polymul(numP, numC))
    roots = np.roots(char)
    Acl = pid_loop_matrix(PIDGains(Kp=[Kp], Ki=[Ki], Kd=[Kd]), Ts, ONE_L, [0.0], delay_samples=delay)
    assert Acl.shape == (5 + delay,) * 2 and roots.size == 5 + delay
    poles = np.linalg.eigvals(Acl)
    cost = np.abs(poles[:, None] - roots[None, :])
    i, j = linear_sum_assignment(cost)
    assert cost[i, j].max() < 1e-6          # measured ~1e-12; roots of a degree <= 7 polynomial
    assert np.abs(poles).max() > 0.5        # a real loop, not all poles at 0


@pytest.mark.parametrize("method", ["tustin", "prewarp", "backward", "filtered_tustin"])
def test_compensator_state_space_is_scipys(method):
    # the local tf2ss (no import of scipy.signal) gives scipy.signal.tf2ss's arrays bit for bit,
    # on every discretization's compensator and on odd coefficients (unnormalized, near-zero lead)
    import scipy.signal

    from dfl.design.drive_loop import _tf2ss

    kw = {"prewarp": 20.0} if method == "prewarp" else {}
    c = discretize_pd(GAINS1, 0.01, method, **kw)
    cases = [(c.num[0], c.den[0]), ([0.5, -0.25, 3.0], [2.0, -1.0, 0.3]), ([1e-3], [4.0, 0.1, -0.2, 0.05]),
             ([7.0, 1.0], [0.0, 3.0, 1.5])]
    for num, den in cases:
        mine, ref = _tf2ss(np.trim_zeros(np.asarray(num, float), "f"), den), scipy.signal.tf2ss(
            np.trim_zeros(np.asarray(num, float), "f"), den)
        for a, b in zip(mine, ref):
            assert a.shape == b.shape and np.array_equal(a, b), (method, num, den)
    with pytest.warns(UserWarning, match="Badly conditioned"):
        A, B, Cm, Dm = _tf2ss([1e-16, 1.0, 2.0], [1.0, 0.5, 0.1])
    with pytest.warns(UserWarning):
        ref = scipy.signal.tf2ss([1e-16, 1.0, 2.0], [1.0, 0.5, 0.1])
    for a, b in zip((A, B, Cm, Dm), ref):
        assert np.array_equal(a, b)


def test_a_plant_with_inductance_is_analysed_with_its_currents():
    # the drive loop of a plant whose motors have L > 0 has the currents as states: the loop of
    # drive_loop_matrix_inductance (the Jacobian of the simulated one-sample map, tested in
    # tests/simulate/test_inductance.py), not the L = 0 loop. On the PUMA 560 at L/R = 1 ms the
    # current's lag makes the paper's Tustin loop stable: 0.9860 against 1.0494 without (docs/simulation.md)
    from dfl.design.drive_loop import spectral_radius_inductance

    c = discretize_pd(lqr_gains(), 0.01, method="tustin")
    m = PLANT.motors
    plant_L = PLANT.with_motors(m.replace(L=np.asarray(m.R) * 1e-3))
    for delay in (0, 1):
        with_L = analyze_drive_loop(c, plant_L, POSE, delay_samples=delay)
        assert with_L.max_pole_magnitude == pytest.approx(
            spectral_radius_inductance(c, plant_L, POSE, delay_samples=delay), rel=1e-12)
        assert with_L.poles.size == analyze_drive_loop(c, PLANT, POSE, delay_samples=delay).poles.size + 6
    assert analyze_drive_loop(c, plant_L, POSE).max_pole_magnitude == pytest.approx(0.9860, abs=5e-4)
    assert analyze_drive_loop(c, plant_L, POSE).stable
    assert analyze_drive_loop(c, PLANT, POSE).max_pole_magnitude == pytest.approx(1.0494, abs=5e-4)


def _puma_with_gravity(gravity):
    from dfl.models.builtin import _builtin_tables, arm_from_table

    robot = dict(_builtin_tables("puma560")["robot"], gravity=list(gravity))
    return dfl.Plant(arm_from_table(robot), PLANT.motors)


def _top_moduli(A, k=12):
    return np.sort(np.abs(np.linalg.eigvals(A)))[-k:]


def test_mismatched_model_equals_jacobian_of_the_mismatched_loop():
    """A law whose model is not the plant (heavier links, a payload, other motor constants): the analysis
    equals the finite-difference one-step map of that loop. Without gravity every pose at rest is an
    equilibrium of the mismatched loop too, so the Jacobian is exactly the analysis's linearization."""
    from dfl.simulate import mismatched_plant

    model = _puma_with_gravity((0.0, 0.0, 0.0))
    plant = mismatched_plant(model, mass_scale=1.3, payload_kg=2.0, payload_com=(0.0, 0.0, 0.1),
                             motor_scale={"km": 0.85, "kb": 0.85, "R": 1.2, "Jm": 1.1, "bm": 1.5})
    c = discretize_pd(lqr_gains(), 0.01)
    ref = _top_moduli(_one_step_jacobian(plant, c, POSE, model=model))
    ours = analyze_drive_loop(c, plant, POSE, controller_plant=model)
    # the same tolerance as test_linear_model_equals_jacobian_of_the_nonlinear_loop (central differences)
    assert np.allclose(_top_moduli(np.diag(ours.poles)), ref, atol=2e-5)
    assert ours.max_pole_magnitude == pytest.approx(ref[-1], abs=2e-5)
    # and the mismatch matters at that tolerance: the analysis that assumes the law knows the plant is off
    known = analyze_drive_loop(c, plant, POSE)
    assert abs(known.max_pole_magnitude - ours.max_pole_magnitude) > 1e-2


def test_mismatched_gravity_stiffness_is_the_plants_not_the_laws():
    """A law without a gravity model on the arm with gravity, at a pose where gravity's torque is zero (so the
    pose at rest is an equilibrium): the analysis equals the finite-difference map of that loop, whose
    gravity stiffness the law does not cancel."""
    import scipy.optimize

    plant = _puma_with_gravity((0.0, 0.0, -9.81))
    model = _puma_with_gravity((0.0, 0.0, 0.0))
    # joints 2 to 5 put the arm where gravity's torques vanish (upright), joints 1 and 6 as POSE
    sol = scipy.optimize.least_squares(lambda x: plant.arm.gravity(np.r_[0.7, x, 0.7]),
                                       [-1.5, 1.5, 0.7, 0.7], xtol=1e-15, ftol=1e-15, gtol=1e-15)
    pose = np.r_[0.7, sol.x, 0.7]
    assert np.abs(plant.arm.gravity(pose)).max() < 1e-10
    c = discretize_pd(lqr_gains(), 0.01, method="backward")
    ref = _top_moduli(_one_step_jacobian(plant, c, pose, model=model))
    ours = analyze_drive_loop(c, plant, pose, controller_plant=model)
    assert np.allclose(_top_moduli(np.diag(ours.poles)), ref, atol=2e-5)
    # the analysis of the law that cancels gravity's stiffness is off by far more than that tolerance
    known = _top_moduli(np.diag(analyze_drive_loop(c, plant, pose).poles))
    assert np.abs(known - ref).max() > 1e-4


def test_controller_plant_that_is_the_plant_changes_nothing():
    """controller_plant=plant (or an equal copy) is the perfect-knowledge analysis: the same poles."""
    c = discretize_pd(lqr_gains(), 0.01)
    a = np.sort_complex(analyze_drive_loop(c, PLANT, POSE).poles)
    b = np.sort_complex(analyze_drive_loop(c, PLANT, POSE, controller_plant=PLANT).poles)
    twin = dfl.puma560()
    d = np.sort_complex(analyze_drive_loop(c, PLANT, POSE, controller_plant=twin).poles)
    assert np.array_equal(a, b)
    # the copy goes through the general (inductance-form) matrix: equal to round-off (4e-14 measured there)
    assert np.abs(a - d).max() < 1e-12


def test_mismatched_loop_with_currents_delay_and_backward_difference_equals_simulate_digital():
    """Delay 1, backward-difference velocity, motors with L/R = 1 ms, the law's model the nominal PUMA 560 while
    the plant's km, kb, R, Jm, bm differ, gravity on: at a pose where gravity's torque vanishes (an equilibrium of
    the mismatched loop; its stiffness does not vanish) the central-difference response of simulate_digital itself
    over k = 1..10 samples from a perturbed x0 is A^k s0, s0 the state its start implies (the held command of zero
    error at x0, the steady currents of that voltage, q_{-1} such that the first estimate is qd0)."""
    import scipy.optimize

    from dfl.design.drive_loop import _gravity_stiffness, drive_loop_matrix_inductance
    from dfl.simulate import mismatched_plant, quintic, simulate_digital

    m = PLANT.motors
    model = PLANT.with_motors(m.replace(L=np.asarray(m.R) * 1e-3))
    plant = mismatched_plant(model, motor_scale={"km": 0.9, "kb": 1.1, "R": 1.1, "Jm": 1.1, "bm": 1.5})
    sol = scipy.optimize.least_squares(lambda x: plant.arm.gravity(np.r_[0.7, x, 0.7]), [-1.5, 1.5, 0.7, 0.7],
                                       xtol=1e-15, ftol=1e-15, gtol=1e-15)
    pose = np.r_[0.7, sol.x, 0.7]
    assert np.abs(plant.arm.gravity(pose)).max() < 1e-10 and np.abs(_gravity_stiffness(plant, pose)).max() > 20
    c = discretize_pd(lqr_gains(), 0.01, method="backward")
    n, Ts, kw = 6, c.Ts, {"delay_samples": 1, "velocity": "backward_difference"}
    A, nL = drive_loop_matrix_inductance(c, plant, pose, controller_plant=model, **kw)
    knows, _ = drive_loop_matrix_inductance(c, plant, pose, **kw)
    Np, mc = 2 * n + nL, A.shape[0] - 2 * n - nL - 4 * n
    rng = np.random.default_rng(7)
    dq, dqd = rng.normal(size=n) * 1e-5, rng.normal(size=n) * 1e-4
    # the linear state simulate_digital starts from: (q, qd, i, compensator, held (v, qd, q), q_{-1})
    ginv, Bm, Gm = 1 / model.motors.voltage_gain, model.motors.reflected_damping, _gravity_stiffness(model, pose)
    pm = plant.motors
    s0 = np.concatenate([dq, dqd, (ginv * (Bm * dqd + Gm @ dq) - pm.kb / pm.r * dqd) / pm.R, np.zeros(mc),
                         np.zeros(n), dqd, dq, dq - Ts * dqd])
    K = 10
    runs = [simulate_digital(plant, c, None, quintic(pose, pose, 1.0), K * Ts, controller_plant=model,
                             x0=np.r_[pose + sg * dq, sg * dqd], rtol=1e-13, atol=1e-15, check_joint_limits=False,
                             saturate=False, **kw) for sg in (1, -1)]
    cur = [np.asarray(r.metadata["current_A"]) for r in runs]
    worst = off = 0.0
    for k in range(1, K + 1):
        ref = np.concatenate([runs[0].q[k] - runs[1].q[k], runs[0].qd[k] - runs[1].qd[k], cur[0][k] - cur[1][k]]) / 2
        scale = np.abs(ref).max()
        worst = max(worst, np.abs((np.linalg.matrix_power(A, k) @ s0)[:Np] - ref).max() / scale)
        off = max(off, np.abs((np.linalg.matrix_power(knows, k) @ s0)[:Np] - ref).max() / scale)
    # 2.4e-10 measured (the integrator at rtol 1e-13, the differences' own error); the law that knows the plant: 0.83
    assert worst < 1e-8
    assert off > 5e-2


def test_the_table_says_when_the_armature_currents_are_states():
    c = discretize_pd(lqr_gains(), 0.01)
    plain = analyze_drive_loop(c, PLANT, POSE)
    L = PLANT.with_motors(PLANT.motors.replace(L=PLANT.motors.R * 1e-3))
    withL = analyze_drive_loop(c, L, POSE)
    assert plain.current_states == 0 and withL.current_states == 6
    assert withL.to_dict()["current_states"] == 6
    from dfl.design import format_drive_loop_table

    assert "armature currents" not in format_drive_loop_table([plain])
    assert "the armature currents of 6 joints (motors with L > 0) are states" in format_drive_loop_table([withL])
    # 12 states of the arm, 6 currents, the compensators: the poles count them
    assert withL.poles.size == plain.poles.size + 6
