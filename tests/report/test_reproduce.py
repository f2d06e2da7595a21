"""dfl reproduce end to end (short horizon) and its atomic output."""

import csv
import json
import multiprocessing

import numpy as np
import pytest

from dfl.report import reproduce as rp
from dfl.report.claims import alternating_component

DURATION = 0.3  # s: enough for every run, figure and claim to be computed
LONG = 0.6      # s: the long horizon of the long runs and of the perturbation table (10 s in dfl reproduce)


PROGRESS = []


@pytest.fixture(scope="module")
def result(tmp_path_factory):
    out = tmp_path_factory.mktemp("repro") / "out"
    return rp.reproduce(out_dir=out, duration=DURATION, long_duration=LONG,
                        progress=lambda text, f: PROGRESS.append((text, f)))


def test_progress_goes_from_0_to_1_without_going_back(result):
    fractions = [f for _, f in PROGRESS]
    assert fractions[0] == 0.0 and fractions[-1] == 1.0
    assert all(b >= a for a, b in zip(fractions, fractions[1:])), PROGRESS
    stages = [text for text, _ in PROGRESS]
    for stage in ("design", "simulate continuous", "simulate digital_tustin", "simulate digital_prewarp",
                  "delay, quantization, model error", "figures and report", "done"):
        assert stage in stages


def test_every_listed_file_is_written(result):
    names = {p.name for p in result.out_dir.iterdir()}
    expected = (set(rp.FIGURE_FILES) | {"summary.json", "report.md", "report.html"}
                | {f"timeseries_{n}.csv" for n in rp.RUN_NAMES})
    assert names == expected | {".dfl-manifest.json"}
    assert set(result.files) == expected
    assert set(json.loads((result.out_dir / ".dfl-manifest.json").read_text())["files"]) == expected
    for fig in rp.FIGURE_FILES:
        assert (result.out_dir / fig).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_summary_json_keys_and_values(result):
    s = json.loads((result.out_dir / "summary.json").read_text())
    metrics = ("max_abs_error_rad", "rms_error_rad", "max_abs_voltage_V", "saturated_fraction",
               "max_abs_load_torque_Nm")
    for name in rp.RUN_NAMES:
        for m in metrics:
            assert len(s["runs"][name][m]) == 6
        assert np.allclose(s["runs"][name]["max_abs_error_rad"], result.runs[name].summary().max_abs_error_rad)
    d = s["design"]
    assert d["gains"]["Kp"] == pytest.approx([1000.0] * 6)
    assert d["sampling"]["Ts_s"] == 0.01
    assert d["controllers"]["tustin"]["num"][0] == pytest.approx([9944.2719, -7944.2719], abs=1e-4)
    assert any(not a["stable"] for a in d["drive_stability"] if a["method"] == "tustin")
    assert {c["id"] for c in s["claims"]} >= {"gains", "bandwidth", "sampling_range", "tustin", "char_poly",
                                               "poles", "stability", "digital_error", "voltages",
                                               "wrist_load_torque", "continuous_vs_digital"}


def test_csv_has_time_then_named_per_joint_columns_with_units(result):
    with open(result.out_dir / "timeseries_digital_tustin.csv") as fh:
        rows = list(csv.reader(fh))
    header = rows[0]
    assert header[0] == "t_s"
    for col in ("q1_rad", "q6_rad", "error2_rad", "V3_V", "tau_l4_Nm"):
        assert col in header
    data = np.array(rows[1:], dtype=float)
    r = result.runs["digital_tustin"]
    assert np.allclose(data[:, 0], r.t) and np.allclose(data[:, header.index("V3_V")], r.V[:, 2])


def test_report_md_has_each_claim_with_verdict(result):
    text = (result.out_dir / "report.md").read_text()
    assert f"| # | claim | paper | ours | verdict ({DURATION:g} s) | verdict ({LONG:g} s) | note |" in text
    for c in result.claims:
        assert c.claim in text and f"**{c.verdict}**" in text
    assert "What the paper does not report" in text and "hidden" in text.lower()
    by_key = {c.key: c for c in result.claims}
    assert by_key["gains"].verdict == "agrees" and by_key["tustin"].verdict == "agrees"
    assert by_key["char_poly"].verdict == "agrees"
    assert by_key["stability"].verdict == "does not hold"   # unstable on the electrically driven arm
    assert by_key["poles"].verdict.startswith("differs in the 4th decimal")


def test_the_table_made_in_this_process_is_the_table_of_the_workers(result, tmp_path):
    # --workers 0: the perturbation table's runs in this process, after the figures; the same cells
    here = rp.reproduce(out_dir=tmp_path / "out", duration=DURATION, long_duration=LONG, workers=0)
    assert here.sensitivity == result.sensitivity and len(here.sensitivity.cells) == 60
    # the CSV files and two of the figures, written by a forked process in the default run and by this
    # one here, and the other figures: byte for byte
    for name in [f"timeseries_{n}.csv" for n in rp.RUN_NAMES] + list(rp.FIGURE_FILES):
        assert (here.out_dir / name).read_bytes() == (result.out_dir / name).read_bytes(), name
    assert set(rp._FORKED_FIGURES) <= set(rp.FIGURE_FILES)
    with pytest.raises(ValueError, match="workers must be an integer >= 0"):
        rp.reproduce(out_dir=tmp_path / "bad", workers=-1)
    assert not (tmp_path / "bad").exists()


def test_failure_leaves_no_directory(tmp_path, monkeypatch):
    out = tmp_path / "out"

    def boom(*args, **kwargs):
        raise RuntimeError("figure failed")

    monkeypatch.setattr(rp.simfig, "plot_load_torques", boom)
    with pytest.raises(RuntimeError, match="figure failed"):
        rp.reproduce(out_dir=out, duration=0.05, long_duration=0.1)
    assert list(tmp_path.iterdir()) == []
    # the forked processes (the table's workers, the inductance study's, the CSV files' and figures') are ended
    assert multiprocessing.active_children() == []


def test_a_failed_csv_file_leaves_no_directory(tmp_path, monkeypatch):
    # the CSV files are written by a forked process: its error is raised here, and nothing is left
    from dfl.simulate.results import SimulationResult

    def boom(self, path):
        raise OSError("disk full")

    monkeypatch.setattr(SimulationResult, "to_csv", boom)
    with pytest.raises(OSError, match="disk full"):
        rp.reproduce(out_dir=tmp_path / "out", duration=0.05, long_duration=0.1)
    assert list(tmp_path.iterdir()) == []
    assert multiprocessing.active_children() == []


def test_output_dir_that_is_a_file_fails_before_work(tmp_path, monkeypatch):
    f = tmp_path / "file"
    f.write_text("x")
    monkeypatch.setattr(rp, "run_paper_scenario", lambda *a, **k: pytest.fail("work started"))
    with pytest.raises(ValueError, match="exists and is not a directory"):
        rp.reproduce(out_dir=f)
    assert f.read_text() == "x"


def test_alternating_component_measure():
    k = np.arange(50)
    V = np.column_stack([3.0 * (-1.0) ** k, 0.01 * k**2 * 1e-2])
    amp = alternating_component(V)
    assert amp[0] == pytest.approx(3.0, rel=1e-12)
    assert amp[1] == pytest.approx(0.01 * 1e-2 * 2 / 4, rel=1e-9)   # second difference of a k^2 / 4


def test_write_run(tmp_path):
    from dfl.study import builtin_study_path, load_study

    study = load_study(builtin_study_path("puma560"))
    r = study.simulate_digital(duration=0.1)
    files = rp.write_run(r, tmp_path / "run", V_max=study.plant().motors.V_max)
    assert set(files) | {".dfl-manifest.json"} == {p.name for p in (tmp_path / "run").iterdir()}
    s = json.loads((tmp_path / "run" / "summary.json").read_text())
    assert s["run"]["kind"] == "digital" and len(s["run"]["max_abs_error_rad"]) == 6


def test_study_without_tustin_in_its_methods_still_reproduces(tmp_path):
    from dfl.study import parse_study

    text = '[robot]\nbuiltin = "puma560"\n[design]\nmethods = ["backward"]\n'
    study = parse_study(text, tmp_path)
    r = rp.reproduce(study, tmp_path / "out", duration=0.05, long_duration=0.1)
    assert set(r.design.controllers) == {"backward", "tustin", "prewarp"}
    assert (tmp_path / "out" / "report.md").is_file()


def test_precompile_is_skipped_when_not_useful(tmp_path, monkeypatch):
    from dfl.study import builtin_study_path

    assert rp.start_digital_precompile(tmp_path / "no-such-study.toml") is None   # in-memory study
    monkeypatch.setattr(rp, "_digital_kernel_cached", lambda: True)
    assert rp.start_digital_precompile(builtin_study_path("puma560")) is None     # warm cache


def test_precompile_child_runs_the_study(monkeypatch):
    from dfl.study import builtin_study_path

    monkeypatch.setattr(rp, "_digital_kernel_cached", lambda: False)
    child = rp.start_digital_precompile(builtin_study_path("puma560"))
    assert child is not None
    child.stdin.close()   # no handshake from this side (reproduce's): the child goes on alone
    assert child.wait(timeout=300) == 0
    child.stdout.close()


def test_long_horizon_runs_claims_and_verdicts_in_summary(result):
    s = json.loads((result.out_dir / "summary.json").read_text())
    for name in rp.LONG_RUN_NAMES:
        assert s["runs"][name]["duration_s"] == pytest.approx(LONG)
        assert (result.out_dir / f"timeseries_{name}.csv").is_file()
    for name in rp.RUN_NAMES:
        assert s["runs"][name]["verdict"] == result.verdicts[name].verdict
        assert s["runs"][name]["verdict_evidence"]["reason"]
    assert s["runs"]["continuous"]["verdict"] == "converged"
    # the paper's Tustin loop on the arm: growing; its spectral radius is the drive-loop analysis at the pose
    # where the run ends (1.049 at the 0.7 rad hold pose of the 2 s run)
    assert s["runs"]["digital_tustin"]["verdict"] == "growing"
    tus = next(a for a in result.drive if a.method == "tustin" and a.delay_samples == 0)
    assert s["runs"]["digital_tustin"]["verdict_evidence"]["spectral_radius"] == pytest.approx(tus.max_pole_magnitude,
                                                                                                rel=1e-12)
    assert tus.max_pole_magnitude > 1
    claims = {c["id"]: c for c in s["claims"]}
    for c in s["claims"]:
        assert set(c) >= {"id", "claim", "paper", "ours", "verdict", "verdict_long", "why"}
    for key in ("digital_error", "voltages", "continuous_vs_digital", "prewarp_error", "stability"):
        assert claims[key]["verdict_long"] in ("holds", "does not hold")
    assert claims["gains"]["verdict_long"] is None
    # the summary's claims are the report's table
    text = (result.out_dir / "report.md").read_text()
    for c in result.claims:
        assert c.to_dict() == claims[c.id]
        if c.verdict_long is not None:
            assert f"**{c.verdict}** | **{c.verdict_long}** |" in text
    assert "Over the long horizon" in text


def test_long_duration_must_exceed_the_paper_horizon(tmp_path, monkeypatch):
    monkeypatch.setattr(rp, "run_paper_scenario", lambda *a, **k: pytest.fail("work started"))
    with pytest.raises(ValueError, match="--long-duration .* greater than the paper's horizon --duration = 2 s"):
        rp.reproduce(out_dir=tmp_path / "o", long_duration=1.0)
    assert list(tmp_path.iterdir()) == []
