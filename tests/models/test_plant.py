"""The combined plant of paper eqs. (13)-(15)."""

import numpy as np
import pytest
from scipy.integrate import solve_ivp

import dfl

P = dfl.puma560()
PF = dfl.puma560(coulomb=True)
LIMITS = P.joint_limits


def states(count, seed):
    rng = np.random.default_rng(seed)
    for _ in range(count):
        yield rng.uniform(LIMITS[:, 0], LIMITS[:, 1]), rng.uniform(-3, 3, 6), rng.uniform(-40, 40, 6)


def test_D_is_arm_inertia_plus_reflected_rotor_inertia():
    m = P.motors
    for q, _, _ in states(20, 1):
        assert np.array_equal(P.D(q), P.arm.mass_matrix(q) + np.diag(m.Jm / m.r**2))


def test_h_at_rest_is_gravity_and_motor_terms_are_linear_in_velocity():
    m = P.motors
    for q, qd, _ in states(20, 2):
        assert np.array_equal(P.h(q, np.zeros(6)), P.arm.gravity(q))
        expected = P.arm.bias(q, qd) + (m.bm + m.kb * m.km / m.R) / m.r**2 * qd
        assert np.allclose(P.h(q, qd), expected, rtol=1e-15, atol=1e-12)


def test_voltage_and_u_round_trip():
    m = P.motors
    for _, _, V in states(10, 3):
        u = P.u_from_voltage(V)
        assert np.allclose(u, m.km / (m.R * m.r) * V, rtol=1e-15)
        assert np.allclose(P.voltage_from_u(u), V, rtol=1e-14)


@pytest.mark.parametrize("plant", [P, PF], ids=["no friction", "coulomb"])
def test_load_torque_is_what_the_arm_feels(plant):
    """Along the plant's motion, tau_l equals the rigid arm's inverse dynamics M qdd + c + g."""
    for q, qd, V in states(20, 4):
        qdd = plant.acceleration(q, qd, V)
        tau_l = plant.load_torque(q, qd, qdd, V)
        assert np.allclose(tau_l, plant.arm.inverse_dynamics(q, qd, qdd), rtol=1e-10, atol=1e-10)
        # and D qdd + h (+ friction) = u: eq. (14)
        lhs = plant.D(q) @ qdd + plant.h(q, qd) + plant.friction(qd)
        assert np.allclose(lhs, plant.u_from_voltage(V), rtol=1e-10, atol=1e-10)


def test_power_balance_of_the_electrically_driven_arm():
    """d/dt (arm + rotor kinetic + potential) = qd.u - qd.(damping qd) - qd.friction, along a simulated motion."""
    V = np.array([5.0, -8.0, 3.0, 2.0, -1.0, 1.5])
    m = PF.motors
    band = 0.05
    plant = dfl.Plant(PF.arm, m, coulomb_velocity_band=band)
    x0 = np.concatenate([[0.2, 0.4, -0.5, 0.1, 0.3, -0.2], np.zeros(6)])

    def f(t, x):
        return plant.state_derivative(x, V)

    def power(x):
        qd = x[6:]
        return qd @ plant.u_from_voltage(V) - qd @ (m.reflected_damping * qd) - qd @ plant.friction(qd)

    sol = solve_ivp(f, (0, 0.2), x0, method="DOP853", rtol=1e-12, atol=1e-12, dense_output=True)
    t = np.linspace(0, 0.2, 401)
    X = sol.sol(t)
    E = np.array([plant.energy(x[:6], x[6:]) for x in X.T])
    P_in = np.array([power(x) for x in X.T])
    # integrate the supplied power with the trapezoid rule; error O(dt^2) ~ 1e-6 J relative to ~J-level energies
    work = np.concatenate([[0], np.cumsum(0.5 * (P_in[1:] + P_in[:-1]) * np.diff(t))])
    assert np.max(np.abs(E - E[0] - work)) < 1e-4 * max(1.0, np.max(np.abs(work)))
    assert np.max(np.abs(work)) > 1.0  # the test moves real energy through the system


def test_state_derivative_layout():
    x = np.concatenate([np.full(6, 0.1), np.full(6, 0.2)])
    V = np.ones(6)
    dx = P.state_derivative(x, V)
    assert dx.shape == (12,)
    assert np.array_equal(dx[:6], x[6:])
    assert np.allclose(dx[6:], P.acceleration(x[:6], x[6:], V))


def test_bad_input_names_the_quantity():
    with pytest.raises(ValueError, match=r"V must have shape \(6,\)"):
        P.u_from_voltage(np.ones(5))
    with pytest.raises(ValueError, match=r"x must have shape \(12,\)"):
        P.state_derivative(np.zeros(6), np.zeros(6))
    with pytest.raises(ValueError, match=r"qd\[0\] must be finite"):
        P.h(np.zeros(6), [np.nan] + [0] * 5)
    with pytest.raises(ValueError, match="motor table has 2 joints but the arm has 6"):
        dfl.Plant(P.arm, dfl.Motors.uniform(2, Jm=1e-4, bm=0, kb=0.1, km=0.1, R=1, r=0.01, V_max=10))


# ---------------------------------------------------- friction by hand (issue 14)
# Corke's PUMA 560 gear ratios G and motor Coulomb friction Tc+ / Tc- (motor side, N*m)
PUMA_G = np.array([-62.6111, 107.815, -53.7063, 76.0364, 71.923, 76.686])
PUMA_TC_POS = np.array([0.395, 0.126, 0.132, 11.2e-3, 9.26e-3, 3.96e-3])
PUMA_TC_NEG = np.array([-0.435, -0.071, -0.105, -16.9e-3, -14.5e-3, -10.5e-3])


def _hand_friction(qd, band):
    level = np.where(qd >= 0, PUMA_TC_POS, -PUMA_TC_NEG) * np.abs(PUMA_G)
    return level * (np.tanh(qd / band) if band > 0 else np.sign(qd))


def test_builtin_friction_and_its_default_velocity_band():
    from dfl.study import COULOMB_VELOCITY_BAND_RAD_S

    assert COULOMB_VELOCITY_BAND_RAD_S == 0.01 and PF.coulomb_velocity_band == 0.01
    assert P.coulomb_velocity_band == 0.0 and not P.motors.has_coulomb
    qd = np.array([1.0, -1.0, 0.005, -0.005, 0.0, 0.02])
    # joint 1 at 1 rad/s: 0.395 N*m * 62.6111 = 24.73 N*m; joint 3 at 0.5 band: tanh(0.5) 0.132 * 53.7 = 3.28
    np.testing.assert_allclose(PF.friction(qd), _hand_friction(qd, 0.01), rtol=1e-13)  # r = 1/|G| of the dossier
    assert PF.friction(qd)[0] == pytest.approx(24.7314, rel=1e-4)
    np.testing.assert_array_equal(P.friction(qd), np.zeros(6))


def test_plant_without_a_band_uses_the_sign():
    plant = dfl.Plant(PF.arm, PF.motors)  # Plant's own default: no smoothing
    assert plant.coulomb_velocity_band == 0.0
    qd = np.array([1e-9, -1e-9, 0.0, 3.0, -3.0, 1e-12])
    np.testing.assert_allclose(plant.friction(qd), _hand_friction(qd, 0.0), rtol=1e-13)
    assert plant.friction(qd)[2] == 0.0


def test_load_torque_and_acceleration_with_friction_by_hand():
    m = PF.motors
    for q, qd, V in states(5, 7):
        qd = qd * 0.01  # inside and around the band, where tanh is not yet +-1
        qdd = np.linspace(-20, 20, 6)
        fric = _hand_friction(qd, 0.01)
        tau = m.km / (m.R * m.r) * V - m.Jm / m.r**2 * qdd - (m.bm + m.kb * m.km / m.R) / m.r**2 * qd - fric
        # sums of terms up to ~1e3 N*m: rounding 1e-13 of the largest term
        np.testing.assert_allclose(PF.load_torque(q, qd, qdd, V), tau, rtol=0, atol=1e-12 * np.max(np.abs(tau)))
        a = PF.acceleration(q, qd, V)
        rhs = m.km / (m.R * m.r) * V - PF.arm.bias(q, qd) - (m.bm + m.kb * m.km / m.R) / m.r**2 * qd - fric
        np.testing.assert_allclose(PF.D(q) @ a, rhs, rtol=0, atol=1e-12 * np.max(np.abs(rhs)))
        # the friction is a real part of the balance here, not a rounding term
        assert np.min(np.abs(fric)) > 1e-4 * np.max(np.abs(rhs))


def test_friction_in_one_direction_on_a_plant():
    arm = dfl.Arm.from_dh([dfl.DHJoint(0.5, 0, 0)], [dfl.LinkInertia(2.0, (-0.25, 0, 0), (0.01, 0.04, 0.04))])
    base = dict(Jm=[2e-4], bm=[1e-3], kb=[0.2], km=[0.2], R=[2.0], r=[0.01], V_max=[40.0])
    up = dfl.Plant(arm, dfl.Motors(**base, coulomb_pos=[0.4]), coulomb_velocity_band=0.1)
    down = dfl.Plant(arm, dfl.Motors(**base, coulomb_neg=[-0.4]), coulomb_velocity_band=0.1)
    # 0.4 N*m / 0.01 = 40 N*m at the joint, times tanh(qd / 0.1)
    assert up.friction([0.1])[0] == pytest.approx(40 * np.tanh(1.0), rel=1e-15)
    assert up.friction([-0.1])[0] == 0.0
    assert down.friction([-0.1])[0] == pytest.approx(-40 * np.tanh(1.0), rel=1e-15)
    assert down.friction([0.1])[0] == 0.0
    # and it enters the motion: the acceleration differs by friction / D
    a_up = up.acceleration([0.0], [0.1], [1.0])[0]
    a_free = dfl.Plant(arm, dfl.Motors(**base)).acceleration([0.0], [0.1], [1.0])[0]
    assert a_free - a_up == pytest.approx(40 * np.tanh(1.0) / up.D([0.0])[0, 0], rel=1e-12)


def test_name_band_and_with_motors():
    assert dfl.Plant(P.arm, P.motors).name == P.arm.name
    p = dfl.Plant(P.arm, P.motors, name="bench", coulomb_velocity_band=0.02)
    assert p.name == "bench" and repr(p) == "Plant(name='bench', n=6)"
    q = p.with_motors(PF.motors)
    assert q.name == "bench" and q.coulomb_velocity_band == 0.02 and q.motors is PF.motors and q.arm is P.arm
    np.testing.assert_array_equal(p.joint_limits, P.arm.joint_limits)


def test_energy_is_arm_energy_plus_rotor_kinetic_energy_by_hand():
    q, qd = np.full(6, 0.2), np.array([1.0, -2.0, 0.5, 3.0, -1.0, 2.0])
    m = P.motors
    rotor = 0.5 * np.sum(m.Jm / m.r**2 * qd**2)  # 1/2 Jm (qd/r)^2 on the motor side
    assert P.energy(q, qd) == pytest.approx(P.arm.kinetic_energy(q, qd) + rotor + P.arm.potential_energy(q),
                                            rel=1e-14)
    # equivalently 1/2 qd^T D(q) qd + potential
    assert P.energy(q, qd) == pytest.approx(0.5 * qd @ P.D(q) @ qd + P.arm.potential_energy(q), rel=1e-12)


# ---------------------------------------------------- armature inductance (by hand)
def test_electric_state_derivative_by_hand():
    m0 = P.motors
    L = m0.R * np.array([1e-3, 0.0, 2e-3, 0.0, 0.0, 5e-4])  # L > 0 on joints 1, 3, 6
    plant = P.with_motors(m0.replace(L=L))
    m = plant.motors
    q, qd = np.linspace(-0.4, 0.5, 6), np.array([0.3, -0.2, 0.5, 0.1, -0.4, 0.2])
    V = np.array([8.0, -5.0, 3.0, 2.0, -1.0, 4.0])
    i = np.array([1.5, 99.0, -0.7, 99.0, 99.0, 0.4])    # the L = 0 slots are ignored
    dx = plant.electric_state_derivative(np.concatenate([q, qd, i]), V)
    assert dx.shape == (18,)
    np.testing.assert_array_equal(dx[:6], qd)
    cur = np.where(L > 0, i, (V - m.kb / m.r * qd) / m.R)   # algebraic current where L = 0
    tau = m.km / m.r * cur - m.bm / m.r**2 * qd - plant.arm.bias(q, qd)
    np.testing.assert_allclose(plant.D(q) @ dx[6:12], tau, rtol=0, atol=1e-12 * np.max(np.abs(tau)))
    di = np.zeros(6)
    has = L > 0
    di[has] = (V[has] - m.R[has] * i[has] - m.kb[has] / m.r[has] * qd[has]) / L[has]
    np.testing.assert_allclose(dx[12:], di, rtol=1e-14)
    assert np.all(dx[12:][~has] == 0.0) and np.all(np.abs(dx[12:][has]) > 100)


def test_electric_state_derivative_with_the_algebraic_current_is_the_plant_without_inductance():
    # every L = 0: the current is (V - kb qd / r) / R and (qd, qdd) are state_derivative's
    q, qd = np.full(6, 0.3), np.array([1.0, -0.5, 0.2, 0.0, 0.7, -1.0])
    V = np.array([5.0, -8.0, 3.0, 2.0, -1.0, 1.5])
    for plant in (P, PF):
        dx = plant.electric_state_derivative(np.concatenate([q, qd, np.zeros(6)]), V)
        ref = plant.state_derivative(np.concatenate([q, qd]), V)
        np.testing.assert_allclose(dx[:12], ref, rtol=1e-11, atol=1e-11 * np.max(np.abs(ref)))
        np.testing.assert_array_equal(dx[12:], np.zeros(6))


def test_magnetic_energy_by_hand():
    plant = P.with_motors(P.motors.replace(L=[1e-3, 2e-3, 0.0, 0.0, 4e-3, 0.0]))
    # 1/2 (1e-3 * 4 + 2e-3 * 1 + 4e-3 * 0.25) = 3.5e-3 J
    assert plant.magnetic_energy([2.0, -1.0, 7.0, 7.0, 0.5, 7.0]) == pytest.approx(3.5e-3, rel=1e-15)
    assert P.magnetic_energy(np.ones(6)) == 0.0
