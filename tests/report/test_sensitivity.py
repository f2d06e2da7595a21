"""The perturbations x designs table of dfl reproduce, and its building block."""

import contextlib
import dataclasses
import io
import json

import numpy as np
import pytest

from dfl.cli import main
from dfl.design.discretize import discretize_pd
from dfl.design.drive_loop import analyze_drive_loop
from dfl.report.sensitivity import (SensitivityCase, default_cases, default_perturbations, format_sensitivity_table,
                                    sensitivity_runs, sensitivity_table)
from dfl.study import builtin_study_path, load_study

STUDY = load_study(builtin_study_path("puma560"))
#: The long horizon of these tests. dfl reproduce uses 10 s; 4 s is past the settling of the
#: slowest stable cell (Coulomb friction: 1.9 mrad still moving at 2 s, 0.59 mrad at 3 s) and
#: keeps the table (120 runs) to a few seconds.
LONG = 4.0
DESIGNS = ("tustin", "prewarp", "backward", "filtered_tustin")


@pytest.fixture(scope="module")
def rows():
    cases = {c.label: c for c in default_cases(6)}
    return {r.label: r for r in sensitivity_runs(STUDY, cases.values(), duration=2.0)}


@pytest.fixture(scope="module")
def table():
    return sensitivity_table(STUDY, duration=2.0, long_duration=LONG)


# ----------------------------------------------------------------------------- the table
def test_table_covers_every_perturbation_design_and_delay(table):
    keys = [p.key for p in default_perturbations(6)]
    assert keys == ["nominal", "delay", "encoder_sampled", "encoder_backward_difference", "model_error",
                    "motor_constants", "coulomb", "everything"]
    assert table.designs == DESIGNS
    # every row has delays 0 and 1 but the delay row itself (delay 1 only)
    assert len(table.cells) == (len(keys) - 1) * len(DESIGNS) * 2 + len(DESIGNS)
    for c in table.cells:
        assert c.delay_samples in ((1,) if c.perturbation == "delay" else (0, 1))


def test_a_cell_equals_the_same_run_through_dfl_simulate(table):
    cell = table.cell("encoder_backward_difference", "backward", 0)
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        assert main(["simulate", "--method", "backward", "--encoder-counts", "4096", "--velocity",
                     "backward_difference", "--json"]) == 0
    run = json.loads(out.getvalue())["run"]
    # the same computation (same options, same compiled loop): equal to the last digit
    assert cell.max_abs_error_rad == max(run["max_abs_error_rad"])
    assert cell.saturated_fraction == max(run["saturated_fraction"])
    assert cell.max_abs_voltage_V == max(run["max_abs_voltage_V"])


@pytest.mark.parametrize("key, method, flags", [("nominal", "backward", []),
                                                ("coulomb", "tustin", ["--coulomb"])])
def test_a_cell_at_both_horizons_equals_dfl_simulate(table, key, method, flags):
    """Both horizons of a cell come from one run (its first 2 s are the 2 s run): each equals
    `dfl simulate` with that duration to the last digit, the friction limit cycle of Tustin
    (which amplifies any difference) included."""
    cell = table.cell(key, method, 0)
    for duration, err, sat in ((2.0, cell.max_abs_error_rad, cell.saturated_fraction),
                               (LONG, cell.max_abs_error_long_rad, cell.saturated_fraction_long)):
        out = io.StringIO()
        with contextlib.redirect_stdout(out):
            assert main(["simulate", "--method", method, "--duration", f"{duration:g}", *flags, "--json"]) == 0
        run = json.loads(out.getvalue())["run"]
        assert err == max(run["max_abs_error_rad"]) and sat == max(run["saturated_fraction"])


def test_backward_column_converges_but_friction_settles_slowly(table):
    for p in default_perturbations(6):
        for d in p.delays:
            c = table.cell(p.key, "backward", d)
            assert c.verdict_long == "converged", (p.key, d, c.reason_long)
            # at the paper's 2 s the friction rows are still creeping to rest (not a failure:
            # bounded, settling, converged by the long horizon); every other row has settled
            if p.key in ("coulomb", "everything"):
                assert c.verdict == "bounded" and "not settled" in c.reason, (p.key, d, c.reason)
            else:
                assert c.verdict == "converged", (p.key, d, c.reason)


def test_tustin_is_not_converged_in_the_nominal_row(table):
    c = table.cell("nominal", "tustin", 0)
    assert c.verdict == "growing" and c.verdict_long in ("growing", "saturating")
    assert c.spectral_radius == pytest.approx(1.0494, abs=1e-4)
    # one sample of delay stabilises it on the drive (|z| = 0.976), and the runs agree
    d1 = table.cell("nominal", "tustin", 1)
    assert d1.verdict == d1.verdict_long == "converged"
    rho = analyze_drive_loop(discretize_pd(STUDY.gains(), 0.01, "tustin"), STUDY.plant(), np.full(6, 0.7),
                             delay_samples=1).max_pole_magnitude
    assert d1.spectral_radius == pytest.approx(rho, rel=1e-12) and rho < 1


def test_rows_with_model_error_get_their_own_loops_radius(table):
    """Model-error cells: the drive loop of their mismatched plant, the law cancelling with the nominal model;
    the cells with Coulomb friction (no linearization at rest) are judged on their time series alone."""
    perts = {p.key: p for p in default_perturbations(6)}
    nominal = table.cell("nominal", "backward", 0).spectral_radius
    for key in ("model_error", "motor_constants"):
        opts = dataclasses.replace(STUDY.simulation_options(), method="backward", delay_samples=0,
                                   **perts[key].changes)
        plant, model = STUDY.simulation_plants(opts)
        assert plant is not model
        rho = analyze_drive_loop(discretize_pd(STUDY.gains(), 0.01, "backward"), plant, np.full(6, 0.7),
                                 controller_plant=model).max_pole_magnitude
        cell = table.cell(key, "backward", 0)
        assert cell.spectral_radius == pytest.approx(rho, rel=1e-12)
        assert cell.spectral_radius != pytest.approx(nominal, rel=1e-3)
    for key in ("coulomb", "everything"):
        assert table.cell(key, "backward", 0).spectral_radius is None
    assert table.cell("encoder_sampled", "backward", 0).spectral_radius is not None


def test_findings_quote_the_table(table):
    text = "\n".join(table.findings)
    assert "tustin is not stable even without a perturbation" in text
    assert "prewarp is not stable even without a perturbation" in text
    assert "Stable designs (nominal run converged at both horizons): backward, filtered_tustin." in text
    # the quantization effect on the stable designs, recomputed from the cells
    inc = []
    for m in ("backward", "filtered_tustin"):
        for d in (0, 1):
            c, ref = table.cell("encoder_backward_difference", m, d), table.cell("nominal", m, d)
            inc += [c.max_abs_error_rad - ref.max_abs_error_rad, c.max_abs_error_long_rad - ref.max_abs_error_long_rad]
    assert f"backward-difference velocity adds at most {1e3 * max(inc):.3g} mrad" in text
    assert 0 < max(inc) < 2e-3          # quantization costs the stable designs under 2 mrad
    # the worst Tustin cell is many times the stable designs' under the same perturbation
    assert "own instability, not the perturbation's" in text


def test_markdown_and_summary_rows(table):
    md = format_sensitivity_table(table)
    assert md.count("\n| ") + 1 >= len(default_perturbations(6)) * len(DESIGNS) + 1
    assert "| perturbation | design | delay 0: 2 s | delay 0: 4 s | delay 1: 2 s | delay 1: 4 s |" in md
    rows = table.to_list()
    assert len(rows) == len(table.cells)
    json.dumps(rows)                     # plain data
    r = rows[0]
    for key in ("perturbation", "design", "delay_samples", "max_abs_error_rad", "max_abs_error_long_rad",
                "saturated_fraction", "saturated_fraction_long", "verdict", "verdict_long"):
        assert key in r


def test_processes_give_the_same_rows():
    cases = [SensitivityCase(f"{m} {d}", {"method": m, "delay_samples": d, "duration_s": 0.5})
             for m in ("tustin", "backward") for d in (0, 1)]
    serial = sensitivity_runs(STUDY, cases, processes=1)
    forked = sensitivity_runs(STUDY, cases, processes=2)
    for a, b in zip(serial, forked):
        assert a.label == b.label and a.verdict.verdict == b.verdict.verdict
        assert np.array_equal(a.max_abs_error_rad, b.max_abs_error_rad)


@pytest.mark.parametrize("kw, match", [({"long_duration": 2.0}, "long_duration"),
                                       ({"long_duration": 1.0}, "long_duration"),
                                       ({"processes": 0}, "processes")])
def test_bad_arguments(kw, match):
    with pytest.raises(ValueError, match=match):
        if "processes" in kw:
            sensitivity_runs(STUDY, [SensitivityCase("x", {"duration_s": 0.1})], **kw)
        else:
            sensitivity_table(STUDY, duration=2.0, **kw)


# ----------------------------------------------------------------------------- the building block
def test_default_cases_cover_delay_quantization_model_error_friction():
    labels = " ".join(c.label for c in default_cases(6))
    for word in ("delay", "encoder", "masses", "Coulomb", "backward difference", "filtered PD"):
        assert word in labels


def test_effects_go_the_expected_way(rows):
    paper = rows["Tustin, as the paper"]
    delay = rows["Tustin, one-sample computation delay"]
    heavy = rows["Tustin, true masses +20 %, 1 kg payload (model error)"]
    # the drive-loop analysis says Tustin d = 0 is unstable (|z| = 1.049) and d = 1 is stable (0.976):
    assert np.max(delay.alternating_voltage_V) < 0.01 * np.max(paper.alternating_voltage_V)
    assert paper.verdict.verdict == "growing" and delay.verdict.verdict == "converged"
    # the delay makes the tracking itself worse (phase lag), model error too
    assert np.max(delay.max_abs_error_rad) > np.max(paper.max_abs_error_rad)
    assert np.max(heavy.max_abs_error_rad) > 2 * np.max(paper.max_abs_error_rad)
    for r in rows.values():
        assert not r.diverged and np.all(r.max_abs_voltage_V <= 40.0 + 1e-9)


def test_paper_row_equals_the_plain_run(rows):
    r = STUDY.simulate_digital(duration=2.0, output="dense")      # the table reports inter-sample extremes
    assert np.allclose(rows["Tustin, as the paper"].max_abs_error_rad, r.summary().max_abs_error_rad, rtol=1e-12)


@pytest.mark.parametrize("design, simulated, case_method", [
    ({}, "prewarp", "tustin"),                                        # was a RuntimeError
    ({"derivative_filter_tau_s": 0.002}, "filtered_tustin", "tustin"),  # was a RuntimeError
    ({"derivative_filter_tau_s": 0.002}, "tustin", "filtered_tustin"),  # was a RuntimeError
    ({"prewarp_rad_s": 60.0}, "tustin", "prewarp"),
])
def test_a_case_of_another_method_is_that_methods_study_run(design, simulated, case_method):
    """A case that changes the method runs the study of that method: its own prewarp frequency and
    derivative filter (the design's), none of the simulated method's."""
    study = STUDY.with_changes({"design": design, "simulation": {"method": simulated}})
    (row,) = sensitivity_runs(study, [SensitivityCase("m", {"method": case_method})], duration=0.5,
                              drive_loop=False)
    ref = study.with_changes({"simulation": {"method": case_method}}).simulate_digital(duration=0.5, output="dense")
    assert row.method == case_method
    np.testing.assert_allclose(row.max_abs_error_rad, ref.summary().max_abs_error_rad, rtol=1e-12, atol=0)
    if case_method != "tustin":   # the design's value takes effect: the default one gives another run
        plain = STUDY.with_changes({"simulation": {"method": case_method}}).simulate_digital(duration=0.5,
                                                                                             output="dense")
        assert np.max(np.abs(row.max_abs_error_rad / plain.summary().max_abs_error_rad - 1)) > 1e-4


def test_table_and_dict(rows):
    text = format_sensitivity_table(rows.values())
    assert text.count("\n") == len(rows) + 1 and "| case |" in text
    d = next(iter(rows.values())).to_dict()
    assert len(d["max_abs_error_rad"]) == 6 and d["diverged"] == "" and d["verdict"] == "growing"


def test_a_diverging_case_is_reported_not_raised():
    case = SensitivityCase("Tustin at Ts = 0.05 s, no saturation", {"method": "tustin", "Ts_s": 0.05,
                                                                     "saturate": False})
    (row,) = sensitivity_runs(STUDY, [case], duration=2.0)
    assert "diverged at t = " in row.diverged and row.max_abs_error_rad is None
    assert row.verdict.verdict == "diverged"
    assert "diverged" in format_sensitivity_table([row])


def test_forked_workers_end_even_when_the_parent_handles_sigterm():
    # a parent whose SIGTERM handler does not exit (as dfl's CLI installs one) must not keep
    # the pool's workers alive: they reset SIGTERM and the pool ends them on its own
    import signal

    previous = signal.signal(signal.SIGTERM, lambda signum, frame: None)
    try:
        cases = [SensitivityCase(f"{m}", {"method": m, "duration_s": 0.1}) for m in ("tustin", "backward")]
        rows = sensitivity_runs(STUDY, cases, processes=2)
        assert [r.label for r in rows] == ["tustin", "backward"]
    finally:
        signal.signal(signal.SIGTERM, previous)


# ----------------------------------------------------------------------------- the text, on tables built by hand
# (no simulation: every number of the findings is written out here from the cells below)
def _cell(p, label, m, d, err, err_long, verdict="converged", verdict_long="converged", sat=0.0, sat_long=0.0):
    from dfl.report.sensitivity import SensitivityCell

    return SensitivityCell(p, label, m, d, err, err_long, sat, sat_long, 10.0, verdict, verdict_long,
                           f"{verdict} because", f"{verdict_long} because", None, None)


def _built_table(nominal_delays=(0, 1)):
    from dfl.report.sensitivity import Perturbation, SensitivityTable, sensitivity_findings

    P = (Perturbation("nominal", "nominal", {}, nominal_delays), Perturbation("delay", "one-sample delay", {}, (1,)),
         Perturbation("encoder", "encoder", {}, (0, 1)), Perturbation("coulomb", "Coulomb", {}, (0,)))
    cells = [
        # backward: converged at both horizons with and without the delay (the stable design)
        _cell("nominal", "nominal", "backward", 0, 1.0e-3, 1.1e-3),
        _cell("nominal", "nominal", "backward", 1, 1.5e-3, 1.6e-3),
        # tustin: growing; filtered_tustin converged at 2 s only: neither is stable
        _cell("nominal", "nominal", "tustin", 0, 2.0e-3, 5.0e-3, "growing", "saturating"),
        _cell("nominal", "nominal", "tustin", 1, 1.2e-3, 1.3e-3),
        _cell("nominal", "nominal", "filtered_tustin", 0, 1.1e-3, 1.2e-3, "converged", "bounded"),
        _cell("nominal", "nominal", "filtered_tustin", 1, 1.1e-3, 1.2e-3),
        # the delay row is compared with the nominal delay-0 cell: +2.0 and +2.1 mrad (not +1.5, +1.6)
        _cell("delay", "one-sample delay", "backward", 1, 3.0e-3, 3.2e-3, sat=0.25),
        _cell("delay", "one-sample delay", "tustin", 1, 9.0e-3, 9.0e-3),
        _cell("delay", "one-sample delay", "filtered_tustin", 1, 1.0e-3, 1.0e-3),
        # encoder: +0.4, +0.2 mrad at delay 0; at delay 1 the long run diverges (no long error)
        _cell("encoder", "encoder", "backward", 0, 1.4e-3, 1.3e-3),
        _cell("encoder", "encoder", "backward", 1, 1.5e-3, None, "converged", "diverged"),
        _cell("encoder", "encoder", "tustin", 0, 8.0e-3, 9.0e-3, "growing", "growing"),
        _cell("encoder", "encoder", "tustin", 1, 1.0e-3, 1.0e-3),
        _cell("encoder", "encoder", "filtered_tustin", 0, 1.5e-3, 1.5e-3),
        _cell("encoder", "encoder", "filtered_tustin", 1, 1.0e-3, 1.0e-3),
        # Coulomb: the stable design diverges at both horizons
        _cell("coulomb", "Coulomb", "backward", 0, None, None, "diverged", "diverged"),
        _cell("coulomb", "Coulomb", "tustin", 0, 3.0e-3, 3.0e-3, "growing", "growing"),
        _cell("coulomb", "Coulomb", "filtered_tustin", 0, None, None, "diverged", "diverged"),
    ]
    cells = [c for c in cells if c.perturbation != "nominal" or c.delay_samples in nominal_delays]
    table = SensitivityTable(tuple(cells), P, ("backward", "tustin", "filtered_tustin"), 2.0, 10.0)
    return dataclasses.replace(table, findings=tuple(sensitivity_findings(table)))


def test_built_table_findings():
    assert list(_built_table().findings) == [
        "tustin is not stable even without a perturbation: its nominal run is growing at 2 s and saturating at 10 s; "
        "its cells measure that instability as much as the perturbation.",
        # only bounded at 10 s: not settled, which says nothing about its stability (it was called
        # "not stable even without a perturbation", which a bounded run does not show)
        "filtered_tustin has not settled without a perturbation: its nominal run is converged at 2 s and bounded "
        "at 10 s (not converged at both); its cells are not used to attribute effects to the perturbations.",
        "Stable designs (nominal run converged at both horizons): backward.",
        "On the stable designs, one-sample delay adds at most 2.1 mrad to max |e| and leaves every run converged.",
        "On the stable designs, encoder adds at most 0.4 mrad to max |e|; not converged (paper horizon / long): "
        "backward delay 1: converged / diverged.",
        "On the stable designs, Coulomb: every run diverged; not converged (paper horizon / long): backward delay 0: "
        "diverged / diverged.",
        # 8 mrad against the best stable 1.4 mrad under the encoder: 5.71 times; Coulomb has no stable error
        "On tustin (delay 0) the same perturbations look 5.71 times worse at most ('encoder': 8 mrad, growing, "
        "against 1.4 mrad on the stable designs): that excess is tustin's own instability, not the perturbation's.",
        # (no "own instability" sentence for filtered_tustin: it is not shown unstable)
        # backward's Coulomb cell diverged: the worst cell is the worst that ran to the end, and says so
        "The worst stable-design cell that ran to the end (diverged: backward delay 0 under 'Coulomb') is backward "
        "with delay 1 under 'one-sample delay': 3 mrad over 2 s, within the paper's 8 mrad.",
    ]


def test_built_table_worst_cell_at_and_beyond_the_spec():
    from dfl.report.sensitivity import TRACKING_SPEC_RAD, sensitivity_findings

    t = _built_table()
    for err, word in ((TRACKING_SPEC_RAD, "within"), (TRACKING_SPEC_RAD * (1 + 1e-9), "beyond")):
        cells = tuple(dataclasses.replace(c, max_abs_error_rad=err) if (c.perturbation, c.design) == ("delay",
                                                                                                     "backward") else c
                      for c in t.cells)
        last = sensitivity_findings(dataclasses.replace(t, cells=cells))[-1]
        assert last.endswith(f"over 2 s, {word} the paper's 8 mrad."), last


def test_built_table_without_a_stable_design():
    from dfl.report.sensitivity import sensitivity_findings

    t = _built_table()
    # backward's long nominal run only bounded: no design converged at both horizons, nothing attributed
    cells = tuple(dataclasses.replace(c, verdict_long="bounded") if (c.perturbation, c.design, c.delay_samples)
                  == ("nominal", "backward", 0) else c for c in t.cells)
    f = sensitivity_findings(dataclasses.replace(t, cells=cells))
    assert len(f) == 4 and f[0].startswith("backward has not settled without a perturbation: its nominal run is "
                                           "converged at 2 s and bounded at 10 s")
    assert f[-1] == ("No design is converged in the nominal row: no effect below can be attributed to a "
                     "perturbation alone.")
    # a nominal row without delay 0: no design is judged either way
    assert _built_table(nominal_delays=(1,)).findings == (f[-1],)


def test_an_unstable_design_no_worse_than_the_stable_ones_is_not_blamed():
    # tustin grows in its nominal run, but under the encoder its error (1.2 mrad) is below the stable
    # design's (1.4 mrad): "look 0.857 times worse ... that excess is tustin's own instability" would be
    # false; the sentence says it is no worse
    from dfl.report.sensitivity import sensitivity_findings

    t = _built_table()
    cells = tuple(dataclasses.replace(c, max_abs_error_rad=1.2e-3) if (c.perturbation, c.design, c.delay_samples)
                  == ("encoder", "tustin", 0) else c for c in t.cells)
    f = sensitivity_findings(dataclasses.replace(t, cells=cells))
    ratio = 1.2e-3 / 1.4e-3     # the encoder is tustin's only row with a stable error (Coulomb diverged there)
    assert ("On tustin (delay 0) the same perturbations look no worse than on the stable designs (at most "
            f"{ratio:.3g} times, 'encoder': 1.2 mrad, growing, against 1.4 mrad on the stable designs).") in f
    assert not any("tustin's own instability" in x for x in f)


def test_built_table_markdown_and_rows():
    t = _built_table()
    md = format_sensitivity_table(t)
    lines = md.splitlines()
    assert lines[:2] == ["| perturbation | design | delay 0: 2 s | delay 0: 10 s | delay 1: 2 s | delay 1: 10 s |",
                         "|---|---|---|---|---|---|"]
    assert len(lines) == 2 + 4 * 3 + 1 + len(t.findings)
    assert lines[2] == ("| nominal | backward | 1 mrad, 0 % sat, converged | 1.1 mrad, 0 % sat, converged | "
                        "1.5 mrad, 0 % sat, converged | 1.6 mrad, 0 % sat, converged |")
    assert lines[5] == ("| one-sample delay | backward | — | — | 3 mrad, 25 % sat, converged | "
                        "3.2 mrad, 0 % sat, converged |")
    assert lines[8] == ("| encoder | backward | 1.4 mrad, 0 % sat, converged | 1.3 mrad, 0 % sat, converged | "
                        "1.5 mrad, 0 % sat, converged | diverged |")
    assert lines[11] == "| Coulomb | backward | diverged | diverged | — | — |"
    assert lines[14] == "" and lines[15:] == [f"- {f}" for f in t.findings]
    no_findings = format_sensitivity_table(dataclasses.replace(t, findings=()))
    assert no_findings == "\n".join(lines[:14])
    assert t.cell("encoder", "backward", 1).max_abs_error_long_rad is None
    with pytest.raises(KeyError, match=r"no cell \('delay', 'backward', delay 0\)"):
        t.cell("delay", "backward", 0)
    rows = t.to_list()
    assert len(rows) == len(t.cells) and rows[0]["max_abs_error_rad"] == 1.0e-3
    inf = dataclasses.replace(t.cells[0], growth_factor_per_sample=float("inf"), spectral_radius=float("nan"))
    d = inf.to_dict()
    assert d["growth_factor_per_sample"] is None and d["spectral_radius"] is None and d["max_abs_error_long_rad"] == \
        1.1e-3
    json.dumps(rows, allow_nan=False)


def test_built_table_unstable_design_takes_the_largest_ratio():
    from dfl.report.sensitivity import Perturbation, sensitivity_findings

    t = _built_table()
    # Coulomb now has a stable error (1 mrad) and 9 mrad on tustin: 9 times, more than the encoder's 5.71
    cells = [dataclasses.replace(c, max_abs_error_rad=1e-3, verdict="converged")
             if (c.perturbation, c.design) == ("coulomb", "backward") else
             dataclasses.replace(c, max_abs_error_rad=9e-3) if (c.perturbation, c.design) == ("coulomb", "tustin")
             else c for c in t.cells]
    # and a row with the delay column only, which the delay-0 comparison leaves out
    late = Perturbation("late", "late only", {}, (1,))
    cells += [_cell("late", "late only", m, 1, 1e-3, 1e-3) for m in t.designs]
    f = sensitivity_findings(dataclasses.replace(t, cells=tuple(cells), perturbations=t.perturbations + (late,)))
    assert ("On tustin (delay 0) the same perturbations look 9 times worse at most ('Coulomb': 9 mrad, growing, "
            "against 1 mrad on the stable designs)") in "\n".join(f)


def test_built_worst_joint():
    from dfl.report.sensitivity import _worst

    # a cell's metric is the worst joint's; a diverged run has none
    assert _worst(np.array([1e-3, 3e-3, 2e-3])) == 3e-3 and type(_worst(np.array([1.0]))) is float
    assert _worst(None) is None


def test_built_rows_markdown():
    from dfl.report.sensitivity import SensitivityRow
    from dfl.simulate.verdict import RunVerdict

    v = RunVerdict("converged", "settled", 0.5, 0.1, 0.0, 1e-4, 1e-6)
    ok = SensitivityRow("case a", "tustin", np.array([1e-3, 2.5e-3]), np.array([5e-4, 1e-3]), np.array([3.0, 12.5]),
                        np.array([0.0, 0.125]), np.array([0.01, 0.2]), verdict=v)
    bad = SensitivityRow("case b", "tustin", None, None, None, None, None, diverged="diverged at t = 0.5 s")
    assert format_sensitivity_table([ok, bad]).splitlines() == [
        "| case | max abs error (rad) | rms error (rad) | max abs V (V) | saturated samples | alternating V (V) | "
        "verdict |", "|---|---|---|---|---|---|---|",
        "| case a | 0.0025 | 0.001 | 12.5 | 12.5% | 0.2 | converged |",
        "| case b | diverged: diverged at t = 0.5 s | | | | |  |"]   # no verdict


def test_a_motor_table_without_coulomb_friction_gets_the_table_without_that_row(tmp_path):
    """`dfl reproduce` of a study whose motors have no Coulomb friction (examples/planar2 and
    examples/ur5, a study from `dfl init`) stopped on the table's friction row after every run and
    figure ('simulation.mismatch.coulomb: the motor table has no Coulomb friction'; with forked
    workers it hung). The row is left out and the everything row is all the others: its cell is
    the run `dfl simulate` makes of a study file with that model error, without friction."""
    from pathlib import Path

    path = Path(__file__).resolve().parents[2] / "examples" / "planar2" / "study.toml"
    study = load_study(path)
    t = sensitivity_table(study, duration=0.5, long_duration=0.6, processes=1)
    assert not study.has_coulomb_friction and STUDY.has_coulomb_friction
    assert [p.key for p in default_perturbations(2, coulomb=False)] == [
        "nominal", "delay", "encoder_sampled", "encoder_backward_difference", "model_error", "motor_constants",
        "everything"]
    assert {c.perturbation for c in t.cells} == {p.key for p in default_perturbations(2, coulomb=False)}
    mismatched = tmp_path / "study.toml"
    mismatched.write_text(path.read_text() + "\n[simulation.mismatch]\nmass_scale = 1.2\npayload_kg = 1.0\n"
                          "km_scale = 0.9\nkb_scale = 1.1\nR_scale = 1.1\n")
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        assert main(["simulate", "--config", str(mismatched), "--method", "tustin", "--delay", "1",
                     "--encoder-counts", "4096", "--velocity", "backward_difference", "--duration", "0.5",
                     "--json"]) == 0
    run = json.loads(out.getvalue())["run"]
    cell = t.cell("everything", "tustin", 1)
    assert cell.max_abs_error_rad == max(run["max_abs_error_rad"])
    assert cell.saturated_fraction == max(run["saturated_fraction"])


def test_default_cases_of_a_study_without_friction_run():
    """sensitivity_runs(study) of a motor table without Coulomb friction (examples/ur5) stopped with
    'simulation.mismatch.coulomb: the motor table has no Coulomb friction' (default_cases had a friction case)."""
    from pathlib import Path

    ur5 = load_study(Path(__file__).resolve().parents[2] / "examples" / "ur5" / "study.toml")
    assert not ur5.has_coulomb_friction
    cases = default_cases(ur5.n, coulomb=False)
    assert not any(c.changes.get("coulomb") for c in cases)
    assert len(cases) == len(default_cases(ur5.n)) - 1
    rows = sensitivity_runs(ur5, cases[:2], duration=0.05)
    assert len(rows) == 2 and all(r.max_abs_error_rad is not None for r in rows)
    assert len(sensitivity_runs(ur5, None, duration=0.05)) == len(cases)
