"""The digital loop's dense output (interpolated, not stepped to), its friction-kink landing,
and the results at several horizons from one run (simulate_digital_horizons)."""

import numpy as np
import pytest
from scipy.integrate import solve_ivp

import dfl
from held_intervals import interval_errors
from dfl.design.discretize import discretize_pd
from dfl.simulate import SimulationDiverged, bundles, kernels, simulate_digital, simulate_digital_horizons

ARRAYS = ("t", "q", "qd", "qdd", "V", "u", "tau_l", "error", "saturated", "t_samples", "q_measured_samples",
          "qd_estimate_samples", "error_samples", "v_samples", "u_samples", "V_samples", "V_applied_samples",
          "saturated_samples")


@pytest.fixture(scope="module")
def friction_puma():
    return dfl.puma560(coulomb=True)      # asymmetric levels, tanh band 0.01 rad/s


@pytest.mark.parametrize("coulomb", [False, True])
def test_dense_output_leaves_the_steps_alone(puma, friction_puma, gains, tustin, paper_traj, coulomb):
    """The dense points are interpolated: the integration, hence every sample, is that of the
    run without them, to the last bit."""
    plant = friction_puma if coulomb else puma
    dense = simulate_digital(plant, tustin, gains, paper_traj, 0.5, output="dense", points_per_interval=7,
                             controller_plant=puma)
    samples = simulate_digital(plant, tustin, gains, paper_traj, 0.5, controller_plant=puma)
    np.testing.assert_array_equal(dense.q[::7], samples.q)
    np.testing.assert_array_equal(dense.qd[::7], samples.qd)
    np.testing.assert_array_equal(dense.V_samples, samples.V_samples)
    assert dense.metadata["n_steps"] == samples.metadata["n_steps"]
    assert dense.metadata["n_rejected_steps"] == samples.metadata["n_rejected_steps"]


@pytest.mark.parametrize("integrator", ["exponential", "dop853"])
def test_dense_points_against_a_tight_reference(puma, friction_puma, gains, paper_traj, integrator):
    """Each interval of a run with friction (Tustin at Ts = 0.01 s, held voltages up to the
    limits) integrated again by scipy's DOP853 at rtol = atol = 1e-13 from the run's own state at
    the sample, with the run's voltage: the interpolated points agree to the step's accuracy
    (measured 2e-13 rad, 3e-11 rad/s; the tolerances promise ~1e-10 rad)."""
    ctrl = discretize_pd(gains, 0.01, "tustin")
    N = 5
    r = simulate_digital(friction_puma, ctrl, gains, paper_traj, 0.3, output="dense", points_per_interval=N,
                         controller_plant=puma, integrator=integrator)
    dq, dqd = interval_errors(r, friction_puma, N, range(r.t_samples.size), method="DOP853", rtol=1e-13, atol=1e-13)
    assert dq <= 1e-11 and dqd <= 1e-9


def test_velocity_reversals_through_the_friction_kink(friction_puma):
    """Every joint reverses within one held-voltage interval, through the slope jump of the
    asymmetric friction at qd = 0: the steps land on each crossing instead of being rejected
    down to it (measured 25-27 rejected steps, those left entering the tanh bands; 68-70
    without the landing), and the state agrees with scipy's DOP853 at rtol = atol = 1e-13."""
    P = bundles.plant_bundle(friction_puma)
    assert np.all(P.coulomb_pos != -P.coulomb_neg) and P.coulomb_band > 0
    x0 = np.concatenate([np.full(6, 0.1), np.full(6, 0.4)])
    V = np.array([-40.0, -40.0, -40.0, -20.0, -20.0, -20.0])
    ref = solve_ivp(lambda _, y: friction_puma.state_derivative(y, V), (0.0, 0.02), x0, method="DOP853",
                    rtol=1e-13, atol=1e-13).y[:, -1]
    assert np.all(ref[6:] < 0)                 # every joint reversed
    for use_if in (False, True):
        it = bundles.integrator(x0.copy(), 1e-10, 1e-12)
        st = kernels.integrate_held(0.0, 0.02, bundles.Dynamics(P, V, bundles.scratch(6)), it,
                                    bundles.exponential_integrator(6, use_if))
        assert st == 0
        assert np.abs(it.x[:6] - ref[:6]).max() <= 1e-11 and np.abs(it.x[6:] - ref[6:]).max() <= 1e-9
        assert it.counters[2] <= 30, it.counters


def _assert_same_run(a, b):
    for name in ARRAYS:
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name), err_msg=name)
    for key in ("n_samples", "n_steps", "n_rejected_steps", "n_rhs_evaluations"):
        assert a.metadata[key] == b.metadata[key], key


@pytest.mark.parametrize("coulomb", [False, True])
def test_horizons_equal_separate_runs(puma, friction_puma, gains, tustin, paper_traj, coulomb):
    """A run's first samples are those of a shorter run to the last bit (every interval is Ts,
    the last one too): the results at 0.2 s and 0.6 s read off one run equal the separate runs,
    and 0.335 s (not a sample instant) is run on its own."""
    plant = friction_puma if coulomb else puma
    kw = dict(output="dense", points_per_interval=3, controller_plant=puma, delay_samples=1)
    durations = (0.6, 0.2, 0.335)
    outcomes = simulate_digital_horizons(plant, tustin, gains, paper_traj, durations, **kw)
    for T, r in zip(durations, outcomes):
        _assert_same_run(r, simulate_digital(plant, tustin, gains, paper_traj, T, **kw))
        assert r.t[-1] == T


def test_horizons_of_a_diverging_run(puma, gains, paper_traj):
    """Tustin at Ts = 0.05 s without saturation blows up within 2 s: the 0.1 s horizon is a result,
    the 2 s one the same SimulationDiverged (message, time, partial result) as the run alone."""
    ctrl = discretize_pd(gains, 0.05, "tustin")
    short, long = simulate_digital_horizons(puma, ctrl, gains, paper_traj, (0.1, 2.0), saturate=False)
    _assert_same_run(short, simulate_digital(puma, ctrl, gains, paper_traj, 0.1, saturate=False))
    with pytest.raises(SimulationDiverged) as info:
        simulate_digital(puma, ctrl, gains, paper_traj, 2.0, saturate=False)
    assert isinstance(long, SimulationDiverged)
    assert str(long) == str(info.value) and long.time == info.value.time and long.joint == info.value.joint
    _assert_same_run(long.partial_result, info.value.partial_result)


def test_horizons_input_errors(puma, gains, tustin, paper_traj):
    with pytest.raises(ValueError, match="durations must not be empty"):
        simulate_digital_horizons(puma, tustin, gains, paper_traj, ())
    with pytest.raises(ValueError, match="durations"):
        simulate_digital_horizons(puma, tustin, gains, paper_traj, (0.1, -1.0))
