"""Tables, findings, figures and the output directory of ``dfl compare``.

:func:`findings` states where the PID's error grows faster than feedback linearization's
and by how much, and at which move times both hit the voltage limit (no winner is declared
there) and why: the motors cannot deliver the motion (the voltage it needs on the simulated
plant, :func:`dfl.compare.engine.required_voltage_at`, exceeds ``V_max``), or the saturation
is the controllers' transients. :func:`write_compare` writes ``report.md``,
``compare.json``, ``table.csv`` and three figures atomically (figures without pyplot).
"""

from __future__ import annotations

import csv
import io
import json
import math
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure
from matplotlib.ticker import NullFormatter

from .._io import atomic_directory
from .engine import CONTROLLERS, CompareSpec, JobResult

__all__ = ["findings", "compare_dict", "format_table", "report_markdown", "write_compare",
           "MARKER_FILE", "FIGURES", "NEGATIVE_KD_NOTE"]

#: The machine-readable result of ``dfl compare``.
MARKER_FILE = "compare.json"
FIGURES = ("fig_error_vs_speed.png", "fig_fastest_error.png", "fig_fastest_voltage.png")
#: Under the PID gains (``report.md``; ``dfl compare``'s text output when a Kd is negative).
NEGATIVE_KD_NOTE = ("A negative Kd means the motor's back-EMF damping alone exceeds the damping the rule asks "
                    "for: the rule removes part of it.")


def _is_pid(name: str) -> bool:
    return name.startswith("pid")


def _is_fl(name: str) -> bool:
    return name.startswith("fl_")


def _worst(r: JobResult) -> float:
    return float(np.max(r.max_error_rad))


def _speed(r: JobResult) -> float:
    return float(np.max(r.peak_speed_rad_s))


def _saturates(r: JobResult) -> bool:
    return bool(np.max(r.saturated_fraction) > 0.0)


def _holds(r: JobResult) -> bool:
    """The run holds the motion: its verdict is converged or bounded (not saturating, growing or diverged)."""
    return r.verdict in ("converged", "bounded")


def _fit_runs(rs: list[JobResult]) -> list[JobResult]:
    """The runs a growth exponent is fitted over: no saturation, verdict converged or bounded, a finite error > 0."""
    return [r for r in rs if not _saturates(r) and _holds(r) and 0 < _worst(r) < math.inf]


def _one_fails(failed: JobResult, held: JobResult, fl_fails: bool) -> str:
    """The clause for a move time at which ``failed`` does not hold the motion and ``held`` does."""
    who = ("the PID holds the motion and feedback linearization does not" if fl_fails
           else "feedback linearization holds the motion and the PID does not")
    return (f"at {failed.move_time_s:g} s {failed.controller} is {failed.verdict} while {held.controller} is "
            f"{held.verdict} (max error {_worst(held):.3g} rad): there {who}")


def _fit_span(rs: list[JobResult]) -> str:
    """The peak joint speeds a growth exponent was fitted over, in words (its runs: :func:`_fit_runs`)."""
    speeds = sorted(_speed(r) for r in _fit_runs(rs))
    return f"fitted over {len(speeds)} runs, {speeds[0]:.3g} to {speeds[-1]:.3g} rad/s peak joint speed"


def _slope(rs: list[JobResult]) -> float:
    """Least-squares exponent a of max error ~ (peak speed)^a over :func:`_fit_runs` (nan with fewer than 2)."""
    pts = [(math.log(_speed(r)), math.log(_worst(r))) for r in _fit_runs(rs)]
    if len(pts) < 2:
        return math.nan
    x, y = np.array(pts).T
    return float(np.polyfit(x, y, 1)[0])


def _required(rs: list[JobResult]) -> dict | None:
    """The required voltage of a move time (:attr:`JobResult.required_voltage`), from its first run that has it."""
    return next((r.required_voltage for r in rs if r.required_voltage is not None), None)


def _peak_words(req: dict) -> tuple[str, str]:
    """``("41.7 V on joint 2 at t = 0.407 s", "V_max = 40 V")`` for the joint nearest to (or beyond) its limit."""
    j = int(np.argmax(req["peak_fraction"]))
    return (f"{req['peak_V'][j]:.3g} V on joint {j + 1} at t = {req['peak_time_s'][j]:.3g} s",
            f"V_max = {req['V_max_V'][j]:.3g} V")


def _and(names: list[str]) -> str:
    """``"a"``, ``"a and b"``, ``"a, b and c"``."""
    return names[0] if len(names) == 1 else ", ".join(names[:-1]) + " and " + names[-1]


def _held_words(rs: list[JobResult]) -> str:
    """``"; fl_backward still ends converged (max error 0.0075 rad), ..."`` for the runs of ``rs`` that hold the
    motion (verdict converged or bounded), or ``""``."""
    held = [r for r in rs if _holds(r)]
    if not held:
        return ""
    return "; " + ", ".join(f"{r.controller} {'still ends ' if k == 0 else ''}{r.verdict} (max error "
                            f"{_worst(r):.3g} rad)" for k, r in enumerate(held))


def _voltage_sentence(T: float, rs: list[JobResult], both: bool) -> str | None:
    """What the voltage limit means at move time ``T`` (its runs ``rs``; ``both``: a PID and an FL run saturate).

    The motors cannot deliver the motion only where the voltage that makes the simulated plant
    follow it exactly exceeds ``V_max`` (:attr:`JobResult.required_voltage`); where both families
    saturate on a motion that needs less, the saturation is the controllers' transients. The
    runs that still hold the motion there (verdict converged or bounded) are named with their
    verdicts and errors: "no controller tracks it" is said only when none does.
    """
    req = _required(rs)
    sat = [r for r in rs if _saturates(r)]
    names = _and([r.controller for r in sat]) if sat else ""
    fractions = ", ".join(f"{r.controller} {100 * float(np.max(r.saturated_fraction)):.3g} %" for r in sat)
    held = _held_words(rs)
    # the runs that do not saturate there are still compared (the pair sentences): name the ones that are not
    between = ("" if not both or len(sat) == len(rs) else
               f" between {_and([r.controller for r in sat if _is_pid(r.controller)])} and "
               f"{_and([r.controller for r in sat if _is_fl(r.controller)])}")
    no_winner = f"; the comparison declares no winner there{between}" if both else ""
    verb = "saturates" if len(sat) == 1 else "saturate"
    if req is not None and req["exceeds_V_max"]:
        peak, limit = _peak_words(req)
        who = f"{names} {verb}" if sat else "no run saturates"
        tracks = "no controller can follow it exactly" if held else "no controller tracks it"
        return (f"At a move time of {T:g} s the motors cannot deliver this motion, {tracks}: following "
                f"it exactly on the simulated plant needs {peak}, beyond its {limit} ({who}){no_winner}{held}.")
    if not both:
        return None
    if req is None:
        return (f"At a move time of {T:g} s both a PID and a feedback-linearizing controller hit the voltage limit "
                f"({names} {verb}; the voltage the motion needs was not computed): "
                + (f"the comparison declares no winner there{between}" if held
                   else f"no controller tracks it, and the comparison declares no winner there{between}") + f"{held}.")
    peak, limit = _peak_words(req)
    share = 100 * float(np.max(req["peak_fraction"]))
    return (f"At a move time of {T:g} s both a PID and a feedback-linearizing controller hit the voltage limit "
            f"(saturated samples, max over joints: {fractions}), but following the motion exactly on the simulated "
            f"plant needs at most {peak} ({share:.3g} % of its {limit}): the saturation is the controllers' "
            f"transients, not the motors' limit{no_winner}{held}.")


def findings(results: list[JobResult]) -> dict:
    """What the sweep shows (plain data and sentences).

    Returns
    -------
    dict
        ``growth_exponent`` per controller (max error ~ peak speed^a, fitted over its
        non-saturating runs), ``both_saturate_s`` (move times at which some PID and some FL
        run both saturate), ``comparisons`` (per PID x FL pair and move time: the error ratio),
        ``required_voltage`` (per move time, longest first, where the runs carry it: the peak
        voltage that makes the simulated plant follow the motion exactly, per joint, against
        ``V_max``: ``move_time_s`` and the keys of :meth:`RequiredVoltage.to_dict
        <dfl.simulate.required.RequiredVoltage.to_dict>`), ``sentences`` (the report's statements:
        per pair the growth rates and error ratios, the move times at which one of the pair holds
        the motion (verdict converged or bounded) and the other does not; per move time at which
        both families saturate, or whose motion needs more than ``V_max``, what the voltage limit
        means there and which runs, if any, still hold the motion).
    """
    by: dict[str, list[JobResult]] = {}
    for r in results:
        by.setdefault(r.controller, []).append(r)
    for rs in by.values():
        rs.sort(key=lambda r: -r.move_time_s)
    growth = {c: _slope(rs) for c, rs in by.items()}
    pids = [c for c in by if _is_pid(c)]
    fls = [c for c in by if _is_fl(c)]
    times = sorted({r.move_time_s for r in results}, reverse=True)
    sat_at = [T for T in times
              if any(_saturates(r) for c in pids for r in by[c] if r.move_time_s == T)
              and any(_saturates(r) for c in fls for r in by[c] if r.move_time_s == T)]
    comparisons = []
    sentences = []
    for p in pids:
        for f in fls:
            rows = []
            pairs = list(zip(by[p], by[f], strict=True))
            for rp, rf in pairs:
                both = _saturates(rp) and _saturates(rf)
                ok_f = _holds(rf)
                ratio = _worst(rp) / _worst(rf) if _worst(rf) > 0 else math.inf
                rows.append({"move_time_s": rp.move_time_s, "peak_speed_rad_s": _speed(rp), "pid_error_rad": _worst(rp),
                             "fl_error_rad": _worst(rf), "ratio": ratio, "both_saturate": both, "fl_works": ok_f})
            comparisons.append({"pid": p, "fl": f, "rows": rows})
            # the rows whose ratio is quoted: a number (not a NaN error, nor an FL error of 0)
            usable = [row for row in rows
                      if not row["both_saturate"] and row["fl_works"] and math.isfinite(row["ratio"])]
            # a FL run that fails where the PID does not saturate too: the law's failure, not the drive's
            fl_fails = [pair for pair, row in zip(pairs, rows, strict=True)
                        if not row["fl_works"] and not row["both_saturate"]]
            if not any(row["fl_works"] for row in rows):
                if fl_fails:   # otherwise it fails only where both saturate: the saturation sentences say so
                    s = (f"{f} does not work on this plant at any move time (verdicts: "
                         f"{', '.join(sorted({r.verdict for r in by[f]}))}): it is no baseline for the PID.")
                    if s not in sentences:
                        sentences.append(s)
                continue
            if len(usable) >= 1:
                lo, hi = usable[0], usable[-1]
                gp, gf = growth[p], growth[f]
                if math.isfinite(gp) and math.isfinite(gf):
                    if f"{gp:.2f}" == f"{gf:.2f}":
                        faster = "grows at the same rate as"
                        shown = " (to the two decimals shown)"
                    else:
                        faster = "grows faster than" if gp > gf else "does not grow faster than"
                        shown = ""
                    sentences.append(
                        f"{p} vs {f}: the max error of {p} grows as speed^{gp:.2f} ({_fit_span(by[p])}), "
                        f"that of {f} as speed^{gf:.2f} ({_fit_span(by[f])}): the "
                        f"PID's error {faster} feedback linearization's{shown}. {p}'s error is "
                        f"{lo['ratio']:.3g}x {f}'s at {lo['move_time_s']:g} s and {hi['ratio']:.3g}x at "
                        f"{hi['move_time_s']:g} s ({hi['pid_error_rad']:.3g} vs {hi['fl_error_rad']:.3g} rad).")
                else:
                    sentences.append(f"{p} vs {f}: {p}'s error is {hi['ratio']:.3g}x {f}'s at {hi['move_time_s']:g} s "
                                     f"(no growth rate: its fit needs two runs that neither saturate nor grow or "
                                     f"diverge; {p} has {len(_fit_runs(by[p]))}, {f} {len(_fit_runs(by[f]))}, of "
                                     f"{len(times)} move time{'s' if len(times) != 1 else ''}).")
            # where one of the pair holds the motion and the other does not (a saturating PID run is in the
            # ratios above; a growing or diverged one, and every failing FL run, is said here)
            clauses = [_one_fails(rf, rp, True) for rp, rf in fl_fails if _holds(rp)]
            clauses += [_one_fails(rp, rf, False) for rp, rf in pairs
                        if rp.verdict in ("growing", "diverged") and _holds(rf)
                        and not (_saturates(rp) and _saturates(rf))]
            if clauses:
                sentences.append(f"{p} vs {f}: " + "; ".join(clauses) + ".")
    required = []
    for T in times:
        at = [r for c in by for r in by[c] if r.move_time_s == T]
        req = _required(at)
        if req is not None:
            required.append({"move_time_s": T, **req})
        sentence = _voltage_sentence(T, at, T in sat_at)
        if sentence is not None:
            sentences.append(sentence)
    if not pids or not fls:
        sentences.append("Only one family of controllers was run: nothing to compare.")
    return {"growth_exponent": growth, "both_saturate_s": sat_at, "comparisons": comparisons,
            "required_voltage": required, "sentences": sentences}


def compare_dict(study, spec: CompareSpec, results: list[JobResult]) -> dict:
    """The ``--json`` / ``compare.json`` content."""
    return {"study": study.name, "controllers": {c: CONTROLLERS[c] for c in spec.controllers},
            "move_times_s": list(spec.move_times_s), "velocity_limits_rad_s": list(spec.velocity_limits_rad_s),
            "compensate_inductance": spec.compensate_inductance,
            "inductance_H": np.asarray(study.plant().motors.L).tolist(),
            "runs": [r.to_dict() for r in results], "findings": _jsonable(findings(results))}


def _jsonable(obj):
    if isinstance(obj, dict):
        return {str(k): _jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_jsonable(v) for v in obj]
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    if isinstance(obj, (np.floating, np.integer)):
        return _jsonable(obj.item())
    if isinstance(obj, np.bool_):
        return bool(obj)
    return obj


def _joints(a, scale=1.0, fmt="{:.3g}") -> str:
    return " / ".join(fmt.format(float(x) * scale) for x in np.asarray(a))


def format_table(results: list[JobResult]) -> str:
    """Markdown table: controller x move time, per-joint max and RMS error (mrad), peak |V|, saturation, verdict."""
    lines = ["| controller | move time (s) | peak speed (rad/s) | max abs error per joint (mrad) | "
             "RMS error per joint (mrad) | peak abs V (V) | saturated (max over joints) | verdict |",
             "|---|---:|---:|---|---|---:|---:|---|"]
    for r in results:
        lines.append(f"| {r.controller} | {r.move_time_s:g} | {_speed(r):.3g} | {_joints(r.max_error_rad, 1e3)} | "
                     f"{_joints(r.rms_error_rad, 1e3)} | {float(np.max(r.peak_voltage_V)):.3g} | "
                     f"{100 * float(np.max(r.saturated_fraction)):.1f} % | {r.verdict} |")
    return "\n".join(lines)


def _table_csv(results: list[JobResult]) -> str:
    n = results[0].max_error_rad.size
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(["controller", "move_time_s", "peak_speed_rad_s"] + [f"max_error{j + 1}_rad" for j in range(n)]
               + [f"rms_error{j + 1}_rad" for j in range(n)] + [f"peak_V{j + 1}_V" for j in range(n)]
               + [f"saturated_fraction{j + 1}" for j in range(n)] + ["verdict"])
    for r in results:
        w.writerow([r.controller, repr(r.move_time_s), repr(_speed(r))] + [repr(float(x)) for x in r.max_error_rad]
                   + [repr(float(x)) for x in r.rms_error_rad] + [repr(float(x)) for x in r.peak_voltage_V]
                   + [repr(float(x)) for x in r.saturated_fraction] + [r.verdict])
    return buf.getvalue()


def report_markdown(study, spec: CompareSpec, results: list[JobResult]) -> str:
    """``report.md``: the question, the findings, the table, the gains, the figures."""
    f = findings(results)
    motors = study.plant().motors
    pid = next((r for r in results if _is_pid(r.controller)), None)
    lines = [f"# dfl compare: {study.name}", "",
             "Does feedback linearization beat independent-joint PID on the voltage as the motion gets faster? "
             "Every controller runs the study's motion played at each move time (then holds for at least "
             f"1 s), with the study's mismatch, delay, quantization and saturation options. Velocity limits "
             f"(each motor's no-load speed V_max r / kb): {_joints(spec.velocity_limits_rad_s)} rad/s.", ""]
    if motors.has_inductance:
        lines += [f"Armature inductance L = {_joints(motors.L * 1e3)} mH (L/R = "
                  f"{_joints(motors.L / motors.R * 1e3)} ms): the simulated plant carries the currents; "
                  f"the controllers assume L = 0" + (" except for the first-order compensation of the digital "
                                                    "controllers (fl_continuous has none)."
                                                    if spec.compensate_inductance else "."), ""]
    lines += ["## Findings", ""] + [f"- {s}" for s in f["sentences"]] + ["", "## Runs", "", format_table(results), "",
              "Verdicts: `dfl.simulate.verdict.classify_run`, for the digital controllers also with the "
              "spectral radius of the loop on the electrically driven arm at the hold pose.", ""]
    if f["required_voltage"]:
        lines += ["The voltage the motion needs: the armature voltage that makes the simulated plant (with the "
                  "study's mismatch) follow it exactly, `dfl.simulate.required_voltage` (peak over the move and "
                  "the hold; above V_max no controller tracks the motion).", "",
                  "| move time (s) | peak required abs V per joint (V) | largest share of V_max | where |",
                  "|---:|---|---:|---|"]
        for req in f["required_voltage"]:
            j = int(np.argmax(req["peak_fraction"]))
            lines.append(f"| {req['move_time_s']:g} | {_joints(req['peak_V'])} | "
                         f"{100 * req['peak_fraction'][j]:.3g} % | joint {j + 1}, t = {req['peak_time_s'][j]:.3g} s |")
        lines.append("")
    if pid is not None:
        g = pid.gains
        d = g.get("design", {})
        lines += ["## PID gains (from the model, docs/compare.md)", "",
                  f"Rule: {d.get('rule', '')}; nominal pose q_nom = {_joints(d.get('q_nom_rad', []))} rad, "
                  f"target wn = {_joints(d.get('wn_rad_s', []))} rad/s, zeta = {_joints(d.get('zeta', []))}.", "",
                  "| joint | J (kg m^2) | B (N m s/rad) | b (N m/V) | Kp (V/rad) | Ki (V/(rad s)) | Kd (V s/rad) |",
                  "|---:|---:|---:|---:|---:|---:|---:|"]
        for j in range(len(g["Kp_V_per_rad"])):
            lines.append(f"| {j + 1} | {d['J_kg_m2'][j]:.4g} | {d['B_N_m_s_per_rad'][j]:.4g} | "
                         f"{d['b_N_m_per_V'][j]:.4g} | {g['Kp_V_per_rad'][j]:.4g} | {g['Ki_V_per_rad_s'][j]:.4g} | "
                         f"{g['Kd_V_s_per_rad'][j]:.4g} |")
        lines += ["", NEGATIVE_KD_NOTE, ""]
    lines += ["## Figures", "", "- `fig_error_vs_speed.png`: max error against peak joint speed, per controller "
              "(log scales)", "- `fig_fastest_error.png`, `fig_fastest_voltage.png`: error and voltage time series "
              f"at the fastest move time ({min(spec.move_times_s):g} s)", ""]
    return "\n".join(lines)


def _fig_error_vs_speed(results) -> Figure:
    fig = Figure(figsize=(7.0, 4.5), layout="constrained")
    ax = fig.subplots()
    by: dict[str, list[JobResult]] = {}
    for r in results:
        by.setdefault(r.controller, []).append(r)
    for k, (c, rs) in enumerate(by.items()):
        rs = sorted(rs, key=_speed)
        ax.plot([_speed(r) for r in rs], [_worst(r) for r in rs], "o-" if _is_fl(c) else "s--", color=f"C{k}",
                label=c)
        for r in rs:
            if _saturates(r):
                ax.plot(_speed(r), _worst(r), "x", color="k", markersize=9)
    ax.set_xscale("log")
    ax.set_yscale("log")
    # the speeds of the runs as the x ticks: log-axis ticks label one decade (or every minor tick
    # of a narrow span, overlapping) and no run's speed could be read
    speeds = sorted({float(f"{_speed(r):.3g}") for r in results})
    ax.set_xticks(speeds, [f"{v:.3g}" for v in speeds])
    ax.xaxis.set_minor_formatter(NullFormatter())
    ax.set_xlabel("peak desired joint speed (rad/s)")
    ax.set_ylabel("max |error| over joints (rad)")
    ax.set_title("Tracking error against speed (x: the run saturates)")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize="small")
    return fig


def _fig_fastest(results, what: str) -> Figure:
    T = min(r.move_time_s for r in results)
    rs = [r for r in results if r.move_time_s == T]
    fig = Figure(figsize=(7.5, 2.3 * len(rs)), layout="constrained")
    axes = fig.subplots(len(rs), 1, sharex=True, squeeze=False)[:, 0]
    for ax, r in zip(axes, rs):
        Y = r.error_rad if what == "error" else r.voltage_V
        for j in range(Y.shape[1]):
            ax.plot(r.t_s, Y[:, j], color=f"C{j}", label=f"joint {j + 1}")
        ax.set_ylabel("error (rad)" if what == "error" else "V (V)")
        ax.set_title(f"{r.controller}, move time {T:g} s: {r.verdict}", fontsize="small")
        ax.grid(True, alpha=0.3)
    axes[0].legend(ncol=6, fontsize="x-small")
    axes[-1].set_xlabel("time (s)")
    return fig


def write_compare(study, spec: CompareSpec, results: list[JobResult], out, *, force: bool = False,
                  command: str | None = None) -> list[str]:
    """Write the comparison into ``out`` atomically; returns the file names.

    The output rule is dfl's (:func:`dfl._io.atomic_directory`): an existing directory is
    written into only if ``dfl`` wrote it (its manifest) or ``force``; files ``dfl`` did not
    write are never removed.
    """
    files = []
    with atomic_directory(out, "--out", force=force, command=command) as tmp:
        tmp = Path(tmp)
        (tmp / "report.md").write_text(report_markdown(study, spec, results))
        from ..report.html import generated_info, write_report_html
        data = _jsonable(compare_dict(study, spec, results))
        data["generated"] = generated_info()   # command, dfl version, time: for report.html
        (tmp / MARKER_FILE).write_text(json.dumps(data, indent=1))
        (tmp / "table.csv").write_text(_table_csv(results))
        for name, fig in zip(FIGURES, (_fig_error_vs_speed(results), _fig_fastest(results, "error"),
                                       _fig_fastest(results, "voltage"))):
            fig.savefig(tmp / name, dpi=100)
        write_report_html(tmp)   # report.html from compare.json and the figures
        files = sorted(p.name for p in tmp.iterdir())
    return files
