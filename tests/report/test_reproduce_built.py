"""The helpers of ``dfl reproduce`` on synthetic runs and hand-built parts (no simulation): summary.json's
assembly, the hold pose, the run verdict's drive-loop evidence, ``write_run`` and the figure set."""

import dataclasses
import json
from types import SimpleNamespace

import numpy as np
import pytest
from synthetic_runs import make_run

from dfl.report import reproduce as rp
from dfl.simulate.verdict import classify_run
from dfl.study import builtin_study_path, load_study


@pytest.fixture(scope="module")
def study():
    return load_study(builtin_study_path("puma560"))


def test_jsonable():
    x = {1: np.float64(2.5), "a": (np.int64(3), np.bool_(True), [np.inf, -np.inf, np.nan, 1.0]),
         "arr": np.array([[1.5, np.nan]]), "s": "text", "n": None, "f": float("inf"), "b": False, "i": 7}
    out = rp._jsonable(x)
    assert out == {"1": 2.5, "a": [3, True, [None, None, None, 1.0]], "arr": [[1.5, None]], "s": "text",
                   "n": None, "f": None, "b": False, "i": 7}
    assert type(out["a"][0]) is int and type(out["a"][1]) is bool and type(out["1"]) is float
    json.dumps(out, allow_nan=False)


def test_summary_dict_assembly():
    runs = {"continuous": make_run(0.5, kind="continuous", n=2), "digital_tustin": make_run(0.3, error=0.002, n=2)}
    runs["digital_tustin"] = dataclasses.replace(runs["digital_tustin"],
                                                 metadata={**runs["digital_tustin"].metadata, "diverged": "at 0.2 s"})
    design = SimpleNamespace(to_dict=lambda: {"gains": {"Kp": np.array([1.0, 2.0])}})
    drive = (SimpleNamespace(to_dict=lambda: {"method": "tustin", "max_pole_magnitude": np.float64(1.05)}),)
    claims = (SimpleNamespace(to_dict=lambda: {"key": "c1", "verdict": "agrees"}),)
    verdict = classify_run(runs["digital_tustin"])
    sens = SimpleNamespace(to_list=lambda: [{"label": "x", "max_abs_error_rad": np.float64(0.5)}])
    s = rp._summary_dict(design, runs, claims, {"design": 0.25}, drive, sens, {"digital_tustin": verdict})
    assert s["units"] == {"angles": "rad", "time": "s", "voltage": "V", "torque": "N*m"}
    assert s["design"] == {"gains": {"Kp": [1.0, 2.0]}, "drive_stability": [{"method": "tustin",
                                                                             "max_pole_magnitude": 1.05}]}
    assert s["claims"] == [{"key": "c1", "verdict": "agrees"}] and s["timings_s"] == {"design": 0.25}
    assert s["sensitivity"] == [{"label": "x", "max_abs_error_rad": 0.5}]
    c, d = s["runs"]["continuous"], s["runs"]["digital_tustin"]
    assert c["kind"] == "continuous" and c["Ts_s"] is None and c["method"] is None
    assert c["duration_s"] == 0.5 and d["duration_s"] == 0.3 and d["Ts_s"] == 0.01 and d["method"] == "tustin"
    assert d["delay_samples"] == runs["digital_tustin"].delay_samples
    assert "diverged" not in c and d["diverged"] == "at 0.2 s"
    assert "verdict" not in c and d["verdict"] == verdict.verdict
    assert d["verdict_evidence"] == rp._jsonable(verdict.to_dict())
    assert d["max_abs_error_rad"] == pytest.approx([0.002, 0.002], abs=1e-15)
    s = rp._summary_dict(design, {}, (), {})
    assert s["sensitivity"] == [] and s["runs"] == {} and s["design"]["drive_stability"] == []
    result = rp.ReproduceResult(out_dir=None, design=design, runs=runs, claims=claims, timings_s={"t": 1.0},
                                drive=drive, sensitivity=sens, verdicts={"digital_tustin": verdict})
    assert result.summary_dict() == rp._summary_dict(design, runs, claims, {"t": 1.0}, drive, sens,
                                                     {"digital_tustin": verdict})


def test_hold_pose_is_the_desired_pose_at_the_end(study):
    T = study.simulation_options().duration_s
    q_d, _, _ = study.trajectory().evaluate(np.array([T]))
    np.testing.assert_array_equal(rp.hold_pose(study), q_d[0])
    q_early, _, _ = study.trajectory().evaluate(np.array([0.2 * T]))
    np.testing.assert_array_equal(rp.hold_pose(study, 0.2 * T), q_early[0])
    assert not np.allclose(q_early[0], q_d[0])              # the two times give different poses
    assert rp.hold_pose(study).shape == (6,)


def test_run_verdict_takes_the_drive_loop_at_the_last_time(study):
    from dfl.design.discretize import discretize_pd
    from dfl.design.drive_loop import analyze_drive_loop

    plant, traj = study.plant(), study.trajectory()
    ctrl = discretize_pd(study.gains(), 0.01, "backward")
    run = make_run(0.4, error=1e-3)
    pose = traj.evaluate(np.array([0.4]))[0][0]
    for velocity in ("sampled", "backward_difference"):
        ref = analyze_drive_loop(ctrl, plant, pose, delay_samples=run.delay_samples, velocity=velocity)
        v = rp.run_verdict(run, plant, controller=ctrl, trajectory=traj, velocity=velocity)
        assert v.spectral_radius == pytest.approx(float(ref.max_pole_magnitude), rel=1e-12)
        assert v == classify_run(run, spectral_radius=float(ref.max_pole_magnitude))
    rho_s = rp.run_verdict(run, plant, controller=ctrl, trajectory=traj).spectral_radius
    rho_b = rp.run_verdict(run, plant, controller=ctrl, trajectory=traj, velocity="backward_difference").spectral_radius
    assert rho_s != rho_b                                     # the velocity source is passed on
    # without a controller or trajectory, or for a continuous run: the time series alone
    assert rp.run_verdict(run, plant, controller=ctrl).spectral_radius is None
    assert rp.run_verdict(run, plant, trajectory=traj).spectral_radius is None
    assert rp.run_verdict(run, plant) == classify_run(run)
    cont = make_run(0.4, kind="continuous")
    assert rp.run_verdict(cont, plant, controller=ctrl, trajectory=traj) == classify_run(cont)


def test_run_verdict_of_a_failure(study, monkeypatch):
    from dfl.design import drive_loop
    from dfl.design.discretize import discretize_pd
    from dfl.simulate import SimulationDiverged
    from dfl.simulate.verdict import classify_failure

    plant, traj = study.plant(), study.trajectory()
    ctrl = discretize_pd(study.gains(), 0.01, "tustin")
    run = make_run(0.2)
    exc = SimulationDiverged("diverged", time=0.1, joint=2, reason="non-finite state")
    expected = classify_failure(exc)
    v = rp.run_verdict(None, plant, failure=exc)
    assert (v.verdict, v.reason, v.spectral_radius) == ("diverged", expected.reason, None)
    v = rp.run_verdict(run, plant, controller=ctrl, trajectory=traj, failure=exc)
    rho = rp.run_verdict(run, plant, controller=ctrl, trajectory=traj).spectral_radius
    assert (v.verdict, v.reason) == ("diverged", expected.reason) and v.spectral_radius == rho is not None
    # a singular linearization or a non-finite radius: no drive-loop evidence
    for bad in (np.inf, np.nan):
        monkeypatch.setattr(drive_loop, "analyze_drive_loop",
                            lambda *a, _b=bad, **k: SimpleNamespace(max_pole_magnitude=_b))
        assert rp.run_verdict(run, plant, controller=ctrl, trajectory=traj).spectral_radius is None

    def singular(*a, **k):
        raise np.linalg.LinAlgError("singular")

    monkeypatch.setattr(drive_loop, "analyze_drive_loop", singular)
    assert rp.run_verdict(run, plant, controller=ctrl, trajectory=traj) == classify_run(run)


def test_stage_reports_progress():
    seen = []
    rp._stage(lambda text, f: seen.append((text, f)), "design", 0.25)
    rp._stage(None, "nothing", 0.5)
    assert seen == [("design", 0.25)]


def test_write_run_files_and_summary(tmp_path, monkeypatch):
    titles = {}
    monkeypatch.setattr(rp.simfig, "save_figure",
                        lambda fig, path: (titles.__setitem__(path.name, fig.axes[0].get_title()),
                                           path.write_bytes(b"png")))
    run = make_run(0.3, error=0.002, n=2)
    files = rp.write_run(run, tmp_path / "a", V_max=[40.0, 40.0], extra={"x": np.float64(1.5)}, command="dfl x")
    assert files == ("load_torques.png", "motor_voltages.png", "output.png", "summary.json", "timeseries.csv",
                     "tracking_error.png")
    assert titles == {"tracking_error.png": "Tracking error, digital (tustin, Ts = 0.01 s)",
                      "output.png": "Output trajectory, digital (tustin, Ts = 0.01 s)",
                      "motor_voltages.png": "Motor voltages, digital (tustin, Ts = 0.01 s)",
                      "load_torques.png": "Load torques, digital (tustin, Ts = 0.01 s)"}
    s = json.loads((tmp_path / "a" / "summary.json").read_text())
    v = classify_run(run)
    assert s["run"]["verdict"] == v.verdict and s["run"]["verdict_evidence"] == rp._jsonable(v.to_dict())
    assert s["run"]["kind"] == "digital" and s["run"]["Ts_s"] == 0.01 and s["run"]["duration_s"] == 0.3
    assert s["run"]["method"] == "tustin" and s["run"]["max_abs_error_rad"] == pytest.approx([0.002, 0.002])
    assert s["options"] == {"x": 1.5} and s["units"]["torque"] == "N*m"
    assert (tmp_path / "a" / "timeseries.csv").read_text().startswith("t_s,")
    from dfl._io import read_manifest

    assert read_manifest(tmp_path / "a")["command"] == "dfl x"
    given = dataclasses.replace(v, verdict="diverged")
    rp.write_run(make_run(0.2, kind="continuous", n=2), tmp_path / "b", title="mine", verdict=given)
    assert titles["output.png"] == "Output trajectory, mine"
    s = json.loads((tmp_path / "b" / "summary.json").read_text())
    assert s["run"]["verdict"] == "diverged" and s["options"] == {}
    rp.write_run(make_run(0.2, kind="continuous", n=2), tmp_path / "c")
    assert titles["load_torques.png"] == "Load torques, continuous"
    (tmp_path / "d").mkdir()
    (tmp_path / "d" / "mine.txt").write_text("x")
    with pytest.raises(Exception):
        rp.write_run(run, tmp_path / "d")                     # a directory dfl did not write
    rp.write_run(run, tmp_path / "d", force=True)
    assert (tmp_path / "d" / "mine.txt").read_text() == "x" and (tmp_path / "d" / "summary.json").is_file()


def test_write_figures_set_and_titles(tmp_path, monkeypatch, study):
    from dfl.design import run_design

    saved = {}
    monkeypatch.setattr(rp.simfig, "save_figure", lambda fig, path: saved.__setitem__(path, fig))
    design = run_design()
    runs = {"continuous": make_run(0.5, kind="continuous"), "digital_tustin": make_run(0.5, error=1e-3),
            "digital_prewarp": make_run(0.5, error=1e-3, method="prewarp")}
    names = rp._write_figures(tmp_path, study, design, runs)
    assert names == [n for n in rp.FIGURE_FILES if n != "fig14_long_horizon.png" and n.startswith("fig")
                     and n != "fig15_inductance.png"][:len(names)]
    assert set(saved) == {tmp_path / n for n in names} and "fig14_long_horizon.png" not in names
    title = {p.name: f.axes[0].get_title() for p, f in saved.items()}
    assert title["fig07_output_digital.png"] == "Output trajectory, digital loop (Tustin, Ts = 0.01 s)"
    assert title["fig08_tracking_error_digital.png"] == "Tracking error, digital loop (Tustin, Ts = 0.01 s)"
    assert title["fig11_tracking_error_prewarp.png"] == \
        f"Tracking error, digital loop (prewarped Tustin, w = {design.spec.prewarp_rad_s:g} rad/s)"
    assert title["fig04_tracking_error_continuous.png"] == "Tracking error, continuous loop"
    assert title["fig09_motor_voltages.png"] == "Motor voltages, digital loop (Tustin)"
    t3 = saved[tmp_path / "fig03_desired_trajectory.png"].axes[0].get_lines()[0].get_xdata()
    np.testing.assert_allclose(t3, np.linspace(0.0, 0.5, 801), rtol=0, atol=1e-15)
    # the voltage limits of the plant on the voltage figure
    levels = sorted({abs(float(ln.get_ydata()[0])) for ln in saved[tmp_path / "fig09_motor_voltages.png"].axes[0]
                     .get_lines() if list(ln.get_xdata()) == [0, 1]})
    assert levels == sorted(set(np.asarray(study.plant().motors.V_max, float).tolist()))
    one_long = {**runs, "digital_tustin_long": make_run(1.0, error=1e-3)}      # both long runs or no fig14
    assert "fig14_long_horizon.png" not in rp._write_figures(tmp_path, study, design, one_long)
    runs |= {"digital_tustin_long": make_run(1.0, error=1e-3), "digital_prewarp_long": make_run(1.0, method="prewarp")}
    names = rp._write_figures(tmp_path, study, design, runs)
    assert names[-1] == "fig14_long_horizon.png"
    axes = saved[tmp_path / "fig14_long_horizon.png"].axes
    assert axes[0].get_title() == "Tustin, 1 s (dashed: the paper's 0.5 s)"
    assert [ax.get_title() for ax in axes if ax.get_title()][1] == "prewarped Tustin, 1 s (dashed: the paper's 0.5 s)"


def test_write_figures_only_and_skip_split_the_set(tmp_path, monkeypatch, study):
    # the forked process draws _FORKED_FIGURES, this one the others: together every figure, each once
    from dfl.design import run_design

    design = run_design()
    runs = {"continuous": make_run(0.5, kind="continuous"), "digital_tustin": make_run(0.5, error=1e-3),
            "digital_prewarp": make_run(0.5, error=1e-3, method="prewarp"),
            "digital_tustin_long": make_run(1.0, error=1e-3), "digital_prewarp_long": make_run(1.0, method="prewarp")}
    saved = []
    monkeypatch.setattr(rp.simfig, "save_figure", lambda fig, path: saved.append(path.name))
    every = rp._write_figures(tmp_path, study, design, runs)
    saved.clear()
    here = rp._write_figures(tmp_path, study, design, runs, skip=rp._FORKED_FIGURES)
    forked = rp._write_figures(tmp_path, study, design, runs, only=rp._FORKED_FIGURES)
    assert sorted(here + forked) == sorted(every) == sorted(saved) and set(forked) == set(rp._FORKED_FIGURES)


def test_forked_part_writes_every_time_series_then_its_figures(tmp_path, monkeypatch, study):
    # what the forked process writes: each run's CSV file (as the run writes it) and _FORKED_FIGURES
    from dfl.design import run_design
    from dfl.report import reproduce_figures as rf

    runs = {"continuous": make_run(0.5, kind="continuous"), "digital_tustin": make_run(0.5, error=1e-3),
            "digital_prewarp": make_run(0.5, error=1e-3, method="prewarp"),
            "digital_tustin_long": make_run(1.0, error=1e-3), "digital_prewarp_long": make_run(1.0, method="prewarp")}
    saved = []
    monkeypatch.setattr(rp.simfig, "save_figure", lambda fig, path: saved.append(path))
    (tmp_path / "alone").mkdir()
    names = rf._write_forked_part(tmp_path, study, run_design(), runs, ())
    assert names[:len(runs)] == [f"timeseries_{n}.csv" for n in runs]
    assert sorted(names[len(runs):]) == sorted(rf._FORKED_FIGURES)
    assert saved == [tmp_path / n for n in names[len(runs):]]
    for name, run in runs.items():
        run.to_csv(tmp_path / "alone" / "a.csv")
        assert (tmp_path / f"timeseries_{name}.csv").read_bytes() == (tmp_path / "alone" / "a.csv").read_bytes()
