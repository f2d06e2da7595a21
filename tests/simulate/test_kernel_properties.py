"""Properties of the numba kernels (dfl.models.compiled, dfl.simulate.kernels): the DOP853
tableau is scipy's, the integrator has order 8, and every kernel output depends on the
inputs it documents (perturbing one changes the output where the physics says it must)."""

import numpy as np
import pytest
from scipy.integrate import solve_ivp

import dfl
from dfl.models import compiled as C
from dfl.simulate import bundles, engine, kernels


# ------------------------------------------------------------------ DOP853 tableau
def test_dop853_tableau_is_scipys():
    from scipy.integrate._ivp import dop853_coefficients as ref

    n = kernels._NST
    assert n == ref.N_STAGES == 12
    # copied digit for digit: equal, not close
    np.testing.assert_array_equal(kernels._C, ref.C[:n])
    np.testing.assert_array_equal(kernels._A, ref.A[:n, :n])
    np.testing.assert_array_equal(kernels._B, ref.B)
    np.testing.assert_array_equal(kernels._E3, ref.E3)
    np.testing.assert_array_equal(kernels._E5, ref.E5)
    # and the tableau's own identities: row sums of A are the nodes, B sums to 1,
    # the error weights sum to 0 (they are differences of two solutions)
    np.testing.assert_allclose(kernels._A.sum(axis=1), kernels._C, rtol=0, atol=1e-14)
    assert kernels._B.sum() == pytest.approx(1.0, abs=1e-14)
    assert kernels._E5.sum() == pytest.approx(0.0, abs=1e-14)
    assert kernels._E3.sum() == pytest.approx(0.0, abs=1e-14)


# ------------------------------------------------------------------ order of convergence
@pytest.fixture(scope="module")
def puma():
    return dfl.puma560()


def _fixed_steps(puma, x0, V, T, N, use_if):
    """N fixed DOP853 steps of T/N through kernels._dop853_step (the integrator's own step)."""
    dyn = bundles.Dynamics(engine._plant_bundle(puma), V, engine._scratch(6))
    P, S = dyn.plant, dyn.scratch
    it = bundles.integrator(x0.copy(), 1e-8, 1e-8)
    IF = bundles.exponential_integrator(6, use_if)
    h = T / N
    for k in range(N):
        kernels._rhs(k * h, it.x, dyn, None, it.f)
        if use_if:
            S.q[:] = it.x[:6]
            S.qd[:] = it.x[6:]
            assert kernels._plant_factor(P, S.q, S.qd, S.inertia, S.bias, S.inertia_diagonal)
            kernels._damping_modes(S.inertia, P.reflected_damping, IF)
            IF.phi_key[1] = 0.0  # the modes changed: rebuild the phi table
        err, ok = kernels._dop853_step(k * h, h, dyn, None, IF, it)
        assert ok and np.isfinite(err)
        it.x[:] = it.work[bundles.WORK_X_NEW]
    return it.x.copy()


@pytest.mark.parametrize("use_if", [False, True])
def test_integrator_has_order_eight(puma, use_if):
    x0 = np.concatenate([np.full(6, 0.3), np.full(6, 0.5)])
    V = np.array([10.0, 25.0, 5.0, 2.0, -2.0, 1.0])
    T = 0.16
    # reference: the same integrator with 32x the finest step (error ~1e-19, below rounding), itself
    # checked against scipy's DOP853 at rtol = atol = 1e-13
    ref = _fixed_steps(puma, x0, V, T, 512, use_if)
    scipy_ref = solve_ivp(lambda t, y: puma.state_derivative(y, V), (0, T), x0, method="DOP853", rtol=1e-13,
                          atol=1e-13).y[:, -1]
    assert np.max(np.abs(ref - scipy_ref)) < 1e-10
    Ns = [4, 8, 16]
    errs = [np.max(np.abs(_fixed_steps(puma, x0, V, T, N, use_if) - ref)) for N in Ns]
    rates = np.log2(np.array(errs[:-1]) / np.array(errs[1:]))
    # global error ~ h^8: halving h divides it by 2^8 = 256 (observed rates 7.9-8.5; 7.5 .. 8.7 allows
    # the pre-asymptotic terms at the coarsest step, h = 0.04 s, and excludes orders 7 and 9); the
    # finest error (6e-13) stays far above rounding (~1e-15)
    assert errs[-1] > 1e-13, errs
    assert np.all((rates > 7.5) & (rates < 8.7)), (errs, rates)


def test_integrator_order_against_a_known_solution(puma):
    """Fixed DOP853 steps of the continuous computed-torque loop (kernels._dop853_step with the law
    at every stage) on the PUMA 560 with its exact model: the plant is nonlinear, but the law
    makes the tracking error obey ``e'' + Kd e' + Kp e = 0``, so the state is known in closed
    form, ``q = q_d - e``, ``qd = qd_d - e'`` (here ``wn = 20 rad/s``, damping 0.6, sinusoidal
    ``q_d``). The global error's slope against h, fitted over five step sizes, is the order."""
    n = 6
    Kp, Kd = np.full(n, 400.0), np.full(n, 24.0)
    sigma, wd = 12.0, 16.0                                   # 0.6 * 20 and 20 * sqrt(1 - 0.6^2), 1/s
    traj = dfl.simulate.sinusoid(np.full(n, 0.3), np.full(n, 0.8), offset=0.1, phase=np.linspace(0.0, 1.0, n),
                                 n_joints=n)
    law = bundles.ContinuousLaw(bundles.controller_model(puma), traj.kernel_spec(), Kp, Kd, np.full(n, 1e9), False)
    e0, ed0 = np.linspace(0.02, -0.03, n), np.linspace(-0.1, 0.2, n)
    c2 = (ed0 + sigma * e0) / wd

    def exact(t):
        q_d, qd_d, _ = traj.evaluate(np.array([t]))
        c, s = np.cos(wd * t), np.sin(wd * t)
        e = np.exp(-sigma * t) * (e0 * c + c2 * s)
        ed = np.exp(-sigma * t) * ((wd * c2 - sigma * e0) * c - (sigma * c2 + wd * e0) * s)
        return np.concatenate([q_d[0] - e, qd_d[0] - ed])

    def fixed_steps(T, N):
        dyn = bundles.Dynamics(engine._plant_bundle(puma), np.zeros(n), engine._scratch(n))
        it = bundles.integrator(exact(0.0), 1.0, 1.0)
        h = T / N
        for k in range(N):
            kernels._rhs(k * h, it.x, dyn, law, it.f)
            err, ok = kernels._dop853_step(k * h, h, dyn, law, None, it)
            assert ok and np.isfinite(err)
            it.x[:] = it.work[bundles.WORK_X_NEW]
        return it.x

    T = 0.4
    # the closed form is the loop's solution: 2000 steps reach it to rounding (observed 9e-15)
    assert np.abs(fixed_steps(T, 2000) - exact(T)).max() < 1e-13
    Ns = np.array([8, 12, 16, 24, 32])
    errs = np.array([np.abs(fixed_steps(T, N) - exact(T)).max() for N in Ns])
    slope = np.polyfit(np.log(T / Ns), np.log(errs), 1)[0]
    # global error ~ C h^8 (+ h^9 terms): observed pairwise slopes 8.1-8.2 and a fitted 8.13; 7.7 .. 8.5
    # excludes orders 7 and 9. The finest error (1.7e-13) stays 20x above the rounding floor.
    assert errs[-1] > 5e-14, errs
    assert 7.7 < slope < 8.5, (errs, slope)


# ------------------------------------------------------------------ inputs that must matter
PF = dfl.puma560(coulomb=True)
P_PF = engine._plant_bundle(PF)
CHAIN = P_PF[:9]  # parent, placement_rotation, placement_translation, axis, mass, com, inertia_com, gravity, work
CHAIN_NAMES = ("parent", "placement_rotation", "placement_translation", "axis", "mass", "com", "inertia_com",
               "gravity")
RNG = np.random.default_rng(14)
Q = np.array([0.3, -0.4, 0.5, 0.2, -0.6, 0.7])
QD = np.array([0.5, -0.3, 0.8, -1.1, 0.6, -0.4])
QDD = np.array([1.0, -2.0, 0.5, 3.0, -1.5, 2.0])
TAU = np.array([5.0, -40.0, 10.0, 1.0, -0.5, 0.2])


def _rx(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])


def _perturbed_chain(name):
    """The chain with one parameter changed physically: a tree instead of a chain, rotated frames,
    moved origins and centres of mass, tilted axes, other masses and inertias, other gravity."""
    args = list(CHAIN)
    i = CHAIN_NAMES.index(name)
    a = np.array(args[i], copy=True)
    if name == "parent":
        a[3] = 1  # joint 4 hangs from joint 2: a tree
    elif name == "placement_rotation":
        a = np.einsum("kij,jl->kil", a, _rx(1e-3))
    elif name == "axis":
        a = a + 1e-3 * RNG.normal(size=a.shape)
        a /= np.linalg.norm(a, axis=1, keepdims=True)
    elif name == "inertia_com":  # rotated principal axes and 0.1 % more: still positive definite
        a = 1.001 * np.einsum("ij,kjl,ml->kim", _rx(1e-2), a, _rx(1e-2))
    elif name == "gravity":
        a = a + np.array([0.5, -0.3, 0.2])
    else:
        a = a * (1 + 1e-3 * RNG.uniform(1, 2, size=a.shape)) + 1e-3 * RNG.normal(size=a.shape)
    a = np.ascontiguousarray(a)
    a.setflags(write=False)  # like the originals (ChainParameters freezes them): no new numba signature
    args[i] = a
    return tuple(args)


def _call(kernel, chain, *state, out_shape=(6,)):
    out = np.empty(out_shape)
    work = np.zeros_like(chain[8])
    kernel(*chain[:8], work, *state, out)
    return out


KERNELS = {
    # name: (kernel, state inputs, inputs it must depend on, inputs it must not depend on)
    "rnea": (C.rnea_kernel, (Q, QD, QDD), set(CHAIN_NAMES), set()),
    "bias": (C.bias_kernel, (Q, QD), set(CHAIN_NAMES), set()),
    "gravity": (C.gravity_kernel, (Q,), set(CHAIN_NAMES) - {"inertia_com"}, {"inertia_com"}),
    "mass_matrix": (C.mass_matrix_kernel, (Q,), set(CHAIN_NAMES) - {"gravity"}, {"gravity"}),
    "forward_dynamics": (C.forward_dynamics_kernel, (Q, QD, TAU), set(CHAIN_NAMES), set()),
}


@pytest.mark.parametrize("kernel_name", list(KERNELS))
def test_every_chain_parameter_and_state_input_changes_the_compiled_kernel(kernel_name):
    kernel, state, must, must_not = KERNELS[kernel_name]
    shape = (6, 6) if kernel_name == "mass_matrix" else (6,)
    base = _call(kernel, CHAIN, *state, out_shape=shape)
    scale = np.max(np.abs(base))
    for name in CHAIN_NAMES:
        out = _call(kernel, _perturbed_chain(name), *state, out_shape=shape)
        if name in must:
            assert np.max(np.abs(out - base)) > 1e-7 * scale, (kernel_name, name)
        if name in must_not:
            np.testing.assert_array_equal(out, base, err_msg=f"{kernel_name} depends on {name}")
    for i in range(len(state)):
        pert = [s.copy() for s in state]
        pert[i] = pert[i] + 1e-3 * RNG.uniform(1, 2, 6)
        out = _call(kernel, CHAIN, *pert, out_shape=shape)
        assert np.max(np.abs(out - base)) > 1e-7 * scale, (kernel_name, i)
    # where each state input must act: rnea is affine in qdd with slope M(q) (the mass matrix kernel),
    # bias(qd = 0) is gravity, rnea(qdd = 0) is bias, forward dynamics inverts rnea
    M = _call(C.mass_matrix_kernel, CHAIN, Q, out_shape=(6, 6))
    g = _call(C.gravity_kernel, CHAIN, Q)
    b = _call(C.bias_kernel, CHAIN, Q, QD)
    np.testing.assert_allclose(_call(C.rnea_kernel, CHAIN, Q, QD, QDD), M @ QDD + b, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(_call(C.bias_kernel, CHAIN, Q, np.zeros(6)), g, rtol=1e-13, atol=1e-13)
    qdd = _call(C.forward_dynamics_kernel, CHAIN, Q, QD, TAU)
    np.testing.assert_allclose(M @ qdd + b, TAU, rtol=1e-11, atol=1e-11)


def test_every_input_changes_the_aba_kernel():
    arm = P_PF[9]
    base = np.empty(6)
    C.aba_kernel(*CHAIN, arm, Q, QD, TAU, base)
    for name in set(CHAIN_NAMES) - {"axis"}:
        out = np.empty(6)
        C.aba_kernel(*_perturbed_chain(name)[:8], np.zeros_like(CHAIN[8]), arm, Q, QD, TAU, out)
        assert np.max(np.abs(out - base)) > 1e-7 * np.max(np.abs(base)), name
    with pytest.raises(ValueError, match="every joint axis must be e_z"):
        C.aba_kernel(*_perturbed_chain("axis"), arm, Q, QD, TAU, np.empty(6))
    for i, (a, b) in enumerate([(arm, arm * 1.01), (Q, Q + 1e-3), (QD, QD + 1e-3), (TAU, TAU + 1e-2)]):
        args = [arm, Q, QD, TAU]
        args[i] = b
        out = np.empty(6)
        C.aba_kernel(*CHAIN, *args, out)
        assert np.max(np.abs(out - base)) > 1e-7 * np.max(np.abs(base)), i
    # (M + diag(armature)) qdd = tau - bias: the armature enters the diagonal, nothing else
    M = _call(C.mass_matrix_kernel, CHAIN, Q, out_shape=(6, 6))
    np.testing.assert_allclose((M + np.diag(arm)) @ base, TAU - _call(C.bias_kernel, CHAIN, Q, QD), rtol=1e-11,
                               atol=1e-11)


def _plant_acc(P, q=Q, qd=None, V=None):
    qd = np.array([0.004, -0.004, 0.03, -0.03, 0.0, 0.5]) if qd is None else qd
    V = np.array([5.0, 20.0, 3.0, 1.0, -1.0, 0.5]) if V is None else V
    out = np.empty(6)
    assert kernels.plant_acceleration(bundles.PlantBundle._make(P), q, qd, V, out)
    return out


def test_every_input_changes_the_plant_acceleration():
    """kernels.plant_acceleration: chain, rotor inertia Jr, damping Dm, voltage gain, Coulomb levels of
    both signs and the tanh band, and q, qd, V. qd has joints inside the band (0.004 < 0.01 rad/s),
    beyond it, of both signs, and one at rest."""
    base = _plant_acc(P_PF)
    scale = np.max(np.abs(base))
    for name in CHAIN_NAMES:
        if name == "axis":
            continue
        P = _perturbed_chain(name) + P_PF[8:]
        P = P[:8] + (np.zeros_like(CHAIN[8]),) + P_PF[9:]
        assert np.max(np.abs(_plant_acc(P) - base)) > 1e-7 * scale, name
    for i, label in zip(range(9, 15), ("Jr", "Dm", "gain", "cpos", "cneg", "band")):
        P = list(P_PF)
        P[i] = P[i] * 1.5
        P[8] = np.zeros_like(CHAIN[8])
        assert np.max(np.abs(_plant_acc(tuple(P)) - base)) > 1e-7 * scale, label
    assert np.max(np.abs(_plant_acc(P_PF, q=Q + 1e-3) - base)) > 1e-7 * scale
    assert np.max(np.abs(_plant_acc(P_PF, V=np.array([5.0, 20.0, 3.0, 1.0, -1.0, 0.6])) - base)) > 1e-7 * scale
    # against the pinocchio plant, friction included (tanh band 0.01 rad/s)
    qd = np.array([0.004, -0.004, 0.03, -0.03, 0.0, 0.5])
    np.testing.assert_allclose(base, PF.acceleration(Q, qd, [5.0, 20.0, 3.0, 1.0, -1.0, 0.5]), rtol=1e-10,
                               atol=1e-10 * scale)


def test_every_input_changes_integrate_held():
    P = engine._plant_bundle(PF)

    def run(x0, V, t1, use_if):
        x = x0.copy()
        st = kernels.integrate_held(0.0, t1, bundles.Dynamics(P, V, engine._scratch(6)),
                                    bundles.integrator(x, 1e-10, 1e-12), bundles.exponential_integrator(6, use_if))
        assert st == 0
        return x

    x0 = np.concatenate([Q, QD])
    V = np.array([5.0, 20.0, 3.0, 1.0, -1.0, 0.5])
    for use_if in (False, True):
        base = run(x0, V, 0.02, use_if)
        for x1, V1, t1 in ((x0 + 1e-4, V, 0.02), (x0, V + 0.1, 0.02), (x0, V, 0.021)):
            assert np.max(np.abs(run(x1, V1, t1, use_if) - base)) > 1e-7, use_if
        ref = solve_ivp(lambda t, y: PF.state_derivative(y, V), (0, 0.02), x0, method="DOP853", rtol=1e-13,
                        atol=1e-13).y[:, -1]
        np.testing.assert_allclose(base, ref, rtol=0, atol=1e-9)


# ------------------------------------------------------------- the loop kernels
def _digital(**kw):
    from dfl.design import discretize_pd, lqr_gains
    from dfl.simulate import paper_trajectory, simulate_digital

    gains = kw.pop("gains", lqr_gains())
    method = kw.pop("method", "tustin")
    plant = kw.pop("plant", PF)
    traj = kw.pop("trajectory", paper_trajectory(6))
    c = discretize_pd(gains, 0.01, method)
    return simulate_digital(plant, c, gains, traj, 0.08, **kw)


def test_every_option_of_the_digital_run_changes_its_output():
    """kernels.digital_run (through simulate_digital, 8 samples of the paper's loop on the PUMA with
    friction): each documented input -- D(z)'s numerator and denominator, the inner loop's gains, delay,
    encoder resolution, velocity source, saturation level, plant and controller model, initial state,
    trajectory, integrator -- changes the sampled voltages or the motion."""
    from dfl.design import lqr_gains
    from dfl.simulate import quintic

    base = _digital()

    def differs(r, what, tol=1e-9):
        dv = np.max(np.abs(r.V_samples - base.V_samples))
        dq = np.max(np.abs(r.q - base.q))
        assert dv > tol * np.max(np.abs(base.V_samples)) or dq > tol, what

    differs(_digital(gains=lqr_gains(2e6, 1.0, 6)), "gains (D(z) numerator, inner loop)")
    differs(_digital(method="filtered_tustin"), "denominator of D(z)")
    differs(_digital(delay_samples=1), "delay")
    differs(_digital(encoder_counts=np.full(6, 4096.0)), "encoder resolution")
    differs(_digital(velocity="backward_difference"), "velocity source")
    small = PF.with_motors(PF.motors.replace(V_max=np.full(6, 2.0)))
    r = _digital(plant=small)
    assert np.max(np.abs(r.V_samples)) <= 2.0 + 1e-12 and np.any(r.saturated)
    assert np.any(np.abs(_digital(plant=small, saturate=False).V_samples) > 2.0), "saturation switch"
    differs(_digital(plant=PF.with_motors(PF.motors.replace(R=PF.motors.R * 1.1))), "plant motors")
    # (friction is not in the controller's model: dfl.puma560() without it would be the same model)
    wrong_rotors = PF.with_motors(PF.motors.replace(Jm=PF.motors.Jm * 1.2))
    differs(_digital(controller_plant=wrong_rotors), "controller model")
    differs(_digital(x0=np.concatenate([np.full(6, 1e-3), np.zeros(6)])), "initial state")
    differs(_digital(trajectory=quintic(np.zeros(6), np.full(6, 0.5), 1.0)), "trajectory")
    differs(_digital(integrator="dop853"), "integrator", tol=1e-15)  # same loop to ~1e-10: not identical


def test_every_option_of_the_continuous_run_changes_its_output():
    from dfl.design import lqr_gains
    from dfl.simulate import paper_trajectory, quintic, simulate_continuous

    g = lqr_gains()
    traj = paper_trajectory(6)
    x0 = np.concatenate([np.full(6, 1e-3), np.zeros(6)])
    base = simulate_continuous(PF, g, traj, 0.05, x0=x0)

    def differs(r, what):
        assert np.max(np.abs(r.q - base.q)) > 1e-9 or np.max(np.abs(r.V - base.V)) > 1e-6, what

    differs(simulate_continuous(PF, lqr_gains(2e6, 1.0, 6), traj, 0.05, x0=x0), "Kp")
    differs(simulate_continuous(PF, lqr_gains(1e6, 1.0, 6, q2=500.0), traj, 0.05, x0=x0), "Kd")
    differs(simulate_continuous(PF, g, quintic(np.zeros(6), np.full(6, 0.5), 1.0), 0.05, x0=x0), "trajectory")
    differs(simulate_continuous(PF, g, traj, 0.05, x0=2 * x0), "initial state")
    wrong_rotors = PF.with_motors(PF.motors.replace(Jm=PF.motors.Jm * 1.2))
    differs(simulate_continuous(PF, g, traj, 0.05, x0=x0, controller_plant=wrong_rotors), "controller model")
    small = PF.with_motors(PF.motors.replace(V_max=np.full(6, 2.0)))
    r = simulate_continuous(small, g, traj, 0.05, x0=x0, saturate=True)
    assert np.max(np.abs(r.V)) <= 2.0 + 1e-12
    assert np.max(np.abs(simulate_continuous(small, g, traj, 0.05, x0=x0).V)) > 2.0, "saturation switch"
