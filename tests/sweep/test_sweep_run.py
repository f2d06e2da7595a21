"""Running sweeps in this process: rows equal the API's runs, any chunking gives the same table,
Ctrl-C leaves nothing claiming completeness and --resume continues, failures become rows, the
verdicts agree with the drive-loop analysis (PUMA 560 and the planar arm), the CLI end to end."""

import json
import re

import numpy as np
import pandas as pd
import pytest
from sweep_studies import PLANAR2, PUMA, SMALL, sweep_study

from dfl.design.drive_loop import analyze_drive_loop
from dfl.report.reproduce import hold_pose
from dfl.simulate.verdict import classify_run
from dfl.sweep import plan_sweep, run_sweep
from dfl.sweep.runner import SweepComplete
from dfl.sweep.spec import apply_overrides, build_study, study_data
from dfl.sweep.store import partial_dir


@pytest.fixture(scope="module")
def reference(small_study, tmp_path_factory):
    """The small sweep run once, serially, in batches of 4."""
    out = tmp_path_factory.mktemp("ref") / "out"
    res = run_sweep(small_study, out, batch_runs=4)
    return res, res.table()


def test_rows_equal_the_api_runs(small_study, reference):
    res, table = reference
    assert list(table["run"]) == list(range(16)) and set(table["status"]) == {"ok"}
    plan = plan_sweep(small_study)
    for run in (1, 6, 13):
        row = table.iloc[run]
        _, values = plan.values(run)
        study = build_study(apply_overrides(study_data(small_study), values), small_study.base_dir, "api")
        # the public path: Study -> mismatched_plant -> simulate_digital, at the sweep's tolerances
        api = study.simulate_digital(rtol=plan.rtol, atol=plan.atol)
        s = api.summary()
        for name in ("max_abs_error_rad", "rms_error_rad", "max_abs_voltage_V", "saturated_fraction"):
            per_joint = getattr(s, name)
            assert row[name] == pytest.approx(per_joint.max(), rel=1e-12, abs=1e-15)
            assert [row[f"{name}[{j}]"] for j in range(6)] == pytest.approx(list(per_joint), rel=1e-12, abs=1e-15)
        opts = study.simulation_options()
        # the drive loop of the run's own (mismatched) plant, the law cancelling with the study's model
        plant, model = study.simulation_plants()
        assert plant is not model
        rho = analyze_drive_loop(opts.controller(study.gains()), plant, hold_pose(study), controller_plant=model,
                                 delay_samples=opts.delay_samples, velocity=opts.velocity).max_pole_magnitude
        assert rho != pytest.approx(analyze_drive_loop(opts.controller(study.gains()), model, hold_pose(study),
                                                       delay_samples=opts.delay_samples,
                                                       velocity=opts.velocity).max_pole_magnitude, rel=1e-6)
        v = classify_run(api, spectral_radius=rho)
        assert row["spectral_radius"] == pytest.approx(rho, rel=1e-12)
        assert (row["verdict"], row["time_series_verdict"]) == (v.verdict, v.time_series_verdict)
        assert row["meets_spec"] == (row["max_abs_error_rad"] <= 0.008 and v.verdict in ("converged", "bounded"))
        assert row["simulation.mismatch.payload_kg"] == values["simulation.mismatch.payload_kg"]


def test_table_is_bit_identical_for_any_chunking(small_study, reference, tmp_path):
    _, table = reference
    for size in (1, 7):
        other = run_sweep(small_study, tmp_path / f"b{size}", batch_runs=size, figures=False).table()
        pd.testing.assert_frame_equal(table, other, check_exact=True)


def test_outputs_summary_and_report(small_study, reference):
    res, table = reference
    files = sorted(p.name for p in res.out_dir.iterdir())
    # .dfl-manifest.json: dfl's record of the files it wrote (what a later --out may replace)
    assert files == [".dfl-manifest.json", "fig_error_distribution.png", "report.html", "report.md", "runs.parquet",
                     "summary.json"]
    s = json.loads((res.out_dir / "summary.json").read_text())
    assert s["runs"] == 16 and s["status_counts"]["ok"] == 16
    assert sum(s["verdict_counts"].values()) == 16
    assert len(s["grid_points"]) == 4
    for p in s["grid_points"]:
        part = table[table["grid_point"] == p["grid_point"]]
        assert p["runs"] == 4
        assert p["fraction_meeting_spec"] == pytest.approx(part["meets_spec"].mean())
        assert p["max_abs_error_rad_quantiles"]["max"] == pytest.approx(part["max_abs_error_rad"].max())
        lo, hi = p["fraction_meeting_spec_95ci"]
        assert lo <= p["fraction_meeting_spec"] <= hi
    report = (res.out_dir / "report.md").read_text()
    assert "meets the specification" in report and "Drive-loop cross-check" in report
    assert "fig_error_distribution.png" in report


def test_interrupt_leaves_no_complete_output_and_resume_gives_the_same_table(small_study, reference, tmp_path):
    _, table = reference
    out = tmp_path / "out"
    seen = []

    def ctrl_c_after_two_chunks(done, total, elapsed):
        seen.append(done)
        if done >= 6:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        run_sweep(small_study, out, batch_runs=3, progress=ctrl_c_after_two_chunks)
    assert not out.exists()                              # nothing that claims to be complete
    chunks = sorted(p.name for p in (partial_dir(out) / "chunks").iterdir())
    assert chunks == ["runs-000000000-000000003.parquet", "runs-000000003-000000006.parquet"]
    with pytest.raises(ValueError, match="--resume"):
        run_sweep(small_study, out)
    with pytest.raises(ValueError, match="different study, seed"):
        run_sweep(small_study, out, seed=8, resume=True)
    res = run_sweep(small_study, out, resume=True, batch_runs=5)
    assert res.runs_executed == 10 and not partial_dir(out).exists()
    pd.testing.assert_frame_equal(table, res.table(), check_exact=True)
    with pytest.raises(ValueError, match="no partial sweep") as info:
        run_sweep(small_study, out, resume=True)
    assert isinstance(info.value, SweepComplete) and "is already complete (16 runs)" in str(info.value)
    with pytest.raises(ValueError, match="no partial sweep") as info:
        run_sweep(small_study, out, resume=True, seed=8)
    assert not isinstance(info.value, SweepComplete) and "is not this one" in str(info.value)


def test_diverging_and_raising_runs_become_rows(tmp_path, monkeypatch):
    import dfl.sweep.batch as batch

    study = sweep_study('[sweep]\nruns = 3\n[sweep.grid]\n"simulation.saturate" = [false]\n'
                        '"simulation.mismatch.Jm_scale" = [0.02, 1.0]\n'
                        '[sweep.random]\n"simulation.mismatch.payload_kg" = { uniform = [0.0, 5.0] }\n',
                        duration_s=0.5)
    real = batch.fast_plant_arrays
    plan = plan_sweep(study)
    payloads = sorted(plan.draws(k)["simulation.mismatch.payload_kg"] for k in range(3))
    threshold = 0.5 * (payloads[0] + payloads[1])       # the heaviest two draws raise

    def flaky(cfg, fast):
        if fast["simulation.mismatch.payload_kg"] > threshold:
            raise RuntimeError("a run that raises")
        return real(cfg, fast)

    monkeypatch.setattr(batch, "fast_plant_arrays", flaky)
    table = run_sweep(study, tmp_path / "out", figures=False).table()
    raised = table["simulation.mismatch.payload_kg"] > threshold
    assert raised.any() and (~raised).any()
    err = table[raised]
    assert set(err["status"]) == {"error"} and all("RuntimeError: a run that raises" in m for m in err["message"])
    assert err["max_abs_error_rad"].isna().all()
    rest = table[~raised]
    weak = rest[rest["simulation.mismatch.Jm_scale"] == 0.02]      # rotor inertia / 50: loop gain x ~50
    assert len(weak) and set(weak["status"]) == {"diverged"} and set(weak["verdict"]) == {"diverged"}
    assert all("velocity bound" in m for m in weak["message"]) and (weak["diverged_at_s"] < 0.5).all()
    assert weak["max_abs_error_rad"].isna().all()
    nominal = rest[rest["simulation.mismatch.Jm_scale"] == 1.0]
    assert len(nominal) and set(nominal["status"]) == {"ok"}


CROSS = '''
[sweep]
[sweep.grid]
"design.Ts_s" = [0.004, 0.01, 0.02]
"simulation.method" = ["tustin", "backward"]
"simulation.delay_samples" = [0, 1]
'''


@pytest.mark.parametrize("arm", ["puma560", "planar2"])
def test_verdicts_agree_with_the_drive_loop_analysis(arm, tmp_path):
    kw = {} if arm == "puma560" else {"base": PLANAR2, "replace": [('methods = ["tustin", "prewarp"]',
                                                                  'methods = ["tustin", "backward"]')]}
    study = sweep_study(CROSS, duration_s=2.0, **kw)
    res = run_sweep(study, tmp_path / "out")
    table = res.table()
    rho = table["spectral_radius"].to_numpy()
    ts = table["time_series_verdict"]
    assert (rho > 1.01).sum() >= 2 and (rho < 0.99).sum() >= 4
    # clearly unstable loops grow or saturate; clearly stable ones do not, and those with margin settle
    assert set(ts[rho > 1.005]) <= {"growing", "saturating"}
    assert set(ts[rho < 0.995]) <= {"converged", "bounded"}
    assert set(ts[rho < 0.95]) == {"converged"}
    assert (table.loc[rho > 1.005, "agrees_with_drive_loop"]).all()
    cc = res.summary["drive_loop_cross_check"]
    assert cc["grid_points_checked"] == 12
    assert (res.out_dir / "fig_sampling_map.png").is_file()


def test_cli_sweep_end_to_end(tmp_path, capsys):
    from dfl.cli import main

    from sweep_studies import PUMA

    path = tmp_path / "study.toml"            # the small sweep, written as a file
    path.write_text(PUMA.read_text().replace("duration_s = 2.0", "duration_s = 0.5", 1) + SMALL)
    out = tmp_path / "out"
    assert main(["sweep", str(path), "--out", str(out), "--workers", "0", "--runs", "2"]) == 0
    captured = capsys.readouterr()
    assert "8 runs" in captured.out and "runs/s" in captured.err
    assert re.fullmatch(rf"dfl sweep: 8 runs in {re.escape(str(out))} \(\d+\.\d s\): runs\.parquet, .*",
                        captured.out.splitlines()[0]), captured.out
    table = pd.read_parquet(out / "runs.parquet")
    assert len(table) == 8 and set(table["status"]) == {"ok"}
    # --resume of the finished sweep: it said "no partial sweep" (exit code 2); docs/sweep.md promises
    # nothing for it, so it says the sweep is complete, exit code 0, and runs nothing
    before = {p.name: p.stat().st_mtime_ns for p in out.iterdir()}
    assert main(["sweep", str(path), "--out", str(out), "--workers", "0", "--runs", "2", "--resume"]) == 0
    captured = capsys.readouterr()
    assert captured.out.splitlines()[0] == (f"dfl sweep: the sweep in {out} is already complete (8 runs); nothing to "
                                            f"resume. Its report: {out / 'report.md'}, {out / 'report.html'}")
    assert "runs/s" not in captured.err and {p.name: p.stat().st_mtime_ns for p in out.iterdir()} == before
    # a finished sweep of other draws is not this one: no partial sweep to resume (exit code 2)
    for other in (["--runs", "2", "--seed", "8"], []):
        assert main(["sweep", str(path), "--out", str(out), "--workers", "0", "--resume", *other]) == 2
        err = capsys.readouterr().err
        assert "no partial sweep" in err and "is not this one" in err
    assert main(["sweep", str(path), "--out", str(out), "--workers", "1", "--scheduler", "tcp://x:1"]) == 2
    assert np.all(table["run"].to_numpy() == np.arange(8))


def test_cli_summary_line_counts_one_run_as_one_run(tmp_path, capsys):
    """The summary read "(2.3 s, 32 run now)"; one run is "1 run", on stderr too."""
    from dfl.cli import main

    path = tmp_path / "study.toml"
    path.write_text(PUMA.read_text().replace("duration_s = 2.0", "duration_s = 0.2", 1)
                    + '[sweep]\nruns = 1\n[sweep.random]\n'
                    + '"simulation.mismatch.mass_scale" = { uniform = [0.9, 1.1] }\n')
    out = tmp_path / "out"
    assert main(["sweep", str(path), "--out", str(out), "--workers", "0"]) == 0
    captured = capsys.readouterr()
    assert captured.err.splitlines()[0] == "dfl sweep: 1 run (1 grid point(s) x 1 draw(s)) on this process"
    assert re.fullmatch(rf"dfl sweep: 1 run in {re.escape(str(out))} \(\d+\.\d s\): runs\.parquet, .*",
                        captured.out.splitlines()[0]), captured.out
    assert len(pd.read_parquet(out / "runs.parquet")) == 1


def test_cli_ctrl_c_then_resume(tmp_path, capsys, monkeypatch, reference):
    import dfl.sweep.runner as runner
    from sweep_studies import PUMA

    from dfl.cli import main

    path = tmp_path / "study.toml"
    path.write_text(PUMA.read_text().replace("duration_s = 2.0", "duration_s = 0.5", 1) + SMALL)
    out = tmp_path / "out"
    real = runner.run_batch
    calls = []

    def interrupted(ctx, a, b):
        calls.append(a)
        if len(calls) == 3:
            raise KeyboardInterrupt           # what Ctrl-C raises in the main thread
        return real(ctx, a, b)

    monkeypatch.setattr(runner, "run_batch", interrupted)
    args = ["sweep", str(path), "--out", str(out), "--workers", "0", "--batch-runs", "4", "--quiet"]
    assert main(args) == 130
    err = capsys.readouterr().err
    assert "interrupted" in err and "--resume" in err and not out.exists()
    monkeypatch.setattr(runner, "run_batch", real)
    assert main(args + ["--resume"]) == 0
    first = capsys.readouterr().out.splitlines()[0]          # it read "(2.3 s, 8 run now)"
    assert re.fullmatch(rf"dfl sweep: 16 runs in {re.escape(str(out))} \(8 runs done now in \d+\.\d s, 8 by the "
                        r"interrupted sweep\): runs\.parquet, summary\.json, .*", first), first
    pd.testing.assert_frame_equal(reference[1], pd.read_parquet(out / "runs.parquet"), check_exact=True)


def _ctrl_c_in_a_finalizer():
    """Send this process SIGINT while a ``__del__`` runs, as when dask's ``Future.__del__`` runs during the
    final write: Python ignores the KeyboardInterrupt a finalizer raises ("Exception ignored in ...")."""
    import os
    import signal

    class Released:
        def __del__(self):
            os.kill(os.getpid(), signal.SIGINT)
            for _ in range(10_000):      # the handler runs between these bytecodes, inside __del__
                pass

    Released()                           # dropped at once: its __del__ runs here


def test_ctrl_c_lost_in_a_finalizer_does_not_pass_for_a_finished_sweep(tmp_path, capsys, monkeypatch, reference):
    """Ctrl-C during the final write was swallowed (Python printed "Exception ignored in Future.__del__ ...
    KeyboardInterrupt") and the sweep wrote its directory and exited 0; it now exits 130 and writes nothing
    that claims completeness, and --resume finishes it from the chunks (all there: no run is done again)."""
    import signal

    import dfl.sweep.report as report
    from sweep_studies import PUMA

    from dfl.cli import main

    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler      # what the latch takes over
    path = tmp_path / "study.toml"
    path.write_text(PUMA.read_text().replace("duration_s = 2.0", "duration_s = 0.5", 1) + SMALL)
    out = tmp_path / "out"
    real = report.write_outputs

    def interrupted_write(*args, **kwargs):
        _ctrl_c_in_a_finalizer()
        return real(*args, **kwargs)     # goes on: nothing raised here

    monkeypatch.setattr(report, "write_outputs", interrupted_write)
    args = ["sweep", str(path), "--out", str(out), "--workers", "0", "--batch-runs", "4", "--quiet"]
    assert main(args) == 130
    err = capsys.readouterr().err
    assert "interrupted" in err and "--resume" in err and "Exception ignored" not in err
    assert not out.exists() and not list(tmp_path.glob(".out.dfl-*"))        # no directory, no temporary one
    chunks = sorted(p.name for p in (partial_dir(out) / "chunks").iterdir())
    assert chunks == [f"runs-{a:09d}-{a + 4:09d}.parquet" for a in range(0, 16, 4)]
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler      # put back
    monkeypatch.setattr(report, "write_outputs", real)
    assert main(args + ["--resume"]) == 0
    assert "(0 runs done now in " in capsys.readouterr().out
    pd.testing.assert_frame_equal(reference[1], pd.read_parquet(out / "runs.parquet"), check_exact=True)


def test_ctrl_c_during_the_commit_waits_for_it(small_study, reference, tmp_path, monkeypatch):
    """A Ctrl-C while the output directory is moved into place neither cuts the commit in two nor is lost:
    the directory is complete, the partial folder gone, and then the interrupt is raised."""
    import os
    import signal

    import dfl._io as io
    from dfl.sweep import SweepInterrupted          # named in dfl.sweep.__all__ since the start, defined now

    out = tmp_path / "out"
    real = io._commit

    def commit(*args, **kwargs):
        os.kill(os.getpid(), signal.SIGINT)       # Ctrl-C as the commit starts
        for _ in range(10_000):                   # the handler runs here
            pass
        return real(*args, **kwargs)

    monkeypatch.setattr(io, "_commit", commit)
    with pytest.raises(SweepInterrupted) as info:
        run_sweep(small_study, out, batch_runs=8, figures=False)
    assert isinstance(info.value, KeyboardInterrupt) and info.value.complete and not partial_dir(out).exists()
    pd.testing.assert_frame_equal(reference[1], pd.read_parquet(out / "runs.parquet"), check_exact=True)


@pytest.mark.parametrize("base", [PUMA, PLANAR2])
def test_run_radius_is_that_of_the_mismatched_plant(base):
    """run_spectral_radius builds no Plant (it sets the run's inertias in a pinocchio copy): its radius is the
    one of the law on mismatched_plant's plant, to the last bit, for every mismatch key, per joint and scalar."""
    import numpy as np

    from dfl.simulate import mismatched_plant
    from dfl.sweep import batch
    from dfl.sweep.runner import sweep_context

    study = sweep_study('[sweep]\n[sweep.grid]\n"simulation.mismatch.payload_kg" = [0.0]\n', base=base,
                        duration_s=None)
    cfg = batch.prepare_config(sweep_context(study, plan_sweep(study)), {})
    assert cfg.error is None, cfg.error
    n = study.n
    rng = np.random.default_rng(3)
    M = "simulation.mismatch."
    cases = [{}, {M + "mass_scale": list(rng.uniform(0.8, 1.2, n))}, {M + "payload_kg": 3.0},
             {M + "payload_kg": 2.0, M + "payload_com_m": [0.01, -0.02, 0.05]},
             {**{M + k: list(rng.uniform(0.8, 1.2, n)) for k in ("Jm_scale", "bm_scale", "km_scale", "kb_scale",
                                                                  "R_scale")}},
             {M + "mass_scale": 1.1, M + "payload_kg": 1.0, M + "km_scale": 0.9, M + "R_scale": 1.2}]
    case = cfg.arrays["drive_loop"]
    radii = []
    for fast in cases:
        vals = batch._mismatch_values(cfg, fast)
        plant = mismatched_plant(case.base, mass_scale=vals["mass_scale"], payload_kg=vals["payload_kg"],
                                 payload_com=vals["payload_com_m"],
                                 motor_scale={name: vals[key] for key, name in batch._MOTOR_KEYS})
        rho = batch.run_spectral_radius(cfg, fast)
        assert rho == case.law.spectral_radius(plant), fast
        radii.append(rho)
    assert len(set(radii)) == len(radii)          # every mismatch changes the loop
    # and the pinocchio copy of the configuration does not carry one run's inertias into the next
    assert batch.run_spectral_radius(cfg, {}) == radii[0]


def test_run_radius_of_concurrent_threads_is_each_runs_own(monkeypatch):
    """A configuration is cached per process and a Dask worker with several threads runs tasks of it at
    once: with one shared pinocchio copy, a run whose inertias another thread replaced before its mass
    matrix was computed got the other run's radius. Thread A is held just before its mass matrix while
    this thread computes the radius of another run; A's radius is still its own (the sequential one)."""
    import threading

    import dfl.models.arm as arm
    from dfl.sweep import batch
    from dfl.sweep.runner import sweep_context

    study = sweep_study('[sweep]\n[sweep.grid]\n"simulation.mismatch.payload_kg" = [0.0]\n', duration_s=None)
    cfg = batch.prepare_config(sweep_context(study, plan_sweep(study)), {})
    assert cfg.error is None, cfg.error
    M = "simulation.mismatch."
    fast_a, fast_b = {M + "payload_kg": 0.0}, {M + "payload_kg": 5.0, M + "mass_scale": 1.2}
    rho_a, rho_b = batch.run_spectral_radius(cfg, fast_a), batch.run_spectral_radius(cfg, fast_b)
    assert rho_a != rho_b
    inside, done = threading.Event(), threading.Event()
    mass_matrix = arm.symmetric_mass_matrix

    def held(model, data, q):
        if threading.current_thread().name == "A":
            inside.set()
            assert done.wait(60.0)
        return mass_matrix(model, data, q)

    monkeypatch.setattr(arm, "symmetric_mass_matrix", held)
    got = {}
    thread = threading.Thread(target=lambda: got.update(a=batch.run_spectral_radius(cfg, fast_a)), name="A")
    thread.start()
    assert inside.wait(60.0)
    got["b"] = batch.run_spectral_radius(cfg, fast_b)
    done.set()
    thread.join(60.0)
    assert got == {"a": rho_a, "b": rho_b}


@pytest.mark.parametrize("span", [(0.0045, 0.0149), (0.0075, 0.0175), (0.00101, 0.00109), (0.002, 0.05), (1e-4, 0.9)])
def test_error_distribution_figure_labels_its_axis_and_keeps_the_legend_off_the_boxes(tmp_path, span):
    """The log x axis of fig_error_distribution.png labelled only '10^-2' for a sweep of 4.5-15 mrad
    (the usual sweep of stable designs spans less than a decade): no error could be read off it, and
    the legend sat on the last box's whisker. Now (linear under a decade, log with 1-2-5 labels over
    one or more) at least three ticks are labelled with plain numbers, each its own position's value,
    none overlapping, and the legend overlaps no box, whisker or flier."""
    from types import SimpleNamespace

    import pandas as pd
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    from dfl.sweep.report import plot_error_distribution

    lo, hi = span
    rng = np.random.default_rng(3)
    errors = [np.exp(rng.uniform(np.log(lo), np.log(hi), 8)) for _ in range(4)]
    pd.DataFrame({"grid_point": np.repeat(np.arange(4), 8), "status": "ok",
                  "max_abs_error_rad": np.concatenate(errors)}).to_parquet(tmp_path / "runs.parquet")
    summary = {"runs": 32, "grid_points": [{"grid_point": g, "values": {"simulation.delay_samples": g},
                                            "fraction_meeting_spec": 0.25} for g in range(4)]}
    fig = plot_error_distribution(tmp_path / "runs.parquet", SimpleNamespace(spec_rad=0.008), summary)
    canvas = FigureCanvasAgg(fig)
    canvas.draw()
    renderer = canvas.get_renderer()
    ax = fig.axes[0]
    x0, x1 = ax.get_xlim()
    labels = [t for t in ax.get_xticklabels(minor=False) + ax.get_xticklabels(minor=True)
              if t.get_visible() and t.get_text() and x0 <= t.get_position()[0] <= x1]
    assert len(labels) >= 3, [t.get_text() for t in labels]
    for t in labels:       # plain numbers, each the value at its position
        assert float(t.get_text()) == pytest.approx(t.get_position()[0], rel=1e-9), t.get_text()
    boxes = sorted((t.get_window_extent(renderer) for t in labels), key=lambda b: b.x0)
    assert all(a.x1 <= b.x0 for a, b in zip(boxes, boxes[1:]))
    legend = ax.get_legend().get_window_extent(renderer)
    drawn = [a for a in ax.lines if a.get_label().startswith("_")]      # the boxes' lines and fliers
    assert drawn
    for line in drawn:
        assert not legend.overlaps(line.get_window_extent(renderer)), line


def test_one_run_reads_as_one_run_and_the_resume_hint_has_no_gap(tmp_path):
    """'1 runs executed by this call' and 'dfl sweep  --out ...' (two spaces without a study file) are gone."""
    import argparse

    from dfl.cli.sweep import _interrupted_text
    from dfl.sweep.store import partial_dir

    study = sweep_study('[sweep]\n[sweep.grid]\n"simulation.mismatch.payload_kg" = [0.0]\n', duration_s=0.05)
    res = run_sweep(study, tmp_path / "one", figures=False)
    text = (tmp_path / "one" / "report.md").read_text()
    assert "1 run: 1 grid point(s)" in text and "(1 run executed by this call" in text, text
    out = tmp_path / "cut"
    partial_dir(out).mkdir()
    hint = _interrupted_text(KeyboardInterrupt(), argparse.Namespace(config=None, out=out), finished=False)
    assert f"continue with `dfl sweep --out {out} --resume`" in hint, hint
    assert res.summary["runs"] == 1


def test_each_thread_gets_its_own_configuration():
    """The compiled loop writes its carried buffers (the configuration's arrays) during a run: two threads of
    one Dask worker must not share them. prepare_config caches per thread; within a thread, once."""
    import threading

    from dfl.sweep import batch
    from dfl.sweep.runner import sweep_context

    study = sweep_study('[sweep]\n[sweep.grid]\n"simulation.mismatch.payload_kg" = [0.0]\n', duration_s=0.05)
    ctx = sweep_context(study, plan_sweep(study))
    here = batch.prepare_config(ctx, {})
    assert batch.prepare_config(ctx, {}) is here
    other = []
    t = threading.Thread(target=lambda: other.append(batch.prepare_config(ctx, {})))
    t.start()
    t.join()
    assert other[0] is not here and other[0].arrays["loop"] is not here.arrays["loop"]
    assert other[0].spectral_radius == here.spectral_radius
