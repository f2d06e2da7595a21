"""The digital design as plain text: :func:`format_design_report` and the polynomial formatters.

The report (``dfl design``) has a table per step, with units, and the verdicts in
words; :func:`format_poly` and :func:`format_tf` write polynomials and transfer
functions in ``z`` (also used by :mod:`dfl.report`).
"""

from __future__ import annotations

import math

import numpy as np

from .result import DesignResult

__all__ = ["format_design_report", "format_poly", "format_tf"]


def format_poly(p, var: str = "z", digits: int = 6, decimals: int | None = None) -> str:
    """Polynomial (highest power first) as text, e.g. ``z^2 - 1.5028 z + 0.6028``.

    ``digits`` significant digits, or ``decimals`` fixed decimals when given.
    """
    p = np.asarray(p, float)
    nz = np.flatnonzero(p)
    if nz.size == 0:
        return "0"
    p = p[nz[0]:]
    n = p.size - 1
    out: list[str] = []
    for i, c in enumerate(p):
        if c == 0:
            continue
        k = n - i
        mag = abs(c)
        coef = f"{mag:.{decimals}f}" if decimals is not None else f"{mag:.{digits}g}"
        if k == 0:
            term = coef
        else:
            pw = var if k == 1 else f"{var}^{k}"
            term = pw if math.isclose(mag, 1.0, rel_tol=0, abs_tol=1e-15) else f"{coef} {pw}"
        if not out:
            out.append(("-" if c < 0 else "") + term)
        else:
            out.append(("- " if c < 0 else "+ ") + term)
    return " ".join(out)


def format_tf(num, den, var: str = "z", digits: int = 6, decimals: int | None = None) -> str:
    """``(num)/(den)`` as text."""
    return f"({format_poly(num, var, digits, decimals)}) / ({format_poly(den, var, digits, decimals)})"


def _fz(z, digits: int = 4) -> str:
    z = complex(z)
    if abs(z.imag) < 1e-12:
        return f"{z.real:.{digits}f}"
    return f"{z.real:.{digits}f} {'+' if z.imag >= 0 else '-'} {abs(z.imag):.{digits}f}j"


def _poles_text(poles, digits: int = 4) -> str:
    shown = []
    for z in sorted(poles, key=lambda z: (-abs(z), z.real, -z.imag)):
        if z.imag < -1e-12 and any(abs(np.conj(z) - w) < 1e-9 for w in poles):
            continue
        if z.imag > 1e-12:
            shown.append(f"{z.real:.{digits}f} ± {z.imag:.{digits}f}j")
        else:
            shown.append(f"{z.real:.{digits}f}")
    return ", ".join(shown)


def _num(x, fmt: str = ".4g") -> str:
    return "inf" if x is None or (isinstance(x, float) and math.isinf(x)) else (
        "n/a" if isinstance(x, float) and math.isnan(x) else format(x, fmt))


def _table(headers, rows) -> str:
    widths = [max(len(str(h)), *(len(str(r[i])) for r in rows)) if rows else len(str(h))
              for i, h in enumerate(headers)]
    line = "  ".join(str(h).ljust(w) for h, w in zip(headers, widths)).rstrip()
    sep = "  ".join("-" * w for w in widths)
    body = ["  ".join(str(c).ljust(w) for c, w in zip(r, widths)).rstrip() for r in rows]
    return "\n".join([line, sep, *body])


def _joints_label(joints) -> str:
    """1-based joint numbers for the text report."""
    joints = [j + 1 for j in joints]
    if len(joints) > 1 and joints == list(range(joints[0], joints[-1] + 1)):
        return f"{joints[0]}-{joints[-1]}"
    return ",".join(str(j) for j in joints)


def format_design_report(result: DesignResult) -> str:
    """A readable plain-text report of a design (tables with units, verdicts in words)."""
    if not isinstance(result, DesignResult):
        raise ValueError(f"result must be a DesignResult, got {type(result).__name__}")
    s, g, sc = result.spec, result.gains, result.sampling
    out: list[str] = []
    add = out.append
    add("DIGITAL FEEDBACK-LINEARIZATION DESIGN")
    add("=" * 37)
    add("(joints numbered 1..n in this report)")
    add("")
    add("Step 1 - continuous outer loop  v = qdd_d + Kd (qd_d - qd) + Kp (q_d - q)")
    src = s.gain_source
    if src == "lqr":
        w = s.lqr_weights()
        assert w is not None
        add(f"  LQR on each double integrator, Q = diag(q1, q2), R = rho: q1 = {w['q1']}, q2 = {w['q2']}, "
            f"rho = {w['rho']}")
        add("  (the paper prints Q = 10000, R = 100, a typo: that gives K = [10, 4.47]; its K = [1000, 44.7]"
            " needs q1/rho = 1e6)")
    else:
        add(f"  gains given as {src.replace('_', ' ')}")
    rows = [[_joints_label(grp), f"{g.Kp[grp[0]]:.6g}", f"{g.Kd[grp[0]]:.6g}",
             f"{g.natural_frequency[grp[0]]:.4g}", f"{g.damping[grp[0]]:.4g}"] for grp in result.joint_groups]
    add(_table(["joints", "Kp [1/s^2]", "Kd [1/s]", "wn [rad/s]", "zeta [-]"], rows))
    add("")
    add("Step 2 - closed-loop bandwidth and sampling period")
    bwdef = "half-power, |T| = 1/sqrt(2)" if s.bandwidth_dbdrop is None else f"{s.bandwidth_dbdrop:g} dB"
    add(f"  T(s) = (Kd s + Kp)/(s^2 + Kd s + Kp); bandwidth: {bwdef}; rule {sc.factor_range[0]:g} < ws/wb < "
        f"{sc.factor_range[1]:g}, Ts = 2 pi / ws")
    rows = []
    for grp in result.joint_groups:
        j = grp[0]
        rows.append([_joints_label(grp), f"{result.bandwidth_rad_s[j]:.4f}",
                     f"{sc.omega_s_range[j, 0]:.1f} - {sc.omega_s_range[j, 1]:.1f}",
                     f"{sc.Ts_range_s[j, 0]:.5f} - {sc.Ts_range_s[j, 1]:.5f}", f"{sc.sampling_factor[j]:.3f}"])
    add(_table(["joints", "wb [rad/s]", "ws range [rad/s]", "Ts range [s]", "ws/wb at Ts"], rows))
    add(f"  Ts = {sc.Ts_s:g} s ({'given' if sc.Ts_given else 'chosen: the longest inside every range'})")
    for wtxt in sc.warnings:
        add(f"  WARNING: {wtxt}")
    add("")
    add("Steps 3-4 - digitized controllers D(z) = U(z)/E(z) (e = q_d - q), per joint")
    rows = []
    for m, c in result.controllers.items():
        for grp in result.joint_groups:
            j = grp[0]
            rows.append([m, _joints_label(grp), format_tf(c.num[j], c.den[j]), c.difference_equation(j)])
    add(_table(["method", "joints", "D(z)", "difference equation"], rows))
    for m, c in result.controllers.items():
        if m == "prewarp":
            add(f"  prewarp: matched at w = {c.params['prewarp_rad_s']:g} rad/s")
        if m == "filtered_tustin":
            tau = np.atleast_1d(c.params["derivative_filter_tau_s"])
            add(f"  filtered_tustin: derivative filter tau = {tau[0] * 1e3:.4g} ms"
                + (" (Kd/Kp/10)" if "derivative_filter_N" in c.params else ""))
    add("")
    add("Stability - loop D(z) G(z) z^-d with the ZOH double integrator G(z) = Ts^2 (z+1) / (2 (z-1)^2)")
    add("  'reduced' = after the pole-zero cancellations (what the paper solves); the verdict is on the")
    add("  unreduced loop, which keeps every cancelled (hidden) mode.")

    def paper_rows(pool):
        return [[a.method, f"{a.Ts:g}", str(a.delay_samples), _joints_label(result.joints_of(a)),
                 format_poly(a.reduced_char_poly, decimals=4), _poles_text(a.reduced_poles),
                 f"{a.reduced_max_pole_magnitude:.4f}", "pass" if a.reduced_jury_stable else "FAIL"]
                for a in pool]

    def honest_rows(pool):
        rows = []
        for a in pool:
            dm = a.delay_margin_s * 1e3 if math.isfinite(a.delay_margin_s) else a.delay_margin_s
            rows.append([
                a.method, f"{a.Ts:g}", str(a.delay_samples),
                ", ".join(_fz(h.location) for h in a.hidden_modes) or "-",
                f"{a.max_pole_magnitude:.4f}", "pass" if a.jury_stable else "FAIL",
                _num(a.gain_margin, ".3f"), _num(a.phase_margin_deg, ".2f"), _num(a.crossover_rad_s, ".2f"),
                _num(dm, ".2f"), a.verdict,
            ])
        return rows

    hdr_p = ["method", "Ts [s]", "d", "joints", "reduced char. poly", "reduced poles", "max|z|", "Jury"]
    hdr_h = ["method", "Ts [s]", "d", "hidden modes", "max|z|", "Jury", "GM [-]", "PM [deg]", "wc [rad/s]",
             "DM [ms]", "verdict"]
    pools = [("at the design Ts", result.stability)]
    if result.comparisons:
        pools.append(("at other sampling periods", result.comparisons))
    add("")
    add("  (a) the paper's view: reduced loop")
    for title, pool in pools:
        add(f"  {title}:")
        add(_table(hdr_p, paper_rows(pool)))
    add("")
    add("  (b) the full loop: hidden modes, Jury on the unreduced polynomial, margins, verdict")
    for title, pool in pools:
        add(f"  {title}:")
        add(_table(hdr_h, honest_rows(pool)))
    add("  GM: factor the loop gain may grow (< 1: already unstable); PM at the gain crossover wc;")
    add("  DM = PM/wc: extra continuous-time delay the loop absorbs (one sample = Ts).")

    paper = result.paper_case
    if paper is not None:
        add("")
        add(f"The paper's case (Tustin, Ts = {paper.Ts:g} s, no computation delay) next to the honest one")
        add(f"  open loop (reduced)   L(z) = "
            f"{format_tf(paper.reduced_open_loop_num, paper.reduced_open_loop_den, decimals=4)}")
        add(f"  paper's char. poly    {format_poly(paper.reduced_char_poly, decimals=4)} = 0")
        add(f"  its poles             {_poles_text(paper.reduced_poles)}  (|z| = "
            f"{paper.reduced_max_pole_magnitude:.4f}; the paper prints 0.7514 ± 0.1956j)")
        add("  Jury table (reduced polynomial):")
        add(paper.reduced_jury.format())
        add(f"  unreduced char. poly  {format_poly(paper.char_poly, decimals=4)} = 0")
        add(f"  all closed-loop modes {_poles_text(paper.poles)}")
        for h in paper.hidden_modes:
            add(f"  hidden mode z = {_fz(h.location)} ({h.kind}): {h.description}")
        add("  Jury table (unreduced polynomial):")
        add(paper.jury.format())
        add(f"  verdict: {paper.verdict}")
        for d in s.delays:
            if d == 0:
                continue
            try:
                a = result.analysis("tustin", d)
            except ValueError:
                continue
            add(f"  with a {d}-sample computation delay: PM = {_num(a.phase_margin_deg, '.1f')} deg, "
                f"GM = {_num(a.gain_margin, '.2f')}; {a.verdict}")
        for ts in s.compare_Ts:
            for d in s.delays:
                try:
                    a = result.analysis("tustin", d, Ts=ts)
                except ValueError:
                    continue
                add(f"  at Ts = {ts:g} s, d = {d}: PM = {_num(a.phase_margin_deg, '.1f')} deg; {a.verdict}")
    if result.warnings:
        add("")
        add("Warnings")
        for wtxt in result.warnings:
            add(f"  - {wtxt}")
    return "\n".join(out) + "\n"
