"""The paper's claims, checked against our numbers, and the ``report.md`` text."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from ..simulate.results import alternating_component
from ..simulate.verdict import final_window_span_s

__all__ = ["Claim", "evaluate_claims", "format_report", "alternating_component"]

#: The paper's printed values (seed text, eqs. 22-32 and Section V).
PAPER: dict[str, Any] = {
    "Kp": 1000.0, "Kd": 44.7, "bandwidth": 64.9, "omega_s": (649.0, 1298.0), "Ts_range": (0.0048, 0.0097),
    "Ts": 0.01, "tustin": ((9944.0, -7944.0), (1.0, 1.0)), "char_poly": (1.0, -1.5028, 0.6028),
    "poles": (0.7514, 0.1956), "max_error": 0.008,
}


@dataclass(frozen=True)
class Claim:
    """One claim of the paper with our value and a verdict (at the paper's horizon and over a long one).

    Attributes
    ----------
    id : str
        Short identifier (``"bandwidth"`` ...).
    claim : str
        What the paper states.
    paper : str
        The paper's value, as printed.
    ours : str
        Our value (for claims about simulated behaviour: at the paper's horizon, then over
        the long one).
    verdict : str
        ``"agrees"``, ``"differs"``, ``"holds"``, ``"does not hold"`` or ``"incomplete"``, at the
        paper's horizon.
    why : str
        Why they differ, or what the claim leaves out (and when it stops holding).
    verdict_long : str or None
        The same test over the long horizon (``dfl reproduce --long-duration``); None for a
        claim about the design, which does not depend on a horizon.
    stops_holding_s : float or None
        Over the long horizon, the first time at which the claim fails, s (None if it never does).
    """

    id: str
    claim: str
    paper: str
    ours: str
    verdict: str
    why: str = ""
    verdict_long: str | None = None
    stops_holding_s: float | None = None

    @property
    def key(self) -> str:
        """Alias of :attr:`id`."""
        return self.id

    @property
    def note(self) -> str:
        """Alias of :attr:`why`."""
        return self.why

    def to_dict(self) -> dict:
        """The claim as in ``summary.json``: ``id, claim, paper, ours, verdict, verdict_long, why,
        stops_holding_s`` (s)."""
        return {"id": self.id, "claim": self.claim, "paper": self.paper, "ours": self.ours,
                "verdict": self.verdict, "verdict_long": self.verdict_long, "why": self.why,
                "stops_holding_s": self.stops_holding_s}


def _fmt_vec(values, fmt="{:.4g}") -> str:
    values = np.asarray(values, dtype=float)
    if np.allclose(values, values[0], rtol=1e-12, atol=0):
        return fmt.format(values[0]) + " (all joints)"
    return "[" + ", ".join(fmt.format(v) for v in values) + "]"


def _max_joint(values) -> tuple[float, int]:
    values = np.asarray(values, dtype=float)
    j = int(np.argmax(values))
    return float(values[j]), j


def _bandwidth_note(design) -> str:
    """How the bandwidth was read, with the half-power point of this design's gains."""
    from ..design.frequency import bandwidth

    wb = np.asarray(design.bandwidth_rad_s, dtype=float)
    drop = design.spec.bandwidth_dbdrop
    if drop is None:
        return "exact half-power point |T| = 1/sqrt(2) of (Kd s + Kp)/(s^2 + Kd s + Kp)"
    half = np.asarray(bandwidth(design.gains, None), dtype=float)
    shift = float(np.max(np.abs(half - wb)))
    return (f"exact {drop:g} dB point of (Kd s + Kp)/(s^2 + Kd s + Kp); the exact half-power point (-3.01 dB) is "
            f"{shift:.2g} rad/s {'higher' if np.max(half - wb) >= 0 else 'lower'}; the paper read its value off a plot")


def evaluate_claims(study, design, runs, drive=(), verdicts=None) -> list[Claim]:
    """Check each claim of the paper against the design and the runs.

    Parameters
    ----------
    study : dfl.study.Study
    design : dfl.design.DesignResult
    runs : dict
        ``continuous``, ``digital_tustin``, ``digital_prewarp`` SimulationResults at the paper's
        horizon; with ``continuous_long``, ``digital_tustin_long`` and ``digital_prewarp_long``
        each claim about simulated behaviour also gets ``verdict_long`` and ``stops_holding_s``.
    drive : sequence of DriveLoopAnalysis
        The loop on the electrically driven arm (:func:`dfl.design.analyze_drive_loops`).
    verdicts : dict, optional
        Run name -> :class:`dfl.simulate.verdict.RunVerdict`; the stability claim's
        ``verdict_long`` is the verdict of ``digital_tustin_long`` (a stable loop's run
        converges or stays bounded).

    Returns
    -------
    list of Claim
    """
    from ..design import format_poly, format_tf

    verdicts = verdicts or {}

    claims = []
    g = design.gains
    kp_ok = np.allclose(g.Kp, PAPER["Kp"], rtol=1e-9)
    kd_ok = np.all(np.round(g.Kd, 1) == PAPER["Kd"])
    claims.append(Claim(
        "gains", "LQR outer-loop gains (eq. 22)", "K = [1000 I6, 44.7 I6]",
        f"Kp = {_fmt_vec(g.Kp)}, Kd = {_fmt_vec(g.Kd, '{:.4f}')}",
        "agrees" if kp_ok and kd_ok else "differs",
        "the paper's printed weights Q = 10000, R = 100 would give K = [10, 4.47]; its K needs q1/rho = 1e6 "
        "(a typo in eq. 21)" if kp_ok and kd_ok else "this study uses other gains than the paper"))

    wb = design.bandwidth_rad_s
    claims.append(Claim(
        "bandwidth", "closed-loop bandwidth from the Bode diagram (Fig. 6)", "approximately 64.9 rad/s",
        f"{_fmt_vec(wb, '{:.2f}')} rad/s (-3 dB)",
        "agrees" if np.all(np.abs(wb - PAPER["bandwidth"]) / PAPER["bandwidth"] < 0.01) else "differs",
        _bandwidth_note(design)))

    sc = design.sampling
    ts_lo, ts_hi = float(np.max(sc.Ts_range_s[:, 0])), float(np.min(sc.Ts_range_s[:, 1]))
    ws = sc.omega_s_range
    ok = round(ts_lo, 4) == PAPER["Ts_range"][0] and round(ts_hi, 4) == PAPER["Ts_range"][1]
    claims.append(Claim(
        "sampling_range", "sampling range 10 wb < ws < 20 wb (eqs. 23-24)",
        "ws = 649 to 1298 rad/s, Ts = 0.0048 to 0.0097 s",
        f"ws = {np.min(ws[:, 0]):.1f} to {np.max(ws[:, 1]):.1f} rad/s, Ts = {ts_lo:.4f} to {ts_hi:.4f} s",
        "agrees" if ok else "differs", "ws/wb from 10 to 20, Ts = 2 pi / ws"))

    Ts = sc.Ts_s
    claims.append(Claim(
        "sampling_period", "chosen sampling period (Step 2)", "Ts = 0.01 s, \"the worse\" rate",
        f"Ts = {Ts:g} s" + ("" if sc.in_range else f"; {sc.warnings[0]}" if sc.warnings else ""),
        "agrees" if Ts == PAPER["Ts"] else "differs",
        "0.01 s lies just outside the paper's own 10x rule: ws/wb = "
        f"{2 * np.pi / Ts / float(np.max(wb)):.2f}" if Ts == PAPER["Ts"] else ""))

    tustin = design.controllers.get("tustin")
    if tustin is not None:
        num, den = tustin.num[0], tustin.den[0]
        ok = (np.allclose(np.trunc(num), PAPER["tustin"][0]) and np.allclose(den, PAPER["tustin"][1]))
        claims.append(Claim(
            "tustin", "digitized compensator, Tustin (eq. 26)", "D(z) = (9944 z - 7944)/(z + 1)",
            format_tf(num, den, decimals=2), "agrees" if ok else "differs",
            "Tustin of 44.72 s + 1000 puts a controller pole at z = -1" if ok else ""))

    paper_case = design.paper_case
    if paper_case is not None:
        red = np.real_if_close(paper_case.reduced_char_poly)
        ok = len(red) == 3 and np.allclose(np.round(red, 4), PAPER["char_poly"])
        claims.append(Claim(
            "char_poly", "closed-loop characteristic equation (eq. 31)", "z^2 - 1.5028 z + 0.6028 = 0",
            format_poly(red, decimals=4) + " = 0 (after cancelling (z + 1))", "agrees" if ok else "differs",
            f"the unreduced loop's polynomial is {format_poly(paper_case.char_poly, decimals=4)}"))
        poles = np.asarray(paper_case.reduced_poles)
        top = poles[np.argmax(np.imag(poles))]
        re_ok = round(float(np.real(top)), 4) == PAPER["poles"][0]
        im_ok = round(float(np.imag(top)), 4) == PAPER["poles"][1]
        claims.append(Claim(
            "poles", "closed-loop poles (eq. 32)", "z = 0.7514 +- 0.1956j",
            f"z = {np.real(top):.4f} +- {np.imag(top):.4f}j (|z| = {abs(top):.4f})",
            "agrees" if re_ok and im_ok else ("differs in the 4th decimal" if re_ok else "differs"),
            "the paper's own polynomial z^2 - 1.5028 z + 0.6028 has roots 0.7514 +- 0.1954j: its printed "
            "imaginary part is a slip" if re_ok and not im_ok else ""))
        hidden = [h for h in paper_case.hidden_modes if h.on_or_outside_unit_circle]
        real = next((a for a in drive if a.method == "tustin" and a.delay_samples == 0), None)
        ours = (f"reduced polynomial: Jury {'passes' if paper_case.reduced_jury_stable else 'fails'}; unreduced "
                f"loop: {paper_case.verdict}")
        note = ("the cancelled factor (z + 1) stays in the closed loop: a mode on the unit circle, so the loop is "
                "only marginally stable; the Jury test on the reduced polynomial cannot see it" if hidden else "")
        verdict = "incomplete" if hidden else ("agrees" if paper_case.jury_stable else "does not hold")
        if real is not None:
            ours += f"; on the electrically driven arm: {real.verdict}"
            if not real.stable:
                verdict = "does not hold"
                note += ("; the controller holds the voltage, not v, so between samples the motors' back-EMF "
                         "damping acts on the current velocity: the plant is no double integrator, its ZOH zero "
                         "leaves z = -1 and the uncancelled controller pole drives a growing alternating mode "
                         "(see the voltages of Fig. 9)")
        run_v = verdicts.get("digital_tustin_long")
        v_long = None
        if run_v is not None:
            TL = float(runs["digital_tustin_long"].t[-1])
            v_long = "holds" if run_v.verdict in ("converged", "bounded") else "does not hold"
            ours += f"; the Tustin run over {TL:g} s: {run_v.verdict}"
            note += f"; over {TL:g} s the simulated Tustin loop is {run_v.verdict}: {run_v.reason}"
        claims.append(Claim(
            "stability", "Jury test: all poles inside the unit circle, the digital loop is stable (Sect. VI)",
            "stable", ours, verdict, note, v_long))

    claims += _simulated_claims(study, runs, design.spec.prewarp_rad_s)
    return claims


#: The paper's significance scale: a tracking error under about 0.008 rad (Fig. 8) is "small".
#: "Similar" (Fig. 11) is taken as: the two error curves differ by at most this fraction of the
#: larger run's largest error so far.
SIMILAR_FRACTION = 0.2
#: "Approximately zero" (Fig. 10): the wrist's load torques stay below this fraction of the largest
#: load torque of joints 1-3 during the paper's run.
NEGLIGIBLE_FRACTION = 0.02


def _first_failure(t, ok) -> float | None:
    """The first time at which ``ok`` is False, s (None when it never is)."""
    ok = np.asarray(ok, dtype=bool)
    bad = np.flatnonzero(~ok)
    return None if bad.size == 0 else float(np.asarray(t)[bad[0]])


def _max_abs_diff_series(a, b, field="q") -> tuple[np.ndarray, np.ndarray]:
    """``(t, max_j |a.field(t) - b.field(t)|)`` on ``a``'s output times (``b`` interpolated)."""
    A, B = getattr(a, field), getattr(b, field)
    d = np.zeros(len(a.t))
    for j in range(A.shape[1]):
        d = np.maximum(d, np.abs(A[:, j] - np.interp(a.t, b.t, B[:, j])))
    return np.asarray(a.t), d


def _continuous_vs_digital(cont, dig) -> float:
    """max |q_digital - q_continuous| over the digital run's output times, rad."""
    return float(np.max(_max_abs_diff_series(dig, cont)[1]))


def _similar_series(pre, tus):
    """``(t, ok)``: whether the prewarped run's error stays within SIMILAR_FRACTION of Tustin's so far."""
    t, d = _max_abs_diff_series(pre, tus, "error")
    e = np.abs(np.asarray(tus.error))
    largest = np.max(np.column_stack([np.interp(t, tus.t, e[:, j]) for j in range(e.shape[1])]), axis=1)
    return t, d, d <= SIMILAR_FRACTION * np.maximum.accumulate(largest)


def _voltage_ok_series(run, vmax):
    """``(t, ok)`` per controller sample (digital) or output point: no saturation, |V| <= V_max."""
    vmax = np.asarray(vmax, dtype=float)
    if run.kind == "digital" and run.t_samples is not None and run.V_samples is not None:
        t = np.asarray(run.t_samples)
        sat = np.any(np.asarray(run.saturated_samples), axis=1) if run.saturated_samples is not None \
            else np.zeros(len(t), bool)
        return t, ~sat & np.all(np.abs(run.V_samples) <= vmax * (1 + 1e-12), axis=1)
    return np.asarray(run.t), ~np.any(run.saturated, axis=1) & np.all(np.abs(run.V) <= vmax * (1 + 1e-12), axis=1)


def _holds(flag: bool) -> str:
    return "holds" if flag else "does not hold"


def _trajectory_text(study) -> str:
    tv = study.trajectory_values
    if tv.get("kind") == "quintic":
        q0, q1 = np.atleast_1d(tv["q_start_rad"]), np.atleast_1d(tv["q_end_rad"])
        move = np.max(np.abs(np.asarray(q1, float) - np.asarray(q0, float)))
        return f"a quintic move of up to {move:.3g} rad in {float(tv['move_time_s']):g} s"
    return f"the study's {tv.get('kind', 'given')} trajectory"


def _simulated_claims(study, runs, prewarp_rad_s: float) -> list[Claim]:
    """The claims about simulated behaviour, at the paper's horizon and, when the long runs are in
    ``runs`` (``digital_tustin_long`` ...), over the long horizon with the time the claim stops holding."""
    from .figures import ROUND_OFF_RAD

    cont, dig, pre = runs["continuous"], runs["digital_tustin"], runs["digital_prewarp"]
    cont_l, dig_l, pre_l = (runs.get(n) for n in ("continuous_long", "digital_tustin_long", "digital_prewarp_long"))
    T = float(cont.t[-1])
    claims = []
    thr = PAPER["max_error"]
    plant = study.plant()

    def long_part(run, verdict_ok, t_fail, text, fail_what):
        """verdict_long, stops_holding_s, extra ours text, extra why text."""
        if run is None:
            return None, None, "", ""
        TL = float(run.t[-1])
        vl = _holds(verdict_ok)
        why = (f"over {TL:g} s it stops holding at t = {t_fail:.3g} s ({fail_what} from {t_fail:.3g} s)"
               if t_fail is not None else f"holds over the whole {TL:g} s")
        return vl, t_fail, f"; over {TL:g} s: {text}", why

    def join(*parts):
        return "; ".join(p for p in parts if p)

    # --- digital tracking error (Fig. 8): under about 0.008 rad
    sd = dig.summary()
    err, j = _max_joint(sd.max_abs_error_rad)
    vl = tf = None
    ours_l = why_l = ""
    if dig_l is not None:
        e_l = np.max(np.abs(dig_l.error), axis=1)
        tf = _first_failure(dig_l.t, e_l < thr)
        err_l, jl = _max_joint(dig_l.summary().max_abs_error_rad)
        vl, tf, ours_l, why_l = long_part(dig_l, err_l < thr, tf, f"max |e| = {err_l:.3g} rad (joint {jl + 1})",
                                          f"|e| exceeds {thr:g} rad")
    claims.append(Claim(
        "digital_error", "digital tracking error (Fig. 8)", f"under about {thr:g} rad",
        f"max |e| = {err:.3g} rad (joint {j + 1}); per joint {_fmt_vec(sd.max_abs_error_rad, '{:.2g}')} rad" + ours_l,
        _holds(err < thr),
        join(f"tested: max |e| < {thr:g} rad over the run; our desired trajectory (the paper's figure is lost) is "
             f"{_trajectory_text(study)}; the error scales with the trajectory's speed", why_l), vl, tf))

    # --- motor voltages within limits (Fig. 9)
    vmax = plant.motors.V_max
    ratio = np.asarray(sd.max_abs_voltage_V) / vmax
    sat = float(np.max(sd.saturated_fraction))
    _, ok = _voltage_ok_series(dig, vmax)
    vl = tf = None
    ours_l = why_l = ""
    if dig_l is not None:
        tl_, okl = _voltage_ok_series(dig_l, vmax)
        tf = _first_failure(tl_, okl)
        sl = dig_l.summary()
        vl, tf, ours_l, why_l = long_part(
            dig_l, bool(np.all(okl)), tf,
            f"max |V| = {_fmt_vec(sl.max_abs_voltage_V, '{:.1f}')} V, saturated samples: "
            f"{float(np.max(sl.saturated_fraction)):.1%}", "saturates")
    labels = plant.motors.labels.get("V_max", [])
    status = ("assumed (no public source)" if any("assumed" in x for x in labels) else
              "as given by the study's motor table")
    claims.append(Claim(
        "voltages", "motor voltages within limits (Fig. 9)", "within limits",
        f"max |V| = {_fmt_vec(sd.max_abs_voltage_V, '{:.1f}')} V of V_max = {_fmt_vec(vmax, '{:g}')} V "
        f"(max {np.max(ratio):.0%}); saturated samples: {sat:.1%}" + ours_l,
        _holds(bool(np.all(ok))),
        join(f"tested: no sample saturates and |V| <= V_max; V_max = {_fmt_vec(vmax, '{:g}')} V is {status}; "
             f"see `dfl info`", why_l), vl, tf))

    # --- wrist load torques about zero (Fig. 10)
    n = len(sd.max_abs_load_torque_Nm)
    if n == 6:
        tl = np.asarray(sd.max_abs_load_torque_Nm)
        wrist, arm = float(np.max(tl[3:])), float(np.max(tl[:3]))
        limit = NEGLIGIBLE_FRACTION * arm
        vl = tf = None
        ours_l = why_l = ""
        if dig_l is not None:
            w_l = np.max(np.abs(dig_l.tau_l[:, 3:]), axis=1)
            tf = _first_failure(dig_l.t, w_l < limit)
            vl, tf, ours_l, why_l = long_part(dig_l, tf is None, tf,
                                              f"max |tau_l| joints 4-6: {float(np.max(w_l)):.3g} N*m",
                                              f"a wrist load torque exceeds {limit:.3g} N*m")
        masses = np.asarray(plant.arm.link_masses(), dtype=float)
        claims.append(Claim(
            "wrist_load_torque", "load torques of joints 4-6 about zero (Fig. 10)", "approximately zero",
            f"max |tau_l| joints 4-6: {_fmt_vec(tl[3:], '{:.3g}')} N*m vs joints 1-3: {_fmt_vec(tl[:3], '{:.3g}')} N*m"
            + ours_l,
            _holds(wrist < limit),
            join(f"tested: joints 4-6 stay under {NEGLIGIBLE_FRACTION:.0%} of the largest load torque of joints 1-3 "
                 f"in the {T:g} s run ({limit:.3g} N*m); the wrist links weigh "
                 f"{', '.join(f'{m:.2g}' for m in masses[3:])} kg", why_l), vl, tf))

    # --- continuous vs digital (Sect. VII): no significant difference
    sc_ = cont.summary()
    diff = _continuous_vs_digital(cont, dig)
    vl = tf = None
    ours_l = why_l = ""
    if dig_l is not None and cont_l is not None:
        t_d, d_l = _max_abs_diff_series(dig_l, cont_l)
        tf = _first_failure(t_d, d_l < thr)
        vl, tf, ours_l, why_l = long_part(dig_l, float(np.max(d_l)) < thr, tf,
                                          f"max |q_digital - q_continuous| = {float(np.max(d_l)):.3g} rad",
                                          f"the outputs differ by more than {thr:g} rad")
    exact = float(np.max(sc_.max_abs_error_rad)) < ROUND_OFF_RAD
    claims.append(Claim(
        "continuous_vs_digital", "no significant difference between continuous and digital control (Sect. VII)",
        "close", f"max |q_digital - q_continuous| = {diff:.3g} rad; continuous max |e| = "
                 f"{np.max(sc_.max_abs_error_rad):.2g} rad" + ours_l,
        _holds(diff < thr),
        join(f"tested: the two outputs differ by less than the paper's error scale, {thr:g} rad"
             + ("; with the exact model and the state starting on the trajectory the continuous loop tracks to "
                "round-off (e(0) = 0 and e'' + Kd e' + Kp e = 0); the paper's Fig. 4 shows a small error that its "
                "text does not explain" if exact else ""), why_l), vl, tf))

    # --- prewarping (Fig. 11): similar to Tustin
    sp = pre.summary()
    perr, pj = _max_joint(sp.max_abs_error_rad)
    _, dmax, ok = _similar_series(pre, dig)
    vl = tf = None
    ours_l = why_l = ""
    if pre_l is not None and dig_l is not None:
        t_s, d_s, ok_l = _similar_series(pre_l, dig_l)
        tf = _first_failure(t_s, ok_l)
        vl, tf, ours_l, why_l = long_part(pre_l, bool(np.all(ok_l)), tf,
                                          f"max |e_prewarp - e_Tustin| = {float(np.max(d_s)):.3g} rad",
                                          "the error curves part")
    claims.append(Claim(
        "prewarp_error", f"tracking error with prewarping at {prewarp_rad_s:g} rad/s (Fig. 11)",
        "similar to Tustin (plot only)",
        f"max |e| = {perr:.3g} rad (joint {pj + 1}) vs Tustin {err:.3g} rad; max |e_prewarp - e_Tustin| = "
        f"{float(np.max(dmax)):.3g} rad" + ours_l,
        _holds(bool(np.all(ok))),
        join(f"tested: the two error curves differ by at most {SIMILAR_FRACTION:.0%} of Tustin's largest error "
             f"so far, at every time", why_l), vl, tf))
    return claims


def _findings(study, design, runs, drive=(), claims=(), verdicts=None) -> list[str]:
    from ..design import format_drive_loop_table
    from .figures import ROUND_OFF_RAD

    out = []
    pc = design.paper_case
    if pc is not None:
        for h in pc.hidden_modes:
            out.append(f"- **Hidden mode.** {h.description}.")
    dig = runs["digital_tustin"]
    if dig.V_samples is not None:
        alt = alternating_component(dig.V_samples)
        j = int(np.argmax(alt))
        out.append(f"- **Voltage chatter.** In the Tustin run the sample-to-sample alternating part of the motor "
                   f"voltage reaches {alt[j]:.3g} V (joint {j + 1}); per joint "
                   f"{_fmt_vec(alt, '{:.2g}')} V. It is the mode at z = -1, excited whenever the error "
                   f"changes; " + ("on the electrically driven arm it grows (see below)." if any(
                       not a.stable for a in drive if a.method == "tustin" and a.delay_samples == dig.delay_samples)
                       else "it does not decay."))
    rows = []
    for a in design.stability + tuple(getattr(design, "comparisons", ())):
        rows.append(f"| {a.method} | {a.Ts:g} | {a.delay_samples} | {_num(a.gain_margin, '.3g')} | "
                    f"{_num(a.phase_margin_deg, '.1f')} | "
                    f"{_num(1e3 * a.delay_margin_s if a.delay_margin_s is not None else None, '.2f')} | "
                    f"{a.verdict.replace('|', chr(92) + '|')} |")
    if rows:
        d1 = design.analysis("tustin", 1) if ("tustin" in design.controllers and 1 in design.spec.delays) else None
        if d1 is not None:
            out.append(f"- **Computation delay.** The one-sample delay of Step 3 is not in the paper's stability "
                       f"analysis. With it (open loop z^-1 D(z) G(z)) the phase margin falls from "
                       f"{pc.phase_margin_deg:.1f} deg to {d1.phase_margin_deg:.1f} deg and the gain margin from "
                       f"{pc.gain_margin:.2f} to {d1.gain_margin:.2f}.")
        out.append("")
        out.append("| method | Ts (s) | delay (samples) | gain margin | phase margin (deg) | delay margin (ms) "
                   "| verdict |")
        out.append("|---|---|---|---|---|---|---|")
        out.extend(rows)
    if drive:
        out += ["", "- **The loop on the electrically driven arm.** The stability analysis above (and the paper's) "
                "treats each joint as a double integrator between samples. The controller holds the *voltage*; "
                "between samples the motors' back-EMF and viscous damping act on the current velocity while the "
                "controller cancelled them at the sampled one. The exact discretization of the linearized "
                "arm-plus-motors at the hold pose gives (`dfl.design.analyze_drive_loop`):", "", "```",
                format_drive_loop_table(drive), "```"]
        worst = max(drive, key=lambda a: a.max_pole_magnitude)
        if not worst.stable:
            line = (f"  So the {worst.method} design is unstable on the arm it was designed for: the "
                    f"alternating voltage grows instead of staying bounded.")
            v = (verdicts or {}).get("digital_tustin")
            vl = (verdicts or {}).get("digital_tustin_long")
            tus = next((a for a in drive if a.method == "tustin" and a.delay_samples == dig.delay_samples), None)
            if v is not None and tus is not None and np.isfinite(v.growth_factor_per_sample):
                span = final_window_span_s(dig, v.window_s)
                line += (f" In the simulated Tustin run ({float(dig.t[-1]):g} s, verdict: {v.verdict}) the voltage "
                         f"oscillation changes by x{v.growth_factor_per_sample:.4f} per sample over the last "
                         f"{span:.3g} s; the linearized analysis at the hold pose predicts |z| = "
                         f"{tus.max_pole_magnitude:.4f}.")
            if vl is not None:
                line += f" Over the long horizon the Tustin run is {vl.verdict}."
            out.append(line)
    cont = runs["continuous"].summary()
    out.append("")
    cerr = float(np.max(cont.max_abs_error_rad))
    if cerr < ROUND_OFF_RAD:
        out.append(f"- **Continuous loop.** With the exact model the continuous tracking error stays at "
                   f"{cerr:.1g} rad (round-off): feedback linearization cancels the "
                   f"dynamics exactly. Every error of the digital runs comes from sampling, hold and digitizing.")
    else:
        out.append(f"- **Continuous loop.** The continuous tracking error reaches {cerr:.3g} rad: "
                   f"{_continuous_error_causes(study, cont)}.")
    verdicts = verdicts or {}
    longs = [n for n in ("digital_tustin_long", "digital_prewarp_long") if n in runs]
    if longs:
        TL = float(runs[longs[0]].t[-1])
        out.append("")
        parts = []
        for n in longs:
            v = verdicts.get(n)
            label = {"digital_tustin_long": "the Tustin run", "digital_prewarp_long": "the prewarped Tustin run"}[n]
            parts.append(f"{label} is "
                         f"{v.verdict if v is not None else 'unclassified'}"
                         + (f" ({v.reason})" if v is not None else ""))
        stops = [c for c in claims if c.stops_holding_s is not None and c.verdict == "holds"]
        failed = [c for c in claims if c.stops_holding_s is not None and c.verdict != "holds"]
        out.append(f"- **Over the long horizon ({TL:g} s).** " + "; ".join(parts) + "."
                   + ((" Claims that hold at the paper's horizon stop holding: "
                       + "; ".join(f"{c.claim} at t = {c.stops_holding_s:.3g} s" for c in stops) + ".") if stops else
                      " Every claim about simulated behaviour that holds at the paper's horizon still holds.")
                   + ((" Claims that do not hold at the paper's horizon already fail from: "
                       + "; ".join(f"{c.claim} at t = {c.stops_holding_s:.3g} s" for c in failed) + ".")
                      if failed else ""))
    return out


def _continuous_error_causes(study, summary) -> str:
    """Why the continuous loop does not track to round-off: what of saturation, the study's mismatch and
    armature inductance this run has (``summary``: the continuous run's :class:`RunSummary`)."""
    sat = float(np.max(summary.saturated_fraction))
    causes = []
    if sat > 0:
        causes.append(f"the motor voltage is at its limit on {sat:.1%} of the run's output points (worst joint)")
    if study.simulation_options().has_mismatch:
        causes.append("the simulated plant differs from the controller's model (this study's mismatch)")
    if study.motors().has_inductance:
        causes.append("the simulated motors have armature inductance, the controller's model has none")
    if not causes:
        return ("the run has no saturation, no model mismatch and no armature inductance, yet feedback "
                "linearization does not cancel the dynamics exactly")
    return "; ".join(causes) + ", so feedback linearization does not cancel the dynamics exactly"


def _num(x, fmt):
    if x is None or (isinstance(x, float) and not np.isfinite(x)):
        return "inf" if x is not None else "-"
    return format(x, fmt)


def format_report(study, design, runs, claims, figure_files: dict, drive=(), sensitivity=(), verdicts=None) -> str:
    """The ``report.md`` text: claims table, findings, runs (with their verdicts), parameters, files."""
    verdicts = verdicts or {}
    plant = study.plant()
    T = float(runs["continuous"].t[-1])
    longs = [r for n, r in runs.items() if n.endswith("_long")]
    TL = float(max(r.t[-1] for r in longs)) if longs else None
    lines = [f"# dfl reproduce: {study.name}", "",
             f"Robot: {plant.name}, {plant.n} joints. Units: rad, s, V, N*m. Design: "
             f"Ts = {design.sampling.Ts_s:g} s, compensators Tustin and prewarped Tustin "
             f"(w = {design.spec.prewarp_rad_s:g} rad/s). Simulated {T:g} s (the paper's horizon)"
             + (f" and {TL:g} s (the long horizon)." if TL is not None else "."), "",
             "## The paper's claims", "",
             "Each claim about simulated behaviour is tested as the paper words it, at the paper's horizon "
             "and over the long one; the note says what was tested and when the claim stops holding.", "",
             f"| # | claim | paper | ours | verdict ({T:g} s) | verdict ({TL:g} s) | note |" if TL is not None else
             f"| # | claim | paper | ours | verdict ({T:g} s) | verdict (long) | note |",
             "|---|---|---|---|---|---|---|"]
    for i, c in enumerate(claims, start=1):
        cells = [str(i), c.claim, c.paper, c.ours, f"**{c.verdict}**",
                 "-" if c.verdict_long is None else f"**{c.verdict_long}**", c.why]
        lines.append("| " + " | ".join(x.replace("|", "\\|") for x in cells) + " |")
    lines += ["", "## What the paper does not report", ""]
    lines += _findings(study, design, runs, drive, claims, verdicts)
    if sensitivity:
        from .sensitivity import format_sensitivity_table

        lines += ["", "## Delay, quantization and model error, on every design", "",
                  "Each perturbation on each designed discretization, with and without the one-sample "
                  f"computation delay, over {sensitivity.duration_s:g} s (the paper's horizon) and "
                  f"{sensitivity.long_duration_s:g} s: max |e| of the worst joint, the fraction of samples "
                  "saturated and the run's verdict. Model error and friction act in the simulated plant "
                  "only; the controller keeps the nominal model. The findings below the table separate "
                  "what the perturbations do from what the designs' own stability does.", "",
                  format_sensitivity_table(sensitivity)]
    lines += ["", "## Runs (per joint, from summary.json)", "",
              "| run | duration (s) | verdict | max abs error (rad) | rms error (rad) | max abs V (V) "
              "| saturated fraction | max abs tau_l (N*m) |",
              "|---|---|---|---|---|---|---|---|"]
    for name, r in runs.items():
        s = r.summary()
        v = verdicts.get(name)
        lines.append(f"| {name} | {float(r.t[-1]):g} | {v.verdict if v is not None else '-'} | "
                     f"{_fmt_vec(s.max_abs_error_rad, '{:.3g}')} | {_fmt_vec(s.rms_error_rad, '{:.3g}')} | "
                     f"{_fmt_vec(s.max_abs_voltage_V, '{:.3g}')} | {_fmt_vec(s.saturated_fraction, '{:.3g}')} | "
                     f"{_fmt_vec(s.max_abs_load_torque_Nm, '{:.3g}')} |")
    assumed = sorted({k for k, v in plant.motors.labels.items() if "assumed" in v})
    lines += ["", "## Parameters", "",
              "Rigid body and drive mechanics as cited in the study file; electrical constants marked "
              f"*assumed* have no public source ({', '.join(assumed) if assumed else 'none'}). "
              "`dfl info` prints the full table.", "",
              "## Files", ""]
    for name, what in figure_files.items():
        lines.append(f"- `{name}`: {what}")
    lines += ["- `timeseries_<run>.csv`: time series of each run (t_s, then per-joint columns with units)",
              "- `summary.json`: the design numbers, the run metrics and these claims", ""]
    return "\n".join(lines)
