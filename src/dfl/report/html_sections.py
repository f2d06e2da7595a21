"""The sections of the ``dfl reproduce`` page built from ``summary.json``: claims, findings, tables.

The claims table and its verdict counts, the main findings (one sentence each, with
the figure that shows it), the perturbation x design table and the armature
inductance findings; :func:`dfl.report.html.report_context` puts them on the page.
"""

from __future__ import annotations

from collections import Counter

from .html_format import _num, _run_verdict, _worst, _z, verdict_class

__all__: list[str] = []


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

