"""Dense output without the accelerations (``simulate_digital(..., record_acceleration=False)``):
the same run to the last bit, ``qdd`` (and what comes from it) NaN inside the sample intervals."""

import numpy as np
import pytest

import dfl
from dfl.design.discretize import discretize_pd
from dfl.simulate import SimulationDiverged, simulate_digital, simulate_digital_horizons
from dfl.simulate.runs import interior_points

#: What the skipped evaluations must leave alone, bit for bit.
SAME = ("t", "q", "qd", "V", "u", "error", "saturated", "t_samples", "q_measured_samples", "qd_estimate_samples",
        "error_samples", "compensator_output_samples", "v_samples", "u_samples", "V_command_samples", "V_samples",
        "V_applied_samples", "saturated_samples")
N = 5


@pytest.fixture(scope="module")
def friction_puma():
    return dfl.puma560(coulomb=True)      # asymmetric levels, tanh band 0.01 rad/s


def _assert_same_but_qdd(full, bare, N):
    """``bare`` is ``full`` with qdd (and tau_l) NaN at the interior points and one evaluation fewer for each."""
    for name in SAME:
        np.testing.assert_array_equal(getattr(bare, name), getattr(full, name), err_msg=name)
    inside = interior_points(full.t.size, N)
    assert inside.sum() == (full.t.size - 1) // N * (N - 1)
    assert np.isnan(bare.qdd[inside]).all() and np.isnan(bare.tau_l[inside]).all()
    np.testing.assert_array_equal(bare.qdd[~inside], full.qdd[~inside])
    np.testing.assert_array_equal(bare.tau_l[~inside], full.tau_l[~inside])
    assert np.isfinite(full.qdd).all()
    for key in ("n_steps", "n_rejected_steps"):
        assert bare.metadata[key] == full.metadata[key], key
    if full.metadata["n_rhs_evaluations"] is not None and full.metadata["backend"] == "compiled":
        # one right-hand-side evaluation per interior point is all that is saved
        assert full.metadata["n_rhs_evaluations"] - bare.metadata["n_rhs_evaluations"] == inside.sum()
    assert bare.metadata["record_acceleration"] is False and full.metadata["record_acceleration"] is True
    s_full, s_bare = full.summary(), bare.summary()
    for name in ("max_abs_error_rad", "rms_error_rad", "max_abs_voltage_V", "saturated_fraction"):
        np.testing.assert_array_equal(getattr(s_bare, name), getattr(s_full, name), err_msg=name)
    assert np.isnan(s_bare.max_abs_load_torque_Nm).all()      # never a max over the sample instants alone


CASES = {
    "tustin": dict(method="tustin"),
    "backward": dict(method="backward"),
    "delay": dict(method="tustin", delay_samples=1),
    "quantization": dict(method="tustin", encoder_counts=2000.0, velocity="backward_difference"),
    "coulomb_mismatch": dict(method="tustin", coulomb=True),
}


@pytest.mark.parametrize("integrator", ["exponential", "dop853"])
@pytest.mark.parametrize("case", list(CASES))
def test_without_the_accelerations_the_run_is_the_same(puma, friction_puma, gains, paper_traj, case, integrator):
    kw = dict(CASES[case])
    ctrl = discretize_pd(gains, 0.01, kw.pop("method"))
    plant = friction_puma if kw.pop("coulomb", False) else puma
    runs = [simulate_digital(plant, ctrl, gains, paper_traj, 0.4, output="dense", points_per_interval=N,
                             controller_plant=puma, integrator=integrator, record_acceleration=record, **kw)
            for record in (True, False)]
    _assert_same_but_qdd(*runs, N)


def test_horizons_and_the_reference_backend(puma, gains, tustin, paper_traj):
    """The horizons of one run (the shorter one's end point is a sample instant: its qdd is kept),
    and the reference backend, which skips the same points."""
    kw = dict(output="dense", points_per_interval=N)
    full = simulate_digital_horizons(puma, tustin, gains, paper_traj, (0.2, 0.3), **kw)
    bare = simulate_digital_horizons(puma, tustin, gains, paper_traj, (0.2, 0.3), record_acceleration=False, **kw)
    for a, b in zip(full, bare):
        _assert_same_but_qdd(a, b, N)
    ref = [simulate_digital(puma, tustin, gains, paper_traj, 0.05, backend="reference", record_acceleration=r, **kw)
           for r in (True, False)]
    _assert_same_but_qdd(*ref, N)


def test_a_diverging_run_diverges_the_same(puma, gains, paper_traj):
    """Tustin at Ts = 0.05 s without saturation blows up within 2 s: the same time, joint,
    message and partial result (but its qdd) with or without the accelerations."""
    ctrl = discretize_pd(gains, 0.05, "tustin")
    errors = []
    for record in (True, False):
        with pytest.raises(SimulationDiverged) as info:
            simulate_digital(puma, ctrl, gains, paper_traj, 2.0, saturate=False, output="dense",
                             points_per_interval=N, record_acceleration=record)
        errors.append(info.value)
    full, bare = errors
    assert (str(bare), bare.time, bare.joint) == (str(full), full.time, full.joint)
    a, b = full.partial_result, bare.partial_result
    for name in SAME:
        np.testing.assert_array_equal(getattr(b, name), getattr(a, name), err_msg=name)
    inside = interior_points(a.t.size, N)
    assert inside.any() and np.isnan(b.qdd[inside]).all()
    np.testing.assert_array_equal(b.qdd[~inside], a.qdd[~inside])


def test_record_acceleration_must_be_a_bool(puma, gains, tustin, paper_traj):
    with pytest.raises(ValueError, match="record_acceleration must be True or False"):
        simulate_digital(puma, tustin, gains, paper_traj, 0.1, output="dense", record_acceleration=0)


@pytest.mark.parametrize("backend", ["compiled", "reference"])
def test_with_inductance(puma, gains, tustin, paper_traj, backend):
    """Motors with an armature inductance (electrical time constant 1 ms): their loops record qdd
    at every point at no extra cost, and leave it NaN inside the intervals all the same."""
    plant = puma.with_motors(puma.motors.replace(L=puma.motors.R * 1e-3))
    runs = [simulate_digital(plant, tustin, gains, paper_traj, 0.03, output="dense", points_per_interval=N,
                             controller_plant=puma, backend=backend, record_acceleration=r) for r in (True, False)]
    full, bare = runs
    for name in SAME:
        np.testing.assert_array_equal(getattr(bare, name), getattr(full, name), err_msg=name)
    np.testing.assert_array_equal(bare.metadata["current_A"], full.metadata["current_A"])
    inside = interior_points(full.t.size, N)
    assert np.isfinite(full.qdd).all() and np.isnan(bare.qdd[inside]).all() and np.isnan(bare.tau_l[inside]).all()
    np.testing.assert_array_equal(bare.qdd[~inside], full.qdd[~inside])
    np.testing.assert_array_equal(bare.tau_l[~inside], full.tau_l[~inside])
    assert bare.metadata["record_acceleration"] is False and full.metadata["record_acceleration"] is True


def test_simulate_sampled_without_inductance(puma, tustin, paper_traj):
    """The loop of any sampled law, on the rigid plant: qdd evaluated (pinocchio) at the sample
    instants only; everything else the same."""
    from dfl.control.laws import DigitalComputedTorqueLaw
    from dfl.simulate import simulate_sampled

    law = DigitalComputedTorqueLaw(controller=tustin, model=puma)
    full, bare = (simulate_sampled(puma, law, paper_traj, 0.03, points_per_interval=N, record_acceleration=r)
                  for r in (True, False))
    for name in SAME:
        np.testing.assert_array_equal(getattr(bare, name), getattr(full, name), err_msg=name)
    inside = interior_points(full.t.size, N)
    assert np.isfinite(full.qdd).all() and np.isnan(bare.qdd[inside]).all() and np.isnan(bare.tau_l[inside]).all()
    np.testing.assert_array_equal(bare.qdd[~inside], full.qdd[~inside])
    assert bare.metadata["record_acceleration"] is False
