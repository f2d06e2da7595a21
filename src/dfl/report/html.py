"""``report.html``: one self-contained page of a ``dfl`` output directory.

The page is rendered by jinja2 (``templates/report.html.j2``) from the directory's
``summary.json`` and the figures in it, nothing else: ``dfl report DIR`` re-renders
it without simulating, and ``dfl reproduce`` writes it beside ``report.md`` from
the same ``summary.json`` data. It opens from disk with no network: the CSS and
the few lines of JavaScript are inline, every figure is embedded as a PNG data URI
(or inline SVG).

:func:`report_metadata` collects what ``summary.json`` needs beyond the numbers
(the study and robot, the parameter table with provenance labels, the figure
captions, the command, version and time); :func:`report_context` turns a summary
into the template's context; :func:`write_report_html` writes the page atomically.
"""

from __future__ import annotations

import base64
import json
import platform
import re
import sys
from collections import Counter
from datetime import datetime, timezone
from pathlib import Path

import numpy as np

from .._io import MANIFEST, read_manifest, write_text_atomic

__all__ = ["REPORT_HTML", "GENERATOR", "COMPARE_JSON", "report_metadata", "generated_info", "report_context",
           "render_report_html", "compare_context", "render_compare_html", "write_report_html", "verdict_class",
           "is_sweep_summary", "sweep_context", "render_sweep_html"]

#: File name of the page in an output directory.
REPORT_HTML = "report.html"

#: ``<meta name="generator">`` of every page dfl writes; a ``report.html`` without it is not dfl's and is
#: never overwritten.
GENERATOR = "dfl report.html"

_TEMPLATE = "report.html.j2"

#: The figures that show the key finding (the growing voltage chatter of the Tustin loop on the driven arm):
#: the chatter (over the long horizon when there is one, else at the paper's) and the pole outside the circle.
_KEY_FIGURES = (("fig14_long_horizon.png", "fig09_motor_voltages.png"), ("fig13_z_plane.png",))
_FIGURE_SUFFIXES = (".png", ".svg")


# ----------------------------------------------------------------------------- data written into summary.json
def report_metadata(study, design, runs, drive=(), *, figure_files=None, command: str | None = None,
                    sensitivity=None) -> dict:
    """The parts of ``summary.json`` the reports need besides the numbers.

    Parameters
    ----------
    study : dfl.study.Study
    design : dfl.design.DesignResult
    runs : dict of SimulationResult
    drive : sequence of DriveLoopAnalysis
    figure_files : dict, optional
        Figure file -> description (default :data:`dfl.report.reproduce.FIGURE_FILES`).
    command : str, optional
        The command that produced the directory (default: this process's command line).
    sensitivity : dfl.report.sensitivity.SensitivityTable, optional
        Its findings and horizons go into ``sensitivity_findings`` and ``sensitivity_horizons_s``
        (its cells are ``summary.json["sensitivity"]`` already).

    Returns
    -------
    dict
        ``study`` (name, robot, joints, source), ``parameters``
        (:func:`dfl.report.tables.parameter_dict`: values with units and
        sourced/derived/assumed labels), ``figures`` (file -> caption, from
        :func:`dfl.report.captions.figure_captions`) and ``generated`` (command,
        dfl version, UTC time, Python); with ``sensitivity``, ``sensitivity_findings``
        (list of str) and ``sensitivity_horizons_s`` ([paper's, long], s).
    """
    from .captions import figure_captions
    from .tables import parameter_dict

    plant = study.plant()
    source = getattr(study, "source", None)
    extra = {}
    if sensitivity is not None and hasattr(sensitivity, "findings"):
        extra = {"sensitivity_findings": [str(f) for f in sensitivity.findings],
                 "sensitivity_horizons_s": [float(sensitivity.duration_s), float(sensitivity.long_duration_s)]}
    return {**extra,
        "study": {"name": study.name, "robot": plant.name, "n_joints": plant.n,
                  "source": str(source) if source is not None else None},
        "parameters": parameter_dict(plant),
        "figures": figure_captions(study, design, runs, drive, figure_files),
        "generated": generated_info(command),
    }


def generated_info(command: str | None = None, *, api: str = "dfl.report.reproduce.reproduce") -> dict:
    """What produced an output directory: ``command``, ``dfl_version``, ``created_utc``, ``python``.

    Parameters
    ----------
    command : str, optional
        Default: this process's command line (``dfl ...``).
    api : str
        The Python function named as the command when the process is not ``dfl``.
    """
    from .. import __version__

    return {"command": command or _command_line(api), "dfl_version": __version__,
            "created_utc": datetime.now(timezone.utc).strftime("%Y-%m-%dT%H:%M:%SZ"),
            "python": platform.python_version()}


def _command_line(api: str = "dfl.report.reproduce.reproduce") -> str:
    import shlex

    argv0 = Path(sys.argv[0]).name if sys.argv and sys.argv[0] else ""
    if argv0 == "dfl":
        return shlex.join(["dfl", *sys.argv[1:]])
    return f"{api}(...) from Python" + (f" ({argv0})" if argv0 else "")


# ----------------------------------------------------------------------------- formatting
def verdict_class(verdict) -> str:
    """CSS class of a verdict: ``good`` (agrees, holds), ``bad`` (does not hold), ``warn`` (differs, incomplete,
    stops holding ...), ``none`` (no verdict)."""
    if verdict is None or str(verdict).strip() in ("", "-", "n/a", "not applicable"):
        return "none"
    v = str(verdict).strip().lower()
    if v.startswith(("does not hold", "fails", "not ", "unstable", "diverged", "growing", "saturating")):
        return "bad"
    if v in ("agrees", "holds", "converged") or v.startswith(("agrees", "holds", "converged")) and \
            not any(w in v for w in ("until", "stops", "then", "but")):
        return "good"
    return "warn"


def _num(x, fmt: str = ".4g", unit: str = "") -> str:
    if x is None:
        return "-"
    if isinstance(x, str):
        return x
    x = float(x)
    if not np.isfinite(x):
        return "inf" if x > 0 else "-inf"
    return format(x, fmt) + (f" {unit}" if unit else "")


def _vec(values, fmt: str = ".4g", unit: str = "") -> str:
    """A per-joint vector, ``1000 (all joints)`` when all equal."""
    if values is None:
        return "-"
    if not isinstance(values, (list, tuple)):
        return _num(values, fmt, unit)
    if len(values) == 0:
        return "-"
    if all(v == values[0] for v in values):
        return _num(values[0], fmt, unit) + " (all joints)"
    return "[" + ", ".join(_num(v, fmt) for v in values) + "]" + (f" {unit}" if unit else "")


def _worst(values):
    if not values:
        return None, None
    arr = np.array([np.nan if v is None else float(v) for v in values])
    if np.all(np.isnan(arr)):
        return None, None
    j = int(np.nanargmax(arr))
    return float(arr[j]), j + 1


def _poly(p, decimals: int = 4) -> str:
    from ..design import format_poly

    return format_poly(p, decimals=decimals)


def _tf(num, den, decimals: int = 2) -> str:
    from ..design import format_tf

    return format_tf(num, den, decimals=decimals)


def _z(c, digits: int = 4) -> str:
    re_, im = (c[0], c[1]) if isinstance(c, (list, tuple)) else (float(c), 0.0)
    if abs(im) < 1e-12:
        return f"{re_:.{digits}f}"
    return f"{re_:.{digits}f} {'+' if im >= 0 else '-'} {abs(im):.{digits}f}j"


def _run_verdict(run: dict):
    v = run.get("verdict")
    if isinstance(v, dict):
        return v.get("verdict") or v.get("class") or v.get("label")
    return v


# ----------------------------------------------------------------------------- context
def _claims(summary: dict) -> tuple[list, bool]:
    rows = []
    raw = summary.get("claims") or []
    has_long = any(isinstance(c, dict) and "verdict_long" in c for c in raw)
    for i, c in enumerate(raw, start=1):
        verdict = c.get("verdict")
        long_ = c.get("verdict_long")
        rows.append({"n": i, "id": c.get("id", c.get("key", str(i))), "claim": c.get("claim", ""),
                     "paper": c.get("paper", ""), "ours": c.get("ours", ""),
                     "verdict": verdict if verdict not in (None, "") else "-", "verdict_class": verdict_class(verdict),
                     "verdict_long": long_ if long_ not in (None, "") else "-",
                     "verdict_long_class": verdict_class(long_),
                     "stops": (f"stops holding at t = {float(c['stops_holding_s']):.3g} s"
                               if isinstance(c.get("stops_holding_s"), (int, float)) else ""),
                     "stops_s": (float(c["stops_holding_s"])
                                 if isinstance(c.get("stops_holding_s"), (int, float)) else None),
                     "why": c.get("why", c.get("note", "")) or ""})
    return rows, has_long


def _verdict_counts(rows, key: str) -> list[dict]:
    counts = Counter(r[key] for r in rows if r[key] != "-")
    return [{"verdict": v, "count": n, "cls": verdict_class(v)} for v, n in counts.items()]


def _analysis(summary: dict, method: str, delay: int, key: str = "stability"):
    for a in (summary.get("design") or {}).get(key) or []:
        if a.get("method") == method and a.get("delay_samples") == delay:
            return a
    return None


def _findings(summary: dict, claims: list) -> list[dict]:
    """The main findings, one sentence each, from the summary's numbers (each with the figure that shows it)."""
    out: list[dict] = []   # {"text": str, "href": str, "key": bool}
    bad = [c for c in claims if c["verdict_class"] == "bad"]
    bad_long = [c for c in claims if c["verdict_long_class"] == "bad"]
    if claims:
        good = sum(c["verdict_class"] == "good" for c in claims)
        text = f"{good} of {len(claims)} claims of the paper agree or hold at its horizon"
        if bad:
            text += "; " + ", ".join(f"#{c['n']} ({c['claim']})" for c in bad) + " do" + \
                    ("es" if len(bad) == 1 else "") + " not hold"
        if bad_long:
            text += f"; over the long horizon {len(bad_long)} do not hold"
        out.append({"text": text + ".", "href": "#claims"})
    drive = _analysis(summary, "tustin", 0, "drive_stability") if summary.get("design") else None
    if drive is not None:
        dz = drive.get("dominant_pole")
        where = f"z = {_z(dz, 3)}" if dz else f"|z| = {drive['max_pole_magnitude']:.3f}"
        if not drive.get("stable", True):
            rho = float(drive["max_pole_magnitude"])
            ts = float(drive.get("Ts_s") or 0.0)
            per_s = f" (x{rho ** (1.0 / ts):.3g} per second)" if ts > 0 else ""
            out.append({"text": f"On the electrically driven arm the paper's Tustin loop is unstable: its mode at "
                                f"z = -1 moves to {where}, |z| = {rho:.3f}, so the motor voltages chatter with an "
                                f"amplitude growing x{rho:.3f} per sample{per_s}.",
                        "href": "#fig09_motor_voltages.png", "key": True})
        else:
            out.append({"text": f"On the electrically driven arm the Tustin loop is stable (max |z| = "
                                f"{drive['max_pole_magnitude']:.3f}).", "href": "#drive"})
    long_run = (summary.get("runs") or {}).get("digital_tustin_long")
    if long_run and _run_verdict(long_run):
        ev = long_run.get("verdict_evidence") or {}
        text = (f"Over the long horizon ({_num(long_run.get('duration_s'), 'g')} s) the Tustin run is "
                f"{_run_verdict(long_run)}" + (f": {ev['reason']}" if ev.get("reason") else ""))
        stops = sorted((c["stops_s"], c["claim"]) for c in claims if c["stops_s"] is not None)
        if stops:
            text += "; the paper's claims stop holding from t = " + ", ".join(
                f"{t:.3g} s ({name})" for t, name in stops[:3])
            text += f" and {len(stops) - 3} more" if len(stops) > 3 else ""
        out.append({"text": text + ".", "href": "#fig14_long_horizon.png" if any(
            n == "fig14_long_horizon.png" for n in summary.get("figures") or {}) else "#runs", "key": False})
    pc = _analysis(summary, "tustin", 0)
    if pc is not None:
        hidden = [h for h in pc.get("hidden_modes") or [] if h.get("on_or_outside_unit_circle")]
        if hidden:
            out.append({"text": "Tustin's controller pole at z = -1 cancels the zero of the zero-order hold: the "
                                "unreduced loop keeps a mode on the unit circle that the Jury test on the reduced "
                                "polynomial cannot see.", "href": "#fig13_z_plane.png"})
        d1 = _analysis(summary, "tustin", 1)
        if d1 is not None and pc.get("phase_margin_deg") is not None and d1.get("phase_margin_deg") is not None:
            out.append({"text": f"A one-sample computation delay cuts the phase margin from "
                                f"{pc['phase_margin_deg']:.0f} deg to {d1['phase_margin_deg']:.0f} deg.",
                        "href": "#margins"})
    stable_alt = [a["method"] for a in (summary.get("design") or {}).get("drive_stability") or []
                  if a.get("delay_samples") == 0 and a.get("stable") and a.get("method") not in ("tustin", "prewarp")]
    if stable_alt:
        out.append({"text": "On the driven arm " + " and ".join(stable_alt) + " stay stable (the alternatives to "
                            "Tustin).", "href": "#drive"})
    cont = (summary.get("runs") or {}).get("continuous")
    if cont and cont.get("max_abs_error_rad"):
        peak, _ = _worst(cont["max_abs_error_rad"])
        if peak is not None and peak < 1e-9:
            out.append({"text": f"The continuous loop tracks to round-off ({peak:.0e} rad): every error of the "
                                "digital runs comes from sampling, hold and digitizing.",
                        "href": "#fig04_tracking_error_continuous.png"})
    for f in out:
        f.setdefault("key", False)
    return out


def _figures(summary: dict, directory: Path, prefix: str = "fig") -> list[dict]:
    captions = dict(summary.get("figures") or {})
    if not captions:   # a summary.json written before captions were stored: the short descriptions
        try:
            from .reproduce import FIGURE_FILES
            captions = {k: f"{v[:1].upper()}{v[1:]}." for k, v in FIGURE_FILES.items()}
        except ImportError:  # pragma: no cover
            captions = {}
    names = [n for n in captions if (directory / n).is_file()]
    names += sorted(p.name for p in directory.iterdir()
                    if p.suffix in _FIGURE_SUFFIXES and p.name.startswith(prefix) and p.name not in captions)
    figures = []
    for i, name in enumerate(names, start=1):
        path = directory / name
        fig = {"name": name, "id": name, "n": i, "caption": captions.get(name, ""),
               "title": _figure_title(name), "svg": "", "src": ""}
        if path.suffix == ".svg":
            text = path.read_text(encoding="utf-8")
            fig["svg"] = re.sub(r"^\s*<\?xml[^>]*\?>\s*(<!DOCTYPE[^>]*>\s*)?", "", text)
        else:
            fig["src"] = "data:image/png;base64," + base64.b64encode(path.read_bytes()).decode("ascii")
        figures.append(fig)
    return figures


def _figure_title(name: str) -> str:
    m = re.match(r"fig(\d+)_(.*)\.\w+$", name)
    if not m:
        return name
    return f"Fig. {int(m.group(1))}: " + m.group(2).replace("_", " ")


#: Runs whose voltages and errors the page plots interactively, the first one found in the directory.
_CHART_RUNS = ("digital_tustin_long", "digital_tustin")

#: At most this many points per curve in the interactive chart (the page stays small).
_CHART_MAX_POINTS = 4000


def _chart_data(summary: dict, directory: Path) -> dict | None:
    """Voltages and errors of the Tustin run at its sampling instants, from its CSV, for the zoomable chart."""
    import csv

    runs = summary.get("runs") or {}
    for name in _CHART_RUNS:
        path = directory / f"timeseries_{name}.csv"
        if name in runs and path.is_file():
            break
    else:
        return None
    try:
        with open(path, newline="", encoding="utf-8") as fh:
            reader = csv.reader(fh)
            header = next(reader)
            rows = np.array([[float(x) for x in row] for row in reader if row], dtype=float)
    except (OSError, ValueError, StopIteration, UnicodeDecodeError):
        return None
    v_cols = [i for i, h in enumerate(header) if re.fullmatch(r"V\d+_V", h)]
    e_cols = [i for i, h in enumerate(header) if re.fullmatch(r"error\d+_rad", h)]
    if rows.ndim != 2 or rows.shape[0] < 2 or not v_cols or header[0] != "t_s":
        return None
    t = rows[:, 0]
    ts = runs[name].get("Ts_s")
    if ts:   # the held voltage is constant over a sample: one point per sample shows every step
        k = np.arange(0, int(np.floor(t[-1] / ts + 1e-9)) + 1)
        idx = np.unique(np.clip(np.searchsorted(t, k * ts - 1e-9 * ts), 0, len(t) - 1))
    else:
        idx = np.arange(len(t))
    if idx.size > _CHART_MAX_POINTS:
        idx = idx[:: int(np.ceil(idx.size / _CHART_MAX_POINTS))]

    def col(i):
        return [float(f"{x:.4g}") for x in rows[idx, i]]

    return {"run": name, "Ts_s": ts, "t": [float(f"{x:.6g}") for x in t[idx]],
            "panels": [{"label": "motor voltage V (V)", "step": bool(ts), "series": [col(i) for i in v_cols]},
                       {"label": "tracking error q_d - q (rad)", "step": False, "series": [col(i) for i in e_cols]}]}


def _manifest(directory: Path) -> dict:
    return read_manifest(directory) or {}


def report_context(summary: dict, directory) -> dict:
    """The template's context: every number of the page, from ``summary.json`` and the files of ``directory``.

    Parameters
    ----------
    summary : dict
        The content of ``summary.json``.
    directory : str or Path
        The output directory (figures are read from it).

    Returns
    -------
    dict
        Plain strings, numbers and lists (no NumPy), ready for the template.
    """
    directory = Path(directory)
    design = summary.get("design") or {}
    claims, has_long = _claims(summary)
    study = {"name": None, "robot": None, "n_joints": None, "source": None, **(summary.get("study") or {})}
    runs = summary.get("runs") or ({"run": summary["run"]} if "run" in summary else {})

    run_rows = []
    for name, r in runs.items():
        e, je = _worst(r.get("max_abs_error_rad"))
        rms, _ = _worst(r.get("rms_error_rad"))
        v, jv = _worst(r.get("max_abs_voltage_V"))
        sat, _ = _worst(r.get("saturated_fraction"))
        tl, jt = _worst(r.get("max_abs_load_torque_Nm"))
        rv = _run_verdict(r)
        run_rows.append({"name": name, "kind": r.get("kind", ""), "method": r.get("method") or "-",
                         "Ts": _num(r.get("Ts_s"), "g", "s") if r.get("Ts_s") else "-",
                         "duration": _num(r.get("duration_s"), "g", "s"),
                         "error": f"{_num(e, '.3g')} (joint {je})" if e is not None else "-",
                         "rms": _num(rms, ".3g"), "voltage": f"{_num(v, '.3g')} (joint {jv})" if v is not None else "-",
                         "saturated": f"{sat:.1%}" if sat is not None else "-",
                         "torque": f"{_num(tl, '.3g')} (joint {jt})" if tl is not None else "-",
                         "verdict": rv or "", "verdict_class": verdict_class(rv),
                         "reason": (r.get("verdict_evidence") or {}).get("reason", "") or ""})

    design_rows = []
    gains = design.get("gains") or {}
    if gains:
        kp, kd = _vec(gains.get("Kp"), ".6g", "1/s^2"), _vec(gains.get("Kd"), ".4f", "1/s")
        design_rows.append(("Outer-loop gains (LQR, Step 1)", f"Kp = {kp}; Kd = {kd}"))
    if design.get("bandwidth_rad_s"):
        design_rows.append((f"Closed-loop bandwidth ({design.get('bandwidth_definition', '-3 dB')})",
                            _vec(design["bandwidth_rad_s"], ".2f", "rad/s")))
    sampling = design.get("sampling") or {}
    if sampling:
        lo, hi = (sampling.get("Ts_common_range_s") or [None, None])[:2]
        fr = sampling.get("factor_range") or ["?", "?"]
        design_rows.append((f"Sampling range (omega_s / omega_b from {fr[0]:g} to {fr[1]:g}, Step 2)",
                            f"Ts = {_num(lo, '.4f')} to {_num(hi, '.4f')} s"))
        design_rows.append(("Sampling period Ts", _num(sampling.get("Ts_s"), "g", "s")
                            + ("" if not sampling.get("warnings") else " (" + "; ".join(sampling["warnings"]) + ")")))
    for method, c in (design.get("controllers") or {}).items():
        num, den = c.get("num"), c.get("den")
        if num and den:
            same = all(n == num[0] for n in num) and all(d == den[0] for d in den)
            text = _tf(num[0], den[0]) + (" (all joints)" if same else " (joint 1)")
            design_rows.append((f"D(z), {method} (Step 3): {c.get('description', '')}", text))
    pc = _analysis(summary, "tustin", 0)
    if pc is not None:
        design_rows.append(("Characteristic equation, Tustin, reduced (the paper's)",
                            _poly(pc["reduced_char_poly"]) + " = 0; poles z = "
                            + ", ".join(_z(p) for p in pc.get("reduced_poles") or [])))
        design_rows.append(("Characteristic equation, Tustin, unreduced", _poly(pc["char_poly"]) + " = 0; poles z = "
                            + ", ".join(_z(p) for p in pc.get("poles") or []) + f"; {pc.get('verdict', '')}"))

    margins = []
    for a in (design.get("stability") or []) + (design.get("comparisons") or []):
        dm = a.get("delay_margin_s")
        margins.append({"method": a.get("method"), "Ts": _num(a.get("Ts_s"), "g"), "delay": a.get("delay_samples"),
                        "gm": _num(a.get("gain_margin"), ".3g"), "pm": _num(a.get("phase_margin_deg"), ".1f"),
                        "dm": _num(None if dm is None else 1e3 * dm, ".2f"), "verdict": a.get("verdict", ""),
                        "verdict_class": _stability_class(a.get("verdict", ""))})
    hidden = []
    seen = set()
    for a in design.get("stability") or []:
        for h in a.get("hidden_modes") or []:
            text = h.get("description", "")
            if text and text not in seen:
                seen.add(text)
                hidden.append({"where": f"{a.get('method')}, d = {a.get('delay_samples')}",
                               "location": _z(h.get("location", [0, 0])), "text": text})
    drive = [{"method": a.get("method"), "Ts": _num(a.get("Ts_s"), "g"), "delay": a.get("delay_samples"),
              "velocity": a.get("velocity", ""), "rho": _num(a.get("max_pole_magnitude"), ".4f"),
              "verdict": a.get("verdict", ""), "verdict_class": "good" if a.get("stable") else "bad"}
             for a in design.get("drive_stability") or []]
    pose = next((a.get("pose_rad") for a in design.get("drive_stability") or [] if a.get("pose_rad")), None)

    sensitivity = []
    cells = [r for r in summary.get("sensitivity") or [] if "perturbation" in r]
    for r in ([] if cells else summary.get("sensitivity") or []):
        if r.get("diverged"):
            sensitivity.append({"label": r.get("label"), "diverged": r["diverged"]})
            continue
        sensitivity.append({"label": r.get("label"), "diverged": "",
                            "error": _num(_worst(r.get("max_abs_error_rad"))[0], ".3g"),
                            "rms": _num(_worst(r.get("rms_error_rad"))[0], ".3g"),
                            "voltage": _num(_worst(r.get("max_abs_voltage_V"))[0], ".3g"),
                            "saturated": f"{_worst(r.get('saturated_fraction'))[0]:.1%}"
                            if _worst(r.get("saturated_fraction"))[0] is not None else "-",
                            "alternating": _num(_worst(r.get("alternating_voltage_V"))[0], ".3g")})

    sens_table = _sensitivity_table(cells, summary.get("sensitivity_horizons_s"))
    inductance = _inductance(summary.get("inductance"))

    params = summary.get("parameters") or {}
    motor_rows = []
    for key, p in (params.get("motors") or {}).items():
        prov = p.get("provenance") or []
        kinds = list(dict.fromkeys(_provenance_kind(x) for x in prov))
        motor_rows.append({"key": key, "unit": p.get("unit", ""), "value_text": _vec(p.get("values"), ".4g"),
                           "provenance": _vec(prov) if prov else "-", "kinds": kinds})
    links = [{"n": i, "mass": _num(l.get("mass_kg"), ".4g"), "com": "[" + ", ".join(_num(x, ".3g") for x in
                                                                                   l.get("com_m") or []) + "]"}
             for i, l in enumerate(params.get("links_in_joint_frames") or [], start=1)]

    generated = {"command": None, "dfl_version": None, "created_utc": None, "python": None,
                 **(summary.get("generated") or {})}
    manifest = _manifest(directory)
    for key, mkey in (("command", "command"), ("dfl_version", "version"), ("created_utc", "created")):
        if not generated.get(key) and manifest.get(mkey):
            generated[key] = manifest[mkey]

    figures = _figures(summary, directory)
    key_finding = next((f for f in _findings(summary, claims) if f["key"]), None)
    by_name = {f["name"]: f for f in figures if f["src"]}
    key_figures = [next(by_name[n] for n in names if n in by_name) for names in _KEY_FIGURES
                   if any(n in by_name for n in names)]
    chart = _chart_data(summary, directory)
    durations = sorted({float(r["duration_s"]) for r in runs.values() if r.get("duration_s") is not None})
    return {
        "generator": GENERATOR,
        "title": f"dfl reproduce: {study.get('name') or directory.name}",
        "study": study,
        "directory": str(directory),
        "run_names": list(runs),
        "durations": ", ".join(f"{d:g} s" for d in durations),
        "Ts": _num(sampling.get("Ts_s"), "g", "s") if sampling else "-",
        "claims": claims, "has_long": has_long,
        "verdict_counts": _verdict_counts(claims, "verdict"),
        "verdict_long_counts": _verdict_counts(claims, "verdict_long") if has_long else [],
        "findings": _findings(summary, claims),
        "design_rows": design_rows, "margins": margins, "hidden": hidden, "drive": drive,
        "pose": _vec(pose, ".4g", "rad") if pose else "",
        "sensitivity": sensitivity, "sensitivity_table": sens_table, "inductance": inductance,
        "sensitivity_findings": list(summary.get("sensitivity_findings") or []), "runs": run_rows,
        "motor_rows": motor_rows, "links": links, "robot": params.get("name") or study.get("robot", ""),
        "figures": figures,
        "key_finding": key_finding, "key_figures": key_figures,
        # numbers and a run name only; "<" escaped all the same so the JSON cannot end its <script> element
        "chart": json.dumps(chart, separators=(",", ":")).replace("<", "\\u003c") if chart else "",
        "chart_run": chart["run"] if chart else "",
        "generated": generated,
        "warnings": list(design.get("warnings") or []),
        "units": summary.get("units") or {},
    }


def _sensitivity_table(cells: list, horizons) -> dict | None:
    """Perturbation x design rows, each delay at both horizons (``summary.json["sensitivity"]`` cells)."""
    if not cells:
        return None
    delays = sorted({int(c.get("delay_samples", 0)) for c in cells})
    T, TL = (f"{horizons[0]:g} s", f"{horizons[1]:g} s") if horizons else ("paper's horizon", "long horizon")
    rows, index = [], {}
    for c in cells:
        key = (c.get("label") or c.get("perturbation"), c.get("design"))
        if key not in index:
            index[key] = {"label": key[0], "design": key[1], "cells": {}}
            rows.append(index[key])
        index[key]["cells"][int(c.get("delay_samples", 0))] = c

    def text(err, sat, verdict, reason):
        if err is None:
            return {"text": "diverged", "verdict": verdict or "diverged", "cls": "bad", "reason": reason or ""}
        return {"text": f"{1e3 * err:.3g} mrad, {100 * (sat or 0.0):.0f} % sat", "verdict": verdict or "",
                "cls": verdict_class(verdict), "reason": reason or ""}

    out = []
    for r in rows:
        entries = []
        for d in delays:
            c = r["cells"].get(d)
            if c is None:
                entries += [None, None]
                continue
            entries.append(text(c.get("max_abs_error_rad"), c.get("saturated_fraction"), c.get("verdict"),
                                c.get("reason")))
            entries.append(text(c.get("max_abs_error_long_rad"), c.get("saturated_fraction_long"),
                                c.get("verdict_long"), c.get("reason_long")))
        out.append({"label": r["label"], "design": r["design"], "entries": entries})
    head = [f"delay {d}: {h}" for d in delays for h in (T, TL)]
    return {"head": head, "rows": out}


def _inductance(data) -> dict | None:
    """The armature-inductance findings (``summary.json["inductance"]``) as table rows."""
    if not isinstance(data, dict) or not data.get("runs"):
        return None
    taus = data.get("L_over_R_s") or []
    runs = []
    for name, r in data["runs"].items():
        with_l = any(r.get("L_H") or [])
        runs.append({"method": r.get("method", name),
                     "L": f"L/R = {1e3 * max(taus):.3g} ms" if with_l and taus else "0",
                     "error": _num(max(r.get("max_error_rad") or [0.0]), ".4g"),
                     "current": _num(max(r.get("peak_current_A") or [0.0]), ".4g"),
                     "verdict": r.get("verdict", ""), "verdict_class": verdict_class(r.get("verdict")),
                     "rho": _num(r.get("spectral_radius"), ".4f")})
    methods = list(data.get("spectral_radius") or {})
    sweep = [{"tau": _num(1e3 * 0.0, ".3g"),
              "radii": [_num(data["spectral_radius"][m].get("without_L"), ".4f") for m in methods],
              "error": "", "justified": ""}]
    for r in data.get("sweep") or []:
        sweep.append({"tau": _num(1e3 * float(r["L_over_R_s"]), ".3g"),
                      "radii": [_num((r.get("spectral_radius") or {}).get(m), ".4f") for m in methods],
                      "error": _num(r.get("stable_run_max_error_rad"), ".4g"),
                      "justified": "yes" if r.get("justified") else "no"})
    return {"statement": data.get("statement", ""), "runs": runs, "methods": methods, "sweep": sweep,
            "source": data.get("source", "")}


def _stability_class(verdict: str) -> str:
    v = (verdict or "").lower()
    if v.startswith("unstable"):
        return "bad"
    if v.startswith("marginally"):
        return "warn"
    return "good" if v.startswith("asymptotically") else "none"


def _provenance_kind(label: str) -> str:
    v = (label or "").lower()
    for kind in ("assumed", "derived", "sourced"):
        if kind in v:
            return kind
    return "sourced" if v else "derived"


# ----------------------------------------------------------------------------- dfl compare
#: The data file of a ``dfl compare`` output directory.
COMPARE_JSON = "compare.json"

#: What each figure of ``dfl compare`` shows (its file names are :data:`dfl.compare.report.FIGURES`).
_COMPARE_CAPTIONS = {
    "fig_error_vs_speed.png": "Largest tracking error of each controller against the motion's peak speed (one point "
                              "per move time). What to see: how fast each controller's error grows as the motion "
                              "gets faster, and where runs saturate.",
    "fig_fastest_error.png": "Tracking errors of every controller at the fastest move time. What to see: which "
                             "controller still tracks when the motion is fastest.",
    "fig_fastest_voltage.png": "Motor voltages of every controller at the fastest move time, with the limits. "
                               "What to see: which runs reach the voltage limit.",
}


def compare_context(data: dict, directory) -> dict:
    """The compare page's context, from ``compare.json`` and the figures of ``directory``.

    Parameters
    ----------
    data : dict
        The content of ``compare.json`` (:func:`dfl.compare.report.compare_dict`).
    directory : str or Path

    Returns
    -------
    dict
    """
    directory = Path(directory)
    rows = []
    for r in data.get("runs") or []:
        e, _ = _worst(r.get("max_error_rad"))
        rms, _ = _worst(r.get("rms_error_rad"))
        v, _ = _worst(r.get("peak_voltage_V"))
        sat, _ = _worst(r.get("saturated_fraction"))
        sp, _ = _worst(r.get("peak_speed_rad_s"))
        rows.append({"controller": r.get("controller", ""), "move_time": _num(r.get("move_time_s"), "g"),
                     "speed": _num(sp, ".3g"), "error": _num(None if e is None else 1e3 * e, ".3g"),
                     "rms": _num(None if rms is None else 1e3 * rms, ".3g"), "voltage": _num(v, ".3g"),
                     "saturated": f"{sat:.1%}" if sat is not None else "-", "verdict": r.get("verdict") or "-",
                     "verdict_class": verdict_class(r.get("verdict")), "reason": r.get("verdict_reason") or ""})
    figures = _figures({"figures": {**_COMPARE_CAPTIONS, **(data.get("figures") or {})}}, directory, prefix="fig")
    manifest = _manifest(directory)
    generated = {"command": manifest.get("command"), "dfl_version": manifest.get("version"),
                 "created_utc": manifest.get("created"), "python": None, **(data.get("generated") or {})}
    verdicts = Counter(r["verdict"] for r in rows)
    return {"generator": GENERATOR, "title": f"dfl compare: {data.get('study') or directory.name}",
            "study": data.get("study") or "", "controllers": dict(data.get("controllers") or {}),
            "move_times": [_num(t, "g") for t in data.get("move_times_s") or []],
            "velocity_limits": _vec(data.get("velocity_limits_rad_s"), ".3g"),
            "compensate_inductance": bool(data.get("compensate_inductance")),
            "findings": list((data.get("findings") or {}).get("sentences") or []),
            "runs": rows, "verdict_counts": [{"verdict": k, "count": n, "cls": verdict_class(k)}
                                             for k, n in verdicts.items()],
            "figures": figures, "generated": generated}


# ----------------------------------------------------------------------------- dfl sweep
#: Titles of the sweep's figures (their captions are :data:`dfl.sweep.report.FIGURE_CAPTIONS`).
_SWEEP_TITLES = {"fig_error_distribution.png": "Tracking error per grid point",
                 "fig_sampling_map.png": "Sampling map"}


def _sweep_class(verdict: str) -> str:
    """A sweep verdict's CSS class: converged and bounded keep the specification possible (good), the rest not."""
    return "good" if verdict in ("converged", "bounded") else "bad"


def is_sweep_summary(summary: dict) -> bool:
    """Whether a ``summary.json`` is a ``dfl sweep``'s (it has ``grid_points`` and ``drive_loop_cross_check``)."""
    return isinstance(summary.get("grid_points"), list) and isinstance(summary.get("drive_loop_cross_check"), dict)


def sweep_context(summary: dict, directory) -> dict:
    """The sweep page's context, from a sweep's ``summary.json`` and the figures of ``directory``.

    The table rows and the findings are :func:`dfl.sweep.report.grid_rows`,
    :func:`~dfl.sweep.report.spec_findings` and :func:`~dfl.sweep.report.cross_check_sentences`:
    the same text as ``report.md``.
    """
    from ..sweep.report import FIGURE_CAPTIONS, VERDICT_NOTE, cross_check_sentences, grid_rows, spec_findings
    from ..study.sweep_check import shown

    directory = Path(directory)
    rows = grid_rows(summary)
    for r in rows:
        r["classes"] = {v: _sweep_class(v) for v in r["verdict_counts"]}
    keep, rest = spec_findings(summary)
    agree, disagree = cross_check_sentences(summary)
    findings = [{"text": keep, "href": "#grid"}]
    if rest:
        findings.append({"text": rest, "href": "#grid"})
    findings.append({"text": agree, "href": "#cross-check"})
    if disagree:
        findings.append({"text": disagree, "href": "#cross-check"})
    sc = summary.get("status_counts") or {}
    if sc.get("diverged") or sc.get("error"):
        findings.append({"text": f"{sc.get('diverged', 0)} run(s) diverged and {sc.get('error', 0)} raised an "
                                 "error (they count as not meeting the specification).", "href": "#grid"})
    arm = summary.get("arm") or {}
    captions = {**FIGURE_CAPTIONS, **(summary.get("figures") or {})}
    figures = _figures({"figures": captions}, directory, prefix="fig")
    for f in figures:
        f["title"] = _SWEEP_TITLES.get(f["name"], f["title"])
    generated = {"command": None, "dfl_version": None, "created_utc": None, "python": None,
                 **(summary.get("generated") or {})}
    manifest = _manifest(directory)
    for key, mkey in (("command", "command"), ("dfl_version", "version"), ("created_utc", "created")):
        if not generated.get(key) and manifest.get(mkey):
            generated[key] = manifest[mkey]

    def dist(par: dict) -> str:
        body = [f"{k} {shown(v)}" for k, v in par.items() if k not in ("per_joint", "clip")]
        if par.get("clip"):
            body.append(f"clip {shown(par['clip'])}")
        return " ".join(body) + (" (per joint)" if par.get("per_joint") else "")

    wall = (summary.get("run_info") or {}).get("wall_time_s")
    study = summary.get("study") or ""
    return {"generator": GENERATOR, "title": f"dfl sweep: {Path(study).name if study else directory.name}",
            "study": study,
            "arm": (f"{arm['robot']}, {arm['n_joints']} joints" if arm.get("robot") else "(not recorded)"),
            "grid": [{"key": k, "shown": ", ".join(shown(v) for v in vals)}
                     for k, vals in (summary.get("grid") or {}).items()],
            "random": [{"key": k, "dist": dist(par)} for k, par in (summary.get("random") or {}).items()],
            "runs": summary.get("runs"), "n_points": len(rows), "runs_per_point": summary.get("runs_per_grid_point"),
            "seed": summary.get("seed"), "tolerances": summary.get("integrator_tolerances") or {},
            "wall": _num(wall, ".1f", "s") if wall is not None else "",
            "status_counts": [{"verdict": k, "count": n, "cls": "good" if k == "ok" else "bad" if n else "none"}
                              for k, n in sc.items()],
            "verdict_counts": [{"verdict": k, "count": n, "cls": _sweep_class(k) if n else "none"}
                               for k, n in (summary.get("verdict_counts") or {}).items()],
            "spec_mrad": f"{1e3 * float(summary['spec_max_abs_error_rad']):g}",
            "findings": findings, "rows": rows, "figures": figures,
            "cross_check": {"agree": agree, "disagree": disagree, "note": VERDICT_NOTE.replace("`", "")},
            "generated": generated}


def render_sweep_html(summary: dict, directory) -> str:
    """The page of a ``dfl sweep`` directory (its ``summary.json`` and figures)."""
    return _environment().get_template("sweep.html.j2").render(**sweep_context(summary, directory))


# ----------------------------------------------------------------------------- rendering
def _environment():
    import jinja2

    env = jinja2.Environment(loader=jinja2.FileSystemLoader(str(Path(__file__).with_name("templates"))),
                             autoescape=jinja2.select_autoescape(["html", "j2"]), undefined=jinja2.StrictUndefined,
                             trim_blocks=True, lstrip_blocks=True)
    return env


def render_report_html(summary: dict, directory) -> str:
    """The page's HTML text for the summary of ``directory``.

    Parameters
    ----------
    summary : dict
        The content of ``summary.json``.
    directory : str or Path
        Where the figures are.

    Returns
    -------
    str
    """
    return _environment().get_template(_TEMPLATE).render(**report_context(summary, directory))


def _is_dfl_page(path: Path) -> bool:
    try:
        head = path.read_text(encoding="utf-8", errors="replace")[:2000]
    except OSError:
        return False
    return f'<meta name="generator" content="{GENERATOR}' in head


def render_compare_html(data: dict, directory) -> str:
    """The page of a ``dfl compare`` directory (``compare.json`` and its figures)."""
    return _environment().get_template("compare.html.j2").render(**compare_context(data, directory))


def _read_json(path: Path) -> dict:
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError, UnicodeDecodeError) as exc:
        raise ValueError(f"{path}: not a readable {path.name} ({exc})") from None
    if not isinstance(data, dict):
        raise ValueError(f"{path}: not a dfl {path.name} (a JSON object expected)")
    return data


def write_report_html(directory, summary: dict | None = None) -> Path:
    """Write ``report.html`` into an output directory, atomically.

    Parameters
    ----------
    directory : str or Path
        A directory ``dfl reproduce`` or ``dfl sweep`` wrote (it holds ``summary.json``; a sweep's is
        recognised by its content, :func:`is_sweep_summary`) or ``dfl compare`` wrote (``compare.json``).
    summary : dict, optional
        The content of its ``summary.json`` (default: read from the directory).

    Returns
    -------
    Path
        The page.

    Raises
    ------
    ValueError
        If ``directory`` is not a directory, has no readable ``summary.json`` or ``compare.json``, or
        holds a ``report.html`` that dfl did not write (neither dfl's generator tag in
        it nor listed in the directory's manifest, :data:`dfl._io.MANIFEST`): it is left alone.

    Notes
    -----
    In a directory with a manifest, ``report.html`` is added to its list of files.
    """
    directory = Path(directory)
    if not directory.is_dir():
        raise ValueError(f"{directory} is not a directory")
    compare = None
    if summary is None:
        if (directory / "summary.json").exists():
            summary = _read_json(directory / "summary.json")
        elif (directory / COMPARE_JSON).exists():
            compare = _read_json(directory / COMPARE_JSON)
        else:
            raise ValueError(f"{directory}: no summary.json or {COMPARE_JSON} (not an output directory of "
                             "dfl reproduce, dfl sweep or dfl compare)")
    target = directory / REPORT_HTML
    manifest = read_manifest(directory)
    if target.exists() and not _is_dfl_page(target) and REPORT_HTML not in ((manifest or {}).get("files") or []):
        raise ValueError(f"{target} exists and was not written by dfl; refusing to overwrite it")
    if compare is not None:
        text = render_compare_html(compare, directory)
    else:
        assert summary is not None   # given, or read from summary.json above
        text = (render_sweep_html(summary, directory) if is_sweep_summary(summary)
                else render_report_html(summary, directory))
    write_text_atomic(target, text)
    if manifest is not None and REPORT_HTML not in manifest["files"]:   # dfl's file now: say so in the manifest
        manifest["files"] = sorted([*manifest["files"], REPORT_HTML])
        write_text_atomic(directory / MANIFEST, json.dumps(manifest, indent=2) + "\n")
    return target
