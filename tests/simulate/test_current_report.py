"""dfl.simulate.sampled.current_report: the armature currents a run reports (peak, share beyond I_max)."""

import json

import numpy as np
import pytest

from dfl.design import discretize_pd
from dfl.simulate import simulate_digital
from dfl.simulate.sampled import current_report
from dfl.study import builtin_study_path, load_study


@pytest.fixture(scope="module")
def puma():
    study = load_study(builtin_study_path("puma560"))
    plant, model = study.simulation_plants()
    ctrl = discretize_pd(study.gains(), 0.01, method="backward")
    return study, plant, model, ctrl


def test_the_algebraic_current_is_the_one_that_makes_the_joint_torque(puma):
    # L = 0: i = (V - (kb/r) qd)/R. Independently, the motor torque at the joint is
    # (km/r) i = u - (kb km/(R r^2)) qd, with u = V km/(R r) the run's recorded torque command and
    # kb km/(R r^2) the back-EMF part of the reflected damping (reflected_damping - bm/r^2)
    study, plant, model, ctrl = puma
    run = simulate_digital(plant, ctrl, study.gains(), study.trajectory(), 0.3, controller_plant=model, output="dense")
    m = plant.motors
    rep = current_report(run, m.replace(I_max=np.full(6, 0.5)))
    torque = run.u - (m.reflected_damping - m.bm / m.r**2)[None, :] * run.qd
    i_from_torque = torque / (m.km / m.r)[None, :]
    np.testing.assert_allclose(rep["peak_current_A"], np.abs(i_from_torque).max(axis=0), rtol=1e-12)
    assert rep["current_source"] == "algebraic"
    np.testing.assert_array_equal(rep["over_I_max_fraction"], np.mean(np.abs(i_from_torque) > 0.5, axis=0))
    assert any(0 < f < 1 for f in rep["over_I_max_fraction"])   # a joint crosses the limit during the run
    assert current_report(run, m)["I_max_A"] is None and current_report(run, m)["over_I_max_fraction"] is None


def test_a_run_with_inductance_reports_its_state_currents(puma):
    study, plant, model, ctrl = puma
    m = plant.motors
    plant_L = plant.with_motors(m.replace(L=np.asarray(m.R) * 1e-3, I_max=np.full(6, 0.5)))
    run = simulate_digital(plant_L, ctrl, study.gains(), study.trajectory(), 0.3, controller_plant=model,
                           output="dense")
    rep = current_report(run, plant_L.motors)
    assert rep["current_source"] == "state"
    assert rep["peak_current_A"] == run.metadata["peak_current_A"]
    assert rep["over_I_max_fraction"] == run.metadata["over_I_max_fraction"]
    cur = np.asarray(run.metadata["current_A"])
    np.testing.assert_array_equal(rep["peak_current_A"], np.abs(cur).max(axis=0))


def test_dfl_simulate_prints_the_currents(tmp_path, capsys):
    from dfl.cli import main

    text = builtin_study_path("puma560").read_text().replace("L = 0.0", "L = 0.0\nI_max = 0.5")
    path = tmp_path / "imax.toml"
    path.write_text(text)
    assert main(["simulate", "--config", str(path), "--duration", "0.2", "--json"]) == 0
    cur = json.loads(capsys.readouterr().out)["currents"]
    assert cur["current_source"] == "algebraic" and cur["I_max_A"] == [0.5] * 6
    assert len(cur["peak_current_A"]) == 6 and all(0 <= f <= 1 for f in cur["over_I_max_fraction"])
    assert main(["simulate", "--config", str(path), "--duration", "0.2"]) == 0
    out = capsys.readouterr().out
    assert "peak armature current (algebraic), A:" in out and "beyond I_max (reported, not enforced):" in out
