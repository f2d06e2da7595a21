"""dfl sweep on motors with armature inductance (``[motors] L > 0``): the batch runs the loop
``dfl simulate`` runs for them (``dfl.simulate.electric.digital_run_electric``, state
``(q, qd, i)``), with each run's mismatched motor constants, the currents started as there and
every carried buffer reset. A row equals ``Study.simulate_digital`` of its values, any chunking
gives the same table, the drive-loop radius is the one with the currents as states, and the
loop is called with the API's argument types (one compiled specialization)."""

import numpy as np
import pandas as pd
import pytest
from sweep_studies import TypeSpy, sweep_study

from dfl.design.drive_loop import analyze_drive_loop
from dfl.models.plant import Plant
from dfl.report.reproduce import hold_pose
from dfl.simulate import electric
from dfl.simulate.verdict import classify_run
from dfl.sweep import batch, plan_sweep, run_sweep
from dfl.sweep.runner import sweep_context
from dfl.sweep.spec import apply_overrides, build_study, study_data

#: The PUMA 560's assumed inductance (docs/puma560-inductance.md: L/R about 1 ms).
L_H = "L = [2.1e-3, 2.1e-3, 2.1e-3, 4.0e-3, 4.0e-3, 4.0e-3]"
#: A payload and a km / R mismatch, with and without a computation delay: 2 grid points x 2 draws.
SWEEP_L = ('[sweep]\nseed = 5\nruns = 2\n[sweep.grid]\n"simulation.delay_samples" = [0, 1]\n'
           '[sweep.random]\n"simulation.mismatch.payload_kg" = { uniform = [0.0, 5.0] }\n'
           '"simulation.mismatch.km_scale" = { uniform = [0.8, 1.2] }\n'
           '"simulation.mismatch.R_scale" = { uniform = [0.8, 1.2] }\n')
METRIC_NAMES = ("max_abs_error_rad", "rms_error_rad", "max_abs_voltage_V", "saturated_fraction")


@pytest.fixture(scope="module")
def study_L():
    return sweep_study(SWEEP_L, duration_s=0.5, replace=[("L = 0.0", L_H)])


@pytest.fixture(scope="module")
def table_L(study_L, tmp_path_factory):
    return run_sweep(study_L, tmp_path_factory.mktemp("L") / "out", batch_runs=4, figures=False).table()


def test_a_study_with_inductance_is_planned(study_L):
    # the refusal is gone: a study with L > 0 and a grid over motors.L are planned
    assert study_L.motors().has_inductance
    assert plan_sweep(study_L).total == 4
    swept = sweep_study('[sweep]\n[sweep.grid]\n"motors.L" = [0.0, 1e-3]\n')
    assert plan_sweep(swept).total == 2


def test_rows_equal_the_api_runs_with_inductance(study_L, table_L):
    plan = plan_sweep(study_L)
    assert set(table_L["status"]) == {"ok"}
    radii = []
    for run in range(plan.total):
        row = table_L.iloc[run]
        _, values = plan.values(run)
        assert values["simulation.mismatch.payload_kg"] > 0 and values["simulation.mismatch.km_scale"] != 1.0
        study = build_study(apply_overrides(study_data(study_L), values), study_L.base_dir, "api")
        api = study.simulate_digital(rtol=plan.rtol, atol=plan.atol)
        assert "current_A" in api.metadata               # the API ran the currents as states
        s = api.summary()
        for name in METRIC_NAMES:
            per_joint = getattr(s, name)
            assert row[name] == pytest.approx(per_joint.max(), rel=1e-12, abs=1e-15)
            assert [row[f"{name}[{j}]"] for j in range(6)] == pytest.approx(list(per_joint), rel=1e-12, abs=1e-15)
        opts = study.simulation_options()
        plant, model = study.simulation_plants()
        assert plant.motors.has_inductance and plant is not model
        ctrl = opts.controller(study.gains())
        kw = {"delay_samples": opts.delay_samples, "velocity": opts.velocity}
        rho = analyze_drive_loop(ctrl, plant, hold_pose(study), controller_plant=model, **kw).max_pole_magnitude
        assert row["spectral_radius"] == pytest.approx(rho, rel=1e-12)
        # the radius uses the currents: that of the same plant with L = 0 is another number
        rigid = Plant(plant.arm, plant.motors.replace(L=np.zeros(6)), name="L = 0")
        rho0 = analyze_drive_loop(ctrl, rigid, hold_pose(study), controller_plant=model, **kw).max_pole_magnitude
        assert abs(rho0 - rho) > 1e-3
        v = classify_run(api, spectral_radius=rho)
        assert (row["verdict"], row["time_series_verdict"]) == (v.verdict, v.time_series_verdict)
        assert row["agrees_with_drive_loop"] == v.agrees_with_drive_loop
        assert row["meets_spec"] == (row["max_abs_error_rad"] <= 0.008 and v.verdict in ("converged", "bounded"))
        radii.append(rho)
    assert len(set(radii)) == len(radii)


def test_inductance_changes_the_rows(table_L, tmp_path):
    # the same sweep on the paper's motors (L = 0) gives other errors: the inductance is simulated
    rigid = run_sweep(sweep_study(SWEEP_L, duration_s=0.5), tmp_path / "out", batch_runs=4, figures=False).table()
    err = table_L["max_abs_error_rad"].to_numpy()
    assert np.all(np.abs(rigid["max_abs_error_rad"].to_numpy() - err) > 1e-3 * err)


def test_table_is_bit_identical_for_any_chunking_with_inductance(study_L, table_L, tmp_path):
    for size in (1, 3):
        other = run_sweep(study_L, tmp_path / f"b{size}", batch_runs=size, figures=False).table()
        pd.testing.assert_frame_equal(table_L, other, check_exact=True)


def test_a_run_does_not_depend_on_the_runs_before_it_with_inductance(study_L):
    plan = plan_sweep(study_L)
    ctx = sweep_context(study_L, plan)
    batch.clear_cache()
    runs = [r for r in range(plan.total) if plan.values(r)[1]["simulation.delay_samples"] == 1]
    rows = {}
    for r in runs:                                   # each alone
        rows[r] = batch.run_batch(ctx, r, r + 1).to_pandas()
    # then the whole grid point in one batch, after the other one's runs filled the buffers
    together = batch.run_batch(ctx, 0, plan.total).to_pandas()
    for r in runs:
        pd.testing.assert_frame_equal(rows[r].reset_index(drop=True),
                                      together.iloc[[r]].reset_index(drop=True), check_exact=True)


def test_the_sweep_calls_the_electric_loop_with_the_types_of_study_simulate_digital(study_L, monkeypatch):
    spy = TypeSpy(monkeypatch, electric, "digital_run_electric")
    types = spy.types
    plan = plan_sweep(study_L)
    _, values = plan.values(0)
    api = build_study(apply_overrides(study_data(study_L), values), study_L.base_dir, "api")
    api.simulate_digital(rtol=plan.rtol, atol=plan.atol)
    spy.caller = "sweep"
    batch.clear_cache()
    table = batch.run_batch(sweep_context(study_L, plan), 0, 2).to_pandas()
    assert set(table["status"]) == {"ok"}
    assert len(types["api"]) == 1 and types["sweep"] == types["api"]


def test_cli_sweeps_a_study_with_inductance(tmp_path, capsys):
    # was refused (exit status 2, "motors.L: the study gives the motors an armature inductance")
    from sweep_studies import PUMA

    from dfl.cli import main

    path = tmp_path / "study.toml"
    path.write_text(PUMA.read_text().replace("duration_s = 2.0", "duration_s = 0.5", 1).replace("L = 0.0", L_H)
                    + SWEEP_L)
    out = tmp_path / "out"
    assert main(["sweep", str(path), "--out", str(out), "--workers", "0", "--runs", "1", "--quiet"]) == 0
    table = pd.read_parquet(out / "runs.parquet")
    assert len(table) == 2 and set(table["status"]) == {"ok"}
