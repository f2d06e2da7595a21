"""The PID on the voltage: the python-control closed loop, the gain rule, the feed-forwards."""

from __future__ import annotations

import control as ct
import numpy as np
import pytest

import dfl
from dfl.control.pid import DigitalPIDLaw, PIDGains, pid_gains_from_model
from dfl.design.gains import lqr_gains
from dfl.models.arm import Arm, DHJoint, LinkInertia
from dfl.models.motors import Motors
from dfl.models.plant import Plant
from dfl.simulate import quintic
from dfl.simulate.sampled import simulate_sampled


def rigid_joint(Izz=0.8):
    """One revolute joint, no gravity, a rigid load of inertia Izz (kg*m^2) about the joint axis."""
    arm = Arm.from_dh([DHJoint(a=0.0, d=0.0, alpha=0.0)], [LinkInertia(mass=1.0, com=(0, 0, 0),
                                                                           inertia=(0.1, 0.1, Izz))],
                      gravity=(0.0, 0.0, 0.0), joint_limits=np.array([[-10.0, 10.0]]), name="rigid joint")
    motors = Motors(Jm=np.array([2e-4]), bm=np.array([1e-3]), kb=np.array([0.2]), km=np.array([0.2]),
                    R=np.array([2.0]), r=np.array([1 / 50.0]), V_max=np.array([1e6]))
    return Plant(arm, motors)


def test_pid_loop_equals_the_python_control_discrete_closed_loop():
    """q at the samples of the simulated loop = the step response of C(z) G_zoh(z) / (1 + C G) to 1e-9."""
    plant = rigid_joint()
    J = float(plant.D(np.zeros(1))[0, 0])
    B = float(plant.motors.reflected_damping[0])
    b = float(plant.motors.voltage_gain[0])
    Ts, r0, K = 0.01, 0.05, 150
    gains = pid_gains_from_model(plant, lqr_gains(1e6, 1.0, 1), np.zeros(1))
    Kp, Ki, Kd = (float(a[0]) for a in (gains.Kp, gains.Ki, gains.Kd))
    law = DigitalPIDLaw(gains=gains, Ts=Ts, model=plant)
    traj = quintic(r0, r0, 1.0, n_joints=1)                  # constant reference r0, start at rest at 0
    run = simulate_sampled(plant, law, traj, K * Ts, x0=np.zeros(2), saturate=False, rtol=1e-13, atol=1e-15,
                           check_joint_limits=False)
    G = ct.c2d(ct.tf([b], [J, B, 0.0]), Ts, "zoh")
    z = ct.tf([1, 0], [1], Ts)
    C = Kp + Ki * Ts * z / (z - 1) + Kd * (z - 1) / (Ts * z)
    T = ct.feedback(C * G, 1)
    _, y = ct.step_response(T, T=np.arange(K) * Ts)
    q = run.q[:K, 0]
    assert np.abs(y * r0).max() > 0.9 * r0
    assert np.abs(q - r0 * y).max() < 1e-9


def test_gain_rule_reproduces_the_fl_loop_natural_frequency_and_damping():
    """On each nominal decoupled joint J s^2 + (B + b Kd) s + b Kp has the roots of s^2 + Kd_FL s + Kp_FL."""
    plant = dfl.puma560()
    fl = lqr_gains(1e6, 1.0, 6)
    q_nom = np.array([0.0, 0.7, -0.7, 0.0, 0.3, 0.0])
    g = pid_gains_from_model(plant, fl, q_nom)
    J = np.diag(plant.D(q_nom))
    B = plant.motors.reflected_damping
    b = plant.motors.voltage_gain
    for j in range(6):
        poles = np.roots([J[j], B[j] + b[j] * g.Kd[j], b[j] * g.Kp[j]])
        target = np.roots([1.0, fl.Kd[j], fl.Kp[j]])
        wn, zeta = np.sqrt(np.prod(poles).real), -np.sum(poles).real / (2 * np.sqrt(np.prod(poles).real))
        assert wn == pytest.approx(np.sqrt(fl.Kp[j]), rel=1e-12)
        assert zeta == pytest.approx(fl.Kd[j] / (2 * np.sqrt(fl.Kp[j])), rel=1e-12)
        assert np.sort_complex(poles) == pytest.approx(np.sort_complex(target), rel=1e-9)
    assert g.Ki == pytest.approx(g.Kp * np.sqrt(fl.Kp) / 10.0, rel=1e-14)
    d = g.to_dict()
    assert d["design"]["q_nom_rad"] == q_nom.tolist() and len(d["Kp_V_per_rad"]) == 6


def test_feedforward_and_anti_windup():
    plant = dfl.puma560()
    g = pid_gains_from_model(plant, lqr_gains(1e6, 1.0, 6), np.zeros(6))
    qd = np.array([0.1, 0.5, -0.4, 0.0, 0.2, 0.0])
    law = DigitalPIDLaw(gains=g, Ts=0.01, model=plant, gravity_ff=True, V_max=plant.motors.V_max)
    assert law.feedforward(qd, np.zeros(6), np.zeros(6)) == pytest.approx(
        plant.voltage_from_u(plant.arm.gravity(qd)), rel=1e-12)
    state = law.new_state(np.zeros(12), np.zeros(6))
    big = np.full(6, 5.0)                                  # 5 rad error: saturates every joint
    # the first sample's derivative kick (e_{-1} = 0) may push a joint with Kd < 0 the other way
    law.step(state, np.zeros(6), np.zeros(6), big, np.zeros(6), np.zeros(6))
    law.step(state, np.zeros(6), np.zeros(6), big, np.zeros(6), np.zeros(6))
    assert np.all(np.abs(state.V_previous) > plant.motors.V_max) and np.all(state.V_previous > 0)
    I1 = state.integral.copy()
    law.step(state, np.zeros(6), np.zeros(6), big, np.zeros(6), np.zeros(6))
    assert np.array_equal(state.integral, I1)             # held while saturated towards the error
    law.step(state, np.zeros(6), np.zeros(6), -big, np.zeros(6), np.zeros(6))
    assert np.allclose(state.integral, I1 - 0.01 * big)   # released when the error turns
    with pytest.raises(ValueError, match="Ki"):
        PIDGains(Kp=np.ones(6), Ki=-np.ones(6), Kd=np.ones(6))


def _pid_one_sample(plant, law, pose, z):
    """Simulated one-sample map of the PID loop: z = (q, qd, i, I_{k-1}, e_{k-1})."""
    from dfl.simulate import electric as el
    from dfl.simulate.bundles import integrator
    from dfl.simulate.engine import _plant_bundle

    n = plant.n
    state = law.new_state(np.concatenate([pose, np.zeros(n)]), np.zeros(n))
    state.integral = z[3 * n:4 * n].copy()
    state.e_previous = z[4 * n:].copy()
    so = law.step(state, z[:n], z[n:2 * n], pose, np.zeros(n), np.zeros(n))
    x = np.array(z[:3 * n])
    P = _plant_bundle(plant)
    E = el.electric_bundle(plant.motors, np.diag(plant.D(pose)))
    assert el.integrate_held_electric(0.0, law.Ts, el.electric_dynamics(P, E, np.ascontiguousarray(so.V_command)),
                                      integrator(x, 1e-13, 1e-15, 1e3, 1e4)) == 0
    return np.concatenate([x, state.integral, state.e_previous])


def test_pid_loop_matrix_is_the_jacobian_of_the_simulated_sample():
    from dfl.design.drive_loop import pid_loop_matrix

    plant0 = dfl.puma560()
    plant = plant0.with_motors(plant0.motors.replace(L=plant0.motors.R * 1e-3))
    pose = np.full(6, 0.7)
    g = pid_gains_from_model(plant0, lqr_gains(1e6, 1.0, 6), pose)
    law = DigitalPIDLaw(gains=g, Ts=0.01, model=plant0, gravity_ff=True)
    V0 = plant.voltage_from_u(plant.arm.gravity(pose))
    z0 = np.concatenate([pose, np.zeros(6), plant.motors.current(V0, np.zeros(6)), np.zeros(12)])
    h = np.concatenate([np.full(6, 1e-6), np.full(6, 1e-5), np.full(6, 1e-4), np.full(6, 1e-6), np.full(6, 1e-6)])
    J = np.column_stack([(_pid_one_sample(plant, law, pose, z0 + h[c] * e)
                          - _pid_one_sample(plant, law, pose, z0 - h[c] * e)) / (2 * h[c])
                         for c, e in enumerate(np.eye(30))])
    A = pid_loop_matrix(g, 0.01, plant, pose)
    assert A.shape == (30, 30)
    assert np.abs(J - A).max() < 1e-9 * np.abs(A).max()          # measured 2.4e-11
