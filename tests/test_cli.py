"""The dfl command line: thin wrappers, JSON keys, clear errors before any work."""

import json

import numpy as np
import pytest

from dfl.cli import main


def run(capsys, *argv):
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def test_info_table_labels_assumed_values(capsys):
    code, out, _ = run(capsys, "info", "puma560")
    assert code == 0
    assert "0.228 (assumed)" in out and "2.1 (assumed)" in out and "N*m/A" in out and "ohm" in out
    code, out, _ = run(capsys, "info", "--json")
    d = json.loads(out)
    assert d["motors"]["R"]["provenance"] == ["assumed"] * 6 and d["motors"]["km"]["unit"] == "N*m/A"


def test_info_suggests_coulomb_true_only_for_a_table_with_coulomb_friction(capsys, tmp_path):
    """It suggested `coulomb = true` also for a motor table whose Coulomb values are all 0 (turning it on
    there changes nothing, and simulation.mismatch.coulomb refuses it)."""
    import tomllib

    from dfl.study import builtin_study_path

    hint = "enable it with [motors] coulomb = true"
    none = "The motor table has no Coulomb friction (motors.coulomb_pos and motors.coulomb_neg are 0)."
    code, out, _ = run(capsys, "info", "puma560")          # the PUMA's table has friction, off by default
    assert code == 0 and hint in out and none not in out
    motors = tomllib.loads(builtin_study_path("ur5").read_text())["motors"]
    assert not any(motors.get("coulomb_pos", [0])) and not any(motors.get("coulomb_neg", [0]))
    code, out, _ = run(capsys, "info", "ur5")               # no Coulomb values in its table
    assert code == 0 and hint not in out and none in out.splitlines()
    text = builtin_study_path("puma560").read_text()       # the PUMA with its friction values set to 0
    zeroed = [line if not line.startswith(("coulomb_pos = [0.", "coulomb_neg = [-0.")) else
              line.split("=")[0] + "= 0.0" for line in text.splitlines()]
    assert sum(a != b for a, b in zip(text.splitlines(), zeroed)) == 2
    study = tmp_path / "study.toml"
    study.write_text("\n".join(zeroed) + "\n")
    code, out, _ = run(capsys, "info", "--config", str(study))
    assert code == 0 and hint not in out and none in out.splitlines()


def test_design_json_has_the_documented_keys(capsys):
    code, out, _ = run(capsys, "design", "--json")
    assert code == 0
    d = json.loads(out)
    assert d["gains"]["Kp"] == pytest.approx([1000.0] * 6)
    assert d["gains"]["Kd"] == pytest.approx([np.sqrt(2000.0)] * 6)
    assert d["bandwidth_rad_s"] == pytest.approx([65.0079] * 6, abs=1e-4)
    assert d["sampling"]["factor_range"] == [10.0, 20.0]
    assert np.round(d["sampling"]["Ts_range_s"], 4).tolist() == [[0.0048, 0.0097]] * 6
    assert d["sampling"]["Ts_s"] == 0.01
    for m in ("tustin", "prewarp", "backward", "filtered_tustin"):
        assert len(d["controllers"][m]["num"]) == 6 and len(d["controllers"][m]["den"]) == 6
    assert d["controllers"]["tustin"]["den"][0] == [1.0, 1.0]
    keys = {"method", "delay_samples", "char_poly", "poles", "jury_stable", "hidden_modes", "gain_margin",
            "phase_margin_deg", "delay_margin_s"}
    assert all(keys <= set(e) for e in d["stability"])
    paper = next(e for e in d["stability"] if e["method"] == "tustin" and e["delay_samples"] == 0)
    assert paper["jury_stable"] is False and paper["hidden_modes"]
    d1 = next(e for e in d["stability"] if e["method"] == "tustin" and e["delay_samples"] == 1)
    assert d1["phase_margin_deg"] == pytest.approx(23.62, abs=0.01)
    assert isinstance(paper["poles"][0], list) and len(paper["poles"][0]) == 2   # complex as [re, im]


def test_design_options_change_the_numbers(capsys):
    code, out, _ = run(capsys, "design", "--json", "--Ts", "0.005", "--kp", "400", "--kd", "40", "--delay", "2",
                       "--prewarp", "50")
    assert code == 0
    d = json.loads(out)
    assert d["gains"]["Kp"] == pytest.approx([400.0] * 6) and d["sampling"]["Ts_s"] == 0.005
    # Tustin at Ts = 0.005: b0 = Kp + 2 Kd / Ts
    assert d["controllers"]["tustin"]["num"][0] == pytest.approx([400 + 2 * 40 / 0.005, 400 - 2 * 40 / 0.005])
    c = 50 / np.tan(50 * 0.005 / 2)
    assert d["controllers"]["prewarp"]["num"][0] == pytest.approx([400 + c * 40, 400 - c * 40])
    assert {e["delay_samples"] for e in d["stability"]} == {0, 2}
    code, out, _ = run(capsys, "design", "--json", "--q1", "1e4", "--rho", "1")
    assert json.loads(out)["gains"]["Kp"] == pytest.approx([100.0] * 6)


def test_design_text_report(capsys):
    code, out, _ = run(capsys, "design")
    assert code == 0
    for needle in ("(9944.27 z - 7944.27) / (z + 1)", "z^2 - 1.5028 z + 0.6028", "0.7514 ± 0.1954j",
                   "hidden mode", "Stability on the electrically driven arm", "unstable"):
        assert needle in out


@pytest.mark.parametrize("argv, message", [
    (["design", "--Ts", "0"], "Ts"),
    (["design", "--Ts", "nan"], "Ts"),
    (["design", "--q1", "1e6", "--rho", "0"], "rho"),
    (["design", "--q1", "-1", "--rho", "1"], "q1"),
    (["design", "--prewarp", "400"], "prewarp"),
    (["design", "--delay", "-1"], "delay"),
    (["design", "--kp", "100", "--q1", "3"], "exactly one way"),
    (["simulate", "--Ts", "-0.01"], "Ts"),
    (["simulate", "--duration", "0"], "duration"),
    (["simulate", "--encoder-counts", "0"], "encoder-counts"),
])
def test_bad_options_fail_with_a_named_error(capsys, argv, message):
    code, out, err = run(capsys, *argv)
    assert code == 2 and out == ""
    assert message in err


def test_simulate_json_and_outputs(capsys, tmp_path):
    code, out, _ = run(capsys, "simulate", "--json", "--duration", "0.2", "--method", "backward", "--delay", "1",
                       "--out", str(tmp_path / "sim"))
    assert code == 0
    d = json.loads(out.split("\nwrote")[0])
    assert d["method"] == "backward" and d["delay_samples"] == 1 and len(d["run"]["max_abs_error_rad"]) == 6
    assert (tmp_path / "sim" / "timeseries.csv").is_file() and (tmp_path / "sim" / "motor_voltages.png").is_file()


def test_simulate_reports_divergence_and_writes_nothing(capsys, tmp_path):
    code, out, err = run(capsys, "simulate", "--Ts", "0.05", "--delay", "1", "--duration", "6", "--no-saturation",
                         "--out", str(tmp_path / "sim"))
    assert code == 1
    assert "diverged at t = " in err and "joint" in err
    assert not (tmp_path / "sim").exists()


def test_simulate_with_a_trajectory_csv(capsys, tmp_path):
    t = np.linspace(0, 0.3, 31)
    q = 0.2 * np.sin(2 * np.pi * t)[:, None] * np.ones(6)
    path = tmp_path / "traj.csv"
    np.savetxt(path, np.column_stack([t, q]), delimiter=",", header="t_s," + ",".join(f"q{j}" for j in range(6)))
    code, out, _ = run(capsys, "simulate", "--trajectory", str(path), "--duration", "0.3")
    assert code == 0 and "max |e| (rad)" in out
    bad = tmp_path / "bad.csv"
    bad.write_text("t,q1,q2,q3,q4,q5,q6\n0,0,0,0,0,0,0\n0.1,0,0,,0,0,0\n")
    code, _, err = run(capsys, "simulate", "--trajectory", str(bad))
    assert code == 2 and "line 3" in err


def test_reproduce_refuses_a_file_as_output_dir(capsys, tmp_path):
    f = tmp_path / "out"
    f.write_text("keep")
    code, _, err = run(capsys, "reproduce", "--out", str(f))
    assert code == 2 and "exists and is not a directory" in err
    assert f.read_text() == "keep"


def test_reproduce_refuses_negative_workers_before_work(capsys, tmp_path):
    code, _, err = run(capsys, "reproduce", "--workers", "-1", "--out", str(tmp_path / "r"))
    assert code == 2 and "--workers must be an integer >= 0, got -1" in err
    assert not (tmp_path / "r").exists()


def test_reproduce_short_horizon(capsys, tmp_path):
    code, out, _ = run(capsys, "reproduce", "--duration", "0.2", "--long-duration", "0.5", "--out", str(tmp_path / "r"),
                       "--quiet")
    assert code == 0
    assert "report.md" in out and (tmp_path / "r" / "report.md").is_file()
    # the long horizon's verdict counts, as summary.json has them (the HTML page showed them, the CLI did not)
    claims = json.loads((tmp_path / "r" / "summary.json").read_text())["claims"]
    longs = [c["verdict_long"] for c in claims if c.get("verdict_long") is not None]
    assert longs
    assert (f"  over the long horizon ({len(longs)} claims about simulated behaviour): "
            + ", ".join(f"{v}: {longs.count(v)}" for v in dict.fromkeys(longs))) in out, out


def test_simulate_refuses_a_csv_outside_the_joint_limits_unless_allowed(capsys, tmp_path):
    t = np.linspace(0, 0.2, 21)
    q = np.zeros((21, 6))
    q[:, 2] = np.linspace(0, 1.0, 21)   # joint 3's upper limit is 45 deg = 0.785 rad
    path = tmp_path / "traj.csv"
    np.savetxt(path, np.column_stack([t, q]), delimiter=",", header="t,q1,q2,q3,q4,q5,q6")
    code, _, err = run(capsys, "simulate", "--trajectory", str(path), "--duration", "0.2")
    assert code == 2 and "joint 3" in err
    code, out, _ = run(capsys, "simulate", "--trajectory", str(path), "--duration", "0.2", "--allow-outside-limits")
    assert code == 0 and "max |e| (rad)" in out


# --------------------------------------------------------------------------- --out never loses a user's data
@pytest.mark.parametrize("command", [["simulate", "--duration", "0.05"],
                                     ["reproduce", "--duration", "0.05", "--quiet"]])
def test_out_refuses_a_users_directory_before_any_work(capsys, tmp_path, command):
    import time

    mine = tmp_path / "mine"
    (mine / "sub").mkdir(parents=True)
    (mine / "paper.tex").write_text("mine")
    (mine / "sub" / "x.csv").write_text("1")
    t0 = time.perf_counter()
    code, out, err = run(capsys, *command, "--out", str(mine))
    assert time.perf_counter() - t0 < 1.0
    assert code == 2 and out == "" and "--out" in err and str(mine) in err and "did not write" in err
    assert sorted(p.relative_to(tmp_path).as_posix() for p in tmp_path.rglob("*")) == \
        ["mine", "mine/paper.tex", "mine/sub", "mine/sub/x.csv"]


@pytest.mark.parametrize("out_arg", [".", "..", "afile/sub"])
def test_out_refuses_the_current_directory_and_a_file_parent(capsys, tmp_path, monkeypatch, out_arg):
    import time

    monkeypatch.chdir(tmp_path)
    (tmp_path / "afile").write_text("x")
    for command in (["simulate", "--duration", "0.05"], ["reproduce", "--duration", "0.05", "--quiet"]):
        t0 = time.perf_counter()
        code, out, err = run(capsys, *command, "--out", out_arg)
        assert time.perf_counter() - t0 < 1.0
        assert code == 2 and out == "" and f"--out: {out_arg.split('/')[0] if '/' in out_arg else out_arg}" in err \
            or (code == 2 and "afile" in err)
        assert sorted(p.name for p in tmp_path.iterdir()) == ["afile"]


def test_simulate_out_twice_replaces_its_own_files_and_keeps_the_users(capsys, tmp_path):
    out = tmp_path / "sim"
    assert run(capsys, "simulate", "--duration", "0.05", "--out", str(out))[0] == 0
    manifest = json.loads((out / ".dfl-manifest.json").read_text())
    assert manifest["command"].startswith("dfl simulate") and "summary.json" in manifest["files"]
    assert oct(out.stat().st_mode & 0o777) in (oct(0o755), oct(0o777 & ~_umask()))
    (out / "notes.md").write_text("mine")
    assert run(capsys, "simulate", "--duration", "0.05", "--out", str(out))[0] == 0
    assert (out / "notes.md").read_text() == "mine" and (out / "summary.json").is_file()
    assert [p.name for p in tmp_path.iterdir()] == ["sim"]


def test_simulate_force_writes_into_a_users_directory_keeping_its_files(capsys, tmp_path):
    mine = tmp_path / "mine"
    mine.mkdir()
    (mine / "paper.tex").write_text("mine")
    code, _, _ = run(capsys, "simulate", "--duration", "0.05", "--out", str(mine), "--force")
    assert code == 0 and (mine / "paper.tex").read_text() == "mine" and (mine / "timeseries.csv").is_file()


def _umask():
    import os

    m = os.umask(0o022)
    os.umask(m)
    return m


def test_the_parsers_method_list_is_the_design_registry():
    from dfl.cli import _METHODS
    from dfl.design import DISCRETIZATION_METHODS

    assert _METHODS == tuple(DISCRETIZATION_METHODS)


# --------------------------------------------------------------------------- every run gets a verdict
def test_simulate_json_has_the_verdict_and_its_evidence(capsys):
    code, out, err = run(capsys, "simulate", "--json", "--duration", "0.3", "--method", "backward")
    d = json.loads(out)
    assert code == 0 and d["verdict"] in ("converged", "bounded", "saturating", "growing", "diverged")
    ev = d["verdict_evidence"]
    for key in ("growth_factor_per_sample", "saturated_fraction_last_second", "final_error_rad", "spectral_radius",
                "reason"):
        assert key in ev
    assert ev["spectral_radius"] is not None and ev["spectral_radius"] < 1.0   # backward difference: stable on the arm


@pytest.mark.parametrize("argv, verdict", [
    (["--kp", "1e6", "--kd", "1e4", "--duration", "2"], "saturating"),    # 98 % saturated, +-40 V chatter
    (["--Ts", "0.5", "--duration", "4"], "saturating"),
    (["--duration", "0.5"], "growing"),                                  # the paper's Tustin loop on the arm
])
def test_plainly_broken_runs_are_named_and_warned_about(capsys, argv, verdict):
    code, out, err = run(capsys, "simulate", *argv)
    assert code == 0
    last = out.strip().splitlines()[-1]
    assert last.startswith(f"verdict: {verdict} (")
    assert f"dfl simulate: warning: the run is {verdict}, not converged" in err
    code, out, err = run(capsys, "simulate", "--json", *argv)
    assert json.loads(out)["verdict"] == verdict


def test_a_converged_run_gives_no_warning(capsys):
    code, out, err = run(capsys, "simulate", "--method", "backward", "--duration", "2.5")
    assert code == 0 and out.strip().splitlines()[-1].startswith("verdict: converged (")
    assert "warning" not in err


def test_simulate_out_summary_has_the_verdict(capsys, tmp_path):
    code, _, _ = run(capsys, "simulate", "--duration", "0.3", "--out", str(tmp_path / "s"))
    s = json.loads((tmp_path / "s" / "summary.json").read_text())
    assert code == 0 and s["run"]["verdict"] == "growing" and s["run"]["verdict_evidence"]["spectral_radius"] > 1


def test_a_diverged_run_has_the_verdict_in_json(capsys, tmp_path):
    code, out, err = run(capsys, "simulate", "--json", "--Ts", "0.05", "--delay", "1", "--duration", "6",
                         "--no-saturation")
    assert code == 1 and json.loads(out)["verdict"] == "diverged" and "diverged at t = " in err


def test_simulate_takes_the_gain_options_of_design(capsys, tmp_path):
    for argv in (["--kp", "100", "--kd", "20"], ["--q1", "1e4", "--rho", "1"], ["--wn", "10", "--zeta", "1"]):
        code, _, _ = run(capsys, "simulate", "--duration", "0.1", "--method", "backward", *argv,
                         "--out", str(tmp_path / argv[0][2:]))
        assert code == 0
        opts = json.loads((tmp_path / argv[0][2:] / "summary.json").read_text())["options"]
        assert opts["Kp"] == pytest.approx([100.0] * 6)
    code, _, err = run(capsys, "simulate", "--kp", "100", "--q1", "3")
    assert code == 2 and "exactly one way" in err


# --------------------------------------------------------------------------- trajectory.check_limits = false
def _outside_study(tmp_path, check_limits):
    from dfl.study import builtin_study_path

    text = builtin_study_path("puma560").read_text()
    assert "q_end_rad = 0.7" in text
    text = text.replace("q_end_rad = 0.7", "q_end_rad = [0.7, 0.7, 1.0, 0.7, 0.7, 0.7]")  # joint 3's limit: 0.785 rad
    text = text.replace("check_limits = true", f"check_limits = {str(check_limits).lower()}")
    path = tmp_path / f"outside_{check_limits}.toml"
    path.write_text(text)
    return path


def test_check_limits_false_is_honoured_by_simulate_and_reproduce(capsys, tmp_path):
    path = _outside_study(tmp_path, False)
    assert run(capsys, "validate", str(path))[0] == 0
    code, out, err = run(capsys, "simulate", "--config", str(path), "--duration", "0.2", "--method", "backward")
    assert code == 0, err
    code, out, err = run(capsys, "reproduce", "--config", str(path), "--duration", "0.1", "--long-duration", "0.2",
                         "--quiet", "--out", str(tmp_path / "r"))
    assert code == 0, err


def test_reproduce_has_the_same_opt_out_as_simulate(capsys, tmp_path):
    path = _outside_study(tmp_path, True)
    code, _, err = run(capsys, "reproduce", "--config", str(path), "--duration", "0.1", "--quiet",
                       "--out", str(tmp_path / "r"))
    assert code == 2 and "joint 3" in err and "check_limits" in err and not (tmp_path / "r").exists()
    code, _, err = run(capsys, "reproduce", "--config", str(path), "--duration", "0.1", "--long-duration", "0.2",
                       "--quiet", "--allow-outside-limits", "--out", str(tmp_path / "r"))
    assert code == 0, err
    code, _, err = run(capsys, "simulate", "--config", str(path), "--duration", "0.1", "--allow-outside-limits")
    assert code == 0, err


def test_headerless_csv_is_refused_and_a_header_keeps_the_first_sample(capsys, tmp_path):
    t = np.linspace(0, 0.3, 4)
    q = np.column_stack([t, np.tile([[0.1, 0, 0, 0, 0, 0]], (4, 1))])
    bad = tmp_path / "bad.csv"
    np.savetxt(bad, q, delimiter=",")
    code, _, err = run(capsys, "simulate", "--trajectory", str(bad))
    assert code == 2 and "line 1 is a row of numbers" in err and "t_s,q1_rad,q2_rad" in err
    from dfl.simulate.trajectories import from_csv

    good = tmp_path / "good.csv"
    good.write_text("t_s,q1_rad,q2_rad,q3_rad,q4_rad,q5_rad,q6_rad\n" + bad.read_text())
    assert from_csv(good, 6).t_samples.size == 4


def test_main_puts_the_sigterm_handler_back():
    # dfl.cli.main turns SIGTERM into SystemExit while it runs; a program (or a test run)
    # that calls it must get its own handler back: forked workers inherit it otherwise
    import signal

    before = signal.getsignal(signal.SIGTERM)
    assert main(["info", "--list"]) == 0
    assert signal.getsignal(signal.SIGTERM) is before


def test_a_continuous_runs_summary_records_no_sampling_options(tmp_path):
    # the continuous loop reads neither Ts, the delay, the quantization nor the velocity source: its
    # summary.json must not claim the study's values for them (they were recorded before)
    import json

    from dfl.cli import main

    out = tmp_path / "cont"
    assert main(["simulate", "--method", "continuous", "--duration", "0.1", "--out", str(out)]) == 0
    options = json.loads((out / "summary.json").read_text())["options"]
    assert options["method"] == "continuous"
    assert all(options[k] is None for k in ("Ts_s", "delay_samples", "velocity", "encoder_counts"))
    out_d = tmp_path / "digital"
    assert main(["simulate", "--duration", "0.1", "--out", str(out_d)]) == 0
    options = json.loads((out_d / "summary.json").read_text())["options"]
    assert options["Ts_s"] == 0.01 and options["delay_samples"] == 0 and options["velocity"] == "sampled"


def test_simulate_trajectory_csv_takes_the_studys_spline_end_condition(capsys, tmp_path):
    # the desired trajectory of `dfl simulate --trajectory` is the spline with the study's trajectory.csv_bc:
    # samples with non-zero end slopes, where clamped, natural and not-a-knot splines differ by ~1e-3 rad
    from scipy.interpolate import CubicSpline

    t = np.linspace(0.0, 0.4, 9)
    q = 0.1 * np.sin(3.0 * t[:, None] + np.arange(6))
    path = tmp_path / "given.csv"
    np.savetxt(path, np.column_stack([t, q]), delimiter=",", header="t_s," + ",".join(f"q{j}" for j in range(6)),
               comments="", fmt="%.17g")
    own = tmp_path / "own.csv"   # the study's own trajectory, not the one simulated
    own.write_text("t_s,q1,q2,q3,q4,q5,q6\n0,0,0,0,0,0,0\n1,0,0,0,0,0,0\n")
    used = {}
    for bc in ("natural", "not-a-knot"):
        study = tmp_path / f"{bc}.toml"
        study.write_text(f'[robot]\nbuiltin = "puma560"\n\n[trajectory]\nkind = "csv"\ncsv = "own.csv"\n'
                         f'csv_bc = "{bc}"\n')
        out = tmp_path / bc
        code, _, err = run(capsys, "simulate", "--config", str(study), "--trajectory", str(path), "--method",
                           "continuous", "--duration", "0.4", "--out", str(out))
        assert code == 0, err
        data = np.genfromtxt(out / "timeseries.csv", delimiter=",", names=True)
        q_d = np.column_stack([data[f"q_d{j + 1}_rad"] for j in range(6)])
        expected = CubicSpline(t, q, bc_type=bc, axis=0)(data["t_s"])
        np.testing.assert_allclose(q_d, expected, rtol=0, atol=1e-15)
        used[bc] = q_d
        assert not np.allclose(q_d, CubicSpline(t, q, bc_type="clamped", axis=0)(data["t_s"]), rtol=0, atol=1e-6)
    assert np.max(np.abs(used["natural"] - used["not-a-knot"])) > 1e-5


def test_simulate_says_it_compiles_on_a_cold_cache(capsys, monkeypatch):
    """A first run compiles the loop for up to a minute: dfl simulate says so before it starts, and only then."""
    import dfl.simulate.engine as engine
    from dfl._numba_cache import configure

    asked = []

    def cold(**kind):
        asked.append(kind)
        return False

    monkeypatch.setattr(engine, "kernels_cached", cold)
    assert main(["simulate", "--duration", "0.05"]) == 0
    err = capsys.readouterr().err
    assert asked == [{"continuous": False, "inductance": False}]
    assert "dfl simulate: compiling the simulation kernels" in err and configure() in err, err
    monkeypatch.setattr(engine, "kernels_cached", lambda **kind: True)
    assert main(["simulate", "--duration", "0.05", "--method", "continuous"]) == 0
    assert "compiling" not in capsys.readouterr().err


def test_kernels_cached_reads_numbas_index():
    """After a run in this process the digital loop's index is on disk: kernels_cached says True."""
    from dfl.simulate.engine import kernels_cached
    from dfl.study import builtin_study_path, load_study

    load_study(builtin_study_path("puma560")).simulate_digital(duration=0.02)
    assert kernels_cached(continuous=False, inductance=False)


def test_sweep_says_it_compiles_on_a_cold_cache(tmp_path, capsys, monkeypatch):
    import dfl.simulate.engine as engine

    monkeypatch.setattr(engine, "kernels_cached", lambda **kind: False)
    text = ('[robot]\nbuiltin = "puma560"\n[simulation]\nduration_s = 0.05\n[sweep]\n[sweep.grid]\n'
            '"simulation.mismatch.payload_kg" = [0.0]\n')
    path = tmp_path / "s.toml"
    path.write_text(text)
    assert main(["sweep", str(path), "--out", str(tmp_path / "out"), "--workers", "0"]) == 0
    assert "dfl sweep: compiling the simulation kernels" in capsys.readouterr().err
