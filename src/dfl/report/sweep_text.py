"""A sweep's ``summary.json`` as text: the table's cells and the sentences of its reports.

``dfl sweep`` writes ``report.md`` (:func:`dfl.sweep.report.report_markdown`) and the
page (:func:`dfl.report.html.sweep_context`, also when ``dfl report DIR`` renders it
again) from the same summary; both take their table rows (:func:`grid_rows`), findings
(:func:`spec_findings`, :func:`cross_check_sentences`), the note on the verdict column
(:data:`VERDICT_NOTE`) and the figures' captions (:data:`FIGURE_CAPTIONS`) from here, so
the two say the same. The names are importable from :mod:`dfl.sweep.report` too, where
they were defined before.
"""

from __future__ import annotations

from ..study.sweep_check import shown

__all__ = ["FIGURE_CAPTIONS", "VERDICT_NOTE", "label", "grid_rows", "spec_findings", "cross_check_sentences"]


def _pct(x) -> str:
    return "n/a" if x is None else f"{100 * x:.1f} %"


#: What each figure of a sweep shows and what to see in it (``summary.json["figures"]``, the page's captions).
FIGURE_CAPTIONS = {
    "fig_error_distribution.png": "Maximum tracking error over the joints and the run, one box per grid point (ok "
                                  "runs; box: quartiles, whiskers 1.5 IQR, dots beyond), with the specification as "
                                  "the dashed red line and the fraction meeting it in each label. What to see: which "
                                  "grid points lie left of the line in (nearly) all their runs.",
    "fig_sampling_map.png": "Drive-loop spectral radius max |z| against the sampling period (lines, one marker shape "
                            "per discretization method, one panel per delay), coloured by the majority verdict of "
                            "the simulations. What to see: where the lines cross the dashed unit circle, and whether "
                            "the colours change there too (green/blue below 1, orange/red above).",
}


def label(values: dict) -> str:
    """A grid point's name: ``method=tustin, delay_samples=0`` (``all runs`` without a grid)."""
    return ", ".join(f"{k.rsplit('.', 1)[-1]}={shown(v)}" for k, v in values.items()) or "all runs"


def grid_rows(summary: dict) -> list[dict]:
    """The per-grid-point table as text cells, for ``report.md`` and ``report.html`` alike.

    Each row: ``grid_point``, ``label``, ``runs``, ``status`` (ok / diverged / error), ``status_counts``,
    ``verdicts`` (text), ``verdict_counts`` (the nonzero ones), ``rho``, ``within``, ``meets``, ``ci``
    (the 95 % Wilson interval, text; empty unless both ends are known) and ``q05``, ``q50``, ``q95``,
    ``qmax`` (max |e|, mrad, text).
    """
    rows = []
    for p in summary["grid_points"]:
        s = p["status_counts"]
        q = p["max_abs_error_rad_quantiles"]
        ci = p["fraction_meeting_spec_95ci"]
        counts = {k: v for k, v in p["verdict_counts"].items() if v}
        rows.append({
            "grid_point": p["grid_point"], "label": label(p["values"]), "runs": p["runs"],
            "status": f"{s['ok']} / {s['diverged']} / {s['error']}", "status_counts": dict(s),
            "verdicts": ", ".join(f"{k} {v}" for k, v in counts.items()) or "-", "verdict_counts": counts,
            "rho": "n/a" if p["spectral_radius"] is None else f"{p['spectral_radius']:.4f}",
            "within": _pct(p["fraction_within_spec"]), "meets": _pct(p["fraction_meeting_spec"]),
            "ci": f"{100 * ci[0]:.1f}-{100 * ci[1]:.1f} %" if ci and None not in ci else "",
            **{k: (f"{q[name] * 1e3:.3g}" if q else "n/a")
               for k, name in (("q05", "0.05"), ("q50", "0.5"), ("q95", "0.95"), ("qmax", "max"))}})
    return rows


def spec_findings(summary: dict) -> tuple[str, str]:
    """Which designs keep the specification with probability >= 95 %, and the others (one sentence each;
    the second is empty when every grid point keeps it)."""
    spec_mrad = summary["spec_max_abs_error_rad"] * 1e3
    ranked = sorted(summary["grid_points"], key=lambda p: -(p["fraction_meeting_spec"] or 0.0))
    keep = [p for p in ranked if (p["fraction_meeting_spec"] or 0.0) >= 0.95]
    if keep:
        first = (f"With probability >= 95 % ({spec_mrad:g} mrad and a stable verdict): "
                 + "; ".join(f"{label(p['values'])} ({_pct(p['fraction_meeting_spec'])})" for p in keep) + ".")
    else:
        first = "No grid point meets the specification in at least 95 % of its runs."
    rest = [p for p in ranked if p not in keep]
    second = ("The others: " + "; ".join(
        f"{label(p['values'])} ({_pct(p['fraction_meeting_spec'])} meet; "
        f"{_pct(p['fraction_within_spec'])} within {spec_mrad:g} mrad"
        + (f", verdicts mostly {p['majority_time_series_verdict']}" if p['majority_time_series_verdict'] else "")
        + ")" for p in rest) + ".") if rest else ""
    return first, second


def cross_check_sentences(summary: dict) -> tuple[str, str]:
    """The cross-check of the verdicts against the drive-loop analysis: the agreement (one sentence) and the
    disagreeing grid points (empty when none)."""
    cc = summary["drive_loop_cross_check"]
    agree = (f"For {cc['grid_points_agreeing']} of {cc['grid_points_checked']} grid points the simulations' "
             f"majority verdict (from the time series alone) agrees with the drive-loop analysis at the hold pose "
             f"({cc['rule']}).")
    disagree = ("Disagreeing: " + "; ".join(
        f"{label(d['values'])} (max |z| = {d['spectral_radius']:.4f}, simulated "
        f"{d['majority_time_series_verdict']})" for d in cc["disagreeing"])
        + ". Within about 0.5 % of the unit circle the growth or decay over one final second is too small "
          "for the time series to tell.") if cc["disagreeing"] else ""
    return agree, disagree


#: What the ``verdict`` column is, next to the simulation's own ``time_series_verdict``.
VERDICT_NOTE = ("The `verdict` column already takes the spectral radius into account (an unstable loop is "
                "`growing` even when a short run does not show it yet); `time_series_verdict` is the simulation's "
                "own.")
