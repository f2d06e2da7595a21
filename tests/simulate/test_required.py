"""The voltage that makes a plant follow a trajectory exactly (dfl.simulate.required_voltage).

Checked against independent computations: the continuous computed-torque law with the plant
itself as its model at zero tracking error (crba + nonLinearEffects, where the rule uses one
rnea), the Coulomb friction added by hand; a continuous run of that law, which tracks exactly;
and, with an armature inductance, ``L di/dt`` from pinocchio's analytic RNEA derivatives and the
quintic's jerk.
"""

import numpy as np
import pinocchio as pin
import pytest

import dfl
from dfl.control.laws import ComputedTorqueLaw
from dfl.design.gains import lqr_gains
from dfl.models.plant import Plant
from dfl.simulate import mismatched_plant, quintic, simulate_continuous, via_points
from dfl.simulate.required import required_voltage, required_voltage_grid


@pytest.fixture(scope="module")
def true_plant():
    """The PUMA 560 with heavier links, a payload and the motors' Coulomb friction (smoothed)."""
    p = dfl.puma560()
    coulomb = Plant(p.arm, p.motors.replace(coulomb_pos=[0.395, 0.126, 0.132, 11.2e-3, 9.26e-3, 3.96e-3],
                                            coulomb_neg=[-0.435, -0.071, -0.105, -16.9e-3, -14.5e-3, -10.5e-3]),
                    coulomb_velocity_band=0.01)
    return mismatched_plant(coulomb, mass_scale=[1.1, 1.2, 0.9, 1.0, 1.3, 1.0], payload_kg=1.5,
                            payload_com=(0.0, 0.0, 0.05))


def _law_voltage(plant, q, qd, qdd):
    """The computed-torque law with ``plant`` as its model at q = q_d, qd = qd_d, plus the Coulomb friction."""
    law = ComputedTorqueLaw(gains=lqr_gains(1e6, 1.0, plant.n), model=plant)
    return law(q, qd, q, qd, qdd).V_command + plant.voltage_from_u(plant.friction(qd))


def test_the_required_voltage_is_the_computed_torque_laws_at_zero_error(true_plant):
    traj = via_points(np.array([[0.0] * 6, [0.5, -0.4, 0.3, 0.8, -0.6, 0.7], [0.2, 0.3, -0.2, 0.1, 0.4, -0.5]]),
                      np.array([0.6, 0.5]), continuity="c2")
    rv = required_voltage(true_plant, traj, 1.5, points=400)
    q, qd, qdd = traj.evaluate(rv.t_s)
    expected = np.array([_law_voltage(true_plant, q[k], qd[k], qdd[k]) for k in range(rv.t_s.size)])
    scale = np.abs(expected).max()
    assert scale > 10.0 and not rv.inductive
    np.testing.assert_allclose(rv.V_V, expected, rtol=1e-10, atol=1e-10 * scale)
    # the grid: 400 points over the motion, its inner breakpoint 0.6 s, the hold at the end (a constant voltage there)
    assert np.all(np.isin(traj.breaks, rv.t_s)) and rv.t_s[-1] == 1.5 and rv.t_s.size == 402
    held = _law_voltage(true_plant, q[-1], np.zeros(6), np.zeros(6))
    np.testing.assert_allclose(rv.V_V[-1], held, rtol=1e-12, atol=1e-12 * scale)
    # the peaks
    j = np.argmax(np.abs(expected), axis=0)
    np.testing.assert_array_equal(rv.peak_time_s, rv.t_s[j])
    np.testing.assert_allclose(rv.peak_V, np.abs(expected).max(axis=0), rtol=1e-10)
    np.testing.assert_allclose(rv.peak_fraction, rv.peak_V / 40.0, rtol=1e-15)
    assert rv.exceeds_V_max == bool(np.any(np.abs(expected) > 40.0))


def test_a_continuous_run_with_the_exact_model_sends_the_required_voltage():
    # the continuous law with the true plant as its model, started on the desired state, tracks exactly:
    # its voltage is the required one at every output time (to the integrator's tolerance)
    p = dfl.puma560()
    heavy = mismatched_plant(p, mass_scale=1.2, payload_kg=1.0)
    traj = quintic(np.zeros(6), np.full(6, 0.7), 0.9)
    run = simulate_continuous(heavy, lqr_gains(1e6, 1.0, 6), traj, 1.2, controller_plant=heavy, saturate=False)
    rv = required_voltage(heavy, traj, 1.2)
    q, qd, qdd = traj.evaluate(run.t)
    V = np.array([heavy.required_voltage(q[k], qd[k], qdd[k]) for k in range(run.t.size)])
    assert np.abs(run.error).max() < 1e-12                         # 1.6e-15 rad
    np.testing.assert_allclose(run.V, V, rtol=0, atol=1e-12 * np.abs(V).max())   # 1.9e-14 of the peak
    # the peak on the 2000-point grid is the run's peak (1 ms output steps) to the grids' resolution (1.7e-6)
    assert rv.exceeds_V_max and rv.worst_joint == 1
    np.testing.assert_allclose(rv.peak_V, np.abs(run.V).max(axis=0), rtol=1e-5)


def _jerk(traj, t):
    """Third derivative of a piecewise polynomial trajectory (ascending powers, local time), right-sided."""
    b, c = np.asarray(traj.breaks), np.asarray(traj.coefs)
    idx = np.clip(np.searchsorted(b, t, side="right") - 1, 0, c.shape[0] - 1)
    tau = (t - b[idx])[:, None]
    return sum(p * (p - 1) * (p - 2) * c[idx, p] * tau ** (p - 3) for p in range(3, c.shape[1]))


def test_the_inductive_drop_is_L_times_the_analytic_rate_of_the_current():
    p = dfl.puma560()
    L = np.array([2e-3, 3e-3, 2.5e-3, 1e-3, 1.2e-3, 0.8e-3])
    plant = Plant(p.arm, p.motors.replace(L=L))
    m = plant.motors
    traj = quintic(np.zeros(6), np.full(6, 0.7), 0.8, hold_until=1.0)
    rv = required_voltage(plant, traj, 1.3, points=200)
    assert rv.inductive
    t = rv.t_s
    q, qd, qdd = traj.evaluate(t)
    V = np.empty_like(rv.V_V)
    for k in range(t.size):
        dq, dv, M = pin.computeRNEADerivatives(p.arm.model, p.arm.data, q[k], qd[k], qdd[k])
        M = np.triu(M) + np.triu(M, 1).T
        jerk_right = _jerk(traj, t[k:k + 1])[0] if t[k] < 0.8 else np.zeros(6)
        jerk_left = _jerk(traj, t[k:k + 1] - 1e-9)[0] if 0 < t[k] <= 0.8 else np.zeros(6)
        sides = []
        for jerk in (jerk_right, jerk_left):
            dtau = dq @ qd[k] + dv @ qdd[k] + M @ jerk + (m.Jm * jerk + m.bm * qdd[k]) / m.r**2
            sides.append(plant.required_voltage(q[k], qd[k], qdd[k], di_dt=(m.r / m.km) * dtau))
        right, left = sides
        V[k] = np.where(np.abs(left) > np.abs(right), left, right)
    resistive = np.array([plant.required_voltage(q[k], qd[k], qdd[k], di_dt=np.zeros(6)) for k in range(t.size)])
    inductive = V - resistive
    assert np.abs(inductive).max() > 0.04            # the inductive drop is there (up to 0.047 V here) ...
    # ... and is L di/dt to the one-sided differences' accuracy (7e-9 of its peak); the rest of V to round-off
    np.testing.assert_allclose(rv.V_V - resistive, inductive, rtol=0, atol=1e-7 * np.abs(inductive).max())
    # at the quintic's ends the jerk jumps (60 x 0.7 / 0.8^3 rad/s^3): the larger one-sided value is kept
    k0 = np.searchsorted(t, 0.0)
    assert abs(inductive[k0, 1]) > 0.5 * np.abs(inductive[:, 1]).max()
    # the hold after the move (t > 0.8 s, a constant segment up to 1 s, then held): no inductive drop
    assert np.all(np.abs(inductive[t > 0.8 + 1e-9]) == 0.0)


def test_the_grid_and_its_checks():
    traj = quintic(np.zeros(2), np.ones(2), 1.0)
    t = required_voltage_grid(traj, 2.5, points=11)
    np.testing.assert_array_equal(t, np.append(np.linspace(0.0, 1.0, 11), 2.5))
    with pytest.raises(ValueError, match="duration"):
        required_voltage_grid(traj, 0.0)
    with pytest.raises(ValueError, match="points"):
        required_voltage_grid(traj, 1.0, points=1)
    plant = Plant(dfl.puma560().arm, dfl.puma560().motors.replace(L=1e-3))
    with pytest.raises(ValueError, match="di_dt"):
        plant.required_voltage(np.zeros(6), np.zeros(6), np.zeros(6))
