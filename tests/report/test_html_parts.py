"""The parts of the report.html pages on hand-built inputs (no simulation): number and verdict formatting,
the claims/findings/sensitivity/inductance sections, the embedded figures and the chart's data."""

import base64
import csv

import numpy as np
import pytest

from dfl.design import format_poly, format_tf
from dfl.report import html_figures as hf
from dfl.report import html_format as fmt
from dfl.report import html_sections as hs


# ----------------------------------------------------------------------------- html_format
@pytest.mark.parametrize("verdict, cls", [
    (None, "none"), ("", "none"), ("  ", "none"), ("-", "none"), ("n/a", "none"), ("not applicable", "none"),
    ("agrees", "good"), ("Holds", "good"), ("converged", "good"), (" holds ", "good"),
    ("agrees to 4 decimals", "good"), ("holds: 3 of 3", "good"),
    ("holds until 2.12 s", "warn"), ("agrees, then stops", "warn"), ("holds but saturates", "warn"),
    ("converged then grew", "warn"), ("differs in the 4th decimal", "warn"), ("incomplete", "warn"),
    ("bounded", "warn"),
    ("does not hold", "bad"), ("Does not hold: saturates from 2.12 s", "bad"), ("fails", "bad"),
    ("not stable", "bad"), ("unstable", "bad"), ("diverged", "bad"), ("growing chatter", "bad"),
    ("saturating", "bad"),
])
def test_verdict_class(verdict, cls):
    assert fmt.verdict_class(verdict) == cls


def test_num():
    assert fmt._num(None) == "-"
    assert fmt._num("given") == "given"
    assert fmt._num(1.234567) == "1.235"                    # default: 4 significant digits
    assert fmt._num(1.234567, ".3g", "s") == "1.23 s"
    assert fmt._num(2, "g") == "2"
    assert fmt._num(0.5, ".2f", "") == "0.50"
    assert fmt._num(float("inf"), ".3g", "V") == "inf"
    assert fmt._num(-np.inf) == "-inf"
    assert fmt._num(np.float64(3.0), "g", "rad") == "3 rad"


def test_vec():
    assert fmt._vec(None) == "-"
    assert fmt._vec([]) == "-"
    assert fmt._vec(2.5, "g", "V") == "2.5 V"               # a scalar
    assert fmt._vec([3, 3, 3], "g", "V") == "3 V (all joints)"
    assert fmt._vec((1.0, 1.0)) == "1 (all joints)"
    assert fmt._vec([5.0], "g") == "5 (all joints)"          # one joint
    assert fmt._vec([1, 2.5], "g", "V") == "[1, 2.5] V"
    assert fmt._vec([1, 2.5], "g") == "[1, 2.5]"
    assert fmt._vec([1.23456, 2]) == "[1.235, 2]"
    assert fmt._vec(["sourced", "derived"]) == "[sourced, derived]"


def test_worst_is_the_largest_value_and_its_joint():
    assert fmt._worst(None) == (None, None)
    assert fmt._worst([]) == (None, None)
    assert fmt._worst([None, None]) == (None, None)
    assert fmt._worst([1.0, None, 3.0, 2.0]) == (3.0, 3)
    assert fmt._worst([-5.0, 1.0]) == (1.0, 2)              # signed, not absolute
    assert fmt._worst([4.0]) == (4.0, 1)
    value, joint = fmt._worst([2, 7, 7])
    assert (value, joint) == (7.0, 2) and isinstance(value, float) and isinstance(joint, int)


def test_poly_tf_z():
    p = [1.0, -1.23456, 0.5]
    assert fmt._poly(p) == format_poly(p, decimals=4)
    assert fmt._poly(p, 2) == format_poly(p, decimals=2)
    assert fmt._poly(p) != fmt._poly(p, 2)
    num, den = [0.123456, -0.1], [1.0, 1.0]
    assert fmt._tf(num, den) == format_tf(num, den, decimals=2)
    assert fmt._tf(num, den) != format_tf(num, den, decimals=3)
    assert fmt._z([0.5, 0.0]) == "0.5000"
    assert fmt._z([0.5, 1e-13]) == "0.5000"                  # imaginary part below 1e-12: real
    assert fmt._z([0.5, 1e-12]) == "0.5000 + 0.0000j"        # at the bound: complex
    assert fmt._z([0.5, -0.25]) == "0.5000 - 0.2500j"
    assert fmt._z((-1.0, 0.125), 3) == "-1.000 + 0.125j"
    assert fmt._z(0.3) == "0.3000"
    assert fmt._z(-2, 2) == "-2.00"


def test_run_verdict_stability_and_provenance_classes():
    assert fmt._run_verdict({"verdict": "converged"}) == "converged"
    assert fmt._run_verdict({"verdict": {"verdict": "bounded", "class": "x"}}) == "bounded"
    assert fmt._run_verdict({"verdict": {"class": "diverged", "label": "y"}}) == "diverged"
    assert fmt._run_verdict({"verdict": {"label": "growing"}}) == "growing"
    assert fmt._run_verdict({}) is None
    assert fmt._stability_class("unstable (|z| = 1.05)") == "bad"
    assert fmt._stability_class("Marginally stable") == "warn"
    assert fmt._stability_class("asymptotically stable") == "good"
    assert fmt._stability_class("stable") == "none"
    assert fmt._stability_class("") == fmt._stability_class(None) == "none"
    assert fmt._provenance_kind("assumed (no source)") == "assumed"
    assert fmt._provenance_kind("derived from the paper's table") == "derived"
    assert fmt._provenance_kind("Sourced: Armstrong 1986") == "sourced"
    assert fmt._provenance_kind("assumed, derived") == "assumed"
    assert fmt._provenance_kind("derived, sourced") == "derived"
    assert fmt._provenance_kind("paper, Table 1") == "sourced"    # any other label: a source
    assert fmt._provenance_kind("") == fmt._provenance_kind(None) == "derived"


# ----------------------------------------------------------------------------- html_sections
def _claims_summary():
    return {"claims": [
        {"key": "gains", "claim": "the gains", "paper": "Kp = 1", "ours": "Kp = 1", "verdict": "agrees"},
        {"id": "tustin", "claim": "Tustin tracks", "paper": "p", "ours": "o", "verdict": "does not hold",
         "verdict_long": "does not hold", "stops_holding_s": 2, "why": "it chatters"},
        {"claim": "prewarp tracks", "verdict": "", "verdict_long": "holds until 3 s", "stops_holding_s": 3.14159,
         "note": "a note"},
        {"claim": "odd", "verdict": None, "verdict_long": None, "stops_holding_s": "soon", "why": None},
    ]}


def test_claims_rows():
    rows, has_long = hs._claims(_claims_summary())
    assert has_long
    assert [r["n"] for r in rows] == [1, 2, 3, 4]
    assert [r["id"] for r in rows] == ["gains", "tustin", "3", "4"]
    assert [r["claim"] for r in rows] == ["the gains", "Tustin tracks", "prewarp tracks", "odd"]
    assert rows[0]["paper"] == "Kp = 1" and rows[2]["paper"] == "" and rows[2]["ours"] == ""
    assert [r["verdict"] for r in rows] == ["agrees", "does not hold", "-", "-"]
    assert [r["verdict_class"] for r in rows] == ["good", "bad", "none", "none"]
    assert [r["verdict_long"] for r in rows] == ["-", "does not hold", "holds until 3 s", "-"]
    assert [r["verdict_long_class"] for r in rows] == ["none", "bad", "warn", "none"]
    assert [r["stops"] for r in rows] == ["", "stops holding at t = 2 s", "stops holding at t = 3.14 s", ""]
    assert [r["stops_s"] for r in rows] == [None, 2.0, 3.14159, None]
    assert [r["why"] for r in rows] == ["", "it chatters", "a note", ""]
    rows, has_long = hs._claims({"claims": [{"claim": "x", "verdict": "holds"}]})
    assert not has_long and rows[0]["verdict_long"] == "-"
    assert hs._claims({}) == ([], False)


def test_verdict_counts_leave_out_the_dash():
    rows, _ = hs._claims(_claims_summary())
    assert hs._verdict_counts(rows, "verdict") == [{"verdict": "agrees", "count": 1, "cls": "good"},
                                                   {"verdict": "does not hold", "count": 1, "cls": "bad"}]
    assert hs._verdict_counts(rows, "verdict_long") == [{"verdict": "does not hold", "count": 1, "cls": "bad"},
                                                        {"verdict": "holds until 3 s", "count": 1, "cls": "warn"}]
    rows = [{"v": "holds"}, {"v": "-"}, {"v": "holds"}]
    assert hs._verdict_counts(rows, "v") == [{"verdict": "holds", "count": 2, "cls": "good"}]


def test_analysis_picks_method_and_delay():
    a0, a1, b0 = ({"method": "tustin", "delay_samples": 0}, {"method": "tustin", "delay_samples": 1},
                  {"method": "backward", "delay_samples": 0})
    summary = {"design": {"stability": [b0, a1, a0], "drive_stability": [a1]}}
    assert hs._analysis(summary, "tustin", 0) is a0
    assert hs._analysis(summary, "tustin", 1) is a1
    assert hs._analysis(summary, "backward", 0) is b0
    assert hs._analysis(summary, "backward", 1) is None
    assert hs._analysis(summary, "tustin", 1, "drive_stability") is a1
    assert hs._analysis(summary, "tustin", 0, "drive_stability") is None
    assert hs._analysis({}, "tustin", 0) is None


def _findings_summary(*, stable=False, dominant=True, n_stops=2):
    claims = [{"claim": f"claim {i}", "verdict": "agrees" if i else "does not hold",
               "verdict_long": "does not hold" if i < 2 else "holds",
               "stops_holding_s": (1.5 + i if i < n_stops else None)} for i in range(5)]
    drive = {"method": "tustin", "delay_samples": 0, "stable": stable, "max_pole_magnitude": 1.05, "Ts_s": 0.01}
    if dominant:
        drive["dominant_pole"] = [-1.05, 0.0]
    return {"claims": claims,
            "design": {"drive_stability": [drive,
                                           {"method": "backward", "delay_samples": 0, "stable": True},
                                           {"method": "forward", "delay_samples": 0, "stable": False},
                                           {"method": "prewarp", "delay_samples": 0, "stable": True},
                                           {"method": "zoh", "delay_samples": 1, "stable": True},
                                           {"method": "matched", "delay_samples": 0, "stable": True}],
                       "stability": [{"method": "tustin", "delay_samples": 0, "phase_margin_deg": 61.6,
                                      "hidden_modes": [{"on_or_outside_unit_circle": False},
                                                       {"on_or_outside_unit_circle": True}]},
                                     {"method": "tustin", "delay_samples": 1, "phase_margin_deg": 32.4}]},
            "runs": {"digital_tustin_long": {"duration_s": 10.0, "verdict": {"verdict": "growing"},
                                             "verdict_evidence": {"reason": "the amplitude grows"}},
                     "continuous": {"max_abs_error_rad": [1e-12, 3e-11, None]}},
            "figures": {"fig14_long_horizon.png": "c"}}


def test_findings_quote_the_summary_numbers():
    summary = _findings_summary()
    claims, _ = hs._claims(summary)
    out = hs._findings(summary, claims)
    texts = [f["text"] for f in out]
    assert texts[0] == "4 of 5 claims of the paper agree or hold at its horizon; #1 (claim 0) does not hold; " \
                       "over the long horizon 2 do not hold."
    assert out[0]["href"] == "#claims" and out[0]["key"] is False
    # 1.05 ** (1 / 0.01) = 1.05 ** 100 = 131.5
    assert texts[1] == ("On the electrically driven arm the paper's Tustin loop is unstable: its mode at z = -1 moves "
                        "to z = -1.050, |z| = 1.050, so the motor voltages chatter with an amplitude growing x1.050 "
                        "per sample (x132 per second).")
    assert out[1]["key"] is True and out[1]["href"] == "#fig09_motor_voltages.png"
    assert texts[2] == ("Over the long horizon (10 s) the Tustin run is growing: the amplitude grows; the paper's "
                        "claims stop holding from t = 1.5 s (claim 0), 2.5 s (claim 1).")
    assert out[2]["href"] == "#fig14_long_horizon.png" and out[2]["key"] is False
    assert texts[3].startswith("Tustin's controller pole at z = -1 cancels the zero of the zero-order hold")
    assert out[3]["href"] == "#fig13_z_plane.png"
    assert texts[4] == "A one-sample computation delay cuts the phase margin from 62 deg to 32 deg."
    assert out[4]["href"] == "#margins"
    assert texts[5] == "On the driven arm backward and matched stay stable (the alternatives to Tustin)."
    assert texts[6] == ("The continuous loop tracks to round-off (3e-11 rad): every error of the digital runs comes "
                        "from sampling, hold and digitizing.")
    assert len(out) == 7 and [f["key"] for f in out] == [False, True] + [False] * 5


def test_findings_variants():
    summary = _findings_summary(stable=True, dominant=False, n_stops=5)
    summary["design"]["stability"][0]["hidden_modes"] = [{"on_or_outside_unit_circle": False}]
    summary["design"]["stability"][1]["phase_margin_deg"] = None
    summary["runs"]["continuous"]["max_abs_error_rad"] = [1e-9]      # not below the round-off bound
    summary["runs"]["digital_tustin_long"]["verdict_evidence"] = {}
    summary["figures"] = {}
    claims, _ = hs._claims(summary)
    out = hs._findings(summary, claims)
    texts = [f["text"] for f in out]
    assert texts[1] == "On the electrically driven arm the Tustin loop is stable (max |z| = 1.050)."
    assert out[1]["href"] == "#drive" and out[1]["key"] is False
    assert texts[2] == ("Over the long horizon (10 s) the Tustin run is growing; the paper's claims stop holding "
                        "from t = 1.5 s (claim 0), 2.5 s (claim 1), 3.5 s (claim 2) and 2 more.")
    assert out[2]["href"] == "#runs"
    assert len(out) == 4 and texts[3].startswith("On the driven arm backward and matched")
    # the unstable loop without a dominant pole: its magnitude; a zero sampling period: no rate per second
    summary = _findings_summary(dominant=False)
    summary["design"]["drive_stability"][0]["Ts_s"] = 0.0
    out = hs._findings(summary, hs._claims(summary)[0])
    assert "moves to |z| = 1.050, |z| = 1.050" in out[1]["text"]
    assert out[1]["text"].endswith("growing x1.050 per sample.")
    # exactly three stops: no "and ... more"
    summary = _findings_summary(n_stops=3)
    out = hs._findings(summary, hs._claims(summary)[0])
    assert out[2]["text"].endswith("2.5 s (claim 1), 3.5 s (claim 2).")
    # no claims, no design, no runs: nothing to say
    assert hs._findings({}, []) == []
    two_bad = [{"n": 1, "claim": "a", "verdict_class": "bad", "verdict_long_class": "none"},
               {"n": 2, "claim": "b", "verdict_class": "bad", "verdict_long_class": "none"}]
    assert hs._findings({}, two_bad)[0]["text"] == "0 of 2 claims of the paper agree or hold at its horizon; " \
                                                   "#1 (a), #2 (b) do not hold."


def test_findings_drive_loop_without_a_stable_flag_is_stable():
    summary = _findings_summary()
    summary["design"]["drive_stability"][0].pop("stable")
    out = hs._findings(summary, hs._claims(summary)[0])
    assert out[1]["text"] == "On the electrically driven arm the Tustin loop is stable (max |z| = 1.050)."


def test_findings_without_a_long_verdict_or_a_stops_list():
    summary = _findings_summary()
    summary["runs"]["digital_tustin_long"]["verdict"] = None
    summary["runs"]["continuous"] = {"max_abs_error_rad": []}
    out = hs._findings(summary, hs._claims(summary)[0])
    assert not any(f["text"].startswith("Over the long horizon") for f in out)
    assert not any(f["text"].startswith("The continuous loop") for f in out)
    summary = _findings_summary(n_stops=0)
    out = hs._findings(summary, hs._claims(summary)[0])
    assert out[2]["text"] == "Over the long horizon (10 s) the Tustin run is growing: the amplitude grows."


def test_sensitivity_table():
    cells = [
        {"perturbation": "mass", "label": "mass +10 %", "design": "tustin", "delay_samples": 0,
         "max_abs_error_rad": 0.0015, "saturated_fraction": 0.25, "verdict": "holds",
         "max_abs_error_long_rad": None, "verdict_long": None, "reason_long": "blew up"},
        {"perturbation": "mass", "label": "mass +10 %", "design": "tustin", "delay_samples": 1,
         "max_abs_error_rad": 0.0123456, "saturated_fraction": None, "verdict": "does not hold", "reason": "sat",
         "max_abs_error_long_rad": 2e-4, "saturated_fraction_long": 0.004, "verdict_long": "holds"},
        {"perturbation": "friction", "design": "backward", "delay_samples": 1,
         "max_abs_error_rad": 1e-3, "saturated_fraction": 0.0},
    ]
    t = hs._sensitivity_table(cells, [2.0, 10.0])
    assert t["head"] == ["delay 0: 2 s", "delay 0: 10 s", "delay 1: 2 s", "delay 1: 10 s"]
    assert [(r["label"], r["design"]) for r in t["rows"]] == [("mass +10 %", "tustin"), ("friction", "backward")]
    e = t["rows"][0]["entries"]
    assert e[0] == {"text": "1.5 mrad, 25 % sat", "verdict": "holds", "cls": "good", "reason": ""}
    assert e[1] == {"text": "diverged", "verdict": "diverged", "cls": "bad", "reason": "blew up"}
    assert e[2] == {"text": "12.3 mrad, 0 % sat", "verdict": "does not hold", "cls": "bad", "reason": "sat"}
    assert e[3] == {"text": "0.2 mrad, 0 % sat", "verdict": "holds", "cls": "good", "reason": ""}
    f = t["rows"][1]["entries"]
    assert f[:2] == [None, None]                              # no delay-0 cell for this row
    assert f[2] == {"text": "1 mrad, 0 % sat", "verdict": "", "cls": "none", "reason": ""}
    assert f[3] == {"text": "diverged", "verdict": "diverged", "cls": "bad", "reason": ""}
    t = hs._sensitivity_table(cells[:1], None)
    assert t["head"] == ["delay 0: paper's horizon", "delay 0: long horizon"]
    assert hs._sensitivity_table([], [2.0, 10.0]) is None
    cell = {"label": "x", "design": "d", "max_abs_error_rad": 0.002, "saturated_fraction": 0.126}
    t = hs._sensitivity_table([cell], [2.5, 5])              # no delay key: delay 0
    assert t["head"] == ["delay 0: 2.5 s", "delay 0: 5 s"]
    assert t["rows"][0]["entries"][0]["text"] == "2 mrad, 13 % sat"


def test_inductance_rows():
    data = {"statement": "it matters", "source": "assumed 1 ms", "L_over_R_s": [0.001, 0.0025, 0.002],
            "runs": {"tustin_L": {"method": "tustin", "L_H": [0.0, 0.003], "max_error_rad": [0.001, 0.0123456],
                                  "peak_current_A": [2.0, 3.5], "verdict": "diverged", "spectral_radius": 1.0512345},
                     "backward_noL": {"L_H": [0.0, 0.0], "max_error_rad": [0.002], "verdict": "holds"}},
            "spectral_radius": {"tustin": {"without_L": 1.0, "with_L": 1.05}, "backward": {"without_L": 0.9}},
            "sweep": [{"L_over_R_s": 1e-4, "spectral_radius": {"tustin": 1.01, "backward": 0.91234},
                       "stable_run_max_error_rad": 0.00123456, "justified": True},
                      {"L_over_R_s": 0.003, "spectral_radius": {"tustin": 1.2}, "justified": False}]}
    t = hs._inductance(data)
    assert t["statement"] == "it matters" and t["source"] == "assumed 1 ms"
    assert t["methods"] == ["tustin", "backward"]
    assert t["runs"] == [
        {"method": "tustin", "L": "L/R = 2.5 ms", "error": "0.01235", "current": "3.5", "verdict": "diverged",
         "verdict_class": "bad", "rho": "1.0512"},
        {"method": "backward_noL", "L": "0", "error": "0.002", "current": "0", "verdict": "holds",
         "verdict_class": "good", "rho": "-"}]
    assert t["sweep"] == [
        {"tau": "0", "radii": ["1.0000", "0.9000"], "error": "", "justified": ""},
        {"tau": "0.1", "radii": ["1.0100", "0.9123"], "error": "0.001235", "justified": "yes"},
        {"tau": "3", "radii": ["1.2000", "-"], "error": "-", "justified": "no"}]
    no_taus = dict(data, L_over_R_s=[])
    assert hs._inductance(no_taus)["runs"][0]["L"] == "0"
    assert hs._inductance(None) is None and hs._inductance([1]) is None
    assert hs._inductance({"runs": {}}) is None


# ----------------------------------------------------------------------------- html_figures
_PNG = b"\x89PNG\r\n\x1a\n fake bytes"


def test_figures_embedded_in_caption_order(tmp_path):
    (tmp_path / "fig02_z_plane.png").write_bytes(_PNG + b"2")
    (tmp_path / "fig01_desired_trajectory.png").write_bytes(_PNG + b"1")
    (tmp_path / "fig10_extra_one.svg").write_text('<?xml version="1.0"?>\n<!DOCTYPE svg x>\n<svg>s</svg>')
    (tmp_path / "fig09_extra.png").write_bytes(_PNG + b"9")
    (tmp_path / "other.png").write_bytes(_PNG)                       # not a figure: no prefix
    (tmp_path / "fig11_notes.txt").write_text("not a figure")       # not an image
    summary = {"figures": {"fig02_z_plane.png": "Poles.", "fig01_desired_trajectory.png": "The motion.",
                           "fig05_missing.png": "Not in the directory."}}
    figs = hf._figures(summary, tmp_path)
    assert [f["name"] for f in figs] == ["fig02_z_plane.png", "fig01_desired_trajectory.png", "fig09_extra.png",
                                         "fig10_extra_one.svg"]
    assert [f["n"] for f in figs] == [1, 2, 3, 4]
    assert [f["id"] for f in figs] == [f["name"] for f in figs]
    assert [f["caption"] for f in figs] == ["Poles.", "The motion.", "", ""]
    assert [f["title"] for f in figs] == ["Fig. 2: z plane", "Fig. 1: desired trajectory", "Fig. 9: extra",
                                          "Fig. 10: extra one"]
    assert figs[0]["src"] == "data:image/png;base64," + base64.b64encode(_PNG + b"2").decode()
    assert figs[0]["svg"] == "" and figs[3]["src"] == ""
    assert figs[3]["svg"] == "<svg>s</svg>"
    assert [f["name"] for f in hf._figures(summary, tmp_path, prefix="other")] == [
        "fig02_z_plane.png", "fig01_desired_trajectory.png", "other.png"]


def test_figures_without_captions_use_the_file_descriptions(tmp_path):
    from dfl.report.reproduce import FIGURE_FILES

    name, description = next(iter(FIGURE_FILES.items()))
    (tmp_path / name).write_bytes(_PNG)
    figs = hf._figures({}, tmp_path)
    assert [f["name"] for f in figs] == [name]
    assert figs[0]["caption"] == description[0].upper() + description[1:] + "."


def test_figure_title():
    assert hf._figure_title("fig13_z_plane.png") == "Fig. 13: z plane"
    assert hf._figure_title("fig04_tracking_error_continuous.svg") == "Fig. 4: tracking error continuous"
    assert hf._figure_title("fig_error_vs_speed.png") == "fig_error_vs_speed.png"
    assert hf._figure_title("report.png") == "report.png"


def _write_csv(path, t, n=2, header=None):
    rows = [[tk] + [10.0 * (j + 1) + tk for j in range(n)] + [-(j + 1) * 1e-3 * tk for j in range(n)] for tk in t]
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(header or ["t_s"] + [f"V{j + 1}_V" for j in range(n)] + [f"error{j + 1}_rad" for j in range(n)]
                   + ([] if header else []))
        w.writerows(rows)


def test_chart_data_one_point_per_sample(tmp_path):
    t = np.round(np.arange(0.0, 0.0501, 0.0025), 10)        # 4 integration points per sample of 0.01 s
    _write_csv(tmp_path / "timeseries_digital_tustin.csv", t)
    chart = hf._chart_data({"runs": {"digital_tustin": {"Ts_s": 0.01}}}, tmp_path)
    assert chart["run"] == "digital_tustin" and chart["Ts_s"] == 0.01
    assert chart["t"] == pytest.approx([0.0, 0.01, 0.02, 0.03, 0.04, 0.05], abs=1e-12)
    v, e = chart["panels"]
    assert v["label"] == "motor voltage V (V)" and v["step"] is True
    assert e["label"] == "tracking error q_d - q (rad)" and e["step"] is False
    tt = chart["t"]
    assert v["series"] == [pytest.approx([10.0 + x for x in tt]), pytest.approx([20.0 + x for x in tt])]
    assert e["series"] == [pytest.approx([-1e-3 * x for x in tt]), pytest.approx([-2e-3 * x for x in tt])]


def test_chart_data_keeps_the_last_sample_despite_round_off(tmp_path):
    t = np.round(np.arange(0.0, 0.301, 0.025), 10)          # 0.3 / 0.1 = 2.9999999999999996 in floating point
    assert t[-1] / 0.1 < 3
    _write_csv(tmp_path / "timeseries_digital_tustin.csv", t)
    chart = hf._chart_data({"runs": {"digital_tustin": {"Ts_s": 0.1}}}, tmp_path)
    assert chart["t"] == pytest.approx([0.0, 0.1, 0.2, 0.3], abs=1e-12)


def test_chart_data_takes_the_point_at_the_instant_not_one_just_before(tmp_path):
    t = [0.0, 0.005, 0.01 - 5e-8, 0.01, 0.015, 0.02]          # a step of the integrator ends 50 ns before 0.01 s
    _write_csv(tmp_path / "timeseries_digital_tustin.csv", t)
    chart = hf._chart_data({"runs": {"digital_tustin": {"Ts_s": 0.01}}}, tmp_path)
    assert chart["t"] == [0.0, 0.01, 0.02]


def test_chart_data_rounds_and_prefers_the_long_run(tmp_path):
    t = np.array([0.0, 0.1234567, 0.25])
    _write_csv(tmp_path / "timeseries_digital_tustin_long.csv", t)
    _write_csv(tmp_path / "timeseries_digital_tustin.csv", t[:2])
    runs = {"digital_tustin": {"Ts_s": 0.01}, "digital_tustin_long": {"Ts_s": None}}
    chart = hf._chart_data({"runs": runs}, tmp_path)
    assert chart["run"] == "digital_tustin_long"
    assert chart["t"] == [0.0, 0.123457, 0.25]                  # every point (no Ts), 6 significant digits
    assert chart["panels"][0]["step"] is False
    assert chart["panels"][0]["series"][0] == [10.0, 10.12, 10.25]   # 4 significant digits
    # only the short run in the summary: its CSV
    chart = hf._chart_data({"runs": {"digital_tustin": {"Ts_s": None}}}, tmp_path)
    assert chart["run"] == "digital_tustin" and chart["t"] == [0.0, 0.123457]


def test_chart_data_is_thinned_to_the_point_limit(tmp_path):
    n_points = 2 * hf._CHART_MAX_POINTS + 1
    t = np.arange(n_points) * 1e-3
    _write_csv(tmp_path / "timeseries_digital_tustin.csv", t, n=1)
    chart = hf._chart_data({"runs": {"digital_tustin": {}}}, tmp_path)
    step = int(np.ceil(n_points / hf._CHART_MAX_POINTS))       # 3
    assert len(chart["t"]) == len(range(0, n_points, step)) <= hf._CHART_MAX_POINTS
    assert chart["t"][1] == pytest.approx(step * 1e-3)
    t = np.arange(hf._CHART_MAX_POINTS) * 1e-3                  # exactly at the limit: every point
    _write_csv(tmp_path / "timeseries_digital_tustin.csv", t, n=1)
    assert len(hf._chart_data({"runs": {"digital_tustin": {}}}, tmp_path)["t"]) == hf._CHART_MAX_POINTS


def _write_numbered_csv(path, t):
    """A CSV whose voltage column is the row number, so that the chart's series name the rows it took."""
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["t_s", "V1_V", "error1_rad"])
        w.writerows([[repr(float(tk)), i, 0.0] for i, tk in enumerate(t)])


def _chart_rows(tmp_path, t, ts):
    _write_numbered_csv(tmp_path / "timeseries_digital_tustin.csv", t)
    chart = hf._chart_data({"runs": {"digital_tustin": {"Ts_s": ts}}}, tmp_path)
    return [int(v) for v in chart["panels"][0]["series"][0]]


def test_chart_data_a_time_within_1e_9_ts_before_an_instant_is_that_instant(tmp_path):
    ts = 0.01
    # rows 2 and 6 sit 1.5e-9 Ts before the instants 0.01 and 0.03 s (beyond the tolerance: still the sample
    # before), rows 4 and 8 1e-10 Ts and 0.5e-9 Ts before 0.02 and 0.04 s (within it: those instants)
    t = [0.0, 0.004, 0.01 - 1.5e-9 * ts, 0.012, 0.02 - 1e-10 * ts, 0.024, 0.03 - 1.5e-9 * ts, 0.032,
         0.04 - 0.5e-9 * ts]
    assert _chart_rows(tmp_path, t, ts) == [0, 3, 4, 7, 8]
    # the last row 1.5e-9 Ts before an instant is not a sample of its own; 0.5e-9 Ts before, it is
    assert _chart_rows(tmp_path, t[:7], ts) == [0, 3, 4]
    assert _chart_rows(tmp_path, [0.0, 0.005, 0.01 - 0.5e-9 * ts], ts) == [0, 2]
    # a sample without a row of its own (a gap in the CSV): the first row after it, once
    assert _chart_rows(tmp_path, [0.0, 0.005, 0.035, 0.04, 0.041], ts) == [0, 2, 3]
    # a CSV that starts between two instants: its first row, then the first row of each later sample
    assert _chart_rows(tmp_path, [0.013, 0.017, 0.02, 0.025, 0.031], ts) == [0, 2, 4]


def test_chart_data_thinning_at_and_around_the_4000_point_limit(tmp_path):
    def rows(m, ts=None, per_sample=1):
        t = np.arange(m * per_sample) * (1e-3 / per_sample)
        _write_numbered_csv(tmp_path / "timeseries_digital_tustin.csv", t)
        chart = hf._chart_data({"runs": {"digital_tustin": {"Ts_s": ts}}}, tmp_path)
        return [round(x * 1e3 * per_sample) for x in chart["t"]]

    assert rows(3999) == list(range(3999))
    assert rows(4000) == list(range(4000))                  # at the limit: every point
    assert rows(4001) == list(range(0, 4001, 2))            # one over: every second, 2001 points
    assert rows(8000) == list(range(0, 8000, 2))            # 4000 points
    assert rows(8001) == list(range(0, 8001, 3))            # 2667 points
    # with a sampling period, the samples are thinned (not the rows): 4001 samples of 3 rows each
    assert rows(4001, ts=1e-3, per_sample=3) == list(range(0, 3 * 4001, 6))


def test_chart_data_refuses_what_it_cannot_plot(tmp_path):
    runs = {"runs": {"digital_tustin": {"Ts_s": 0.01}}}
    assert hf._chart_data(runs, tmp_path) is None                       # no CSV
    path = tmp_path / "timeseries_digital_tustin.csv"
    _write_csv(path, [0.0, 0.01])
    assert hf._chart_data({"runs": {}}, tmp_path) is None                # the run is not in the summary
    assert hf._chart_data({}, tmp_path) is None
    assert hf._chart_data(runs, tmp_path) is not None
    _write_csv(path, [0.0])                                              # one row
    assert hf._chart_data(runs, tmp_path) is None
    _write_csv(path, [0.0, 0.01], header=["time", "V1_V", "V2_V", "error1_rad", "error2_rad"])
    assert hf._chart_data(runs, tmp_path) is None                        # the first column is not t_s
    _write_csv(path, [0.0, 0.01], header=["t_s", "u1", "u2", "error1_rad", "error2_rad"])
    assert hf._chart_data(runs, tmp_path) is None                        # no voltage column
    path.write_text("t_s,V1_V\n0,abc\n")
    assert hf._chart_data(runs, tmp_path) is None                        # not a number
    path.write_text("")
    assert hf._chart_data(runs, tmp_path) is None                        # no header


# ----------------------------------------------------------------------------- html_metadata
def test_report_metadata(monkeypatch):
    from types import SimpleNamespace

    from dfl.report import captions, html_metadata, tables

    plant = SimpleNamespace(name="two_link", n=2)
    seen = {}
    monkeypatch.setattr(tables, "parameter_dict", lambda p: {"of": p.name})
    monkeypatch.setattr(captions, "figure_captions",
                        lambda study, design, runs, drive, files: seen.update(args=(design, runs, drive, files))
                        or {"fig01.png": "c"})
    study = SimpleNamespace(name="s", plant=lambda: plant, source=__import__("pathlib").Path("/x/s.toml"))
    sens = SimpleNamespace(findings=["f one", 2], duration_s=2, long_duration_s=10)
    m = html_metadata.report_metadata(study, "D", {"r": 1}, ("d",), figure_files={"a": "b"}, command="dfl x",
                                      sensitivity=sens)
    assert m["study"] == {"name": "s", "robot": "two_link", "n_joints": 2, "source": "/x/s.toml"}
    assert m["parameters"] == {"of": "two_link"} and m["figures"] == {"fig01.png": "c"}
    assert seen["args"] == ("D", {"r": 1}, ("d",), {"a": "b"})
    assert m["sensitivity_findings"] == ["f one", "2"]
    assert m["sensitivity_horizons_s"] == [2.0, 10.0] and all(isinstance(x, float) for x in m["sensitivity_horizons_s"])
    assert m["generated"]["command"] == "dfl x"
    study = SimpleNamespace(name="s", plant=lambda: plant)           # no source; a table without findings
    m = html_metadata.report_metadata(study, "D", {}, sensitivity=SimpleNamespace())
    assert m["study"]["source"] is None and "sensitivity_findings" not in m and "sensitivity_horizons_s" not in m
    assert seen["args"] == ("D", {}, (), None)


def test_generated_info_and_command_line(monkeypatch):
    import platform
    import re
    import sys

    from dfl import __version__
    from dfl.report import html_metadata

    g = html_metadata.generated_info("dfl reproduce --out o")
    assert g["command"] == "dfl reproduce --out o" and g["dfl_version"] == __version__
    assert g["python"] == platform.python_version()
    assert re.fullmatch(r"\d{4}-\d\d-\d\dT\d\d:\d\d:\d\dZ", g["created_utc"])
    monkeypatch.setattr(sys, "argv", ["/usr/bin/dfl", "reproduce", "--out", "my dir"])
    assert html_metadata._command_line() == "dfl reproduce --out 'my dir'"
    assert html_metadata.generated_info()["command"] == "dfl reproduce --out 'my dir'"
    monkeypatch.setattr(sys, "argv", ["/x/run.py", "a"])
    assert html_metadata._command_line() == "dfl.report.reproduce.reproduce(...) from Python (run.py)"
    assert html_metadata.generated_info(api="dfl.sweep")["command"] == "dfl.sweep(...) from Python (run.py)"
    monkeypatch.setattr(sys, "argv", [""])
    assert html_metadata._command_line("f") == "f(...) from Python"
    monkeypatch.setattr(sys, "argv", [])
    assert html_metadata._command_line("f") == "f(...) from Python"
