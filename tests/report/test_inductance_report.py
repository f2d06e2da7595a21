"""The reproduce section on the armature inductance (dfl.report.inductance)."""

import json

import pytest

from dfl.report import inductance as ind
from dfl.study import builtin_study_path, load_study


@pytest.fixture(scope="module")
def data():
    return ind.inductance_study(load_study(builtin_study_path("puma560")), duration=0.5, sweep=(1e-4, 1e-3, 1e-2))


def test_assumed_inductance_and_runs(data):
    assert data["source"] == "assumed"
    assert data["L_over_R_s"] == pytest.approx([ind.ASSUMED_TIME_CONSTANT_S] * 6, rel=1e-12)
    assert set(data["runs"]) == {"tustin_without_L", "tustin_with_L", "backward_without_L", "backward_with_L"}
    for r in data["runs"].values():
        assert len(r["peak_current_A"]) == 6 and r["verdict"] in ("converged", "bounded", "saturating", "growing",
                                                                   "diverged")
    # the controller is the paper's: without L the run is the L = 0 digital loop
    from dfl.design.discretize import discretize_pd
    from dfl.design.drive_loop import analyze_drive_loop
    from dfl.report.reproduce import hold_pose

    study = load_study(builtin_study_path("puma560"))
    ref = analyze_drive_loop(discretize_pd(study.gains(), 0.01, "tustin"), study.plant(), hold_pose(study, 0.5))
    assert data["spectral_radius"]["tustin"]["without_L"] == pytest.approx(ref.max_pole_magnitude, rel=1e-12)
    json.dumps(data, allow_nan=False)


def test_sweep_and_statement(data):
    taus = [r["L_over_R_s"] for r in data["sweep"]]
    assert taus == [1e-4, 1e-3, 1e-2]
    # L -> 0: the spectral radii approach the L = 0 ones
    small = data["sweep"][0]["spectral_radius"]
    for m, rho in data["spectral_radius"].items():
        assert abs(small[m] - rho["without_L"]) < abs(data["sweep"][-1]["spectral_radius"][m] - rho["without_L"])
    first_bad = next((r["L_over_R_s"] for r in data["sweep"] if not r["justified"]), None)
    assert data["limit_L_over_R_s"] == first_bad
    assert ("not justified" in data["statement"]) == (not data["justified_at_study_L"])
    from dfl.design.discretize import discretize_pd
    from dfl.design.drive_loop import spectral_radius_inductance
    from dfl.report.reproduce import hold_pose

    study = load_study(builtin_study_path("puma560"))
    plant = study.plant()
    for meth, tau in data["stability_crossing_L_over_R_s"].items():
        assert 1e-4 < tau < 1e-2
        pl = plant.with_motors(plant.motors.replace(L=plant.motors.R * tau))
        rho = spectral_radius_inductance(discretize_pd(study.gains(), 0.01, meth,
                                                       **({"prewarp": 20.0} if meth == "prewarp" else {})),
                                         pl, hold_pose(study, 0.5))
        assert abs(rho - 1.0) < 1e-5
    assert "tustin" in data["stability_crossing_L_over_R_s"]
    lines = ind.inductance_section(data)
    assert lines[0] == "### Armature inductance" and any("| 10 |" in ln for ln in lines)


def test_insert_section():
    rep = "# r\n\n## What the paper does not report\n\n- a\n\n## Runs\n\nx\n"
    out = ind.insert_section(rep, ["### L", "", "text"])
    assert out.index("### L") < out.index("## Runs") and out.index("- a") < out.index("### L")
    assert ind.insert_section("# r\n", ["### L"]).endswith("### L\n")


def test_bad_sweep():
    with pytest.raises(ValueError, match="sweep: every L/R must be > 0 s"):
        ind.inductance_study(load_study(builtin_study_path("puma560")), sweep=(1e-3, 0.0))


# ------------------------------------------------------------------ the text, on data built by hand (no simulation)
def _built_data():
    run = {"method": "tustin", "L_H": [0.0] * 6, "max_error_rad": [1e-3, 2.5e-3], "peak_current_A": [3.0, 4.25],
           "verdict": "growing", "spectral_radius": 1.04944}
    return {"L_over_R_s": [1e-3, 1e-3, 2e-3], "source": "assumed", "statement": "The statement.",
            "runs": {"tustin_without_L": run,
                     "tustin_with_L": {**run, "L_H": [2.1e-3] * 6, "max_error_rad": [1e-3, 2.75e-3],
                                       "spectral_radius": 1.06},
                     "backward_without_L": {**run, "method": "backward", "verdict": "converged",
                                            "spectral_radius": 0.5}},
            "spectral_radius": {"tustin": {"without_L": 1.04944, "with_L": 1.06},
                                "backward": {"without_L": 0.5, "with_L": 0.51}},
            "sweep": [{"L_over_R_s": 1e-4, "spectral_radius": {"tustin": 1.05, "backward": 0.50004},
                       "stable_run_max_error_rad": 0.00123456, "justified": True},
                      {"L_over_R_s": 1e-2, "spectral_radius": {"tustin": 0.99, "backward": 0.7},
                       "stable_run_max_error_rad": 0.002, "justified": False}]}


def test_built_section_text():
    assert ind.inductance_section(_built_data()) == [
        "### Armature inductance", "",
        "The paper neglects the motors' inductance. Here the current is a state of the simulated plant (L/R = 1, 1, "
        "2 ms, assumed); the controller stays the paper's (L = 0). The statement.", "",
        "| run | L | max abs error (rad) | peak abs current (A) | verdict | spectral radius |",
        "|---|---|---|---|---|---|",
        "| tustin | 0 | 0.0025 | 4.25 | growing | 1.0494 |",
        "| tustin | L/R = 2 ms | 0.00275 | 4.25 | growing | 1.0600 |",      # the largest L/R of the joints
        "| backward | 0 | 0.0025 | 4.25 | converged | 0.5000 |",
        "",
        "Drive-loop spectral radius at the hold pose, without / with the current states, then over the sweep (the "
        "last column: max error of the backward run, rad):", "",
        "| L/R (ms) | tustin | backward | backward max abs error | justified |",
        "|---|---|---|---|---|",
        "| 0 | 1.0494 | 0.5000 | | |",
        "| 0.1 | 1.0500 | 0.5000 | 0.001235 | yes |",
        "| 10 | 0.9900 | 0.7000 | 0.002 | no |",
        "", f"Figure: `{ind.FIGURE_FILE}`.", ""]


def test_built_insert_section():
    lines = ["### L", "", "text"]
    rep = "# r\n\n## What the paper does not report\n\n- a\n\n\n## Runs\n\nx\n"
    assert ind.insert_section(rep, lines) == ("# r\n\n## What the paper does not report\n\n- a\n\n### L\n\ntext"
                                              "\n## Runs\n\nx\n")
    # the heading is the last section, or absent: at the end, after one blank line
    last = "# r\n\n## What the paper does not report\n\n- a\n\n\n"
    assert ind.insert_section(last, lines) == "# r\n\n## What the paper does not report\n\n- a\n\n### L\n\ntext\n"
    assert ind.insert_section("# r\n\n## Runs\n", lines, heading="## Other") == "# r\n\n## Runs\n\n### L\n\ntext\n"
    # a "## " inside the heading's own line does not end the section; a "### " subsection does not either
    rep = "## What the paper does not report\n\n### sub\n\n- b\n## Files\n"
    assert ind.insert_section(rep, lines) == "## What the paper does not report\n\n### sub\n\n- b\n\n### L\n\ntext" \
                                             "\n## Files\n"


def test_built_insert_section_after_a_long_preamble():
    """The section's end is searched after the heading, not before it (a preamble longer than the heading)."""
    preamble = "# Reproduction of the paper\n\n## Summary\n\n" + "A sentence of the summary. " * 4 + "\n\n"
    rep = preamble + "## What the paper does not report\n\n- a\n\n## Runs\n\nx\n"
    assert ind.insert_section(rep, ["### L"]) == preamble + "## What the paper does not report\n\n- a\n\n### L" \
                                                            "\n## Runs\n\nx\n"


def test_check_limits_false_reaches_the_runs():
    """trajectory.check_limits = false: the section's runs (with and without L, and the sweep's) are not
    refused outside the joint limits (they raised a ValueError); the run without L is the study's own."""
    import numpy as np

    from dfl.study import parse_study

    s = parse_study('[robot]\nbuiltin = "puma560"\n[trajectory]\nq_end_rad = [0.7, 0.7, 1.0, 0.7, 0.7, 0.7]\n'
                    'check_limits = false\n')
    assert s.trajectory().evaluate(np.array([1.0]))[0][0, 2] > s.joint_limits[2, 1] + 0.2
    data = ind.inductance_study(s, duration=1.2, sweep=(1e-3,))
    ref = s.with_changes({"simulation": {"method": "backward"}}).simulate_digital(duration=1.2)
    # two integrators (the sampled-law loop, the compiled loop) at rtol 1e-10: 8e-12 apart
    assert data["runs"]["backward_without_L"]["max_error_rad"] == pytest.approx(
        ref.summary().max_abs_error_rad, rel=1e-9)


def test_sweep_sentence_says_from_where_only_when_it_stays_unjustified():
    """'It stops being justified from L/R = X ms on' was said of the smallest unjustified swept value even
    when a larger one was justified again (the PUMA's stable-run error change is not monotone in L/R)."""
    def rows(flags):
        return [{"L_over_R_s": t, "justified": ok} for t, ok in zip((1e-4, 1e-3, 3e-3, 1e-2), flags, strict=True)]

    assert ind._sweep_sentence(rows([True, False, False, False])).startswith(
        "It stops being justified from L/R = 1 ms on (the smallest swept value where")
    s = ind._sweep_sentence(rows([True, False, True, False]))
    assert s.startswith("It is not justified at L/R = 1, 10 ms of the swept values") and s.endswith(
        "justified again at 3 ms."), s
    assert ind._sweep_sentence(rows([True] * 4)) == "It stays justified over the whole sweep (L/R up to 10 ms)."
    # the order of the rows does not matter
    assert ind._sweep_sentence(rows([True, False, False, False])[::-1]) == ind._sweep_sentence(
        rows([True, False, False, False]))


def test_radii_under_model_error_are_those_of_the_law_with_the_nominal_model():
    """With [simulation.mismatch] the runs' law cancels with the nominal model: the section's spectral radii (and
    the L/R sweep's) are that loop's, not the loop of a law that knows the mismatched plant (they were)."""
    from dfl.design.discretize import discretize_pd
    from dfl.design.drive_loop import spectral_radius_inductance
    from dfl.report.reproduce import hold_pose
    from dfl.study import parse_study

    text = builtin_study_path("puma560").read_text().replace(
        "[simulation.mismatch]\nmass_scale = 1.0\npayload_kg = 0.0\n",
        "[simulation.mismatch]\nmass_scale = 1.3\npayload_kg = 2.0\n", 1)
    s = parse_study(text)
    plant, model = s.simulation_plants()
    assert plant is not model and s.simulation_options().payload_kg == 2.0
    data = ind.inductance_study(s, duration=0.03, sweep=(ind.ASSUMED_TIME_CONSTANT_S,))
    pose = hold_pose(s, 0.03)
    plant_L = plant.with_motors(plant.motors.replace(L=plant.motors.R * ind.ASSUMED_TIME_CONSTANT_S))
    for meth in ("tustin", "backward"):
        c = discretize_pd(s.gains(), 0.01, meth)
        for label, pl in (("without_L", plant), ("with_L", plant_L)):
            ours = spectral_radius_inductance(c, pl, pose, controller_plant=model)
            knows = spectral_radius_inductance(c, pl, pose)
            assert data["spectral_radius"][meth][label] == pytest.approx(ours, rel=1e-12)
            assert abs(ours - knows) > 4e-3        # 0.0045 to 0.069 on these four loops (pose 1.8e-4 rad)
        assert data["sweep"][0]["spectral_radius"][meth] == pytest.approx(data["spectral_radius"][meth]["with_L"],
                                                                          rel=1e-12)
