"""Stability of the digital loop (docs/method.md §5-6): ZOH plant, Jury, hidden modes, margins."""

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

import control

from dfl.design import (DiscreteController, analyze_loop, discrete_margins, discretize_pd, gains_direct, jury,
                        lqr_gains, zoh_double_integrator)

KP, KD = 1000.0, np.sqrt(2000.0)


@pytest.fixture(scope="module")
def g():
    return lqr_gains()


@pytest.fixture(scope="module")
def paper(g):
    return analyze_loop(discretize_pd(g, 0.01, "tustin"), joint=0, delay_samples=0)


@pytest.fixture(scope="module")
def paper_d1(g):
    return analyze_loop(discretize_pd(g, 0.01, "tustin"), joint=0, delay_samples=1)


# ------------------------------------------------------------------ ZOH plant
@settings(max_examples=50, deadline=None)
@given(Ts=st.floats(1e-4, 1.0))
def test_zoh_double_integrator_matches_control(Ts):
    num, den = zoh_double_integrator(Ts)
    ref = control.sample_system(control.tf(1, [1, 0, 0]), Ts, "zoh")
    rn, rd = np.asarray(ref.num[0][0], float), np.asarray(ref.den[0][0], float)
    rn, rd = rn / rd[0], rd / rd[0]
    # python-control goes through a matrix exponential and a state-space -> tf
    # conversion; its numerator loses relative accuracy as Ts^2 shrinks (6e-9 at Ts = 1e-4)
    np.testing.assert_allclose(np.trim_zeros(rn, "f"), num, rtol=1e-7)
    np.testing.assert_allclose(rd, den, rtol=1e-10, atol=1e-12)


# ------------------------------------------------------------------ Jury test
def _poly_from_roots(roots):
    roots = np.asarray(roots, complex)
    return np.real(np.poly(roots))


root_st = st.tuples(st.floats(0.0, 1.8), st.floats(0.0, np.pi), st.booleans())


def _roots_from(spec):
    out = []
    for r, th, real in spec:
        if real:
            out.append(r * np.cos(th))  # a real root in (-1.8, 1.8)
        else:
            out += [r * np.exp(1j * th), r * np.exp(-1j * th)]
    return out


@settings(max_examples=400, deadline=None)
@given(spec=st.lists(root_st, min_size=1, max_size=5), lead=st.floats(0.1, 10.0), neg=st.booleans())
def test_jury_verdict_equals_root_test(spec, lead, neg):
    p = (-1 if neg else 1) * lead * _poly_from_roots(_roots_from(spec))
    mags = np.abs(np.roots(p))
    # keep the verdict well posed in floating point: no root within 1e-3 of the circle
    # (roots on / near the circle are tested separately below)
    assume(np.min(np.abs(mags - 1.0)) > 1e-3)
    res = jury(p)
    assert res.stable == bool(np.max(mags) < 1.0)
    assert res.stable == all(ok for _, ok in res.conditions)
    if res.stable:
        assert not res.singular



def _count_exact_refinements(monkeypatch):
    import dfl.design.jury_table as stab   # where jury() looks the refinement up

    calls = []
    orig = stab._jury_exact_margins

    def spy(a):
        calls.append(a)
        return orig(a)

    monkeypatch.setattr(stab, "_jury_exact_margins", spy)
    return calls


def test_jury_clustered_roots_are_decided_by_the_exact_refinement(monkeypatch):
    # hypothesis (seed 1) found this: 0.75 six-fold, 0.5 double. The last level's margin is
    # 2.9e-11 (exact), its actual rounding error ~2e-20; the float screen's worst-case bound
    # (8e-13, times safety 1000) calls it an equality. The exact refinement decides it.
    calls = _count_exact_refinements(monkeypatch)
    spec = [(0.5, 0.0, False), (0.75, 0.0, False), (0.75, 0.0, False), (0.75, 0.0, False)]
    p = 1.0 * _poly_from_roots(_roots_from(spec))
    res = jury(p)
    assert calls  # the float screen was inconclusive
    assert res.stable and not res.singular and res.notes == ()
    assert all(ok for _, ok in res.conditions)
    # well-posed polynomials never reach the exact path
    calls.clear()
    assert jury(_poly_from_roots([0.3, -0.5 + 0.2j, -0.5 - 0.2j])).stable and not calls


@pytest.mark.parametrize("roots", [[0.75] * 4 + [np.exp(0.4j), np.exp(-0.4j)],  # clustered + a pair on the circle
                                   [0.3, 1 + 1e-15, -0.5],                       # within rounding of z = 1
                                   [0.2, -(1 - 2e-16), 0.6j, -0.6j]])            # within rounding of z = -1
def test_jury_roots_within_rounding_of_the_circle_stay_singular(monkeypatch, roots):
    calls = _count_exact_refinements(monkeypatch)
    res = jury(_poly_from_roots(roots))
    assert calls  # decided by the exact refinement, which keeps them equalities
    assert not res.stable and res.singular
    assert any("singular" in n or "root at" in n for n in res.notes)

on_circle_st = st.sampled_from(["z=1", "z=-1", "pair"])


@settings(max_examples=300, deadline=None)
@given(spec=st.lists(st.tuples(st.floats(0.0, 0.95), st.floats(0.0, np.pi), st.booleans()), max_size=4),
       kind=on_circle_st, theta=st.floats(0.05, np.pi - 0.05))
def test_jury_roots_on_the_unit_circle_are_never_stable(spec, kind, theta):
    roots = _roots_from(spec)
    roots += {"z=1": [1.0], "z=-1": [-1.0], "pair": [np.exp(1j * theta), np.exp(-1j * theta)]}[kind]
    res = jury(_poly_from_roots(roots))
    assert not res.stable
    assert res.singular  # the honest note: roots on (or symmetric about) the circle
    assert any("singular" in n or "root at" in n for n in res.notes)


@pytest.mark.parametrize("r", [1 - 1e-6, 1 + 1e-6, 1 - 1e-9, 1 + 1e-9])
@pytest.mark.parametrize("where", ["real+", "real-", "pair"])
def test_jury_near_the_circle(r, where):
    base = [0.3, -0.5 + 0.2j, -0.5 - 0.2j]
    extra = {"real+": [r], "real-": [-r], "pair": [r * np.exp(0.7j), r * np.exp(-0.7j)]}[where]
    res = jury(_poly_from_roots(base + extra))
    # 1e-6 and 1e-9 from the circle are far above the rounding threshold (~1e-13 relative):
    # the verdict follows the roots
    assert res.stable == (r < 1)
    assert not res.singular


def test_jury_roots_symmetric_about_the_circle():
    res = jury(_poly_from_roots([2.0, 0.5, 0.1]))  # r and 1/r: singular, unstable
    assert not res.stable and res.singular


def test_jury_table_entries_are_ogata_determinants():
    # Ogata's worked example: z^4 - 1.2 z^3 + 0.07 z^2 + 0.3 z - 0.08 (stable)
    a = np.array([1.0, -1.2, 0.07, 0.3, -0.08])
    res = jury(a)
    assert res.stable
    assert len(res.table) == 2 * 4 - 3
    np.testing.assert_array_equal(res.table[0], a[::-1])
    np.testing.assert_array_equal(res.table[1], a)
    n = 4
    b = [np.linalg.det([[a[n], a[n - 1 - k]], [a[0], a[k + 1]]]) for k in range(n)]
    np.testing.assert_allclose(res.table[2], b[::-1], rtol=1e-12)  # row 3: b3 b2 b1 b0
    np.testing.assert_allclose(res.table[3], b, rtol=1e-12)
    c = [np.linalg.det([[b[n - 1], b[n - 2 - k]], [b[0], b[k + 1]]]) for k in range(n - 1)]
    np.testing.assert_allclose(res.table[4], c[::-1], rtol=1e-12)
    np.testing.assert_allclose(b[3], 0.08**2 - 1.0, rtol=1e-12)  # b3 = a4^2 - a0^2 = -0.9936


@pytest.mark.parametrize(
    "poly, match",
    [([1.0], "degree >= 1"), ([0.0, 1.0, 2.0], r"poly\[0\]"), ([1.0, np.nan], "finite"), ([[1.0, 2.0]], "1-D")],
)
def test_jury_bad_input(poly, match):
    with pytest.raises(ValueError, match=match):
        jury(poly)


# ----------------------------------------------------------- the paper's loop
def test_paper_reduced_polynomial_and_poles(paper):
    # printed digits (paper eq. 31, docs/method.md §5)
    np.testing.assert_array_equal(np.round(paper.reduced_char_poly, 4), [1.0, -1.5028, 0.6028])
    # exact: z^2 + (-2 + Ts^2/2 (Kp + 2Kd/Ts)) z + (1 + Ts^2/2 (Kp - 2Kd/Ts)), Ts = 0.01
    h = 0.5e-4
    expected = [1.0, -2 + h * (KP + 200 * KD), 1 + h * (KP - 200 * KD)]
    np.testing.assert_allclose(paper.reduced_char_poly, expected, rtol=1e-12)
    p = paper.reduced_poles
    p = p[np.argsort(p.imag)]
    np.testing.assert_array_equal(np.round(p, 4), [0.7514 - 0.1954j, 0.7514 + 0.1954j])
    # the paper prints +-0.1956j, but even its own rounded polynomial z^2 - 1.5028 z + 0.6028
    # has roots 0.7514 +- 0.19544j: the 0.1956 is a slip in the paper
    assert round(abs(np.roots([1, -1.5028, 0.6028])[0].imag), 4) == 0.1954
    assert round(paper.reduced_max_pole_magnitude, 3) == 0.776
    assert paper.reduced_jury_stable


def test_paper_loop_keeps_a_hidden_mode_at_minus_one(paper):
    np.testing.assert_allclose(paper.char_poly, np.polymul([1.0, 1.0], paper.reduced_char_poly), atol=1e-14)
    assert len(paper.hidden_modes) == 1
    hm = paper.hidden_modes[0]
    assert hm.location == pytest.approx(-1.0, abs=1e-12)
    assert hm.kind == "on unit circle" and hm.on_or_outside_unit_circle
    assert "controller pole" in hm.description and "zero" in hm.description
    assert not paper.jury_stable and paper.jury.singular
    assert paper.max_pole_magnitude == pytest.approx(1.0, abs=1e-12)
    assert not paper.asymptotically_stable and paper.marginally_stable
    assert paper.verdict == "marginally stable (hidden mode on the unit circle at z = -1)"


def test_paper_margins(paper, paper_d1):
    # d = 0: PM ~ 52 deg; GM 4.47 at the Nyquist frequency pi/Ts
    assert paper.phase_margin_deg == pytest.approx(51.938, abs=1e-3)
    assert paper.gain_margin == pytest.approx(np.sqrt(20.0), rel=1e-9)  # P(-1) root: k = 4/(Ts^2 (Kp... )) = sqrt(20)
    assert paper.margins.phase_crossover_rad_s == pytest.approx(np.pi / 0.01, rel=1e-12)
    # d = 1: docs/method.md §6 says PM ~ 24 deg, GM ~ 1.9
    assert round(paper_d1.phase_margin_deg) == 24
    assert round(paper_d1.gain_margin, 1) == 1.9
    # one sample of delay costs exactly wc*Ts rad of phase at an unchanged crossover
    assert paper_d1.crossover_rad_s == pytest.approx(paper.crossover_rad_s, rel=1e-12)
    assert paper_d1.phase_margin_deg == pytest.approx(
        paper.phase_margin_deg - np.degrees(paper.crossover_rad_s * 0.01), abs=1e-9)
    assert paper_d1.delay_margin_s == pytest.approx(paper.delay_margin_s - 0.01, abs=1e-12)
    assert paper.delay_margin_s == pytest.approx(np.radians(paper.phase_margin_deg) / paper.crossover_rad_s)


@pytest.mark.parametrize("method", ["tustin", "prewarp", "backward", "filtered_tustin"])
@pytest.mark.parametrize("d", [0, 1, 2])
def test_margins_are_what_they_claim(g, method, d):
    a = analyze_loop(discretize_pd(g, 0.01, method), 0, d)
    N, D = a.reduced_open_loop_num, a.reduced_open_loop_den
    m = a.margins
    # gain margin: 1 + k L has a root on the unit circle at the phase crossover
    if np.isfinite(m.gain_margin):
        roots = np.roots(np.polyadd(D, m.gain_margin * N))
        i = np.argmin(np.abs(np.abs(roots) - 1))
        assert abs(abs(roots[i]) - 1) < 1e-7
        assert abs(np.angle(roots[i])) == pytest.approx(m.phase_crossover_rad_s * a.Ts, abs=1e-6)
    # phase margin: |L| = 1 and angle L = -180 + PM at the crossover
    L = np.polyval(N, np.exp(1j * m.crossover_rad_s * a.Ts)) / np.polyval(D, np.exp(1j * m.crossover_rad_s * a.Ts))
    assert abs(L) == pytest.approx(1.0, abs=1e-9)
    assert (np.degrees(np.angle(L)) + 180 - m.phase_margin_deg + 180) % 360 - 180 == pytest.approx(0, abs=1e-7)


@pytest.mark.parametrize("d", [0, 1, 2])
@pytest.mark.parametrize("Ts", [0.005, 0.01, 0.02])
def test_margins_cross_check_python_control(g, d, Ts):
    a = analyze_loop(discretize_pd(g, Ts, "tustin"), 0, d)
    gm, pm, _, wpc, wgc, _ = control.stability_margins(a.open_loop_tf(reduced=True), returnall=True)
    # python-control finds the same gain crossover and phase margin
    i = np.argmin(np.abs(np.asarray(wgc) - a.crossover_rad_s))
    assert wgc[i] == pytest.approx(a.crossover_rad_s, rel=1e-6)
    assert pm[i] == pytest.approx(a.phase_margin_deg, abs=1e-5)
    # every proper (non ~0) phase-crossover gain it finds is one of ours or the Nyquist end we add
    for k in np.asarray(gm)[np.asarray(gm) > 1e-6]:
        assert k == pytest.approx(a.gain_margin, rel=1e-6) or k == pytest.approx(a.margins.gain_margin_upper, rel=1e-6)


def test_delay_and_slow_sampling_destabilize(g):
    a = analyze_loop(discretize_pd(g, 0.02, "tustin"), 0, 1)
    assert a.verdict.startswith("unstable")
    assert not a.asymptotically_stable and not a.marginally_stable
    assert not a.jury_stable and not a.reduced_jury_stable
    assert a.max_pole_magnitude > 1
    assert a.phase_margin_deg < 0 and a.gain_margin < 1 and a.delay_margin_s < 0


def test_backward_has_no_hidden_mode(g):
    a = analyze_loop(discretize_pd(g, 0.01, "backward"), 0, 0)
    assert a.hidden_modes == () and a.asymptotically_stable and a.verdict == "asymptotically stable"
    np.testing.assert_array_equal(a.char_poly, a.reduced_char_poly)


# ---------------------------------------------- simulation vs reported poles
@pytest.mark.parametrize("method", ["tustin", "prewarp", "backward", "filtered_tustin"])
@pytest.mark.parametrize("d", [0, 1])
def test_simulated_closed_loop_has_the_reported_poles(g, method, d):
    c = discretize_pd(g, 0.01, method)
    a = analyze_loop(c, 0, d)
    num_g, den_g = zoh_double_integrator(0.01)
    Gd = control.tf(num_g, np.polymul(den_g, [1.0] + [0.0] * d), 0.01)
    cl = control.feedback(c.tf(0) * Gd, 1)
    # python-control's closed loop (unreduced, no minreal) has exactly our poles
    np.testing.assert_allclose(np.sort_complex(cl.poles()), np.sort_complex(a.poles), atol=1e-9)
    # the simulated step response obeys the recurrence given by our reduced polynomial:
    # sum_i a_i y[k-i] = sum_i n_i r[k-i] = N(1) for a unit step once k >= degree
    K = 120
    y = np.ravel(control.step_response(cl, T=np.arange(K) * 0.01).outputs)
    p, N = a.reduced_char_poly, a.reduced_open_loop_num / a.reduced_open_loop_den[0]
    n = p.size - 1
    lhs = np.array([np.dot(p, y[k - np.arange(n + 1)]) for k in range(n, K)])
    np.testing.assert_allclose(lhs, np.sum(N), rtol=0, atol=1e-9)


def test_hidden_mode_shows_as_persistent_alternation_in_the_control_signal(g):
    c = discretize_pd(g, 0.01, "tustin")
    num_g, den_g = zoh_double_integrator(0.01)
    u = np.ravel(control.step_response(control.feedback(c.tf(0), control.tf(num_g, den_g, 0.01)),
                                       T=np.arange(400) * 0.01).outputs)
    late = u[300:]
    # the other modes have decayed (|z|^300 = 0.776^300 ~ 1e-33): u[k] = A (-1)^k, undamped
    np.testing.assert_allclose(late[1:], -late[:-1], rtol=1e-9)
    # A = residue at z = -1 of the step response of D/(1 + D G): num_D(-1) den_G(-1) / (red. char(-1) * (-2))
    a = analyze_loop(c)
    A = np.polyval(c.num[0], -1) * 4 / (np.polyval(a.reduced_char_poly, -1) * (-2))
    assert abs(late[0]) == pytest.approx(abs(A), rel=1e-9)  # ~ 11520 rad/s^2 for a 1 rad step


# ----------------------------------------------------- cancellation tolerance
def test_near_cancellation_is_not_a_hidden_mode():
    exact = DiscreteController(num=[[2.0, -1.0]], den=[[1.0, 1.0]], Ts=0.01, method="tustin")
    near = DiscreteController(num=[[2.0, -1.0]], den=[[1.0, 1.0 - 1e-6]], Ts=0.01, method="tustin")
    assert len(analyze_loop(exact).hidden_modes) == 1
    a = analyze_loop(near)
    assert a.hidden_modes == ()
    np.testing.assert_array_equal(a.char_poly, a.reduced_char_poly)


def test_margins_without_crossover():
    # L = 1e-6 z/(z - 0.5): |L| << 1 everywhere and Re(1 - 0.5/z) > 0 keeps |phase| < 90 deg
    m = discrete_margins([1e-6, 0.0], [1.0, -0.5], 0.01)
    assert np.isinf(m.gain_margin) and np.isinf(m.phase_margin_deg) and np.isinf(m.delay_margin_s)


# ---------------------------------------------------------------- bad input
@pytest.mark.parametrize("d", [-1, 1.5, 1.0, True, "1"])
def test_bad_delay(g, d):
    with pytest.raises(ValueError, match="delay_samples must be an integer >= 0"):
        analyze_loop(discretize_pd(g, 0.01), 0, d)


@pytest.mark.parametrize("j", [-1, 6, 0.0])
def test_bad_joint(g, j):
    with pytest.raises(ValueError, match=r"joint must be an integer in \[0, 5\]"):
        analyze_loop(discretize_pd(g, 0.01), j)


@pytest.mark.parametrize("num, den, match", [([1.0, 2.0, 3.0], [1.0, 1.0], "higher degree"),
                                              ([1.0], [0.0, 0.0], "identically zero"),
                                              ([np.nan], [1.0, 1.0], "finite")])
def test_bad_margins_input(num, den, match):
    with pytest.raises(ValueError, match=match):
        discrete_margins(num, den, 0.01)


def test_bad_controller_and_Ts():
    with pytest.raises(ValueError, match="controller must be a DiscreteController"):
        analyze_loop(([1, 2], [1, 1]))
    with pytest.raises(ValueError, match="Ts must be a finite number > 0 s"):
        zoh_double_integrator(-0.01)


# ------------------------------------- margins against an independent reference
def _loop_w(Kp, Kd, Ts, d, method):
    """L(e^{j theta}) of the PD + ZOH double integrator + z^-d loop written by hand in
    w = e^{j theta} - 1 = expm1(j theta) (no polynomial coefficients, no cancellation)."""
    h = 0.5 * Ts * Ts
    if method == "tustin":  # D G = h ((Kp + c Kd) w + 2 Kp) / w^2 after the exact (z + 1) cancellation
        c = 2.0 / Ts
        return lambda th: (lambda w: h * ((Kp + c * Kd) * w + 2 * Kp) / (w * w * (1 + w) ** d))(np.expm1(1j * th))
    # backward: D = (Kp z + (Kd/Ts)(z - 1))/z, G = h (z + 1)/(z - 1)^2
    return lambda th: (lambda w: h * (2 + w) * (Kp * (1 + w) + Kd / Ts * w)
                       / ((1 + w) ** (d + 1) * w * w))(np.expm1(1j * th))


def _reference_margins(L, Ts):
    """Gain crossover by bracketing log|L| = 0 in log theta (brentq), phase margin and
    delay margin from it; phase crossover in (0, pi] by bracketing Im L = 0 with Re L < 0."""
    from scipy.optimize import brentq

    def f(lt):
        return np.log(abs(L(np.exp(lt))))

    lt = brentq(f, np.log(1e-9), np.log(np.pi), xtol=1e-16, rtol=1e-15)
    th = np.exp(lt)
    pm = (np.degrees(np.angle(L(th))) + 360.0) % 360.0 - 180.0  # 180 + angle, in (-180, 180]
    grid = np.geomspace(th / 100, np.pi, 6001)  # from two decades below the gain crossover
    im = np.array([L(x).imag for x in grid])
    gms = [(-1 / L(np.pi).real, np.pi)] if L(np.pi).real < 0 and abs(L(np.pi).imag) < 1e-9 * abs(L(np.pi)) else []
    for i in np.flatnonzero(np.sign(im[:-1]) * np.sign(im[1:]) < 0):
        x = brentq(lambda t: L(t).imag, grid[i], grid[i + 1], xtol=1e-16, rtol=1e-15)
        if L(x).real < 0:
            gms.append((-1 / L(x).real, x))
    return th / Ts, pm, np.radians(pm) / (th / Ts), gms


@pytest.mark.parametrize("d", [0, 1, 2])
@pytest.mark.parametrize("wcTs", np.logspace(-5, -0.5, 10))
@pytest.mark.parametrize("method", ["tustin", "backward"])
def test_margins_over_small_omega_ts_match_an_independent_root_finder(method, wcTs, d):
    # the loop of issue 14: omega_c Ts from 1e-5 (Ts = 2 us) to 0.3; a fixed 1e-3 rad filter
    # near z = 1 used to throw the crossover away below omega_c Ts = 1e-3
    Kp, Kd = 7.69, 4.98
    Ts = wcTs / 5.1953
    a = analyze_loop(discretize_pd(gains_direct(Kp, Kd, n_joints=1), Ts, method), 0, d)
    wc, pm, dm, gms = _reference_margins(_loop_w(Kp, Kd, Ts, d, method), Ts)
    m = a.margins
    # the controller's coefficients carry eps * (2 Kd / Ts) of rounding against their sum 2 Kp
    # (what sets the loop at low frequency): 1e-10 relative at Ts = 2 us, 1e-13 at 1e-3 s
    rel = max(1e-13, 50 * np.finfo(float).eps * 2 * Kd / (Ts * Kp))
    assert m.crossover_rad_s == pytest.approx(wc, rel=rel)
    assert m.phase_margin_deg == pytest.approx(pm, rel=rel)
    assert m.delay_margin_s == pytest.approx(dm, rel=rel)
    assert a.hidden_modes == () if method == "backward" else len(a.hidden_modes) == 1
    k_ref = min(gms, key=lambda kw: abs(np.log(kw[0])))
    assert m.gain_margin == pytest.approx(k_ref[0], rel=max(rel, 1e-11))
    assert m.phase_crossover_rad_s == pytest.approx(k_ref[1] / Ts, rel=max(rel, 1e-11))


def test_margins_of_the_issue_14_loop():
    # Kp = 7.69, Kd = 4.98, Tustin, Ts = 1.44e-4 s, 2 samples of delay: omega_c Ts = 7.5e-4 rad.
    # Continuous PD: omega_c^2 = (Kd^2 + sqrt(Kd^4 + 4 Kp^2))/2, PM = atan(Kd omega_c / Kp) = 73.45 deg;
    # the digital loop loses 2.5 omega_c Ts (delay + ZOH) = 0.107 deg of it
    a = analyze_loop(discretize_pd(gains_direct(7.69, 4.98, n_joints=1), 1.44e-4, "tustin"), 0, 2)
    wc = np.sqrt((4.98**2 + np.sqrt(4.98**4 + 4 * 7.69**2)) / 2)
    assert a.crossover_rad_s == pytest.approx(wc, rel=1e-6)  # Tustin's warping: (wc Ts)^2/12 = 5e-8
    pm_c = np.degrees(np.arctan(4.98 * wc / 7.69))
    assert a.phase_margin_deg == pytest.approx(pm_c - np.degrees(2.5 * wc * 1.44e-4), abs=1e-4)
    assert round(a.phase_margin_deg, 1) == 73.3 and round(a.crossover_rad_s, 1) == 5.2
    assert np.isfinite(a.delay_margin_s) and a.delay_margin_s == pytest.approx(np.radians(a.phase_margin_deg) / wc,
                                                                              rel=1e-6)


@pytest.mark.parametrize("method", ["tustin", "backward"])
@pytest.mark.parametrize("d", [0, 1, 2])
def test_paper_margins_pinned_to_rounding(g, method, d):
    # the paper's loop (Ts = 0.01 s): every margin to ~1e-12 against the hand-written loop
    a = analyze_loop(discretize_pd(g, 0.01, method), 0, d)
    wc, pm, dm, gms = _reference_margins(_loop_w(KP, KD, 0.01, d, method), 0.01)
    assert a.crossover_rad_s == pytest.approx(wc, rel=1e-12)
    assert a.phase_margin_deg == pytest.approx(pm, rel=1e-12)
    assert a.delay_margin_s == pytest.approx(dm, rel=1e-12)
    k, th = min(gms, key=lambda kw: abs(np.log(kw[0])))
    assert a.gain_margin == pytest.approx(k, rel=1e-12)
    assert a.margins.phase_crossover_rad_s == pytest.approx(th / 0.01, rel=1e-12)
    up = [x for x, _ in gms if x > 1]
    lo = [x for x, _ in gms if x < 1]
    assert a.margins.gain_margin_upper == (pytest.approx(min(up), rel=1e-12) if up else np.inf)
    assert a.margins.gain_margin_lower == (pytest.approx(max(lo), rel=1e-12) if lo else 0.0)


def test_margins_pick_the_crossing_gain_closest_to_one_and_both_bounds():
    # L = k0 / (z (z - 0.5)): phase crossovers at theta = pi (L real < 0 there) and where
    # angle(z (z - 0.5)) = pi; a conditionally stable loop is built by hand below
    # 1 + k L(z) = 0 <=> z^2 - 0.5 z + k k0 = 0: roots on the circle at k k0 = 1 (complex pair)
    # and at z = -1: 1 + 0.5 + k k0 = 0 (no: k > 0) -> only the pair; gain margin 1/k0 exactly
    k0 = 0.25
    m = discrete_margins([k0], [1.0, -0.5, 0.0], 0.1)
    assert m.gain_margin == pytest.approx(1 / k0, rel=1e-13)
    assert m.gain_margin_upper == m.gain_margin and m.gain_margin_lower == 0.0
    # the pair on the circle: z^2 - 0.5 z + 1 = 0 -> cos theta = 0.25
    assert m.phase_crossover_rad_s == pytest.approx(np.arccos(0.25) / 0.1, rel=1e-13)
    # the gain crossover: |z| |z - 0.5| = k0 = 0.25 never happens on the circle (min is 0.5): no PM
    assert np.isinf(m.phase_margin_deg) and np.isnan(m.crossover_rad_s) and np.isinf(m.delay_margin_s)
    # scaling the loop by 4 / k0 = 16 puts |L| = 1 at the phase crossover: gain margin 1/4
    m4 = discrete_margins([4.0], [1.0, -0.5, 0.0], 0.1)
    assert m4.gain_margin == pytest.approx(0.25, rel=1e-13)
    assert m4.gain_margin_lower == pytest.approx(0.25, rel=1e-13) and np.isinf(m4.gain_margin_upper)
    # |L| = 1: |z - 0.5| = 4 at |z| = 1 -> 1.25 - cos theta = 16: none; PM stays inf
    assert np.isinf(m4.phase_margin_deg)


# ------------------------------------------------------------ Jury scaling
@pytest.mark.parametrize("scale", [1e300, 1e-300, 2.0**450, 2.0**-450, 2.0**401, 2.0**-401, 3.7, -1e250])
@pytest.mark.parametrize("roots", [[0.3, -0.5 + 0.2j, -0.5 - 0.2j],            # stable cubic
                                   [0.9, 0.3 + 0.9j, 0.3 - 0.9j, -0.2, 0.5],    # |0.3 +- 0.9j| = 0.949: stable
                                   [1.05, 0.2, -0.4],                            # one root outside
                                   [0.5, 0.8j, -0.8j, 1.2j, -1.2j, 0.1]])        # a pair outside
def test_jury_verdict_is_invariant_under_scaling(scale, roots):
    p = _poly_from_roots(roots)
    ref = jury(p)
    res = jury(scale * p)
    assert res.stable == ref.stable == bool(np.max(np.abs(roots)) < 1)
    assert [ok for _, ok in res.conditions] == [ok for _, ok in ref.conditions]
    assert res.singular == ref.singular is False


def test_jury_exercises_the_rescaling_of_deep_tables():
    # a degree-6 table squares its entries 4 times: 1e300 -> 1e600 would overflow to inf and
    # turn every inequality into inf > inf (False) without the power-of-two rescaling
    p = 1e300 * _poly_from_roots([0.5, 0.8j, -0.8j, 0.6j, -0.6j, 0.1])
    res = jury(p)
    assert res.stable and all(np.all(np.isfinite(r)) for r in res.table)


# ---------------------------------------------------- verdicts, hidden modes, text
def _ctrl(num, den, Ts=0.01):
    return DiscreteController(num=[num], den=[den], Ts=Ts, method="tustin")


def test_hidden_modes_inside_and_outside_the_circle():
    # controller pole at z = 0.5 / 1.5 cancelled by its own zero: a mode the closed loop keeps
    for z0, kind, stable in ((0.5, "inside", True), (1.5, "outside", False)):
        a = analyze_loop(_ctrl(np.polymul([1.0, -z0], [500.0, -400.0]), np.polymul([1.0, -z0], [1.0, 0.0])))
        assert len(a.hidden_modes) == 1
        hm = a.hidden_modes[0]
        assert hm.kind == kind and hm.location == pytest.approx(z0, abs=1e-12)
        assert hm.magnitude == pytest.approx(z0, abs=1e-12) and hm.on_or_outside_unit_circle is (not stable)
        assert "controller pole at z = " + f"{z0:.4g}" in hm.description
        assert ("internally unstable" in hm.description) is (not stable)
        assert a.asymptotically_stable is stable
        if not stable:
            assert a.verdict == "unstable (pole at z = 1.5, |z| = 1.5)" and not a.marginally_stable
        # the reduced loop does not have it
        assert np.all(np.abs(a.reduced_poles - z0) > 1e-6)


def test_complex_hidden_pair():
    # a cancelled complex pair r e^{+-j th}: listed twice (both roots), the reduced loop keeps neither
    r, th = 0.6, 0.9
    pair = [1.0, -2 * r * np.cos(th), r * r]
    a = analyze_loop(_ctrl(np.polymul(pair, [500.0, -400.0]), np.polymul(pair, [1.0, 0.0])))
    locs = sorted((h.location for h in a.hidden_modes), key=lambda z: z.imag)
    np.testing.assert_allclose(locs, [r * np.exp(-1j * th), r * np.exp(1j * th)], atol=1e-12)
    assert all(h.kind == "inside" for h in a.hidden_modes)
    assert f"pole at z = {r * np.cos(th):.4g} + {r * np.sin(th):.4g}j cancels" in a.hidden_modes[0].description
    assert len(a.reduced_char_poly) == len(a.char_poly) - 2


def test_verdicts_on_the_circle():
    from dfl.design.stability import _verdict

    # a simple pole on the circle: marginally stable; a repeated one: unstable; one outside: unstable
    ok, marg, text = _verdict(np.array([1.0 + 0j, 0.5 + 0j]), False, ())
    assert (ok, marg) == (False, True) and text == "marginally stable (pole on the unit circle at z = 1)"
    ok, marg, text = _verdict(np.array([-1.0 + 0j, -1.0 + 0j, 0.2 + 0j]), False, ())
    assert (ok, marg) == (False, False) and text == "unstable (repeated pole on the unit circle at z = -1)"
    ok, marg, text = _verdict(np.array([1.2 + 0j, -1.3 + 0j]), False, ())
    assert (ok, marg) == (False, False) and text == "unstable (pole at z = -1.3, |z| = 1.3)"
    # Jury failed within rounding, no pole within UNIT_CIRCLE_TOL of the circle
    ok, marg, text = _verdict(np.array([1.0 - 1e-7 + 0j, 0.1 + 0j]), False, ())
    assert (ok, marg) == (False, True) and text.startswith("marginally stable (pole within rounding")


def test_a_pole_on_the_circle_beside_a_hidden_mode_is_labelled_a_pole():
    from dfl.design.hidden_modes import HiddenMode
    from dfl.design.stability import _verdict

    # poles at -1 (a hidden mode) and at e^{+-j(pi - 1.5e-6)}: 1.5e-6 from -1, farther than the 1e-6
    # that makes two poles one repeated pole, so they are other poles, and only -1 is the hidden mode
    z1 = np.exp(1j * (np.pi - 1.5e-6))
    poles = np.array([-1.0 + 0j, z1, np.conj(z1)])
    hidden = (HiddenMode(location=-1.0 + 0j, magnitude=1.0, on_or_outside_unit_circle=True,
                         kind="on unit circle", description=""),)
    ok, marg, text = _verdict(poles, False, hidden)
    assert (ok, marg) == (False, True)
    assert text.count("hidden mode on the unit circle") == 1 and text.count("pole on the unit circle") == 1
    assert "hidden mode on the unit circle at z = -1;" in text
    ok, marg, text = _verdict(np.array([0.99 + 0j, 0.1 + 0j]), True, ())
    assert (ok, marg, text) == (True, False, "asymptotically stable")
    # a conjugate pair on the circle is named once, with its upper root
    ok, marg, text = _verdict(np.array([np.exp(0.5j), np.exp(-0.5j)]), False, ())
    assert marg and text.count("pole on the unit circle") == 1 and "+ 0.4794j" in text


def test_loop_analysis_accessors(g):
    a = analyze_loop(discretize_pd(g, 0.01, "tustin"), 0, 1)
    assert a.gain_margin_db == pytest.approx(20 * np.log10(a.gain_margin), rel=1e-15)
    assert a.delay_margin_samples == pytest.approx(a.delay_margin_s / 0.01, rel=1e-15)
    assert a.reduced_max_pole_magnitude == pytest.approx(np.max(np.abs(a.reduced_poles)), rel=1e-15)
    tf = a.open_loop_tf()
    np.testing.assert_allclose(np.ravel(tf.num[0][0]), a.reduced_open_loop_num, rtol=1e-15)
    full = a.open_loop_tf(reduced=False)
    np.testing.assert_allclose(np.ravel(full.den[0][0]), a.open_loop_den, rtol=1e-15)
    assert tf.dt == 0.01 and (a.method, a.joint, a.delay_samples, a.Ts) == ("tustin", 0, 1, 0.01)
    # no phase crossover: gain margin inf, in dB too
    none = analyze_loop(discretize_pd(gains_direct(1.0, 1.0, n_joints=1), 0.01, "backward"))
    assert np.isinf(none.gain_margin) == np.isinf(none.gain_margin_db)


def test_jury_format_and_safety_argument():
    res = jury([1.0, -1.2, 0.07, 0.3, -0.08])
    text = res.format(digits=4)
    lines = text.splitlines()
    assert lines[0].startswith("  row  1:") and len([ln for ln in lines if "row" in ln]) == 5
    assert "[pass] |a4| < a0: |-0.08| < 1" in text and lines[-1] == "  verdict: all roots inside the unit circle"
    assert "|b3| > |b0|" in text and "|c2| > |c0|" in text
    bad = jury([1.0, 0.0, -1.0])  # roots +-1
    assert bad.format().splitlines()[-1] == "  verdict: NOT all roots strictly inside the unit circle"
    assert "  note: " in bad.format() and "[FAIL]" in bad.format()
    for s in (0.5, 1e9, True, "10"):
        with pytest.raises(ValueError, match=r"safety must be a number in \[1, 1e8\]"):
            jury([1.0, 0.5], safety=s)
    assert jury([1.0, 0.5], safety=1).stable and jury([1.0, 0.5], safety=1e8).stable
    # a root 1e-10 inside the circle is decided as stable with safety 1, as singular with 1e8
    p = _poly_from_roots([1 - 1e-10, 0.3])
    assert jury(p, safety=1.0).stable
    assert not jury(p, safety=1e8).stable and jury(p, safety=1e8).singular
    # leading-coefficient sign: same roots, same verdict, the table of the normalised polynomial
    np.testing.assert_array_equal(jury([-2.0, 1.0]).poly, [2.0, -1.0])


def test_level_names_beyond_the_alphabet():
    from dfl.design.stability import _level_name

    assert [_level_name(i) for i in (0, 1, 14)] == ["b", "c", "p"]
    assert _level_name(15) == "r15"
    # degree 18: 16 table levels, the last ones named r15, r16
    res = jury(_poly_from_roots(0.5 * np.exp(2j * np.pi * np.arange(18) / 18)))
    assert res.stable and any("|r15" in c for c, _ in res.conditions)


def test_fmt_z():
    from dfl.design.stability import _fmt_z

    assert _fmt_z(-1 + 0j) == "-1" and _fmt_z(0.5 + 1e-14j) == "0.5"
    assert _fmt_z(0.3 - 0.4j) == "0.3 - 0.4j" and _fmt_z(0.3 + 0.4j, digits=2) == "0.3 + 0.4j"
    assert _fmt_z(1e-13j) == "0" and _fmt_z(1e-11j) == "0 + 1e-11j"  # |imag| <= 1e-12 max(1, |z|): real


@pytest.mark.parametrize("n", [1, 2, 3, 5])
def test_jury_table_has_2n_minus_3_rows(n):
    res = jury(_poly_from_roots(0.5 * np.ones(n)))
    assert len(res.table) == (1 if n <= 2 else 2 * n - 3)
    assert len(res.conditions) == 3 + max(0, n - 2)  # |an| < a0, P(1), P(-1), then one per level
    assert res.stable


def test_margins_reject_non_numeric_polynomials():
    with pytest.raises(ValueError, match="num and den must be 1-D arrays of real coefficients"):
        discrete_margins(["a", "b"], [1.0, 0.5], 0.01)
    with pytest.raises(ValueError, match="num and den must be 1-D arrays of finite real coefficients"):
        discrete_margins([[1.0]], [[1.0, 0.5]], 0.01)


def test_hidden_mode_at_the_origin():
    # D(z) = z (500 z - 400) / z^2: the controller's pole at z = 0 cancels its own zero there
    # (a relative residual of 0/0 at z = 0 counts as a root)
    a = analyze_loop(_ctrl([500.0, -400.0, 0.0], [1.0, 0.0, 0.0]))
    assert len(a.hidden_modes) == 1
    hm = a.hidden_modes[0]
    assert hm.location == 0 and hm.kind == "inside" and not hm.on_or_outside_unit_circle
    np.testing.assert_allclose(a.reduced_char_poly, np.polydiv(a.char_poly, [1.0, 0.0])[0], atol=1e-15)


def test_a_delay_pole_cancelled_by_a_controller_zero_is_named():
    # D(z) = (500 z^2 - 400 z)/(z^2 + 0.5 z + 0.1) has a zero at z = 0; one sample of delay puts a pole
    # there: the hidden mode is the delay's pole against the controller's zero
    a = analyze_loop(_ctrl([500.0, -400.0, 0.0], [1.0, 0.5, 0.1]), delay_samples=1)
    assert len(a.hidden_modes) == 1 and a.hidden_modes[0].location == 0
    assert a.hidden_modes[0].description.startswith("delay pole at z = 0 cancels controller zero at z = 0")
    assert analyze_loop(_ctrl([500.0, -400.0, 0.0], [1.0, 0.5, 0.1])).hidden_modes == ()


# ------------------------------------------------ helpers and rare branches, by hand (mutation survivors)
def test_clean_zeroes_coefficients_relative_to_the_largest():
    from dfl.design.stability import _clean

    # 1e-10 <= 1e-13 * 1e4 = 1e-9 is rounding residue; 1e-8 is not; leading zeros are stripped
    np.testing.assert_array_equal(_clean([0.0, 1e4, 1e-10, 1.0]), [1e4, 0.0, 1.0])
    np.testing.assert_array_equal(_clean([1e4, 1e-8, 1.0]), [1e4, 1e-8, 1.0])
    np.testing.assert_array_equal(_clean([1e-4, 1e-18, 1e-16]), [1e-4, 0.0, 1e-16])  # 1e-18 <= 1e-17


def test_relative_residual_by_hand():
    from dfl.design.stability import _rel_residual

    # p = z - 2 at z = 1: |p(1)| = 1 over |1| |1| + |-2| = 3
    assert _rel_residual(np.array([1.0, -2.0]), 1.0) == pytest.approx(1 / 3, rel=1e-15)
    # p = 2 z^2 - 1 at z = 0.5j: |2 (-0.25) - 1| = 1.5 over 2 * 0.25 + 1 = 1.5
    assert _rel_residual(np.array([2.0, 0.0, -1.0]), 0.5j) == pytest.approx(1.0, rel=1e-15)


@pytest.mark.parametrize("poly, text", [([1.0, 0.0, 0.25], "P(-1) > 0 (n even): P(-1) = 1.25"),
                                        ([1.0, -0.5], "P(-1) < 0 (n odd): P(-1) = -1.5")])
def test_jury_condition_on_P_of_minus_one_names_the_parity(poly, text):
    j = jury(poly)
    assert j.stable and j.conditions[2] == (text, True)


def test_jury_level_that_vanishes_holds_with_equality():
    # z^3 + 2 z^2 + 2 z + 1 = (z + 1)(z^2 + z + 1) is palindromic: the first table level
    # b_k = a3 a(k+1) - a(2-k) a0 is identically 0, so |b2| > |b0| holds with equality (0 = 0),
    # besides |a3| = a0 and P(-1) = 0
    j = jury([1.0, 2.0, 2.0, 1.0])
    assert not j.stable and j.singular
    assert "singular table: |b2| > |b0| holds with equality (roots on or symmetric about the unit circle)" in j.notes
    assert "P(-1) = 0: root at z = -1" in j.notes
    assert [ok for _, ok in j.conditions] == [False, True, False, False]


@pytest.mark.parametrize("degree, seed", [(12, 1), (16, 0), (20, 2)])
def test_jury_float_conditions_equal_the_exact_margins_on_long_tables(degree, seed):
    """Degree 12-20 with roots of modulus 0.5-3: the table entries square at every level and fall
    below 2^-400, where jury rescales them by a power of two. Each condition it decides on floats has
    the sign of its exact margin (integer arithmetic, _jury_exact_margins), and the verdict is the roots'."""
    from dfl.design.stability import _jury_exact_margins

    rng = np.random.default_rng(seed)
    r = rng.uniform(0.5, 3.0, degree // 2) * np.exp(1j * rng.uniform(0, np.pi, degree // 2))
    p = np.real(np.poly(np.concatenate([r, r.conj()])))
    # the unscaled recursion leaves the float range (what the rescaling is for)
    s, smallest = p / np.max(np.abs(p)), np.inf
    with np.errstate(under="ignore"):
        while s.size > 3:
            m = s.size - 1
            k = np.arange(m)
            s = s[m] * s[k + 1] - s[m - 1 - k] * s[0]
            smallest = min(smallest, float(np.max(np.abs(s))))
    assert smallest < 2.0**-400
    j = jury(p)
    margins, _ = _jury_exact_margins(np.array(p))
    assert [ok for _, ok in j.conditions] == [mg > 0 for mg in margins[:len(j.conditions)]]
    assert not j.singular and not j.stable and np.abs(np.roots(p)).max() > 1


def test_cancellation_needs_a_common_root_and_a_linear_factor_suffices():
    from dfl.design.stability import _find_cancellations

    # (z - 0.5) / ((z - 0.5)(z - 0.2)) = 1 / (z - 0.2): the mode at 0.5 is hidden
    modes, num, den = _find_cancellations([1.0, -0.5], np.poly([0.5, 0.2]), {}, {})
    assert [m.location for m in modes] == [0.5] and modes[0].kind == "inside"
    np.testing.assert_allclose(num, [1.0], rtol=1e-15)
    np.testing.assert_allclose(den, [1.0, -0.2], rtol=1e-15)
    # numerator and denominator both linear
    modes, num, den = _find_cancellations(np.poly([0.5, 0.3]), [1.0, -0.5], {}, {})
    assert [m.location for m in modes] == [pytest.approx(0.5, rel=1e-15)]
    np.testing.assert_allclose(num, [1.0, -0.3], rtol=1e-15)
    np.testing.assert_allclose(den, [1.0], rtol=1e-15)
    # a pole 1e-7 from the zero is not a common root (rounding puts a common simple root within
    # ~1e-15): no cancellation, although the pole lies within CANCELLATION_DISTANCE of the zero
    modes, num, den = _find_cancellations([1.0, -0.5], np.poly([0.5 + 1e-7, 0.2]), {}, {})
    assert modes == [] and len(den) == 3
