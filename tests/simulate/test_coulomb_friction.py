"""The digital loop's integrator through Coulomb friction (``level(qd) tanh(qd / band)``, levels
that differ by direction: a slope jump at ``qd = 0`` that the steps land on), against
independent computations: one joint sticking and slipping under held voltages, and the PUMA 560
in the Tustin loop's Coulomb limit cycle, where every joint's velocity crosses the band in every
sample interval (docs/simulation.md, "Coulomb friction: cost of the limit-cycle runs")."""

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from dfl.models.motors import Motors
from held_intervals import interval_errors
from dfl.models.plant import Plant
from dfl.simulate import bundles, kernels
from dfl.simulate.engine import double_integrator_plant

BAND = 0.01                  # rad/s, the studies' band
LEVEL_POS, LEVEL_NEG = 1.0, -1.5
DAMPING = 0.5                # N m s/rad
TS = 0.02                    # s, held interval
#: held voltages (V = N m here): creep at qd = band atanh(0.5), slip, reverse through the kink,
#: reverse again and stick at band atanh(0.8) (below the 1 N m breakaway), then come to rest
VOLTAGES = (0.5, 0.5, 3.0, 3.0, -3.0, -3.0, -3.0, 0.8, 0.8, 0.8, 0.0, 0.0)


def _one_joint_plant():
    """One joint with D = 1 kg m^2, Dm = 0.5 N m s/rad, gain 1, Coulomb 1 / -1.5 N m, no gravity."""
    arm = double_integrator_plant(1).arm
    motors = Motors.uniform(1, Jm=1.0, bm=DAMPING, kb=0.0, km=1.0, R=1.0, r=1.0, V_max=1e9,
                            coulomb_pos=LEVEL_POS, coulomb_neg=LEVEL_NEG)
    return Plant(arm, motors, coulomb_velocity_band=BAND)


def _scalar_reference(x0, V, t_span):
    """``q' = w``, ``w' = V - Dm w - level(w) tanh(w / band)`` by Radau at rtol 1e-12, restarted at
    every zero of ``w`` (the slope jump), written here from the model's definition alone."""
    def rhs(_, y):
        w = y[1]
        level = LEVEL_POS if w >= 0.0 else -LEVEL_NEG
        return [w, V - DAMPING * w - level * np.tanh(w / BAND)]

    def crossing(_, y):
        return y[1]
    crossing.terminal = True
    t0, t1 = t_span
    y = np.array(x0, dtype=float)
    while True:
        sol = solve_ivp(rhs, (t0, t1), y, method="Radau", rtol=1e-12, atol=1e-15, events=crossing)
        y = sol.y[:, -1].copy()
        if sol.status != 1 or sol.t[-1] >= t1:
            return y
        # from the zero on, step a hair past it so that the event does not fire again at t0
        t0 = sol.t[-1]
        y[1] = 0.0
        nudge = solve_ivp(rhs, (t0, min(t1, t0 + 1e-9)), y, method="Radau", rtol=1e-13, atol=1e-18)
        t0, y = nudge.t[-1], nudge.y[:, -1].copy()
        if t0 >= t1:
            return y


@pytest.mark.parametrize("integrator", ["exponential", "dop853"])
def test_one_joint_sticks_and_slips_as_the_scalar_model(integrator):
    """The compiled integrator (held voltages, restarts at the samples as in the digital loop)
    against the scalar equation integrated by Radau with restarts at the slope jump. Creep in
    the band (where the friction acts as a 100-150 1/s damping), two reversals through the
    asymmetric kink, sticking below breakaway. Measured 2.6e-14 rad, 6.6e-13 rad/s (both
    integrators); with the positive level in both directions the joint ends 1.3e-3 rad away."""
    P = bundles.plant_bundle(_one_joint_plant())
    x = np.zeros(2)
    it = bundles.integrator(x, 1e-10, 1e-12)
    IF = bundles.exponential_integrator(1, integrator == "exponential")
    S = bundles.scratch(1)
    ref = np.zeros(2)
    worst_q = worst_qd = 0.0
    signs = []
    for k, V in enumerate(VOLTAGES):
        t0 = k * TS
        status = kernels.integrate_held(t0, t0 + TS, bundles.Dynamics(P, np.array([V]), S), it, IF)
        assert status == 0
        ref = _scalar_reference(ref, V, (t0, t0 + TS))
        worst_q = max(worst_q, abs(x[0] - ref[0]))
        worst_qd = max(worst_qd, abs(x[1] - ref[1]))
        signs.append(np.sign(ref[1]))
    # the scenario does what it says: creeping in the band, slipping, two reversals, sticking
    assert 0.0 < x[1] < BAND
    assert np.count_nonzero(np.diff(signs)) == 2
    assert worst_q <= 1e-13 and worst_qd <= 3e-12


def test_limit_cycle_intervals_against_lsoda():
    """The puma560 study with Coulomb friction in the true plant only, Tustin design, delay 0 (a
    cell of ``dfl reproduce``'s perturbation table): from ~2 s on a limit cycle at +-40 V in
    which every joint's velocity crosses the band and the slope jump once per 10 ms interval
    (docs/simulation.md: ~84 step tries per interval). Ten such intervals of the run, each
    integrated again by scipy's LSODA (another method family, no kink landing) at rtol 1e-12
    from the run's state at the sample with the run's voltage, agree at the interpolated
    points: measured 1.0e-13 rad, 1.9e-11 rad/s (Radau and DOP853 at rtol 1e-12, 1e-13 agree
    with the run as closely; the run's tolerances are rtol 1e-10, atol 1e-12; without the kink
    landing the run is off by ~6e-10 rad/s)."""
    from dfl.study import builtin_study_path, load_study
    from dfl.sweep.points import point_study, points_context

    study = load_study(builtin_study_path("puma560"))
    cell = point_study(points_context(study, [{"simulation.mismatch.coulomb": True}], [(3.1,)]), 0)
    N = 5
    r = cell.simulate_digital(duration=3.1, output="dense", points_per_interval=N)
    plant, _ = cell.simulation_plants()
    for k in range(300, 310):
        # the limit cycle: every joint reverses in the interval, every voltage at the limit
        assert np.all(np.sign(r.qd[(k + 1) * N]) != np.sign(r.qd[k * N]))
        assert np.all(np.abs(r.V_applied_samples[k]) == 40.0)
    dq, dqd = interval_errors(r, plant, N, range(300, 310), method="LSODA", rtol=1e-12, atol=1e-14)
    assert dq <= 3e-13 and dqd <= 6e-11
