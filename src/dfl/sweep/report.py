"""What a sweep found: ``summary.json``, figures and ``report.md`` from ``runs.parquet``.

Per grid point: the runs' status and verdict counts, the fraction of runs within
the tracking specification (ok and ``max_abs_error_rad <= spec``) and meeting it
(within, and a converged or bounded verdict) with a 95 % Wilson interval, the
quantiles of the maximum error, and the drive-loop analysis's spectral radius next
to the verdicts of the simulations (the cross-check: radius < 1 with converged
runs, > 1 with growing or saturating ones).

Figures are built with :class:`matplotlib.figure.Figure` (no pyplot, nothing shown). The
table's cells and the sentences (:func:`grid_rows`, :func:`spec_findings`,
:func:`cross_check_sentences`, :data:`VERDICT_NOTE`, :data:`FIGURE_CAPTIONS`) are
:mod:`dfl.report.sweep_text`'s, shared with the page, and importable from here.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from ..report.sweep_text import (  # noqa: F401 (label, _pct: importable from here as before)
    FIGURE_CAPTIONS,
    VERDICT_NOTE,
    _pct,
    cross_check_sentences,
    grid_rows,
    label,
    spec_findings,
)
from ..report.sweep_text import label as _label
from .plan import SweepPlan
from .spec import shown

__all__ = ["summarize", "write_outputs", "plot_error_distribution", "plot_sampling_map", "VERDICT_COLOURS",
           "wilson_interval"]

VERDICT_COLOURS = {"converged": "tab:green", "bounded": "tab:blue", "saturating": "tab:orange",
                   "growing": "tab:red", "diverged": "black", "error": "tab:gray"}
_VERDICT_ORDER = ("converged", "bounded", "saturating", "growing", "diverged")
_COLUMNS = ["run", "grid_point", "status", "verdict", "time_series_verdict", "max_abs_error_rad", "meets_spec",
            "spectral_radius", "agrees_with_drive_loop", "saturated_fraction"]
QUANTILES = (0.05, 0.5, 0.95)


def wilson_interval(k: int, n: int, z: float = 1.96) -> tuple[float, float]:
    """95 % Wilson score interval of a binomial proportion ``k / n`` (``(nan, nan)`` for n = 0)."""
    if n == 0:
        return math.nan, math.nan
    p = k / n
    d = 1 + z * z / n
    c = (p + z * z / (2 * n)) / d
    h = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / d
    return max(0.0, c - h), min(1.0, c + h)


def _num(x):
    return None if x is None or not math.isfinite(float(x)) else float(x)


def _counts(series, names) -> dict:
    vc = series.value_counts()
    return {k: int(vc.get(k, 0)) for k in names if int(vc.get(k, 0)) or k in names[:3]}


def summarize(runs_path, plan: SweepPlan, source: str = "") -> dict:
    """The sweep's summary (what ``summary.json`` holds) from its ``runs.parquet``."""
    import pandas as pd

    df = pd.read_parquet(runs_path, columns=_COLUMNS)
    spec = plan.spec_rad
    out = {"study": source, "runs": int(len(df)), "seed": plan.seed, "runs_per_grid_point": plan.runs_per_point,
           "grid": {k: list(v) for k, v in plan.grid},
           "random": {k: {**{n: v for n, v in par.items() if v is not None}, "per_joint": pj}
                      for k, par, _, pj in plan.random},
           "spec_max_abs_error_rad": spec, "integrator_tolerances": {"rtol": plan.rtol, "atol": plan.atol},
           "status_counts": {k: int((df["status"] == k).sum()) for k in ("ok", "diverged", "error")},
           "verdict_counts": {k: int((df["verdict"] == k).sum()) for k in _VERDICT_ORDER}}
    points = []
    agree_points = []
    disagree = []
    for g, part in df.groupby("grid_point", sort=True):
        ok = part[part["status"] == "ok"]
        n = len(part)
        within = int(((part["status"] == "ok") & (part["max_abs_error_rad"] <= spec)).sum())
        meets = int(part["meets_spec"].sum())
        err = ok["max_abs_error_rad"].to_numpy(float)
        radii = part["spectral_radius"].dropna().to_numpy(float)
        rho = float(np.median(radii)) if radii.size else math.nan
        ts = part["time_series_verdict"]
        ts = ts[ts != ""]
        majority = ts.value_counts().idxmax() if len(ts) else ""
        agrees = part["agrees_with_drive_loop"].dropna()
        point = {
            "grid_point": int(g), "values": {k: v for k, v in plan.grid_values(int(g)).items()}, "runs": n,
            "status_counts": {k: int((part["status"] == k).sum()) for k in ("ok", "diverged", "error")},
            "verdict_counts": {k: int((part["verdict"] == k).sum()) for k in _VERDICT_ORDER},
            "time_series_verdict_counts": {k: int((ts == k).sum()) for k in _VERDICT_ORDER},
            "majority_time_series_verdict": majority,
            "spectral_radius": _num(rho),
            "spectral_radius_range": [_num(float(radii.min())), _num(float(radii.max()))] if radii.size else None,
            "fraction_within_spec": within / n if n else None,
            "fraction_meeting_spec": meets / n if n else None,
            "fraction_meeting_spec_95ci": [_num(x) for x in wilson_interval(meets, n)],
            "max_abs_error_rad_quantiles": ({f"{q:g}": float(np.quantile(err, q)) for q in QUANTILES}
                                            | {"max": float(err.max())}) if err.size else None,
            "fraction_agreeing_with_drive_loop": float(agrees.mean()) if len(agrees) else None,
        }
        points.append(point)
        if math.isfinite(rho) and majority:
            agree_points.append((rho > 1.0) == (majority in ("growing", "saturating")))
            if not agree_points[-1]:
                disagree.append({"grid_point": int(g), "values": point["values"], "spectral_radius": rho,
                                 "majority_time_series_verdict": majority})
    out["grid_points"] = points
    out["drive_loop_cross_check"] = {
        "grid_points_checked": len(agree_points), "grid_points_agreeing": int(sum(agree_points)),
        "disagreeing": disagree,
        "rule": "spectral radius < 1 with converged/bounded runs, > 1 with growing/saturating runs "
                "(majority of the time-series verdicts of a grid point)"}
    return out


# --------------------------------------------------------------------------- figures
def plot_error_distribution(runs_path, plan: SweepPlan, summary: dict):
    """Box plot of the maximum tracking error per grid point (ok runs), with the specification."""
    import pandas as pd
    from matplotlib.figure import Figure

    df = pd.read_parquet(runs_path, columns=["grid_point", "status", "max_abs_error_rad"])
    pts = summary["grid_points"]
    data, labels = [], []
    for p in pts:
        sel = df[(df["grid_point"] == p["grid_point"]) & (df["status"] == "ok")]["max_abs_error_rad"]
        data.append(sel.to_numpy(float))
        frac = p["fraction_meeting_spec"]
        labels.append(f"{_label(p['values'])}  ({100 * frac:.0f} % meet)" if frac is not None else _label(p["values"]))
    height = min(30.0, 1.6 + 0.32 * len(pts))
    fig = Figure(figsize=(8.5, height), layout="constrained")
    ax = fig.subplots()
    pos = np.arange(len(pts))[::-1]
    nonempty = [i for i, d in enumerate(data) if d.size]
    if nonempty:
        ax.boxplot([data[i] for i in nonempty], positions=pos[nonempty], orientation="horizontal", widths=0.6,
                   showfliers=True, flierprops={"markersize": 2})
    ax.axvline(plan.spec_rad, color="tab:red", ls="--", label=f"spec {plan.spec_rad * 1e3:g} mrad")
    ax.set_yticks(pos)
    ax.set_yticklabels(labels, fontsize="small")
    _error_axis(ax)
    ax.set_xlabel("max |e| over joints and time (rad)")
    ax.set_title(f"Tracking error per grid point ({summary['runs']} runs)")
    ax.grid(True, axis="x", alpha=0.3)
    # beside the axes, not on them: inside, it covered the last grid point's box or whiskers
    ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize="small", borderaxespad=0.0)
    return fig


def _error_axis(ax) -> None:
    """The x axis of the errors: log with plain labels at 1-2-5 steps (decades over a wide span)
    when the errors and the specification span a decade or more, else linear with plain labels.
    A log axis over less than a decade showed one label ('10^-2') for the usual sweep of stable
    designs, and no error could be read off it."""
    from matplotlib.ticker import NullFormatter

    lo, hi = ax.dataLim.intervalx
    if not (lo > 0 and hi / lo >= 10):
        ax.ticklabel_format(axis="x", style="plain", useOffset=False)
        return
    ax.set_xscale("log")
    lo, hi = ax.get_xlim()
    decades = range(math.floor(math.log10(lo)), math.ceil(math.log10(hi)) + 1)

    def series(mantissas):
        return [float(f"{m * 10.0**k:.12g}") for k in decades for m in mantissas if lo <= m * 10.0**k <= hi]

    ticks = series((1, 2, 5))
    if len(ticks) > 7 and len(series((1,))) >= 3:
        ticks = series((1,))
    ax.set_xticks(ticks, [f"{t:g}" for t in ticks])
    ax.xaxis.set_minor_formatter(NullFormatter())
    ax.set_xlim(lo, hi)


def plot_sampling_map(summary: dict, ts_key: str = "design.Ts_s", method_key: str = "simulation.method",
                      delay_key: str = "simulation.delay_samples"):
    """Sampling period x method, one panel per delay: the drive-loop spectral radius (lines) and the
    simulations' majority verdict (marker colour) on the same axes. None without a Ts x method grid."""
    from matplotlib.figure import Figure
    from matplotlib.lines import Line2D

    pts = [p for p in summary["grid_points"] if ts_key in p["values"] and method_key in p["values"]
           and isinstance(p["values"][ts_key], (int, float)) and p["spectral_radius"] is not None]
    if not pts:
        return None
    delays = sorted({p["values"].get(delay_key, None) for p in pts}, key=lambda d: (d is None, d))
    methods = list(dict.fromkeys(p["values"][method_key] for p in pts))
    fig = Figure(figsize=(6.0 * len(delays), 4.4), layout="constrained")
    axes = np.atleast_1d(fig.subplots(1, len(delays), sharey=True, squeeze=False)[0])
    markers = "osD^v<>ph*"
    for ax, d in zip(axes, delays):
        for mi, m in enumerate(methods):
            sel = sorted((p for p in pts if p["values"][method_key] == m and p["values"].get(delay_key) == d),
                         key=lambda p: p["values"][ts_key])
            if not sel:
                continue
            ts = [p["values"][ts_key] * 1e3 for p in sel]
            rho = [p["spectral_radius"] for p in sel]
            ax.plot(ts, rho, "-", color="0.6", lw=1, zorder=1)
            ax.scatter(ts, rho, marker=markers[mi % len(markers)], s=55, zorder=2, edgecolors="k", linewidths=0.5,
                       c=[VERDICT_COLOURS.get(p["majority_time_series_verdict"] or "error", "tab:gray")
                          for p in sel])
        ax.axhline(1.0, color="k", ls="--", lw=0.8)
        ax.set_xscale("log")
        ticks = sorted({p["values"][ts_key] * 1e3 for p in pts})
        ax.set_xticks(ticks, [f"{t:g}" for t in ticks], minor=False)
        ax.set_xticks([], minor=True)
        ax.set_xlabel("sampling period Ts (ms)")
        ax.set_title("all runs" if d is None else f"delay {d} sample{'s' if d != 1 else ''}")
        ax.grid(True, which="both", alpha=0.3)
    axes[0].set_ylabel("drive-loop spectral radius max |z|")
    handles = [Line2D([], [], ls="", marker=markers[i % len(markers)], color="0.5", markeredgecolor="k", label=m)
               for i, m in enumerate(methods)]
    handles += [Line2D([], [], ls="", marker="s", color=c, label=v) for v, c in VERDICT_COLOURS.items()
                if v != "error"]
    axes[-1].legend(handles=handles, fontsize="small", loc="best")
    fig.suptitle("Sampling map: spectral radius (lines) and simulated verdict (colour)")
    return fig


# --------------------------------------------------------------------------- report
def report_markdown(summary: dict, plan: SweepPlan, figures: list[str], run_info: dict) -> str:
    spec_mrad = plan.spec_rad * 1e3
    done = int(run_info.get('runs_executed', 0))
    lines = [f"# Sweep report: {summary['study']}", "",
             f"{summary['runs']} run{'s' if summary['runs'] != 1 else ''}: {plan.n_grid_points} grid point(s) x "
             f"{plan.runs_per_point} draw(s), "
             f"seed {plan.seed}. Wall time of the runs: {run_info.get('wall_time_s', math.nan):.1f} s "
             f"({done} run{'s' if done != 1 else ''} executed by this call, "
             f"{run_info.get('workers', 0) or 'no'} Dask worker(s)). Integrator tolerances rtol = {plan.rtol:g}, "
             f"atol = {plan.atol:g}.", ""]
    if plan.grid:
        lines.append("Grid: " + "; ".join(f"`{k}` = {', '.join(shown(v) for v in vals)}" for k, vals in plan.grid)
                     + ".")
    if plan.random:
        lines.append("Random: " + "; ".join(
            f"`{k}` {name} {shown(par[name])}" + (f" clip {shown(par['clip'])}" if par.get("clip") else "")
            + (" (per joint)" if pj else "") for k, par, name, pj in plan.random) + ".")
    sc, vc = summary["status_counts"], summary["verdict_counts"]
    lines += ["", "Status: " + ", ".join(f"{k} {v}" for k, v in sc.items()) + ". Verdicts: "
              + ", ".join(f"{k} {v}" for k, v in vc.items()) + ".", "",
              f"A run *meets the specification* when it finished (status ok), its maximum error over the joints "
              f"and the run is at most {spec_mrad:g} mrad, and its verdict is converged or bounded (not growing, "
              f"saturating or diverged). Intervals are 95 % Wilson intervals.", "",
              "| grid point | runs | ok / diverged / error | verdicts | drive-loop max \\|z\\| | within spec | "
              "meets spec (95 % CI) | max \\|e\\| median / 95 % (mrad) |",
              "|---|---|---|---|---|---|---|---|"]
    for r in grid_rows(summary):
        qs = f"{r['q50']} / {r['q95']}" if r["q50"] != "n/a" else "n/a"
        cis = f" ({r['ci']})" if r["ci"] else ""
        lines.append(f"| {r['label']} | {r['runs']} | {r['status']} | {r['verdicts']} | {r['rho']} | "
                     f"{r['within']} | {r['meets']}{cis} | {qs} |")
    keep, rest = spec_findings(summary)
    lines += ["", "## Which designs keep the specification", "", keep]
    if rest:
        lines += ["", rest]
    agree, disagree = cross_check_sentences(summary)
    lines += ["", "## Drive-loop cross-check", "", agree + " " + VERDICT_NOTE]
    if disagree:
        lines += ["", disagree]
    if figures:
        lines += ["", "## Figures", ""] + [f"![{f}]({f})" for f in figures]
    lines += ["", "Files: `runs.parquet` (one row per run: the swept values, status, verdict, metrics max over "
                  "joints and per joint `name[j]`, j = 0..n-1), `summary.json` (these numbers), `report.html` "
                  "(this report as one self-contained page; `dfl report DIR` renders it again).", ""]
    return "\n".join(lines)


def write_outputs(folder, plan: SweepPlan, ctx, *, figures: bool = True, run_info: dict | None = None,
                  arm: dict | None = None):
    """Write ``summary.json``, the figures, ``report.md`` and ``report.html`` next to ``runs.parquet`` in ``folder``.

    ``arm`` (``{"robot": name, "n_joints": n}``) goes into ``summary.json`` as it is, with the figures'
    captions and what produced the directory (``generated``: command, dfl version, time); ``report.md``
    and ``report.html`` are both built from that summary (:func:`grid_rows`, :func:`spec_findings`,
    :func:`cross_check_sentences`), the page by :func:`dfl.report.html.write_report_html`.

    Returns ``(summary, files)``.
    """
    from ..report.figures import save_figure
    from ..report.html import REPORT_HTML, generated_info, write_report_html

    folder = Path(folder)
    run_info = dict(run_info or {})
    runs_path = folder / "runs.parquet"
    summary = summarize(runs_path, plan, ctx.source)
    summary["run_info"] = run_info
    summary["sweep_fingerprint"] = ctx.fingerprint      # what --resume of a finished sweep compares
    if arm:
        summary["arm"] = dict(arm)
    files = []
    figs = []
    if figures:
        fig = plot_error_distribution(runs_path, plan, summary)
        save_figure(fig, folder / "fig_error_distribution.png")
        figs.append("fig_error_distribution.png")
        fig = plot_sampling_map(summary)
        if fig is not None:
            save_figure(fig, folder / "fig_sampling_map.png")
            figs.append("fig_sampling_map.png")
    summary["figures"] = {f: FIGURE_CAPTIONS.get(f, "") for f in figs}
    summary["generated"] = generated_info(api="dfl.sweep.run_sweep")
    # the page and the Markdown from the same data: summary.json as written (JSON round trip)
    summary = json.loads(json.dumps(summary, allow_nan=False, default=str))
    (folder / "summary.json").write_text(json.dumps(summary, indent=2, allow_nan=False))
    (folder / "report.md").write_text(report_markdown(summary, plan, figs, run_info))
    write_report_html(folder, summary)
    files += ["summary.json", *figs, "report.md", REPORT_HTML]
    return summary, files
