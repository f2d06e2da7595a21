"""report.html from a hand-built summary.json (no simulation): the context's numbers, the page, compare's page
and the rules of write_report_html."""

import base64
import json

import pytest

from dfl._io import MANIFEST, read_manifest
from dfl.design import format_poly, format_tf
from dfl.report import html as rh

_PNG = b"\x89PNG\r\n\x1a\n hand-made"


def _summary():
    return {
        "study": {"name": "hand_built", "robot": "two_link", "n_joints": 2, "source": "/x/hand_built.toml"},
        "claims": [{"key": "gains", "claim": "the gains", "paper": "1", "ours": "1", "verdict": "agrees"},
                   {"key": "tustin", "claim": "Tustin tracks", "paper": "a", "ours": "b",
                    "verdict": "does not hold"}],
        "design": {
            "gains": {"Kp": [100.0, 100.0], "Kd": [20.0, 21.5]},
            "bandwidth_rad_s": [10.123, 12.0], "bandwidth_definition": "-6 dB",
            "sampling": {"Ts_common_range_s": [0.001, 0.02], "factor_range": [10, 40], "Ts_s": 0.01,
                         "warnings": ["w one", "w two"]},
            "controllers": {
                "tustin": {"num": [[1.5, -1.25], [1.5, -1.25]], "den": [[1.0, 1.0], [1.0, 1.0]],
                           "description": "bilinear"},
                "backward": {"num": [[2.0, -1.0], [3.0, -1.0]], "den": [[1.0, 0.0], [1.0, 0.0]],
                             "description": "backward difference"},
                "nothing": {"num": [], "den": [[1.0]]}},
            "stability": [
                {"method": "tustin", "delay_samples": 0, "Ts_s": 0.01, "gain_margin": 3.14159,
                 "phase_margin_deg": 61.62, "delay_margin_s": 0.0123456, "verdict": "asymptotically stable",
                 "reduced_char_poly": [1.0, -1.5, 0.56], "reduced_poles": [[0.8, 0.0], [0.7, 0.0]],
                 "char_poly": [1.0, -0.5, -0.94, 0.56], "poles": [[0.8, 0.0], [0.7, 0.0], [-1.0, 0.0]],
                 "hidden_modes": [{"description": "pole at -1 cancelled", "location": [-1.0, 0.0],
                                   "on_or_outside_unit_circle": True},
                                  {"description": "pole at -1 cancelled", "location": [-1.0, 0.0]},
                                  {"description": "", "location": [0.5, 0.0]}]},
                {"method": "tustin", "delay_samples": 1, "Ts_s": 0.01, "gain_margin": 1.5,
                 "phase_margin_deg": 30.0, "delay_margin_s": None, "verdict": "unstable",
                 "hidden_modes": [{"description": "another mode", "location": [0.25, -0.5]}]}],
            "comparisons": [{"method": "zoh", "delay_samples": 0, "Ts_s": 0.02, "verdict": "marginally stable"}],
            "drive_stability": [
                {"method": "tustin", "delay_samples": 0, "Ts_s": 0.01, "velocity": "sampled", "stable": False,
                 "max_pole_magnitude": 1.0512345, "verdict": "unstable", "dominant_pole": [-1.05, 0.0]},
                {"method": "backward", "delay_samples": 0, "Ts_s": 0.01, "velocity": "measured", "stable": True,
                 "max_pole_magnitude": 0.9, "verdict": "stable", "pose_rad": [0.1, -0.25]}],
            "warnings": ["design warning"]},
        "runs": {
            "continuous": {"kind": "continuous", "duration_s": 0.3, "max_abs_error_rad": [1e-12, 2e-12],
                           "rms_error_rad": [1e-13, 5e-13], "max_abs_voltage_V": [3.0, 4.5],
                           "saturated_fraction": [0.0, 0.0], "max_abs_load_torque_Nm": [7.0, 1.0],
                           "verdict": "converged"},
            "digital_tustin": {"kind": "digital", "method": "tustin", "Ts_s": 0.01, "duration_s": 0.3,
                               "max_abs_error_rad": [0.0012345, 0.002], "rms_error_rad": [0.001, 0.0005],
                               "max_abs_voltage_V": [40.0, 12.0], "saturated_fraction": [0.125, 0.5],
                               "max_abs_load_torque_Nm": [5.0, 9.0],
                               "verdict": {"verdict": "saturating"},
                               "verdict_evidence": {"reason": "hits the limit"}},
            "digital_tustin_long": {"kind": "digital", "method": "tustin", "Ts_s": 0.01, "duration_s": 0.6,
                                    "verdict": "growing"}},
        "sensitivity": [{"label": "nominal", "max_abs_error_rad": [0.001, 0.0025], "rms_error_rad": [1e-4],
                         "max_abs_voltage_V": [12.0, 3.0], "saturated_fraction": [0.25, 0.0],
                         "alternating_voltage_V": [0.5, 1.5]},
                        {"label": "heavy", "diverged": "at 0.2 s"},
                        {"label": "empty"}],
        "sensitivity_findings": ["a finding"],
        "parameters": {"name": "two_link robot",
                       "motors": {"Kt": {"unit": "N*m/A", "values": [0.25, 0.25],
                                         "provenance": ["sourced: paper", "assumed", "sourced: table"]},
                                  "R": {"unit": "ohm", "values": [1.5, 2.0], "provenance": []}},
                       "links_in_joint_frames": [{"mass_kg": 12.3456, "com_m": [0.1, -0.02, 0.0]},
                                                 {"mass_kg": 2.0, "com_m": []}]},
        "figures": {"fig09_motor_voltages.png": "Voltages.", "fig13_z_plane.png": "Poles.",
                    "fig14_long_horizon.png": "Long."},
        "units": {"error": "rad"},
    }


@pytest.fixture
def directory(tmp_path):
    for name in ("fig09_motor_voltages.png", "fig13_z_plane.png"):
        (tmp_path / name).write_bytes(_PNG + name.encode())
    return tmp_path


def test_context_runs_and_title(directory):
    ctx = rh.report_context(_summary(), directory)
    assert ctx["generator"] == rh.GENERATOR
    assert ctx["title"] == "dfl reproduce: hand_built"
    assert ctx["study"]["robot"] == "two_link" and ctx["directory"] == str(directory)
    assert ctx["run_names"] == ["continuous", "digital_tustin", "digital_tustin_long"]
    assert ctx["durations"] == "0.3 s, 0.6 s"
    assert ctx["Ts"] == "0.01 s"
    cont, tustin, long_ = ctx["runs"]
    assert tustin == {"name": "digital_tustin", "kind": "digital", "method": "tustin", "Ts": "0.01 s",
                      "duration": "0.3 s", "error": "0.002 (joint 2)", "rms": "0.001",
                      "voltage": "40 (joint 1)", "saturated": "50.0%", "torque": "9 (joint 2)",
                      "verdict": "saturating", "verdict_class": "bad", "reason": "hits the limit"}
    assert cont["method"] == "-" and cont["Ts"] == "-" and cont["error"] == "2e-12 (joint 2)"
    assert cont["verdict_class"] == "good" and cont["reason"] == "" and cont["torque"] == "7 (joint 1)"
    assert long_["error"] == long_["voltage"] == long_["torque"] == long_["saturated"] == long_["rms"] == "-"
    assert long_["verdict"] == "growing" and long_["verdict_class"] == "bad"
    assert ctx["robot"] == "two_link robot"
    assert ctx["warnings"] == ["design warning"] and ctx["units"] == {"error": "rad"}
    assert ctx["sensitivity_findings"] == ["a finding"]


def test_context_design_rows(directory):
    s = _summary()
    rows = dict(rh.report_context(s, directory)["design_rows"])
    assert rows["Outer-loop gains (LQR, Step 1)"] == "Kp = 100 1/s^2 (all joints); Kd = [20.0000, 21.5000] 1/s"
    assert rows["Closed-loop bandwidth (-6 dB)"] == "[10.12, 12.00] rad/s"
    assert rows["Sampling range (omega_s / omega_b from 10 to 40, Step 2)"] == "Ts = 0.0010 to 0.0200 s"
    assert rows["Sampling period Ts"] == "0.01 s (w one; w two)"
    assert rows["D(z), tustin (Step 3): bilinear"] == format_tf([1.5, -1.25], [1.0, 1.0], decimals=2) \
        + " (all joints)"
    assert rows["D(z), backward (Step 3): backward difference"] == format_tf([2.0, -1.0], [1.0, 0.0], decimals=2) \
        + " (joint 1)"
    assert not any(k.startswith("D(z), nothing") for k in rows)
    assert rows["Characteristic equation, Tustin, reduced (the paper's)"] == \
        format_poly([1.0, -1.5, 0.56], decimals=4) + " = 0; poles z = 0.8000, 0.7000"
    assert rows["Characteristic equation, Tustin, unreduced"] == \
        format_poly([1.0, -0.5, -0.94, 0.56], decimals=4) + " = 0; poles z = 0.8000, 0.7000, -1.0000; " \
        "asymptotically stable"
    assert len(rows) == 8
    # the default bandwidth definition, no warnings, no stability analyses
    s["design"]["sampling"]["warnings"] = []
    s["design"].pop("bandwidth_definition")
    s["design"]["stability"] = []
    rows = dict(rh.report_context(s, directory)["design_rows"])
    assert rows["Sampling period Ts"] == "0.01 s" and "Closed-loop bandwidth (-3 dB)" in rows
    assert not any(k.startswith("Characteristic") for k in rows)
    s["design"] = {}
    ctx = rh.report_context(s, directory)
    assert ctx["design_rows"] == [] and ctx["Ts"] == "-"


def test_context_margins_hidden_modes_drive(directory):
    ctx = rh.report_context(_summary(), directory)
    assert ctx["margins"] == [
        {"method": "tustin", "Ts": "0.01", "delay": 0, "gm": "3.14", "pm": "61.6", "dm": "12.35",
         "verdict": "asymptotically stable", "verdict_class": "good"},
        {"method": "tustin", "Ts": "0.01", "delay": 1, "gm": "1.5", "pm": "30.0", "dm": "-",
         "verdict": "unstable", "verdict_class": "bad"},
        {"method": "zoh", "Ts": "0.02", "delay": 0, "gm": "-", "pm": "-", "dm": "-",
         "verdict": "marginally stable", "verdict_class": "warn"}]
    assert ctx["hidden"] == [                                   # each description once, empty ones left out
        {"where": "tustin, d = 0", "location": "-1.0000", "text": "pole at -1 cancelled"},
        {"where": "tustin, d = 1", "location": "0.2500 - 0.5000j", "text": "another mode"}]
    assert ctx["drive"] == [
        {"method": "tustin", "Ts": "0.01", "delay": 0, "velocity": "sampled", "rho": "1.0512",
         "verdict": "unstable", "verdict_class": "bad"},
        {"method": "backward", "Ts": "0.01", "delay": 0, "velocity": "measured", "rho": "0.9000",
         "verdict": "stable", "verdict_class": "good"}]
    assert ctx["pose"] == "[0.1, -0.25] rad"
    s = _summary()
    s["design"]["stability"][1]["hidden_modes"] = [{"description": "where?"}]   # no location: at the origin
    assert rh.report_context(s, directory)["hidden"][1] == {"where": "tustin, d = 1", "location": "0.0000",
                                                            "text": "where?"}
    s = _summary()
    s["design"]["drive_stability"][1].pop("pose_rad")
    assert rh.report_context(s, directory)["pose"] == ""


def test_context_sensitivity_rows_and_cells(directory):
    ctx = rh.report_context(_summary(), directory)
    assert ctx["sensitivity"] == [
        {"label": "nominal", "diverged": "", "error": "0.0025", "rms": "0.0001", "voltage": "12",
         "saturated": "25.0%", "alternating": "1.5"},
        {"label": "heavy", "diverged": "at 0.2 s"},
        {"label": "empty", "diverged": "", "error": "-", "rms": "-", "voltage": "-", "saturated": "-",
         "alternating": "-"}]
    assert ctx["sensitivity_table"] is None and ctx["inductance"] is None
    s = _summary()
    s["sensitivity"].append({"perturbation": "mass", "label": "mass", "design": "tustin", "delay_samples": 0,
                             "max_abs_error_rad": 0.001, "saturated_fraction": 0.0})
    s["sensitivity_horizons_s"] = [0.3, 0.6]
    s["inductance"] = {"runs": {"r": {"max_error_rad": [0.1]}}, "spectral_radius": {}}
    ctx = rh.report_context(s, directory)
    assert ctx["sensitivity"] == []                             # the cells replace the old rows
    assert ctx["sensitivity_table"]["head"] == ["delay 0: 0.3 s", "delay 0: 0.6 s"]
    assert ctx["sensitivity_table"]["rows"][0]["entries"][0]["text"] == "1 mrad, 0 % sat"
    assert ctx["inductance"]["runs"][0]["error"] == "0.1"


def test_context_parameters(directory):
    ctx = rh.report_context(_summary(), directory)
    assert ctx["motor_rows"] == [
        {"key": "Kt", "unit": "N*m/A", "value_text": "0.25 (all joints)",
         "provenance": "[sourced: paper, assumed, sourced: table]", "kinds": ["sourced", "assumed"]},
        {"key": "R", "unit": "ohm", "value_text": "[1.5, 2]", "provenance": "-", "kinds": []}]
    assert ctx["links"] == [{"n": 1, "mass": "12.35", "com": "[0.1, -0.02, 0]"}, {"n": 2, "mass": "2", "com": "[]"}]
    s = _summary()
    s.pop("parameters")
    ctx = rh.report_context(s, directory)
    assert ctx["robot"] == "two_link" and ctx["motor_rows"] == [] and ctx["links"] == []


def test_context_generated_falls_back_on_the_manifest(directory):
    s = _summary()
    (directory / MANIFEST).write_text(json.dumps({"tool": "dfl", "version": "9.9", "command": "dfl reproduce",
                                                  "created": "2020-01-01T00:00:00Z", "files": []}))
    g = rh.report_context(s, directory)["generated"]
    assert g == {"command": "dfl reproduce", "dfl_version": "9.9", "created_utc": "2020-01-01T00:00:00Z",
                 "python": None}
    s["generated"] = {"command": "dfl reproduce --duration 1", "dfl_version": "1.0", "python": "3.12"}
    g = rh.report_context(s, directory)["generated"]
    assert g == {"command": "dfl reproduce --duration 1", "dfl_version": "1.0",
                 "created_utc": "2020-01-01T00:00:00Z", "python": "3.12"}
    (directory / MANIFEST).unlink()
    s.pop("generated")
    assert rh.report_context(s, directory)["generated"] == {"command": None, "dfl_version": None,
                                                            "created_utc": None, "python": None}


def test_context_key_finding_figures_and_chart(directory):
    ctx = rh.report_context(_summary(), directory)
    assert ctx["key_finding"]["key"] is True and ctx["key_finding"]["text"].startswith(
        "On the electrically driven arm the paper's Tustin loop is unstable")
    assert ctx["findings"][0]["text"].startswith("1 of 2 claims")
    # fig14 is captioned but not in the directory: the voltages stand in for it
    assert [f["name"] for f in ctx["key_figures"]] == ["fig09_motor_voltages.png", "fig13_z_plane.png"]
    assert [f["name"] for f in ctx["figures"]] == ["fig09_motor_voltages.png", "fig13_z_plane.png"]
    assert ctx["chart"] == "" and ctx["chart_run"] == ""
    (directory / "fig14_long_horizon.png").write_bytes(_PNG)
    (directory / "timeseries_digital_tustin.csv").write_text("t_s,V1_V,error1_rad\n0,1,0\n0.01,2,0.5\n")
    ctx = rh.report_context(_summary(), directory)
    assert [f["name"] for f in ctx["key_figures"]] == ["fig14_long_horizon.png", "fig13_z_plane.png"]
    assert ctx["chart_run"] == "digital_tustin"
    chart = json.loads(ctx["chart"])
    assert chart["t"] == [0.0, 0.01] and chart["panels"][0]["series"] == [[1.0, 2.0]]
    assert '": ' not in ctx["chart"] and '", "' not in ctx["chart"]   # compact separators
    (directory / "fig13_z_plane.png").unlink()
    ctx = rh.report_context(_summary(), directory)
    assert [f["name"] for f in ctx["key_figures"]] == ["fig14_long_horizon.png"]


def test_context_of_an_old_summary(directory):
    s = {"run": {"kind": "digital", "Ts_s": 0.02, "duration_s": 2.0, "max_abs_error_rad": [0.5]}}
    ctx = rh.report_context(s, directory)
    assert ctx["run_names"] == ["run"] and ctx["runs"][0]["error"] == "0.5 (joint 1)"
    assert ctx["title"] == f"dfl reproduce: {directory.name}"
    assert ctx["claims"] == [] and not ctx["has_long"] and ctx["verdict_long_counts"] == []
    assert ctx["key_finding"] is None and not ctx["robot"]
    assert rh.report_context({}, directory)["runs"] == []


def test_context_verdict_counts(directory):
    s = _summary()
    s["claims"][1]["verdict_long"] = "does not hold"
    ctx = rh.report_context(s, directory)
    assert ctx["has_long"]
    assert ctx["verdict_counts"] == [{"verdict": "agrees", "count": 1, "cls": "good"},
                                     {"verdict": "does not hold", "count": 1, "cls": "bad"}]
    assert ctx["verdict_long_counts"] == [{"verdict": "does not hold", "count": 1, "cls": "bad"}]


def test_page_quotes_the_context(directory):
    text = rh.render_report_html(_summary(), directory)
    assert f'<meta name="generator" content="{rh.GENERATOR}' in text
    for s in ("Kp = 100 1/s^2 (all joints); Kd = [20.0000, 21.5000] 1/s", "0.002 (joint 2)", "1.0512",
              "[0.1, -0.25] rad", "12.35", "hits the limit", "Voltages.", "Poles."):
        assert s in text, s
    uri = "data:image/png;base64," + base64.b64encode(_PNG + b"fig13_z_plane.png").decode()
    assert text.count(uri) == 2                                 # the figure and the key finding's thumbnail


# ----------------------------------------------------------------------------- dfl compare
def _compare():
    return {"study": "cmp_study", "controllers": {"pid": "PID", "fl": "FL"}, "move_times_s": [2.0, 0.85],
            "velocity_limits_rad_s": [1.5, 2.25], "compensate_inductance": 1,
            "findings": {"sentences": ["fl is faster."]},
            "runs": [{"controller": "pid", "move_time_s": 0.85, "peak_speed_rad_s": [1.0, 2.5],
                      "max_error_rad": [0.0012345, 0.0005], "rms_error_rad": [1e-4], "peak_voltage_V": [40.0],
                      "saturated_fraction": [0.125], "verdict": "does not hold", "verdict_reason": "saturates"},
                     {"controller": "fl", "move_time_s": 2, "verdict": "holds"},
                     {"controller": "fl", "move_time_s": 0.85, "verdict": "holds"}],
            "figures": {"fig_fastest_error.png": "Own caption."}}


def test_compare_context(tmp_path):
    (tmp_path / "fig_fastest_error.png").write_bytes(_PNG)
    (tmp_path / "fig_error_vs_speed.png").write_bytes(_PNG)
    ctx = rh.compare_context(_compare(), tmp_path)
    assert ctx["title"] == "dfl compare: cmp_study" and ctx["generator"] == rh.GENERATOR
    assert ctx["study"] == "cmp_study" and rh.compare_context({}, tmp_path)["study"] == ""
    assert ctx["move_times"] == ["2", "0.85"] and ctx["velocity_limits"] == "[1.5, 2.25]"
    assert ctx["compensate_inductance"] is True and ctx["findings"] == ["fl is faster."]
    assert ctx["controllers"] == {"pid": "PID", "fl": "FL"}
    assert ctx["runs"][0] == {"controller": "pid", "move_time": "0.85", "speed": "2.5", "error": "1.23",
                              "rms": "0.1", "voltage": "40", "saturated": "12.5%", "verdict": "does not hold",
                              "verdict_class": "bad", "reason": "saturates"}
    assert ctx["runs"][1] == {"controller": "fl", "move_time": "2", "speed": "-", "error": "-", "rms": "-",
                              "voltage": "-", "saturated": "-", "verdict": "holds", "verdict_class": "good",
                              "reason": ""}
    assert ctx["verdict_counts"] == [{"verdict": "does not hold", "count": 1, "cls": "bad"},
                                     {"verdict": "holds", "count": 2, "cls": "good"}]
    by_name = {f["name"]: f["caption"] for f in ctx["figures"]}
    assert by_name == {"fig_error_vs_speed.png": rh._COMPARE_CAPTIONS["fig_error_vs_speed.png"],
                       "fig_fastest_error.png": "Own caption."}
    assert ctx["generated"] == {"command": None, "dfl_version": None, "created_utc": None, "python": None}
    (tmp_path / MANIFEST).write_text(json.dumps({"tool": "dfl", "version": "2.0", "command": "dfl compare",
                                                 "created": "t", "files": []}))
    data = dict(_compare(), study="", generated={"python": "3.12"})
    ctx = rh.compare_context(data, tmp_path)
    assert ctx["generated"] == {"command": "dfl compare", "dfl_version": "2.0", "created_utc": "t",
                                "python": "3.12"}
    assert ctx["title"] == f"dfl compare: {tmp_path.name}"
    text = rh.render_compare_html(_compare(), tmp_path)
    assert text.count('<tr class="run">') == 3 and "1.23" in text and "fl is faster." in text


# ----------------------------------------------------------------------------- write_report_html
def test_write_report_html_rules(tmp_path, directory):
    with pytest.raises(ValueError, match="is not a directory"):
        rh.write_report_html(tmp_path / "nowhere")
    empty = tmp_path / "empty"
    empty.mkdir()
    with pytest.raises(ValueError, match="no summary.json or compare.json"):
        rh.write_report_html(empty)
    (empty / "summary.json").write_text("[1, 2]")
    with pytest.raises(ValueError, match="a JSON object expected"):
        rh.write_report_html(empty)
    (empty / "summary.json").write_text("{")
    with pytest.raises(ValueError, match="not a readable summary.json"):
        rh.write_report_html(empty)
    assert not (empty / rh.REPORT_HTML).exists()

    (directory / "summary.json").write_text(json.dumps(_summary()))
    page = rh.write_report_html(directory)
    assert page == directory / rh.REPORT_HTML
    assert page.read_text() == rh.render_report_html(_summary(), directory)
    assert rh.write_report_html(directory) == page              # dfl's own page is replaced
    s = _summary()
    s["study"]["name"] = "given"
    rh.write_report_html(directory, s)                          # a summary given: not read from the file
    assert "dfl reproduce: given" in page.read_text()
    page.write_text("<p>mine</p>")
    with pytest.raises(ValueError, match="not written by dfl"):
        rh.write_report_html(directory)
    assert page.read_text() == "<p>mine</p>"
    # listed in the manifest: dfl's file even without the generator tag
    (directory / MANIFEST).write_text(json.dumps({"tool": "dfl", "files": ["summary.json", rh.REPORT_HTML]}))
    rh.write_report_html(directory)
    assert f'content="{rh.GENERATOR}' in page.read_text()
    assert read_manifest(directory)["files"] == ["summary.json", rh.REPORT_HTML]


def test_write_report_html_adds_itself_to_the_manifest(tmp_path):
    (tmp_path / "summary.json").write_text(json.dumps(_summary()))
    (tmp_path / MANIFEST).write_text(json.dumps({"tool": "dfl", "files": ["zz.csv", "summary.json"]}))
    rh.write_report_html(tmp_path)
    assert read_manifest(tmp_path)["files"] == ["report.html", "summary.json", "zz.csv"]
    assert (tmp_path / MANIFEST).read_text().endswith("\n")


def test_write_report_html_of_a_compare_directory(tmp_path):
    (tmp_path / rh.COMPARE_JSON).write_text(json.dumps(_compare()))
    page = rh.write_report_html(tmp_path)
    assert page.read_text() == rh.render_compare_html(_compare(), tmp_path)
    (tmp_path / "summary.json").write_text(json.dumps(_summary()))   # summary.json wins over compare.json
    assert "dfl reproduce: hand_built" in rh.write_report_html(tmp_path).read_text()


def test_is_dfl_page(tmp_path):
    p = tmp_path / "report.html"
    assert not rh._is_dfl_page(p)                               # missing
    p.write_text(f'<html><head><meta name="generator" content="{rh.GENERATOR} 1.0">')
    assert rh._is_dfl_page(p)
    p.write_text("x" * 2000 + f'<meta name="generator" content="{rh.GENERATOR}">')
    assert not rh._is_dfl_page(p)                               # only the head is read


def test_sweep_summary_recognised_and_classes():
    assert rh.is_sweep_summary({"grid_points": [], "drive_loop_cross_check": {}})
    assert not rh.is_sweep_summary({"grid_points": [], "drive_loop_cross_check": []})
    assert not rh.is_sweep_summary({"grid_points": {}, "drive_loop_cross_check": {}})
    assert not rh.is_sweep_summary({"grid_points": []})
    assert not rh.is_sweep_summary(_summary())
    assert rh._sweep_class("converged") == rh._sweep_class("bounded") == "good"
    assert rh._sweep_class("diverged") == rh._sweep_class("growing") == "bad"
