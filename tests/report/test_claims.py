"""The claims table: every verdict asserted, on designs and runs that must give "differs" / "does not hold",
and the report quotes the numbers the design computed (issue 14's claims gap; issue 9's verdicts over the
long horizon, each testing the claim as the paper words it)."""

import numpy as np
import pytest

from dfl.design import DesignSpec, analyze_drive_loops, run_design
from dfl.report.claims import NEGLIGIBLE_FRACTION, PAPER, SIMILAR_FRACTION, Claim, evaluate_claims, format_report
from dfl.report.reproduce import FIGURE_FILES, hold_pose
from dfl.simulate import SimulationResult
from dfl.study import builtin_study_path, load_study
from synthetic_runs import TS, good_runs, make_run


@pytest.fixture(scope="module")
def study():
    return load_study(builtin_study_path("puma560"))


@pytest.fixture(scope="module")
def paper_design():
    return run_design(DesignSpec())


@pytest.fixture(scope="module")
def other_design():
    # other gains (q1/rho = 1e4: K = [100, 14.1]) and another sampling period
    return run_design(DesignSpec(q1=1e4, rho=1.0, Ts=0.005))


def by_id(claims):
    return {c.id: c for c in claims}


# ------------------------------------------------------------------------------------- design claims
def test_every_claim_of_the_paper_design_with_good_runs(study, paper_design):
    c = by_id(evaluate_claims(study, paper_design, good_runs()))
    expected = {"gains": "agrees", "bandwidth": "agrees", "sampling_range": "agrees", "sampling_period": "agrees",
                "tustin": "agrees", "char_poly": "agrees", "poles": "differs in the 4th decimal",
                "stability": "incomplete", "digital_error": "holds", "voltages": "holds", "wrist_load_torque": "holds",
                "continuous_vs_digital": "holds", "prewarp_error": "holds"}
    assert {k: v.verdict for k, v in c.items()} == expected
    assert all(v.verdict_long is None and v.stops_holding_s is None for v in c.values())   # no long runs given
    assert "ws/wb = 9.67" in c["sampling_period"].why


def test_every_design_claim_differs_for_other_gains_and_period(study, other_design):
    d = other_design
    c = by_id(evaluate_claims(study, d, good_runs()))
    for key in ("gains", "bandwidth", "sampling_range", "sampling_period", "tustin", "char_poly", "poles"):
        assert c[key].verdict == "differs", (key, c[key])
    assert c["gains"].why == "this study uses other gains than the paper"
    assert c["sampling_period"].why == "" and "Ts = 0.005 s" in c["sampling_period"].ours
    # the numbers the design computed are quoted
    assert f"{d.gains.Kp[0]:.4g}" in c["gains"].ours and f"{d.gains.Kd[0]:.4f}" in c["gains"].ours
    assert f"{d.bandwidth_rad_s[0]:.2f}" in c["bandwidth"].ours
    ts_lo = float(np.max(d.sampling.Ts_range_s[:, 0]))
    assert f"{ts_lo:.4f}" in c["sampling_range"].ours
    red = np.real_if_close(d.paper_case.reduced_char_poly)
    assert f"{red[1]:.4f}".lstrip("-") in c["char_poly"].ours
    top = d.paper_case.reduced_poles[np.argmax(np.imag(d.paper_case.reduced_poles))]
    assert f"{np.real(top):.4f}" in c["poles"].ours and f"{abs(top):.4f}" in c["poles"].ours


def test_char_poly_needs_every_coefficient(study, paper_design, monkeypatch):
    # one coefficient off in the 4th decimal: "differs" (an "or" instead of "and" would say "agrees")
    import dataclasses

    pc = paper_design.paper_case
    bad = np.array(pc.reduced_char_poly, dtype=complex)
    bad[2] += 1e-3
    design = dataclasses.replace(paper_design)
    monkeypatch.setattr(type(design), "paper_case",
                        property(lambda self: dataclasses.replace(pc, reduced_char_poly=bad)), raising=False)
    c = by_id(evaluate_claims(study, design, good_runs()))
    assert c["char_poly"].verdict == "differs"


def test_stability_does_not_hold_on_the_electrically_driven_arm(study, paper_design):
    drive = analyze_drive_loops(paper_design, study.plant(), hold_pose(study))
    c = by_id(evaluate_claims(study, paper_design, good_runs(), drive))
    assert c["stability"].verdict == "does not hold"
    worst = next(a for a in drive if a.method == "tustin" and a.delay_samples == 0)
    assert f"{worst.max_pole_magnitude:.4f}" in c["stability"].ours
    # both reasons are given: the hidden mode on the circle, and the drive that moves it outside
    assert "(z + 1) stays in the closed loop" in c["stability"].why
    assert "back-EMF" in c["stability"].why
    # on the double integrator alone (no drive-loop analysis) the hidden mode makes the claim incomplete
    alone = by_id(evaluate_claims(study, paper_design, good_runs()))["stability"]
    assert alone.verdict == "incomplete" and alone.why.startswith("the cancelled factor (z + 1)")


# ------------------------------------------------------------------------------------- simulated claims
def test_simulated_claims_that_must_fail(study, paper_design):
    runs = {"continuous": make_run(kind="continuous"),
            "digital_tustin": make_run(error=0.01, sat_from=1.5, tau=(10, 10, 10, 0.5, 0.01, 0.01)),
            "digital_prewarp": make_run(error=0.02, method="prewarp")}
    c = by_id(evaluate_claims(study, paper_design, runs))
    assert c["digital_error"].verdict == "does not hold" and "0.01 rad" in c["digital_error"].ours
    assert c["voltages"].verdict == "does not hold"
    assert c["wrist_load_torque"].verdict == "does not hold"   # 0.5 N*m > 2 % of 10 N*m
    assert c["continuous_vs_digital"].verdict == "does not hold"   # |q_d - q_c| = 0.01 > 0.008
    assert c["prewarp_error"].verdict == "does not hold"   # twice Tustin's error is not "similar"


def test_thresholds_are_the_papers_words(study, paper_design):
    # just under each threshold: holds; just over: does not hold
    thr = PAPER["max_error"]
    for err, verdict in ((0.99 * thr, "holds"), (1.01 * thr, "does not hold")):
        runs = {"continuous": make_run(kind="continuous"), "digital_tustin": make_run(error=err),
                "digital_prewarp": make_run(error=err, method="prewarp")}
        c = by_id(evaluate_claims(study, paper_design, runs))
        assert c["digital_error"].verdict == verdict and c["continuous_vs_digital"].verdict == verdict
        assert c["prewarp_error"].verdict == "holds"   # identical errors are similar whatever their size
    for factor, verdict in ((1 + 0.9 * SIMILAR_FRACTION, "holds"), (1 + 1.1 * SIMILAR_FRACTION, "does not hold")):
        runs = {"continuous": make_run(kind="continuous"), "digital_tustin": make_run(error=0.001),
                "digital_prewarp": make_run(error=0.001 * factor, method="prewarp")}
        assert by_id(evaluate_claims(study, paper_design, runs))["prewarp_error"].verdict == verdict
    for wrist, verdict in ((0.9 * NEGLIGIBLE_FRACTION * 10, "holds"),
                           (1.1 * NEGLIGIBLE_FRACTION * 10, "does not hold")):
        runs = {**good_runs(), "digital_tustin": make_run(error=0.002, tau=(10, 10, 10, wrist, 0, 0))}
        assert by_id(evaluate_claims(study, paper_design, runs))["wrist_load_torque"].verdict == verdict


def test_long_horizon_verdicts_and_when_they_stop_holding(study, paper_design):
    from dfl.simulate.verdict import RunVerdict

    def grows(t):   # 2 mrad until 2.5 s, then 0.1 rad
        return np.where(t < 2.5, 0.002, 0.1)

    runs = {**good_runs(),
            "continuous_long": make_run(6.0, kind="continuous"),
            "digital_tustin_long": make_run(6.0, error_fn=grows, sat_from=3.0, tau=(10, 10, 10, 0.01, 0.01, 0.01)),
            "digital_prewarp_long": make_run(6.0, error_fn=grows, method="prewarp")}
    verdicts = {"digital_tustin_long": RunVerdict("saturating", "100 % saturated", np.nan, np.nan, 1.0, 0.1, 0.0)}
    c = by_id(evaluate_claims(study, paper_design, runs, verdicts=verdicts))
    assert c["digital_error"].verdict == "holds" and c["digital_error"].verdict_long == "does not hold"
    assert c["digital_error"].stops_holding_s == pytest.approx(2.5)
    assert "stops holding at t = 2.5 s" in c["digital_error"].why and "over 6 s" in c["digital_error"].ours
    assert c["voltages"].verdict == "holds" and c["voltages"].verdict_long == "does not hold"
    assert c["voltages"].stops_holding_s == pytest.approx(3.0) and "saturates from 3 s" in c["voltages"].why
    assert c["continuous_vs_digital"].verdict_long == "does not hold"
    assert c["continuous_vs_digital"].stops_holding_s == pytest.approx(2.5)
    # identical long runs are similar: prewarp holds over the long horizon too
    assert c["prewarp_error"].verdict_long == "holds" and c["prewarp_error"].stops_holding_s is None
    # each claim's "ours" ends with its long-horizon number
    assert c["prewarp_error"].ours.endswith("; over 6 s: max |e_prewarp - e_Tustin| = 0 rad")
    assert c["digital_error"].ours.endswith("; over 6 s: max |e| = 0.1 rad (joint 1)")
    assert c["continuous_vs_digital"].ours.endswith("; over 6 s: max |q_digital - q_continuous| = 0.1 rad")
    assert c["wrist_load_torque"].ours.endswith("; over 6 s: max |tau_l| joints 4-6: 0.01 N*m")
    assert c["voltages"].ours.endswith(f"; over 6 s: max |V| = 40.0 (all joints) V, saturated samples: {301 / 601:.1%}")
    assert c["wrist_load_torque"].verdict_long == "holds"
    assert c["stability"].verdict_long == "does not hold" and "saturating" in c["stability"].why
    for key in ("gains", "bandwidth", "tustin", "char_poly", "poles"):
        assert c[key].verdict_long is None
    d = c["voltages"].to_dict()
    assert list(d) == ["id", "claim", "paper", "ours", "verdict", "verdict_long", "why", "stops_holding_s"]


# ------------------------------------------------------------------------------------- the report text
def test_report_quotes_the_design_numbers(study, paper_design):
    design = paper_design
    drive = analyze_drive_loops(design, study.plant(), hold_pose(study))
    runs = good_runs()
    claims = evaluate_claims(study, design, runs, drive)
    text = format_report(study, design, runs, claims, FIGURE_FILES, drive)
    # the computation-delay finding quotes the margins of d = 0 and d = 1
    pc, d1 = design.paper_case, design.analysis("tustin", 1)
    assert (f"the phase margin falls from {pc.phase_margin_deg:.1f} deg to {d1.phase_margin_deg:.1f} deg and the gain "
            f"margin from {pc.gain_margin:.2f} to {d1.gain_margin:.2f}") in text
    # the margins table: one row per analysis, with its numbers (not "inf" everywhere)
    rows = [line for line in text.splitlines() if line.startswith("| tustin | 0.01 |")]
    assert len(rows) >= 2
    for a in (pc, d1):
        assert any(f"| {a.gain_margin:.3g} | {a.phase_margin_deg:.1f} |" in r for r in rows)
    margins = [r.split("|")[4:7] for r in rows]
    assert not all(cell.strip() == "inf" for m in margins for cell in m)
    # the assumed parameters are those the motor table labels so
    assumed = sorted({k for k, v in study.plant().motors.labels.items() if "assumed" in v})
    assert assumed == ["R", "V_max", "kb", "km"]
    assert f"have no public source ({', '.join(assumed)})" in text
    # each claim is a row with its verdict
    for c in claims:
        assert f"| {c.claim.replace('|', chr(92) + '|')} |" in text and f"**{c.verdict}**" in text


def test_report_notes_come_from_the_study(tmp_path):
    """Another arm's report says its own V_max and masses, not the PUMA's."""
    from pathlib import Path

    ur5 = load_study(Path(__file__).resolve().parents[2] / "examples" / "ur5" / "study.toml")
    design = run_design(ur5.design_spec())
    runs = good_runs()
    claims = by_id(evaluate_claims(ur5, design, runs))
    vmax = ur5.plant().motors.V_max
    assert vmax[0] != 40.0
    assert f"V_max = {vmax[0]:g}" in claims["voltages"].why and "40 (all joints)" not in claims["voltages"].why
    if len(vmax) == 6:
        masses = ur5.plant().arm.link_masses()
        assert f"{masses[3]:.2g}" in claims["wrist_load_torque"].why
        assert "0.82, 0.34, 0.09" not in claims["wrist_load_torque"].why


def test_claim_aliases():
    c = Claim("x", "a claim", "p", "o", "holds", "because")
    assert c.key == "x" and c.note == "because" and c.verdict_long is None


def test_report_findings_quote_the_verdicts_and_the_long_horizon(study, paper_design):
    from dfl.simulate.verdict import RunVerdict

    def grows(t):   # 2 mrad until 2.5 s, then 0.1 rad
        return np.where(t < 2.5, 0.002, 0.1)

    drive = analyze_drive_loops(paper_design, study.plant(), hold_pose(study))
    runs = {**good_runs(),
            "continuous_long": make_run(6.0, kind="continuous"),
            "digital_tustin_long": make_run(6.0, error_fn=grows, sat_from=3.0),
            "digital_prewarp_long": make_run(6.0, error_fn=grows, method="prewarp")}
    verdicts = {"digital_tustin": RunVerdict("growing", "grows", 1.0468, 95.0, 0.0, 0.002, 1e-6),
                "digital_tustin_long": RunVerdict("saturating", "100 % saturated", np.nan, np.nan, 1.0, 0.1, 0.0)}
    claims = evaluate_claims(study, paper_design, runs, drive, verdicts=verdicts)
    text = format_report(study, paper_design, runs, claims, FIGURE_FILES, drive, None, verdicts)
    tus = next(a for a in drive if a.method == "tustin" and a.delay_samples == 0)
    # the growth the run shows next to the pole the analysis predicts, and the long run's verdict
    assert (f"In the simulated Tustin run (2 s, verdict: growing) the voltage oscillation changes by x1.0468 per "
            f"sample over the last 1 s; the linearized analysis at the hold pose predicts |z| = "
            f"{tus.max_pole_magnitude:.4f}. Over the long horizon the Tustin run is saturating.") in text
    # the long-horizon paragraph: each long run's verdict, then every claim that stops holding, with its time
    assert ("- **Over the long horizon (6 s).** the Tustin run is saturating (100 % saturated); the prewarped "
            "Tustin run is unclassified.") in text
    stops = [c for c in claims if c.stops_holding_s is not None]
    assert {c.id for c in stops} >= {"digital_error", "voltages", "continuous_vs_digital"}
    sentence = "Claims that hold at the paper's horizon stop holding: " + "; ".join(
        f"{c.claim} at t = {c.stops_holding_s:.3g} s" for c in stops) + "."
    assert sentence in text
    # the exact continuous loop is round-off; a mismatched one is said to be so
    assert "the continuous tracking error stays at 0 rad (round-off)" in text
    off = {**good_runs(), "continuous": make_run(2.0, kind="continuous", error=0.001)}
    text2 = format_report(study, paper_design, off, evaluate_claims(study, paper_design, off, drive),
                          FIGURE_FILES, drive)
    assert "The continuous tracking error reaches 0.001 rad" in text2 and "Over the long horizon" not in text2


def test_trajectory_text_gives_the_move_amplitude(tmp_path):
    from dfl.report.claims import _trajectory_text
    from dfl.study import parse_study

    s = parse_study('[robot]\nbuiltin = "puma560"\n[trajectory]\nkind = "quintic"\nq_start_rad = 0.2\n'
                    'q_end_rad = [0.7, 0.5, 0.7, -0.3, 0.7, 0.7]\nmove_time_s = 1.5\n', tmp_path)
    # the largest |q_end - q_start| over the joints: joint 4 moves by 0.5 rad, the others less or as much
    assert _trajectory_text(s) == "a quintic move of up to 0.5 rad in 1.5 s"


def test_voltage_claim_is_judged_at_the_controller_samples(study, paper_design):
    # A digital run's samples are its commands: a flag on the output grid between two samples
    # (here every other point, all flagged) is not a saturated command. The claim reads the samples.
    base = make_run(2.0, error=0.002)
    t = base.t
    flagged = np.zeros_like(base.saturated)
    flagged[1::2] = True
    ks = slice(0, None, 2)
    dig = SimulationResult(t=t, q=base.q, qd=base.qd, qdd=base.qdd, q_d=base.q_d, qd_d=base.qd_d, qdd_d=base.qdd_d,
                           error=base.error, V=base.V, u=base.u, tau_l=base.tau_l, saturated=flagged, kind="digital",
                           Ts=2 * TS, method="tustin", t_samples=t[ks], error_samples=base.error[ks],
                           V_applied_samples=base.V[ks], V_samples=base.V[ks],
                           saturated_samples=np.zeros((len(t[ks]), 6), bool))
    runs = {**good_runs(), "digital_tustin": dig}
    assert by_id(evaluate_claims(study, paper_design, runs))["voltages"].verdict == "holds"
    # the same flags on the samples themselves: does not hold
    sat = np.zeros((len(t[ks]), 6), bool)
    sat[3] = True
    dig2 = SimulationResult(**{**{f: getattr(dig, f) for f in ("t", "q", "qd", "qdd", "q_d", "qd_d", "qdd_d", "error",
                                                               "V", "u", "tau_l", "saturated", "kind", "Ts", "method",
                                                               "t_samples", "error_samples", "V_applied_samples",
                                                               "V_samples")}, "saturated_samples": sat})
    runs2 = {**good_runs(), "digital_tustin": dig2}
    assert by_id(evaluate_claims(study, paper_design, runs2))["voltages"].verdict == "does not hold"


# ------------------------------------------------------------------------------------- numbers quoted
def test_paper_design_claims_quote_the_numbers_recomputed(study, paper_design):
    """The "ours" column of each design claim, its numbers recomputed here from the paper's formulas."""
    c = by_id(evaluate_claims(study, paper_design, good_runs()))
    kp, ts = 1000.0, 0.01
    kd = np.sqrt(2 * kp)                     # LQR on the double integrator, q1/rho = 1e6, q2 = 0: Kd = sqrt(2 Kp)
    assert c["gains"].ours == f"Kp = 1000 (all joints), Kd = {kd:.4f} (all joints)" == \
        "Kp = 1000 (all joints), Kd = 44.7214 (all joints)"
    # -3 dB point of T(s) = (Kd s + Kp)/(s^2 + Kd s + Kp): |T|^2 = g is a quadratic in x = w^2
    g = 10 ** (-3 / 10)
    x = max(np.roots([g, g * kd ** 2 - 2 * g * kp - kd ** 2, (g - 1) * kp ** 2]).real)
    wb = np.sqrt(x)
    assert c["bandwidth"].ours == f"{wb:.2f} (all joints) rad/s (-3 dB)" == "65.01 (all joints) rad/s (-3 dB)"
    assert c["sampling_range"].ours == (f"ws = {10 * wb:.1f} to {20 * wb:.1f} rad/s, Ts = {2 * np.pi / (20 * wb):.4f} "
                                        f"to {2 * np.pi / (10 * wb):.4f} s")
    assert c["sampling_period"].ours.startswith("Ts = 0.01 s; ")     # out of range: the warning follows
    assert c["sampling_period"].ours.endswith("omega_s/omega_b = 9.67 < 10")
    assert c["sampling_period"].why == f"0.01 s lies just outside the paper's own 10x rule: ws/wb = " \
                                       f"{2 * np.pi / ts / wb:.2f}"
    b0, b1 = kp + 2 * kd / ts, kp - 2 * kd / ts        # Tustin: s -> (2/Ts)(z - 1)/(z + 1)
    assert c["tustin"].ours == f"({b0:.2f} z - {-b1:.2f}) / (z + 1.00)" == "(9944.27 z - 7944.27) / (z + 1.00)"
    # (z - 1)^2 + Ts^2/2 (b0 z + b1): the ZOH double integrator Ts^2/2 (z + 1)/(z - 1)^2 closed by D(z), (z + 1) gone
    a1, a0 = -2 + ts ** 2 / 2 * b0, 1 + ts ** 2 / 2 * b1
    assert c["char_poly"].ours == f"z^2 - {-a1:.4f} z + {a0:.4f} = 0 (after cancelling (z + 1))"
    assert c["char_poly"].why == ("the unreduced loop's polynomial is "
                                  f"z^3 - {-(a1 + 1):.4f} z^2 - {-(a0 + a1):.4f} z + {a0:.4f}")
    re_, im_ = -a1 / 2, np.sqrt(a0 - a1 ** 2 / 4)
    assert c["poles"].ours == f"z = {re_:.4f} +- {im_:.4f}j (|z| = {np.sqrt(a0):.4f})" == \
        "z = 0.7514 +- 0.1954j (|z| = 0.7764)"
    assert c["stability"].ours == ("reduced polynomial: Jury passes; unreduced loop: marginally stable (hidden mode "
                                   "on the unit circle at z = -1)")


def test_a_voltage_at_the_limit_is_within_it(study, paper_design):
    # |V| = V_max exactly (40 V on the PUMA), nothing flagged saturated: "within limits", on the controller samples
    # and on the output grid of a run without samples
    vmax = float(np.max(study.plant().motors.V_max))
    assert vmax == 40.0
    at = make_run(2.0, error=0.002, V=vmax)
    runs = {**good_runs(), "digital_tustin": at}
    c = by_id(evaluate_claims(study, paper_design, runs))["voltages"]
    assert c.verdict == "holds" and "(max 100%)" in c.ours
    no_samples = SimulationResult(**{**{f: getattr(at, f) for f in ("t", "q", "qd", "qdd", "q_d", "qd_d", "qdd_d",
                                                                    "error", "V", "u", "tau_l", "saturated", "kind",
                                                                    "Ts", "method")}})
    assert no_samples.V_samples is None
    runs = {**good_runs(), "digital_tustin": no_samples}
    assert by_id(evaluate_claims(study, paper_design, runs))["voltages"].verdict == "holds"
    over = make_run(2.0, error=0.002, V=vmax * (1 + 1e-9))
    runs = {**good_runs(), "digital_tustin": over}
    assert by_id(evaluate_claims(study, paper_design, runs))["voltages"].verdict == "does not hold"


def test_wrist_limit_is_strict_at_both_horizons(study, paper_design):
    # a wrist torque of exactly 2 % of the arm's is not "about zero", at the paper's horizon and over the long one
    limit = NEGLIGIBLE_FRACTION * 10.0
    at = (10, 10, 10, limit, 0, 0)
    runs = {**good_runs(), "digital_tustin": make_run(error=0.002, tau=at),
            "digital_tustin_long": make_run(6.0, error=0.002, tau=at)}
    c = by_id(evaluate_claims(study, paper_design, runs))["wrist_load_torque"]
    assert c.verdict == "does not hold" and c.verdict_long == "does not hold" and c.stops_holding_s == 0.0
    runs["digital_tustin"] = make_run(error=0.002)     # the paper's run is fine: the long run still fails at t = 0
    c = by_id(evaluate_claims(study, paper_design, runs))["wrist_load_torque"]
    assert c.verdict == "holds" and c.verdict_long == "does not hold"
    assert f"a wrist load torque exceeds {limit:.3g} N*m from 0 s" in c.why


def test_long_tustin_run_without_a_long_continuous_one(study, paper_design):
    # continuous vs digital needs both long runs; with only the digital one it has no long verdict
    runs = {**good_runs(), "digital_tustin_long": make_run(6.0, error=0.002)}
    c = by_id(evaluate_claims(study, paper_design, runs))
    assert c["continuous_vs_digital"].verdict_long is None and c["continuous_vs_digital"].stops_holding_s is None
    assert c["digital_error"].verdict_long == "holds" and c["voltages"].verdict_long == "holds"
    assert c["prewarp_error"].verdict_long is None                  # no long prewarped run either


def test_at_the_error_scale_the_outputs_are_not_close(study, paper_design):
    # |q_digital - q_continuous| = 0.008 rad exactly: not "less than the paper's error scale", at both horizons
    thr = PAPER["max_error"]
    runs = {**good_runs(), "digital_tustin": make_run(error=thr),
            "continuous_long": make_run(6.0, kind="continuous"), "digital_tustin_long": make_run(6.0, error=thr)}
    c = by_id(evaluate_claims(study, paper_design, runs))
    for key in ("digital_error", "continuous_vs_digital"):
        assert c[key].verdict == "does not hold" and c[key].verdict_long == "does not hold", key
        assert c[key].stops_holding_s == 0.0


def test_round_off_is_below_the_round_off_bound(study, paper_design):
    from dfl.report.figures import ROUND_OFF_RAD

    note = "the continuous loop tracks to round-off"
    for err, exact in ((0.5 * ROUND_OFF_RAD, True), (ROUND_OFF_RAD, False)):
        runs = {**good_runs(), "continuous": make_run(kind="continuous", error=err)}
        claims = evaluate_claims(study, paper_design, runs)
        assert (note in by_id(claims)["continuous_vs_digital"].why) == exact, err
        text = format_report(study, paper_design, runs, claims, FIGURE_FILES)
        assert ("- **Continuous loop.** With the exact model the continuous tracking error stays at "
                f"{err:.1g} rad (round-off)" in text) == exact
        assert (f"- **Continuous loop.** The continuous tracking error reaches {err:.3g} rad" in text) == (not exact)


def test_voltage_chatter_finding(study, paper_design):
    # joint 3's command alternates +-0.25 V around 1 V: an alternating part of 0.25 V (|V[k+1] - 2V[k] + V[k-1]|/4)
    run = make_run(2.0, error=0.002)
    V = run.V_samples.copy()
    V[:, 2] += 0.25 * (-1.0) ** np.arange(len(V))
    dig = SimulationResult(**{**{f: getattr(run, f) for f in ("t", "q", "qd", "qdd", "q_d", "qd_d", "qdd_d", "error",
                                                              "u", "tau_l", "saturated", "kind", "Ts", "method",
                                                              "t_samples", "error_samples", "saturated_samples")},
                              "V": V, "V_applied_samples": V, "V_samples": V})
    runs = {**good_runs(), "digital_tustin": dig}
    head = ("- **Voltage chatter.** In the Tustin run the sample-to-sample alternating part of the motor voltage "
            "reaches 0.25 V (joint 3); per joint [0, 0, 0.25, 0, 0, 0] V. It is the mode at z = -1, excited whenever "
            "the error changes; ")
    text = format_report(study, paper_design, runs, evaluate_claims(study, paper_design, runs), FIGURE_FILES)
    assert head + "it does not decay." in text.splitlines()
    drive = analyze_drive_loops(paper_design, study.plant(), hold_pose(study))
    text = format_report(study, paper_design, runs, evaluate_claims(study, paper_design, runs, drive), FIGURE_FILES,
                         drive)
    assert head + "on the electrically driven arm it grows (see below)." in text.splitlines()


def test_report_header_and_long_horizon_of_one_long_run(study, paper_design):
    runs = {**good_runs(), "digital_tustin_long": make_run(6.0, error=0.002)}
    claims = evaluate_claims(study, paper_design, runs)
    text = format_report(study, paper_design, runs, claims, FIGURE_FILES)
    assert ("Design: Ts = 0.01 s, compensators Tustin and prewarped Tustin (w = 20 rad/s). Simulated 2 s (the "
            "paper's horizon) and 6 s (the long horizon).") in text
    assert "| # | claim | paper | ours | verdict (2 s) | verdict (6 s) | note |" in text
    assert ("- **Over the long horizon (6 s).** the Tustin run is unclassified. Every claim about simulated "
            "behaviour that holds at the paper's horizon still holds.") in text
    text = format_report(study, paper_design, good_runs(), evaluate_claims(study, paper_design, good_runs()),
                         FIGURE_FILES)
    assert "Simulated 2 s (the paper's horizon)." in text and "| verdict (2 s) | verdict (long) |" in text


def test_report_prints_the_sensitivity_table(study, paper_design):
    from dfl.report.sensitivity import Perturbation, SensitivityCell, SensitivityTable, format_sensitivity_table

    cell = SensitivityCell("nominal", "nominal", "backward", 0, 0.002, 0.002, 0.0, 0.0, 5.0, "converged", "converged",
                           "r", "r", None, 0.9)
    table = SensitivityTable((cell,), (Perturbation("nominal", "nominal", {}, (0,)),), ("backward",), 2.0, 10.0,
                             ("a finding",))
    runs = good_runs()
    text = format_report(study, paper_design, runs, evaluate_claims(study, paper_design, runs), FIGURE_FILES,
                         (), table)
    section = text.split("## Delay, quantization and model error, on every design\n\n", 1)[1]
    assert section.startswith("Each perturbation on each designed discretization, with and without the one-sample "
                              "computation delay, over 2 s (the paper's horizon) and 10 s: ")
    assert "\n\n" + format_sensitivity_table(table) + "\n\n## Runs (per joint, from summary.json)" in section
    assert "| nominal | backward | 2 mrad, 0 % sat, converged | 2 mrad, 0 % sat, converged |" in section


def test_growth_finding_quotes_the_window_the_verdict_looked_at(study, paper_design):
    """A run shorter than the verdict's 1 s window: the finding says the span the fit covered (the whole
    0.5 s run, as the verdict's own reason says), not the 1 s of the window parameter."""
    from dfl.simulate.verdict import RunVerdict, classify_run

    drive = analyze_drive_loops(paper_design, study.plant(), hold_pose(study))
    runs = good_runs(0.5)
    verdicts = {"digital_tustin": RunVerdict("growing", "grows", 1.0468, 95.0, 0.0, 0.002, 1e-6)}
    text = format_report(study, paper_design, runs, evaluate_claims(study, paper_design, runs, drive,
                                                                    verdicts=verdicts), FIGURE_FILES, drive, None,
                         verdicts)
    t = runs["digital_tustin"].t_samples
    assert t[-1] - t[0] == pytest.approx(0.5, abs=1e-12)   # the window is the whole run
    assert "per sample over the last 0.5 s; the linearized analysis" in text
    assert "over the last 1 s" not in text
    # the verdict's own reason names the same span
    assert "of the last 0.5 s" in classify_run(runs["digital_tustin"]).reason


def test_long_horizon_finding_does_not_say_a_failed_claim_held(study, paper_design):
    """Claims that already fail at the paper's horizon are not listed among those that "hold at the paper's
    horizon" and stop holding later; each list has the claims the synthetic runs make it have."""
    thr = PAPER["max_error"]
    runs = {**good_runs(), "digital_tustin": make_run(error=1.25 * thr),   # fails at once, at both horizons
            "continuous_long": make_run(6.0, kind="continuous"),
            "digital_tustin_long": make_run(6.0, error=1.25 * thr, sat_from=3.0)}   # saturates from 3 s only
    claims = evaluate_claims(study, paper_design, runs)
    c = by_id(claims)
    assert c["digital_error"].verdict == "does not hold" and c["digital_error"].stops_holding_s == 0.0
    assert c["continuous_vs_digital"].verdict == "does not hold"
    assert c["continuous_vs_digital"].stops_holding_s == 0.0
    assert c["voltages"].verdict == "holds" and c["voltages"].stops_holding_s == pytest.approx(3.0)
    text = format_report(study, paper_design, runs, claims, FIGURE_FILES)
    assert ("Claims that hold at the paper's horizon stop holding: motor voltages within limits (Fig. 9) at "
            "t = 3 s.") in text
    assert ("Claims that do not hold at the paper's horizon already fail from: digital tracking error (Fig. 8) at "
            "t = 0 s; no significant difference between continuous and digital control (Sect. VII) at t = 0 s.") in text
    # nothing fails: no second sentence
    ok = {**good_runs(), "continuous_long": make_run(6.0, kind="continuous"),
          "digital_tustin_long": make_run(6.0, error=0.002)}
    text = format_report(study, paper_design, ok, evaluate_claims(study, paper_design, ok), FIGURE_FILES)
    assert "Every claim about simulated behaviour that holds at the paper's horizon still holds." in text
    assert "already fail" not in text


def test_continuous_error_finding_names_the_causes_the_run_has(study, paper_design, tmp_path):
    """The continuous loop's error is put down to what this study and run have: saturation (its share of the
    output points), the study's mismatch, armature inductance; not to a mismatch the study does not have."""
    sat_run = make_run(2.0, kind="continuous", error=0.001, sat_from=1.0)   # saturated from t = 1 s: 101 of 201 points
    assert np.count_nonzero(sat_run.saturated[:, 0]) == 101 and len(sat_run.t) == 201
    runs = {**good_runs(), "continuous": sat_run}
    assert not study.simulation_options().has_mismatch and not study.plant().motors.has_inductance
    text = format_report(study, paper_design, runs, evaluate_claims(study, paper_design, runs), FIGURE_FILES)
    assert ("- **Continuous loop.** The continuous tracking error reaches 0.001 rad: the motor voltage is at its "
            f"limit on {101 / 201:.1%} of the run's output points (worst joint), so feedback linearization does not "
            "cancel the dynamics exactly.") in text.splitlines()
    assert "mismatch" not in text.split("**Continuous loop.**")[1].splitlines()[0]
    # a study with a payload the controller does not know, and a run that does not saturate
    toml = builtin_study_path("puma560").read_text()
    assert toml.count("payload_kg = 0.0") == 1
    path = tmp_path / "payload.toml"
    path.write_text(toml.replace("payload_kg = 0.0", "payload_kg = 1.0"))
    heavy = load_study(path)
    runs = {**good_runs(), "continuous": make_run(2.0, kind="continuous", error=0.001)}
    text = format_report(heavy, paper_design, runs, evaluate_claims(heavy, paper_design, runs), FIGURE_FILES)
    assert ("- **Continuous loop.** The continuous tracking error reaches 0.001 rad: the simulated plant differs "
            "from the controller's model (this study's mismatch), so feedback linearization does not cancel the "
            "dynamics exactly.") in text.splitlines()
