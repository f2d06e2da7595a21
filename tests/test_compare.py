"""dfl compare: the engine's jobs, the input checks (nothing written on bad input), the outputs."""

from __future__ import annotations

import json
import pickle
from pathlib import Path

import numpy as np
import pytest

from dfl.cli import main
from dfl.compare import (
    check_compare_inputs,
    default_move_times,
    make_jobs,
    run_job,
    scaled_trajectory,
    velocity_limits,
)
from dfl.compare.report import findings
from dfl.study import builtin_study_path, load_study, parse_study

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def study():
    return load_study(builtin_study_path("puma560"))


def test_velocity_limits_are_the_no_load_speeds(study):
    m = study.plant().motors
    lim = velocity_limits(m)
    assert lim == pytest.approx(m.V_max * m.r / m.kb, rel=1e-15)
    times = default_move_times(study)
    assert times == sorted(times, reverse=True) and len(times) == 5
    check_compare_inputs(study, ["pid"], times)          # the defaults pass their own check


def test_bad_inputs_name_the_option_and_write_nothing(tmp_path, capsys):
    out = tmp_path / "out"
    cases = [(["--controllers", "pid,fl_foo"], "--controllers: unknown controller 'fl_foo'"),
             (["--controllers", "pid,pid"], "listed twice"),
             (["--move-times", "1,0"], "--move-times: every move time must be a number > 0 s"),
             (["--move-times", "1,-2"], "> 0 s"),
             (["--move-times", "1,abc"], "'abc' is not a number"),
             (["--move-times", "0.25"], "joint 2 reach 5.25 rad/s, beyond its velocity limit 1.627 rad/s"),
             (["--compensate-inductance"], "needs motors.L > 0")]
    for extra, msg in cases:
        assert main(["compare", "--out", str(out), *extra]) == 2
        assert msg in capsys.readouterr().err
        assert not out.exists()
    assert list(tmp_path.iterdir()) == []


def test_bad_inductance_in_the_study_is_refused_before_work(tmp_path, capsys):
    text = builtin_study_path("puma560").read_text()
    bad = tmp_path / "bad.toml"
    assert "\nL = 0.0\n" in text
    bad.write_text(text.replace("\nL = 0.0\n", "\nL = -1e-3\n", 1))
    out = tmp_path / "out"
    assert main(["compare", str(bad), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "motors.L" in err and ">= 0" in err
    bad.write_text(text.replace("\nL = 0.0\n", "\nL = 0.0\nI_max = 0\n", 1))
    assert main(["compare", str(bad), "--out", str(out)]) == 2
    assert "motors.I_max" in capsys.readouterr().err
    assert not out.exists()


def test_out_dir_with_foreign_files_is_refused(tmp_path, capsys):
    out = tmp_path / "mine"
    out.mkdir()
    (out / "notes.txt").write_text("keep me")
    assert main(["compare", "--controllers", "pid", "--move-times", "2", "--out", str(out)]) == 2
    assert "did not write" in capsys.readouterr().err
    assert (out / "notes.txt").read_text() == "keep me"


def test_jobs_are_picklable_and_independent(study):
    spec = check_compare_inputs(study, ["pid", "fl_backward"], [2.0, 1.2])
    jobs = make_jobs(study, spec)
    assert [(j.controller, j.move_time_s) for j in jobs] == [("pid", 2.0), ("pid", 1.2), ("fl_backward", 2.0),
                                                           ("fl_backward", 1.2)]
    again = pickle.loads(pickle.dumps(jobs[3]))
    a, b = run_job(jobs[3]), run_job(again)
    assert np.array_equal(a.max_error_rad, b.max_error_rad)
    assert pickle.loads(pickle.dumps(a)).verdict == a.verdict
    # the digital FL job is the study's digital loop on the quintic of that move time
    from dfl.design.discretize import discretize_pd
    from dfl.simulate import simulate_digital

    ctrl = discretize_pd(study.gains(), study.sampling_period(), "backward")
    ref = simulate_digital(study.plant(), ctrl, study.gains(), scaled_trajectory(study, 1.2), a.duration_s)
    assert a.max_error_rad == pytest.approx(ref.summary().max_abs_error_rad, rel=1e-12)


def test_via_point_motion_is_time_scaled(tmp_path):
    text = builtin_study_path("puma560").read_text()
    text = text.replace('kind = "quintic"\nq_start_rad = 0.0\nq_end_rad = 0.7\nmove_time_s = 1.0\n',
                        'kind = "via_points"\npoints_rad = [0.0, 0.4, 0.7]\ndurations_s = [0.6, 0.6]\n')
    s = parse_study(text)
    tr0 = s.trajectory()
    tr = scaled_trajectory(s, 2.4)                       # twice as slow
    t = np.linspace(0, 1.2, 13)
    q0, qd0, qdd0 = tr0.evaluate(t)
    q, qd, qdd = tr.evaluate(2 * t)
    assert np.abs(q - q0).max() < 1e-14
    assert np.abs(qd - qd0 / 2).max() < 1e-13 and np.abs(qdd - qdd0 / 4).max() < 1e-12


def test_cli_json_and_report(tmp_path, capsys):
    out = tmp_path / "cmp"
    assert main(["compare", "--controllers", "pid_gravity,fl_backward", "--move-times", "2,0.85", "--out", str(out),
                 "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert {r["controller"] for r in data["runs"]} == {"pid_gravity", "fl_backward"}
    assert len(data["runs"][0]["gains"]["Kp_V_per_rad"]) == 6
    assert data["findings"]["both_saturate_s"] == [0.85]
    assert sorted(p.name for p in out.iterdir()) == [".dfl-manifest.json", "compare.json", "fig_error_vs_speed.png",
                                                      "fig_fastest_error.png", "fig_fastest_voltage.png", "report.html",
                                                      "report.md", "table.csv"]
    report = (out / "report.md").read_text()
    assert "declares no winner" in report and "Kp (V/rad)" in report
    # a second run may replace the directory dfl compare wrote
    assert main(["compare", "--controllers", "pid", "--move-times", "2", "--out", str(out)]) == 0
    assert "pid vs" not in capsys.readouterr().out


def _job_result(c, T, err, sat, verdict=None):
    """A synthetic JobResult of controller c at move time T: peak speed 1/T rad/s, max error err on both
    joints, saturated fraction sat (verdict: ``verdict``, by default saturating if sat > 0, else bounded)."""
    from dfl.compare.engine import JobResult

    if verdict is None:
        verdict = "bounded" if not sat else "saturating"
    return JobResult(c, T, T + 1, np.full(2, 1.0 / T), np.full(2, err), np.full(2, err), np.full(2, 10.0),
                     np.full(2, sat), None, verdict, "", None)


def test_findings_on_synthetic_runs():
    jr = _job_result
    res = [jr("pid", 2.0, 0.01, 0), jr("pid", 1.0, 0.08, 0), jr("pid", 0.5, 0.5, 0.2),
           jr("fl_backward", 2.0, 0.001, 0), jr("fl_backward", 1.0, 0.004, 0), jr("fl_backward", 0.5, 0.2, 0.1)]
    f = findings(res)
    assert f["growth_exponent"]["pid"] == pytest.approx(3.0, rel=1e-12)
    assert f["growth_exponent"]["fl_backward"] == pytest.approx(2.0, rel=1e-12)
    assert f["both_saturate_s"] == [0.5]
    assert "grows faster than" in f["sentences"][0] and "20x" in f["sentences"][0]


def test_findings_say_why_no_growth_rate_is_fitted():
    """A single move time without saturation: the sentence says the fit needs two runs and how many each
    controller has (1 of 1), not that saturation left too few; with a saturated PID run the counts follow."""
    jr = _job_result
    f = findings([jr("pid_ff", 2.0, 0.012, 0), jr("fl_backward", 2.0, 0.004, 0)])
    assert f["sentences"] == ["pid_ff vs fl_backward: pid_ff's error is 3x fl_backward's at 2 s (no growth rate: "
                              "its fit needs two runs that neither saturate nor grow or diverge; pid_ff has 1, "
                              "fl_backward 1, of 1 move time)."]
    # two move times, the PID saturating at the faster one: pid 1 run to fit, fl_backward 2
    f = findings([jr("pid", 2.0, 0.01, 0), jr("pid", 1.0, 0.09, 0.1), jr("fl_backward", 2.0, 0.001, 0),
                  jr("fl_backward", 1.0, 0.003, 0)])
    assert f["growth_exponent"]["fl_backward"] == pytest.approx(np.log2(3.0), rel=1e-12)
    assert f["sentences"] == ["pid vs fl_backward: pid's error is 30x fl_backward's at 1 s (no growth rate: its "
                              "fit needs two runs that neither saturate nor grow or diverge; pid has 1, "
                              "fl_backward 2, of 2 move times)."]


def test_inductance_study_runs_with_currents_and_compensation(capsys):
    text = builtin_study_path("puma560").read_text().replace(
        "\nL = 0.0\n", "\nL = [2.1e-3, 2.1e-3, 2.1e-3, 4.0e-3, 4.0e-3, 4.0e-3]\nI_max = 8.0\n", 1)
    s = parse_study(text)
    spec = check_compare_inputs(s, ["pid", "fl_backward"], [2.0], compensate_inductance=True)
    plain = check_compare_inputs(s, ["pid", "fl_backward"], [2.0])
    runs = [run_job(j) for j in make_jobs(s, spec)]
    base = [run_job(j) for j in make_jobs(s, plain)]
    for r, b in zip(runs, base, strict=True):
        assert r.peak_current_A is not None and r.peak_current_A.shape == (6,)
        assert not np.array_equal(r.max_error_rad, b.max_error_rad)      # the compensation acts
    # the drive-loop analysis has no compensation term: the compensated run reports no radius (it used to
    # report the uncompensated loop's, the same number as base[1]'s), the plain run its own
    assert runs[1].spectral_radius is None and runs[0].spectral_radius is None
    assert base[1].spectral_radius < 1 and base[1].verdict == "converged" and base[0].spectral_radius is not None
    # the continuous law runs on the plant with currents too (simulate_continuous with L > 0)
    assert check_compare_inputs(s, ["fl_continuous"], [2.0]) is not None
    assert main(["compare", "--controllers", "pid", "--move-times", "2"]) == 0
    out = capsys.readouterr().out
    assert "PID gains" in out and "Kp [V/rad] = 503" in out


def test_out_follows_dfls_output_rule(tmp_path, capsys):
    # a directory of the user's is refused before any run; with --force the user's files stay
    out = tmp_path / "mine"
    out.mkdir()
    (out / "notes.txt").write_text("keep me")
    assert main(["compare", "--controllers", "pid", "--move-times", "2", "--out", str(out)]) == 2
    assert "notes.txt" not in capsys.readouterr().out and sorted(p.name for p in out.iterdir()) == ["notes.txt"]
    assert main(["compare", "--controllers", "pid", "--move-times", "2", "--out", str(out), "--force"]) == 0
    assert (out / "notes.txt").read_text() == "keep me" and (out / "compare.json").is_file()


_OUTSIDE = """
[robot]
builtin = "puma560"
[trajectory]
kind = "quintic"
q_start_rad = 0.0
q_end_rad = [0.7, 0.7, 1.0, 0.7, 0.7, 0.7]   # joint 3 ends 0.21 rad beyond its upper limit 0.785 rad
move_time_s = 1.0
check_limits = false
"""


def test_check_limits_false_lets_every_controller_run_outside_the_joint_limits():
    """trajectory.check_limits = false reaches every run (each was refused with a ValueError)."""
    from dfl.design.discretize import discretize_pd
    from dfl.simulate import simulate_digital

    s = parse_study(_OUTSIDE)
    assert not s.check_joint_limits
    spec = check_compare_inputs(s, ["pid", "fl_backward", "fl_continuous"], [1.0])
    res = {j.controller: run_job(j) for j in make_jobs(s, spec)}
    upper = s.joint_limits[2, 1]
    for r in res.values():
        # joint 3 ends within 0.01 rad of its 1.0 rad: q(T) = 1.0 - e(T) is beyond the limit (the run was refused)
        assert r.verdict != "diverged" and abs(r.error_rad[-1, 2]) < 0.01 < 1.0 - upper
    # the FL job is the study's digital loop on this motion without the limit check
    ctrl = discretize_pd(s.gains(), s.sampling_period(), "backward")
    ref = simulate_digital(s.plant(), ctrl, s.gains(), scaled_trajectory(s, 1.0), res["fl_backward"].duration_s,
                           check_joint_limits=False)
    assert np.max(ref.q[:, 2]) > upper + 0.2
    assert res["fl_backward"].max_error_rad == pytest.approx(ref.summary().max_abs_error_rad, rel=1e-12)


def test_the_growth_sentence_quotes_the_speeds_each_exponent_was_fitted_over():
    # move times 2, 1, 0.5 s (peak speeds 0.5, 1, 2 rad/s); the PID saturates at 0.5 s, FL does not:
    # the rows compared (not both saturating) span 0.5-2 rad/s, but the PID's exponent is fitted over
    # 0.5-1 rad/s only (2 runs) and FL's over 0.5-2 rad/s (3 runs); the sentence said "from 0.5 to 2 rad/s
    # ... pid grows as speed^3" for both
    jr = _job_result
    res = [jr("pid", 2.0, 0.01, 0), jr("pid", 1.0, 0.08, 0), jr("pid", 0.5, 0.5, 0.2),
           jr("fl_backward", 2.0, 0.001, 0), jr("fl_backward", 1.0, 0.004, 0), jr("fl_backward", 0.5, 0.016, 0)]
    f = findings(res)
    assert f["growth_exponent"]["pid"] == pytest.approx(3.0, rel=1e-12)          # log2(0.08 / 0.01)
    assert f["growth_exponent"]["fl_backward"] == pytest.approx(2.0, rel=1e-12)  # 0.001, 0.004, 0.016
    s = f["sentences"][0]
    assert "pid grows as speed^3.00 (fitted over 2 runs, 0.5 to 1 rad/s peak joint speed)" in s, s
    assert "fl_backward as speed^2.00 (fitted over 3 runs, 0.5 to 2 rad/s peak joint speed)" in s, s


def test_findings_name_the_move_times_where_one_controller_fails_and_the_other_holds():
    """A FL run that diverges or saturates where the PID does not saturate was dropped from the sentence
    without a word (the PID holds the motion there); a diverged PID run was quoted as a ratio only."""
    jr = _job_result
    f = findings([jr("pid", 2.0, 0.01, 0), jr("pid", 1.0, 0.04, 0), jr("pid", 0.5, 0.16, 0),
                  jr("fl_backward", 2.0, 0.001, 0), jr("fl_backward", 1.0, 0.004, 0),
                  jr("fl_backward", 0.5, 5.0, 0, verdict="diverged")])
    assert f["sentences"][1] == ("pid vs fl_backward: at 0.5 s fl_backward is diverged while pid is bounded "
                                 "(max error 0.16 rad): there the PID holds the motion and feedback "
                                 "linearization does not.")
    # FL saturating alone (the PID does not): the same statement, not silence
    f = findings([jr("pid", 2.0, 0.01, 0), jr("pid", 1.0, 0.04, 0), jr("fl_backward", 2.0, 0.001, 0),
                  jr("fl_backward", 1.0, 0.004, 0.1)])
    assert f["sentences"][1] == ("pid vs fl_backward: at 1 s fl_backward is saturating while pid is bounded "
                                 "(max error 0.04 rad): there the PID holds the motion and feedback "
                                 "linearization does not.")
    # the PID diverging where FL holds: said with its verdict
    f = findings([jr("pid", 2.0, 0.01, 0), jr("pid", 1.0, 0.04, 0), jr("pid", 0.5, 50.0, 0, verdict="diverged"),
                  jr("fl_backward", 2.0, 0.001, 0), jr("fl_backward", 1.0, 0.004, 0), jr("fl_backward", 0.5, 0.016, 0)])
    assert f["sentences"][1] == ("pid vs fl_backward: at 0.5 s pid is diverged while fl_backward is bounded "
                                 "(max error 0.016 rad): there feedback linearization holds the motion and the "
                                 "PID does not.")


def test_a_controller_that_only_fails_where_every_family_saturates_is_not_blamed():
    """Every run saturating (verdict saturating): the report said 'fl_backward does not work on this plant at
    any move time ... it is no baseline', blaming the law for the voltage limit; only the saturation
    sentences are true there."""
    jr = _job_result
    f = findings([jr("pid", 2.0, 0.1, 0.2), jr("pid", 1.0, 0.3, 0.4), jr("fl_backward", 2.0, 0.05, 0.1),
                  jr("fl_backward", 1.0, 0.2, 0.3)])
    assert f["both_saturate_s"] == [2.0, 1.0]
    assert len(f["sentences"]) == 2 and all(s.startswith("At a move time of") for s in f["sentences"])
    assert "no controller tracks it" in f["sentences"][0]
    # a FL law that fails where the PID does not saturate is still named as no baseline
    f = findings([jr("pid", 2.0, 0.01, 0), jr("fl_tustin", 2.0, 0.001, 0, verdict="growing")])
    assert f["sentences"] == ["fl_tustin does not work on this plant at any move time (verdicts: growing): it is "
                              "no baseline for the PID."]


def test_the_saturation_sentence_does_not_say_no_controller_tracks_when_one_does():
    """Both families saturate at 0.85 s but a run there still converges (the PUMA 560's fl_backward at
    0.847 s: 10 % of the samples at the limit, converged, 7.5 mrad): 'no controller tracks it' was false."""
    jr = _job_result
    f = findings([jr("pid", 2.0, 0.01, 0), jr("pid", 0.85, 0.08, 0.15, verdict="bounded"),
                  jr("fl_backward", 2.0, 0.001, 0), jr("fl_backward", 0.85, 0.0075, 0.1, verdict="converged")])
    s = f["sentences"][-1]
    assert f["both_saturate_s"] == [0.85]
    assert "no controller tracks it" not in s and "declares no winner" in s, s
    assert s.endswith("pid still ends bounded (max error 0.08 rad), fl_backward converged (max error 0.0075 rad)."), s


def test_equal_growth_exponents_are_not_said_to_differ():
    """Exponents equal to the two decimals printed ('speed^2.00 ... speed^2.00') were said to grow faster
    or not by the round-off of the fit."""
    jr = _job_result
    for fast in (0.16, 0.16 * (1 + 1e-12)):
        f = findings([jr("pid", 2.0, 0.01, 0), jr("pid", 1.0, 0.04, 0), jr("pid", 0.5, fast, 0),
                      jr("fl_backward", 2.0, 0.001, 0), jr("fl_backward", 1.0, 0.004, 0),
                      jr("fl_backward", 0.5, 0.016, 0)])
        s = f["sentences"][0]
        assert "the PID's error grows at the same rate as feedback linearization's (to the two decimals shown)" in s, s


def test_simulation_saturate_false_switches_the_pid_anti_windup_off_too():
    """With simulation.saturate = false the amplifier never saturates, so the PID's integral is never held;
    the compare job held it whenever |V| > V_max (its law kept V_max: 80.848 instead of 80.871 mrad)."""
    from dfl.control.pid import DigitalPIDLaw, pid_gains_from_model
    from dfl.simulate.sampled import simulate_sampled

    s = parse_study(builtin_study_path("puma560").read_text().replace("saturate = true\n", "saturate = false\n", 1))
    assert not s.simulation_options().saturate
    T = 0.8469                                          # |V| reaches 42 V > V_max = 40 V
    r = run_job(make_jobs(s, check_compare_inputs(s, ["pid"], [T]))[0])
    plant, model = s.simulation_plants(s.simulation_options())
    traj = scaled_trajectory(s, T)
    q_nom = np.full(6, 0.35)
    g = pid_gains_from_model(model, s.gains(), q_nom)
    errs = {}
    for clamp in (False, True):
        law = DigitalPIDLaw(gains=g, Ts=s.sampling_period(), model=model, nominal_pose=q_nom,
                            V_max=model.motors.V_max if clamp else None, V_max_flag=model.motors.V_max)
        errs[clamp] = simulate_sampled(plant, law, traj, r.duration_s, saturate=False).summary().max_abs_error_rad
    assert r.peak_voltage_V.max() > 41.0 and r.saturated_fraction.max() > 0.1     # flagged, not clipped
    assert np.abs(errs[True] - errs[False]).max() > 1e-5                          # the clamp matters here
    assert r.max_error_rad == pytest.approx(errs[False], rel=1e-12, abs=0)


def test_compensate_inductance_with_only_the_continuous_law_is_refused(tmp_path, capsys):
    """--compensate-inductance acts on the held commands of the digital controllers; with fl_continuous
    alone it was accepted and changed nothing (the run was the uncompensated one)."""
    text = builtin_study_path("puma560").read_text().replace(
        "\nL = 0.0\n", "\nL = [2.1e-3, 2.1e-3, 2.1e-3, 4.0e-3, 4.0e-3, 4.0e-3]\n", 1)
    study = tmp_path / "l.toml"
    study.write_text(text)
    out = tmp_path / "out"
    assert main(["compare", str(study), "--controllers", "fl_continuous", "--move-times", "2",
                 "--compensate-inductance", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "--compensate-inductance" in err and "fl_continuous" in err
    assert not out.exists()
    s = parse_study(text)
    assert check_compare_inputs(s, ["pid", "fl_continuous"], [2.0], compensate_inductance=True).compensate_inductance


@pytest.mark.parametrize("times", [(1.0, 0.9), (2.0, 1.613, 1.301, 1.05, 0.8469)])
def test_error_vs_speed_figure_labels_each_runs_speed_legibly(times):
    """The x axis (log) showed one label, '10^0', for the default move times (0.66-1.55 rad/s) and
    overlapping labels at every minor tick for 1.31-1.46 rad/s; each run's speed is now a tick label,
    none overlapping."""
    from dfl.compare.report import _fig_error_vs_speed

    res = [_job_result(c, T, 0.01 / T**2, 0) for c in ("pid", "fl_backward") for T in times]
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    fig = _fig_error_vs_speed(res)
    canvas = FigureCanvasAgg(fig)
    canvas.draw()
    ax = fig.axes[0]
    renderer = canvas.get_renderer()
    labels = [t for t in ax.get_xticklabels(minor=False) + ax.get_xticklabels(minor=True)
              if t.get_visible() and t.get_text() and ax.get_xlim()[0] <= t.get_position()[0] <= ax.get_xlim()[1]]
    shown = sorted((t.get_position()[0], t.get_text()) for t in labels)
    assert [txt for _, txt in shown] == [f"{1.0 / T:.3g}" for T in sorted(times, reverse=True)], shown
    boxes = sorted((t.get_window_extent(renderer) for t in labels), key=lambda b: b.x0)
    assert all(a.x1 <= b.x0 for a, b in zip(boxes, boxes[1:]))


def test_printed_gains_give_the_nominal_pose_as_numbers(capsys):
    """The gains' header printed the pose as a Python list with round-off ('[0.34999999999999964, ...]')."""
    assert main(["compare", "--controllers", "pid", "--move-times", "2"]) == 0
    out = capsys.readouterr().out
    assert "q_nom = 0.35, 0.35, 0.35, 0.35, 0.35, 0.35 rad):" in out, out


@pytest.mark.parametrize("study, negative", [(None, True), (ROOT / "examples" / "planar2" / "study.toml", False)])
def test_printed_gains_explain_a_negative_kd_as_report_md_does(capsys, study, negative):
    """The text output printed a negative Kd (the PUMA's joints 2-6) without report.md's explanation."""
    note = ("A negative Kd means the motor's back-EMF damping alone exceeds the damping the rule asks for: the "
            "rule removes part of it.")
    assert main(["compare", *([str(study)] if study else []), "--controllers", "pid", "--move-times", "2"]) == 0
    lines = capsys.readouterr().out.splitlines()
    kd = next(i for i, line in enumerate(lines) if line.startswith("  Kd [V*s/rad] = "))
    values = [float(v) for v in lines[kd].split("=")[1].split(",")]
    assert any(v < 0 for v in values) == negative
    assert lines.count(note) == int(negative) and (lines[kd + 1] == note) == negative


def test_fl_radius_under_model_error_is_that_of_the_law_with_the_nominal_model():
    """With [simulation.mismatch] the FL job's spectral radius is the drive loop of the mismatched plant with the
    law cancelling with the nominal model (it was the loop of a law that knows the mismatched plant)."""
    from dfl.design.discretize import discretize_pd
    from dfl.design.drive_loop import analyze_drive_loop

    text = builtin_study_path("puma560").read_text().replace(
        "[simulation.mismatch]\nmass_scale = 1.0\npayload_kg = 0.0\n",
        "[simulation.mismatch]\nmass_scale = 1.3\npayload_kg = 2.0\n", 1)
    s = parse_study(text)
    assert s.simulation_options().payload_kg == 2.0
    spec = check_compare_inputs(s, ["fl_tustin"], [2.0])
    (job,) = make_jobs(s, spec)
    r = run_job(job)
    plant, model = s.simulation_plants()
    assert plant is not model
    ctrl = discretize_pd(s.gains(), s.sampling_period(), "tustin")
    q_end = scaled_trajectory(s, 2.0).evaluate(np.array([2.0]))[0][0]
    ours = analyze_drive_loop(ctrl, plant, q_end, controller_plant=model).max_pole_magnitude
    knows = analyze_drive_loop(ctrl, plant, q_end).max_pole_magnitude
    assert r.spectral_radius == pytest.approx(ours, rel=1e-12)
    assert abs(ours - knows) > 1e-3


def _needing(r, peak, V_max=40.0, at=0.2):
    """``r`` carrying a required voltage of ``peak`` (V per joint) against ``V_max`` (the engine's keys)."""
    import dataclasses

    peak = np.asarray(peak, dtype=float)
    req = {"peak_V": peak.tolist(), "peak_time_s": [at] * peak.size, "V_max_V": [V_max] * peak.size,
           "peak_fraction": (peak / V_max).tolist(), "exceeds_V_max": bool(np.any(peak > V_max)),
           "inductive": False, "points": 2001}
    return dataclasses.replace(r, required_voltage=req)


def test_the_voltage_limit_sentence_says_what_the_motion_needs():
    # both families saturate at 0.5 s: "the motors cannot deliver this motion" only where the voltage that
    # makes the plant follow it exactly exceeds V_max (it was said whenever both saturated on one sample)
    jr = _job_result
    base = [jr("pid", 2.0, 0.01, 0), jr("pid", 0.5, 0.5, 0.2), jr("fl_backward", 2.0, 0.001, 0),
            jr("fl_backward", 0.5, 0.2, 0.1)]
    below = findings([_needing(r, [30.0, 19.0 / r.move_time_s]) for r in base])   # 38 V at 0.5 s
    assert below["both_saturate_s"] == [0.5]
    assert not any("cannot deliver" in s for s in below["sentences"])
    assert below["sentences"][-1] == (
        "At a move time of 0.5 s both a PID and a feedback-linearizing controller hit the voltage limit (saturated "
        "samples, max over joints: pid 20 %, fl_backward 10 %), but following the motion exactly on the simulated "
        "plant needs at most 38 V on joint 2 at t = 0.2 s (95 % of its V_max = 40 V): the saturation is the "
        "controllers' transients, not the motors' limit; the comparison declares no winner there.")
    assert [(q["move_time_s"], q["peak_V"][1]) for q in below["required_voltage"]] == [(2.0, 9.5), (0.5, 38.0)]
    above = findings([_needing(r, [30.0, 20.85 / r.move_time_s]) for r in base])  # 41.7 V at 0.5 s
    assert above["sentences"][-1] == (
        "At a move time of 0.5 s the motors cannot deliver this motion, no controller tracks it: following it "
        "exactly on the simulated plant needs 41.7 V on joint 2 at t = 0.2 s, beyond its V_max = 40 V (pid and "
        "fl_backward saturate); the comparison declares no winner there.")
    # the rows compared are the same either way (the exclusion of the rows where both saturate is kept)
    assert below["comparisons"] == above["comparisons"]


def test_compare_runs_carry_the_voltage_the_true_plant_needs():
    # with heavier links and a payload the simulated plant needs 40.5 V on joint 2 at 0.9 s, the controller's
    # model 39.5 V: each run carries the true plant's requirement, which the continuous law with the true
    # plant as its model (exact tracking) sends
    from dfl.simulate import simulate_continuous

    text = (builtin_study_path("puma560").read_text().replace("payload_kg = 0.0", "payload_kg = 2.0", 1)
            .replace("mass_scale = 1.0", "mass_scale = 1.3", 1))
    assert "payload_kg = 2.0" in text and "mass_scale = 1.3" in text
    s = parse_study(text)
    spec = check_compare_inputs(s, ["pid", "fl_backward"], [0.9])
    res = [run_job(j) for j in make_jobs(s, spec)]
    assert res[0].required_voltage == res[1].required_voltage is not None
    req = res[0].required_voltage
    true, nominal = s.simulation_plants()
    exact = simulate_continuous(true, s.gains(), scaled_trajectory(s, 0.9), res[0].duration_s,
                                controller_plant=true, saturate=False)
    assert np.abs(exact.error).max() < 1e-12
    np.testing.assert_allclose(req["peak_V"], np.abs(exact.V).max(axis=0), rtol=1e-5)
    nominal_run = simulate_continuous(nominal, s.gains(), scaled_trajectory(s, 0.9), res[0].duration_s,
                                      saturate=False)
    assert np.abs(nominal_run.error).max() < 1e-12 and np.abs(nominal_run.V).max() < 40.0 < np.abs(exact.V).max()
    assert req["exceeds_V_max"] and req["V_max_V"] == [40.0] * 6
    f = findings(res)
    assert f["required_voltage"] == [{"move_time_s": 0.9, **req}]


def test_findings_quote_no_ratio_of_a_nan_or_zero_error():
    """A run whose max error is NaN (a diverged run's partial result) or an FL error of 0: the pair's sentence quotes
    the ratio at a move time where it is a number ('nanx' and 'infx' were printed); the diverged run is still said."""
    jr = _job_result
    nan = float("nan")
    f = findings([jr("pid", 2.0, 0.01, 0), jr("pid", 1.0, nan, 0, "diverged"),
                  jr("fl_backward", 2.0, 0.001, 0), jr("fl_backward", 1.0, 0.004, 0)])
    text = " ".join(f["sentences"])
    assert "nan" not in text and "inf" not in text, text
    assert f["sentences"][0].startswith("pid vs fl_backward: pid's error is 10x fl_backward's at 2 s"), f["sentences"]
    assert "at 1 s pid is diverged while fl_backward is bounded (max error 0.004 rad)" in f["sentences"][1]
    f = findings([jr("pid", 2.0, 0.01, 0), jr("pid", 1.0, 0.08, 0),
                  jr("fl_backward", 2.0, 0.0, 0, "converged"), jr("fl_backward", 1.0, 0.004, 0)])
    text = " ".join(f["sentences"])
    assert "inf" not in text and "pid's error is 20x fl_backward's at 1 s" in text, text


def test_the_no_winner_clause_names_the_saturating_pair_when_other_runs_are_compared():
    """At 0.5 s pid and fl_backward saturate but fl_continuous does not: 'no winner there' contradicted the pid vs
    fl_continuous sentence, which quotes the ratio at 0.5 s; the clause now names the pair it is about."""
    jr = _job_result
    f = findings([jr("pid", 2.0, 0.01, 0), jr("pid", 0.5, 0.4, 0.2), jr("fl_backward", 2.0, 0.001, 0),
                  jr("fl_backward", 0.5, 0.2, 0.1), jr("fl_continuous", 2.0, 0.001, 0),
                  jr("fl_continuous", 0.5, 0.01, 0)])
    sat = [s for s in f["sentences"] if s.startswith("At a move time of 0.5 s")]
    assert len(sat) == 1 and "no winner there between pid and fl_backward" in sat[0], sat
    assert "(pid and fl_backward saturate;" in sat[0], sat
    pair = [s for s in f["sentences"] if s.startswith("pid vs fl_continuous")]
    assert len(pair) == 1 and "40x fl_continuous's at 0.5 s" in pair[0], f["sentences"]


def test_compare_on_the_sweep_engines_workers_equals_the_serial_run(study):
    """run_compare runs its controller x move-time jobs with dfl.sweep.points.start_map: on two forked
    workers, in this process, or through a mapper, the results are the same to the last bit, in job order."""
    from dfl.compare import run_compare

    spec = check_compare_inputs(study, ["pid", "fl_backward"], [2.0, 1.0])
    here = run_compare(study, spec, workers=0)
    forked = run_compare(study, spec, workers=2)
    mapped = run_compare(study, spec, mapper=map)
    assert [(r.controller, r.move_time_s) for r in here] == [("pid", 2.0), ("pid", 1.0), ("fl_backward", 2.0),
                                                             ("fl_backward", 1.0)]
    for a, b, c in zip(here, forked, mapped, strict=True):
        for name in ("max_error_rad", "rms_error_rad", "peak_voltage_V", "saturated_fraction", "error_rad",
                     "voltage_V"):
            assert np.array_equal(getattr(a, name), getattr(b, name)), name
            assert np.array_equal(getattr(a, name), getattr(c, name)), name
        assert a.verdict == b.verdict == c.verdict and a.spectral_radius == b.spectral_radius


def test_start_map_keeps_item_order_and_raises_a_workers_exception():
    from dfl.sweep.points import start_map

    assert start_map(abs, [-3, 1, -2], workers=2, cost=lambda i: i).result() == [3, 1, 2]
    assert start_map(abs, [], workers=2).result() == []
    with pytest.raises(TypeError):
        start_map(abs, ["x"], workers=2).result()
    with pytest.raises(ValueError, match="workers must be an integer >= 0"):
        start_map(abs, [1], workers=-1)
