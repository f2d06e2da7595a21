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

This module assembles the pages (``dfl reproduce``'s, ``dfl compare``'s and ``dfl
sweep``'s) and writes them; the parts live beside it, and their names are importable
from here too: :mod:`~dfl.report.html_metadata` (:func:`report_metadata`,
:func:`generated_info`), :mod:`~dfl.report.html_format` (numbers and verdicts as text
and CSS classes), :mod:`~dfl.report.html_figures` (figure embedding, the chart's
data) and :mod:`~dfl.report.html_sections` (claims, findings, tables).
"""

from __future__ import annotations

import json
from collections import Counter
from pathlib import Path

from .._io import MANIFEST, read_manifest, write_text_atomic
from .html_figures import _KEY_FIGURES, _chart_data, _figures
from .html_format import _num, _poly, _provenance_kind, _stability_class, _tf, _vec, _worst, _z, verdict_class
from .html_metadata import generated_info, report_metadata
from .html_sections import _analysis, _claims, _findings, _inductance, _sensitivity_table, _verdict_counts

# The names that lived here before the split, still importable from this module.
from .html_figures import _CHART_MAX_POINTS, _CHART_RUNS, _FIGURE_SUFFIXES, _figure_title  # noqa: F401
from .html_format import _run_verdict  # noqa: F401
from .html_metadata import _command_line  # noqa: F401

__all__ = ["REPORT_HTML", "GENERATOR", "COMPARE_JSON", "report_metadata", "generated_info", "report_context",
           "render_report_html", "compare_context", "render_compare_html", "write_report_html", "verdict_class",
           "is_sweep_summary", "sweep_context", "render_sweep_html"]

#: File name of the page in an output directory.
REPORT_HTML = "report.html"

#: ``<meta name="generator">`` of every page dfl writes; a ``report.html`` without it is not dfl's and is
#: never overwritten.
GENERATOR = "dfl report.html"

_TEMPLATE = "report.html.j2"


# ----------------------------------------------------------------------------- dfl reproduce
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
#: Titles of the sweep's figures (their captions are :data:`dfl.report.sweep_text.FIGURE_CAPTIONS`).
_SWEEP_TITLES = {"fig_error_distribution.png": "Tracking error per grid point",
                 "fig_sampling_map.png": "Sampling map"}


def _sweep_class(verdict: str) -> str:
    """A sweep verdict's CSS class: converged and bounded keep the specification possible (good), the rest not."""
    return "good" if verdict in ("converged", "bounded") else "bad"


def is_reproduce_summary(summary: dict) -> bool:
    """Whether a ``summary.json`` is a ``dfl reproduce``'s (it has ``claims`` and ``runs``)."""
    return isinstance(summary.get("claims"), list) and isinstance(summary.get("runs"), dict)


def is_sweep_summary(summary: dict) -> bool:
    """Whether a ``summary.json`` is a ``dfl sweep``'s (it has ``grid_points`` and ``drive_loop_cross_check``)."""
    return isinstance(summary.get("grid_points"), list) and isinstance(summary.get("drive_loop_cross_check"), dict)


def sweep_context(summary: dict, directory) -> dict:
    """The sweep page's context, from a sweep's ``summary.json`` and the figures of ``directory``.

    The table rows and the findings are :func:`dfl.report.sweep_text.grid_rows`,
    :func:`~dfl.report.sweep_text.spec_findings` and :func:`~dfl.report.sweep_text.cross_check_sentences`:
    the same text as ``report.md``.
    """
    from ..study.sweep_check import shown
    from .sweep_text import FIGURE_CAPTIONS, VERDICT_NOTE, cross_check_sentences, grid_rows, spec_findings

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
        If ``directory`` is not a directory, has no readable ``summary.json`` or ``compare.json``, has
        a ``summary.json`` neither of ``dfl reproduce`` nor of ``dfl sweep`` (``dfl simulate``'s), or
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
    if summary is not None and not (is_sweep_summary(summary) or is_reproduce_summary(summary)):
        command = (manifest or {}).get("command")
        by = f" (written by `{command}`)" if command else ""
        raise ValueError(f"{directory}/summary.json{by} is not that of dfl reproduce or dfl sweep: dfl report "
                         "renders the page of dfl reproduce, dfl sweep or dfl compare; this directory has none "
                         "(its figures are its PNG files)")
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
