"""Figures a reader can use: coinciding joints said, round-off labelled, the z-plane zoomed on z = -1."""

import json
from types import SimpleNamespace

import numpy as np
import pytest

from dfl.design import DesignSpec, run_design
from dfl.report import figures as simfig
from dfl.report.design_figures import plot_closed_loop_bode, plot_z_plane


def test_coinciding_joints_groups():
    t = np.linspace(0, 1, 50)[:, None]
    same = np.hstack([t**2] * 6)
    assert simfig.coinciding_joints(same) == [[0, 1, 2, 3, 4, 5]]
    apart = np.hstack([t**2 * (1 + j) for j in range(6)])
    assert simfig.coinciding_joints(apart) == []
    mixed = np.hstack([t, t**2, t, t * 3, t**2 + 1e-6, t * 3])
    assert simfig.coinciding_joints(mixed) == [[0, 2], [1, 4], [3, 5]]
    # a panel where they differ breaks the group, even if another panel coincides
    assert simfig.coinciding_joints(same, apart) == []
    assert simfig.describe_coinciding([[0, 1, 2, 3, 4, 5]], 6).startswith("all 6 joints' curves coincide")
    assert simfig.describe_coinciding([[3, 4, 5], [0, 2]], 6) == "joints 4-6 coincide; joints 1 and 3 coincide"
    assert simfig.describe_coinciding([], 6) == ""


def test_desired_trajectory_says_the_joints_coincide(study):
    fig = simfig.plot_desired_trajectory(study.trajectory(), np.linspace(0, 2, 201))
    title = fig.axes[0].get_legend().get_title().get_text()
    assert "all 6 joints' curves coincide" in title
    styles = {ln.get_label(): ln.get_linestyle() for ln in fig.axes[0].get_lines()}
    assert styles["joint 1"] == "--" and styles["joint 6"] == "--"   # interleaved dashes, all colours show
    dashes = [ln._unscaled_dash_pattern[0] for ln in fig.axes[0].get_lines()]  # noqa: SLF001
    assert len(set(dashes)) == 6                                    # each joint starts its dash elsewhere


def test_bode_says_the_joints_coincide(design):
    ax_m = plot_closed_loop_bode(design).axes[0]
    assert "all 6 joints' curves coincide" in ax_m.get_legend().get_title().get_text()
    other = run_design(DesignSpec(Kp=[1000.0, 400.0], Kd=[44.72, 28.28], n_joints=2, methods=("tustin",),
                                  delays=(0,), compare_Ts=()))
    assert plot_closed_loop_bode(other).axes[0].get_legend().get_title().get_text() == ""


def _run(error):
    k, n = error.shape
    t = np.linspace(0, 1, k)
    return SimpleNamespace(t=t, error=error, q=np.zeros((k, n)), kind="continuous")


def test_round_off_error_figure_says_so():
    k = np.arange(100)[:, None]
    tiny = 1e-16 * np.sin(k * np.arange(1, 7))
    texts = [t.get_text() for t in simfig.plot_tracking_error(_run(tiny)).axes[0].texts]
    assert any(t.startswith("round-off only: max |e| = 1.0e-16 rad") for t in texts), texts
    real = 1e-3 * np.sin(k * np.arange(1, 7) / 10)
    assert not simfig.plot_tracking_error(_run(real)).axes[0].texts


def test_z_plane_zoom_on_minus_one(design, drive):
    fig = plot_z_plane(design, methods=("tustin",), drive=drive)
    (ax,) = fig.axes
    (ins,) = ax.child_axes
    lo, hi = ins.get_xlim()
    tustin0 = next(a for a in drive if a.method == "tustin" and a.delay_samples == 0)
    worst = complex(tustin0.dominant_pole)
    assert worst.real == pytest.approx(-1.049, abs=2e-3) and abs(worst) > 1
    assert lo < worst.real and hi > -1.0 and hi - lo < 0.3            # a zoom that holds the drive pole
    lines = {ln.get_label(): ln for ln in ins.get_lines()}
    ctrl = lines["controller pole (tustin)"]
    zoh = lines["ZOH zero of the plant G(z)"]
    assert ctrl.get_xdata()[0] == pytest.approx(-1.0, abs=1e-12)
    assert np.min(np.abs(np.asarray(zoh.get_xdata()) + 1.0)) < 1e-12
    xs = np.concatenate([np.asarray(ln.get_xdata(), dtype=float) for ln in ins.get_lines()])
    assert np.any(np.isclose(xs, worst.real, atol=1e-12))             # the drive pole is drawn in the zoom
    assert any(f"{worst.real:.3f}" in t.get_text() for t in ins.texts)  # and named with its value
    main = [ln for ln in ax.get_lines() if ln.get_label().startswith("poles on the electrically driven arm")]
    assert len(main) == 1 and f"{abs(worst):.3f}" in main[0].get_label()


def test_captions_say_what_to_see(short_reproduce):
    out, result = short_reproduce
    summary = json.loads((out / "summary.json").read_text())
    caps = summary["figures"]
    assert set(caps) == {p.name for p in out.glob("fig*.png")}
    assert "Round-off only" in caps["fig04_tracking_error_continuous.png"]
    assert "Round-off only" not in caps["fig08_tracking_error_digital.png"]
    for name in ("fig03_desired_trajectory.png", "fig06_closed_loop_bode.png"):
        assert "all 6 joints' curves coincide" in caps[name].lower(), name
    # the digital output coincides at plot resolution or not depending on the run: the caption follows the data
    for name, run in (("fig07_output_digital.png", "digital_tustin"), ("fig05_output_continuous.png", "continuous")):
        groups = simfig.coinciding_joints(result.runs[run].q)
        said = simfig.describe_coinciding(groups, 6)
        assert (said.lower() in caps[name].lower()) if said else ("coincide" not in caps[name]), name
    rho = next(a["max_pole_magnitude"] for a in summary["design"]["drive_stability"]
               if a["method"] == "tustin" and a["delay_samples"] == 0)
    assert f"|z| = {rho:.3f}" in caps["fig13_z_plane.png"] and "unstable" in caps["fig13_z_plane.png"]
    assert f"x{rho:.3f} per sample" in caps["fig09_motor_voltages.png"]


def test_long_horizon_caption_when_the_long_runs_exist(short_reproduce, study):
    from dfl.report.captions import figure_captions
    from dfl.report.reproduce import FIGURE_FILES

    out, result = short_reproduce
    assert "fig14_long_horizon.png" in FIGURE_FILES
    paper_only = {k: v for k, v in result.runs.items() if not k.endswith("_long")}
    caps = figure_captions(study, result.design, paper_only, result.drive, FIGURE_FILES)
    assert caps["fig14_long_horizon.png"] == FIGURE_FILES["fig14_long_horizon.png"].capitalize() + "."
    text = json.loads((out / "summary.json").read_text())["figures"]["fig14_long_horizon.png"]
    r = result.runs["digital_tustin_long"]
    sat = np.flatnonzero(np.any(r.saturated, axis=1))
    when = f"saturates from {r.t[sat[0]]:.2f} s" if sat.size else "never saturates"
    assert f"Tustin: largest |e| {np.max(r.summary().max_abs_error_rad):.3g} rad" in text and when in text
    assert f"over {r.t[-1]:g} s" in text
    assert list(caps) == list(FIGURE_FILES)                            # every figure, in the listed order
