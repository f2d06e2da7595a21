"""discrete_margins on loops whose margins are known in closed form, and its root helpers.

Each loop here is small enough that its crossing gains and angles follow by hand from
``1 + k L(z) = 0`` on ``|z| = 1``; the filtered-Tustin loops are checked against a
bracketing root finder on ``L`` evaluated without the margin code's polynomials.
"""

import dataclasses
from fractions import Fraction
from math import comb

import numpy as np
import pytest

from dfl.design import analyze_loop, discrete_margins, discretize_pd, gains_direct, lqr_gains
from dfl.design.margins import _circle_angles, _taylor_at_one

from .test_stability import _reference_margins

EPS = np.finfo(float).eps


def test_loop_margins_are_frozen():
    m = discrete_margins([0.25], [1.0, -0.5, 0.0], 0.1)
    with pytest.raises(dataclasses.FrozenInstanceError):
        m.gain_margin = 2.0  # type: ignore[misc]


# ------------------------------------------------------------------ _circle_angles
def test_circle_angles_of_constants_and_of_a_linear_factor():
    # a constant has no roots; z + 1 has its root at z = -1 (angle pi), z - 0.5 none on the circle
    assert _circle_angles([0.0]).size == 0 and _circle_angles([3.0]).size == 0
    assert _circle_angles([3.0], shift=1.0).size == 0 and _circle_angles([0.0, 0.0], shift=1.0).size == 0
    np.testing.assert_array_equal(_circle_angles([1.0, 1.0]), [np.pi])  # np.roots gives -1 exactly: angle pi
    assert _circle_angles([1.0, -0.5]).size == 0


@pytest.mark.parametrize("residue", [1e-15, 1e-14, 5e-14])
def test_circle_angles_in_w_drop_only_a_leading_rounding_residue(residue):
    # a polynomial in w = z - 1 with roots at expm1(+-j 1e-5), expm1(+-j 0.1) (on the circle)
    # and -0.5 (z = 0.5): a leading coefficient residue * max|p| is rounding, not a root
    w = np.concatenate([np.expm1(1j * np.array([1e-5, -1e-5, 0.1, -0.1])), [-0.5]])
    p = np.real(np.poly(w))
    ref = _circle_angles(p, shift=1.0)
    np.testing.assert_allclose(ref, [1e-5, 0.1], rtol=1e-9)
    np.testing.assert_array_equal(_circle_angles(np.concatenate([[residue * np.max(np.abs(p))], p]), shift=1.0), ref)


def test_taylor_coefficients_at_one_keep_exact_zeros_and_real_small_ones():
    # (z - 1)^2 (z - c) multiplied out in floats: p(1) and p'(1) are rounding (~eps), the
    # Taylor coefficients in w = z - 1 are exactly [1, 3 - ... , 1 - c, 0, 0] -> w^2 (w + 1 - c)
    c = 0.9984570146142185
    p = np.polymul([1.0, -2.0, 1.0], [1.0, -c])
    q = _taylor_at_one(p)
    assert q[-1] == 0.0 and q[-2] == 0.0
    np.testing.assert_allclose(q[:2], [1.0, 1.0 - c], rtol=1e-12)
    # a genuine double pole 1.5e-6 inside the circle: p(1) = 2.25e-12 is 2500 eps, kept, equal to the
    # exact sum of the float coefficients within the shift's own rounding (3 eps sum|p_i|)
    a = 1 - 1.5e-6
    p = np.poly([a, a])
    q = _taylor_at_one(p)
    exact = float(sum(Fraction(float(x)) for x in p))
    assert exact > 1e-12 and abs(q[-1] - exact) <= 3 * EPS * np.sum(np.abs(p))
    assert q[-2] == pytest.approx(2 * (1 - a), rel=1e-9) and q[0] == 1.0


# ------------------------------------------------------------- loops by hand
def test_no_phase_crossover_gives_the_documented_defaults():
    # L = 1e-6 z/(z - 0.5): |L| << 1 and |angle L| < 90 deg everywhere
    m = discrete_margins([1e-6, 0.0], [1.0, -0.5], 0.01)
    assert np.isinf(m.gain_margin) and np.isinf(m.gain_margin_upper) and m.gain_margin_lower == 0.0
    assert np.isnan(m.phase_crossover_rad_s) and np.isnan(m.crossover_rad_s)


def test_a_loop_on_the_stability_boundary():
    # L = 2/(z - 1): L(-1) = -1 exactly, so the crossing gain at the Nyquist frequency is 1,
    # neither > 1 (upper) nor < 1 (lower); |L| = 1/sin(theta/2) = 1 only at theta = pi: PM 0 there
    Ts = 0.1
    m = discrete_margins([2.0], [1.0, -1.0], Ts)
    assert m.gain_margin == 1.0 and np.isinf(m.gain_margin_upper) and m.gain_margin_lower == 0.0
    assert m.phase_crossover_rad_s == pytest.approx(np.pi / Ts, rel=1e-15)
    assert m.crossover_rad_s == pytest.approx(np.pi / Ts, rel=1e-12)
    assert m.phase_margin_deg == pytest.approx(0.0, abs=1e-9)


def test_a_gain_touching_one_at_dc_only_is_no_crossover():
    # L = 0.5/(z - 0.5): |L| = 0.5/sqrt(1.25 - cos theta) <= 1, = 1 only at theta = 0 (omega = 0,
    # no crossover frequency); L(-1) = -1/3: gain margin 3 at pi/Ts
    m = discrete_margins([0.5], [1.0, -0.5], 0.1)
    assert np.isinf(m.phase_margin_deg) and np.isnan(m.crossover_rad_s) and np.isinf(m.delay_margin_s)
    assert m.gain_margin == pytest.approx(3.0, rel=1e-15) and m.phase_crossover_rad_s == pytest.approx(10 * np.pi)


def test_a_zero_at_dc_is_no_phase_crossover():
    # L = -c (z - 1)/z^2: L(1) = 0 exactly (the candidate theta = 0 is real but not negative: no
    # crossing gain 1/0). L = -c (e^{-j theta} - e^{-2j theta}), so Im L = c sin(theta)(1 - 2 cos theta):
    # the phase crossover is theta = pi/3, where L = -c (gain margin 1/c); L(-1) = 2c > 0. |L| =
    # 2c sin(theta/2) = 1 at theta_c = 2 asin(1/(2c)), where L = -j e^{-1.5j theta_c}: angle -90 deg - 1.5 theta_c
    c, Ts = 0.8, 0.01
    m = discrete_margins([-c, c], [1.0, 0.0, 0.0], Ts)
    assert m.gain_margin == pytest.approx(1 / c, rel=1e-14) and m.gain_margin_upper == m.gain_margin
    assert m.gain_margin_lower == 0.0
    assert m.phase_crossover_rad_s == pytest.approx(np.pi / 3 / Ts, rel=1e-14)
    th_c = 2 * np.arcsin(1 / (2 * c))
    pm = 90.0 - 1.5 * np.degrees(th_c)  # -26.05 deg, in (-180, 180]
    assert m.crossover_rad_s == pytest.approx(th_c / Ts, rel=1e-14)
    assert m.phase_margin_deg == pytest.approx(pm, rel=1e-13)
    assert m.delay_margin_s == pytest.approx(np.radians(pm) / (th_c / Ts), rel=1e-13)


def test_a_double_pole_just_inside_the_circle_keeps_its_small_crossing_gain():
    # L = 10/(z - a)^2, a = 1 - 1.5e-6 (1.5e-6 inside: not "on the circle", whose tolerance is 1e-6):
    # 1 + g L = 0 -> z = a +- j sqrt(10 g), |z| = 1 at g = (1 - a^2)/10, angle atan(sqrt(1 - a^2)/a)
    a = 1 - 1.5e-6
    m = discrete_margins([10.0], np.poly([a, a]), 0.1)
    g = (1 - a * a) / 10
    assert g < 1e-6  # below POLE_CROSSING_GAIN: kept only because no pole is on the circle
    assert m.gain_margin == pytest.approx(g, rel=1e-9, abs=0)
    assert m.gain_margin_lower == pytest.approx(g, rel=1e-9, abs=0)
    assert m.phase_crossover_rad_s == pytest.approx(np.arctan(np.sqrt(1 - a * a) / a) / 0.1, rel=1e-9)


@pytest.mark.parametrize("one_minus_a, kept", [(7e-7, False), (1.4e-6, True), (1e-3, True), (0.1, True), (0.5, True)])
def test_crossing_gains_beside_a_pole_on_the_circle(one_minus_a, kept):
    # L = 1/((z - 1)(z - a)): 1 + g L = 0 -> z^2 - (1 + a) z + a + g, a complex pair with
    # |z|^2 = a + g = 1 at g = 1 - a and cos theta = (1 + a)/2, i.e. theta = 2 asin(sqrt(1 - a)/2).
    # Beside the pole at z = 1 a crossing gain below POLE_CROSSING_GAIN (1e-6) is discarded.
    a = 1.0 - one_minus_a
    m = discrete_margins([1.0], np.poly([1.0, a]), 0.1)
    if not kept:
        assert np.isinf(m.gain_margin) and m.gain_margin_lower == 0.0 and np.isnan(m.phase_crossover_rad_s)
        return
    g = 1.0 - a
    # the coefficient 1 + a carries eps of rounding and g is what is left of it at z = 1:
    # relative error ~eps / g (the unpolished root of the crossover polynomial is 1e-12 off at g = 0.1)
    rel = max(1e-14, 1e-15 / g)
    assert m.gain_margin == pytest.approx(g, rel=rel, abs=0)
    assert m.gain_margin_lower == pytest.approx(g, rel=rel, abs=0)
    assert np.isinf(m.gain_margin_upper)
    assert m.phase_crossover_rad_s == pytest.approx(2 * np.arcsin(np.sqrt(g) / 2) / 0.1, rel=rel, abs=0)


# ---------------------------------------------- filtered Tustin at small omega Ts
def _filtered_loop(c, Ts, d):
    """L(e^{j theta}) with the controller's own coefficients evaluated at z and the plant
    written in w = expm1(j theta): h (z + 1)/w^2 z^-d."""
    num, den = np.asarray(c.num[0], float), np.asarray(c.den[0], float)
    h = 0.5 * Ts * Ts

    def L(th):
        z, w = np.exp(1j * th), np.expm1(1j * th)
        return np.polyval(num, z) / np.polyval(den, z) * h * (z + 1) / (w * w * z**d)
    return L


@pytest.mark.parametrize("Ts", [1e-3, 1e-4, 1e-5, 3e-6])
@pytest.mark.parametrize("d", [0, 2])
@pytest.mark.parametrize("gains", ["small", "paper"])
def test_filtered_tustin_margins_at_small_omega_ts_match_an_independent_root_finder(gains, d, Ts):
    # (z - 1)^2 (z - c) multiplied out in floats has p(1) ~ eps: before the Taylor coefficients'
    # rounding was cut to 0, its poles sat 1e-8 off z = 1, the crossover was 2e-7 off at Ts = 1e-4
    # and at Ts = 1e-5 a spurious phase crossover gave gain margin 0.0019 for a loop with 3.3e4
    g = gains_direct(7.69, 4.98, n_joints=1) if gains == "small" else lqr_gains()
    c = discretize_pd(g, Ts, "filtered_tustin")
    a = analyze_loop(c, 0, d)
    wc, pm, dm, gms = _reference_margins(_filtered_loop(c, Ts, d), Ts)
    # the controller's coefficients carry eps of rounding; evaluated near z = 1 their sum is
    # what is left: condition sum|p_i| / |p(1)| for numerator and denominator
    num, den = np.asarray(c.num[0], float), np.asarray(c.den[0], float)
    cond = np.sum(np.abs(num)) / abs(np.sum(num)) + np.sum(np.abs(den)) / abs(np.sum(den))
    rel = max(1e-12, 50 * EPS * cond)
    m = a.margins
    assert m.crossover_rad_s == pytest.approx(wc, rel=rel)
    assert m.phase_margin_deg == pytest.approx(pm, rel=rel)
    assert m.delay_margin_s == pytest.approx(dm, rel=rel)
    k_ref, th_ref = min(gms, key=lambda kw: abs(np.log(kw[0])))
    assert m.gain_margin == pytest.approx(k_ref, rel=max(rel, 1e-11))
    assert m.phase_crossover_rad_s == pytest.approx(th_ref / Ts, rel=max(rel, 1e-11))


# ------------------------------------------- crossovers against exact rational references
def _autocorrelation(p):
    p = [Fraction(float(x)) for x in p]
    return [sum(p[j] * p[j + m] for j in range(len(p) - m)) for m in range(len(p))]


def _exact_gain_crossover(num, den, lo, hi):
    """The theta in (lo, hi) where |N| = |D| on the circle, for the float coefficients as given:
    |P(e^{j theta})|^2 = r_0 + 2 sum_m r_m cos(m theta) (r: autocorrelation), a polynomial in
    c = cos(theta) (Chebyshev recurrence) evaluated exactly in rationals and bisected in c."""
    rn, rd = _autocorrelation(num), _autocorrelation(den)
    rn += [Fraction(0)] * (len(rd) - len(rn))

    def g(c):
        t0, t1, s = Fraction(1), c, rn[0] - rd[0]
        for m in range(1, len(rd)):
            s += 2 * (rn[m] - rd[m]) * t1
            t0, t1 = t1, 2 * c * t1 - t0
        return s
    a, b = Fraction(float(np.cos(hi))), Fraction(float(np.cos(lo)))
    ga = g(a)
    assert (ga > 0) != (g(b) > 0)
    for _ in range(70):  # the bracket shrinks to 2^-70 < eps^3/2
        c = (a + b) / 2
        gc = g(c)
        if (gc > 0) == (ga > 0):
            a, ga = c, gc
        else:
            b = c
    return float(np.arccos(float((a + b) / 2)))


def _exact_loop(num, den, theta):
    """L(z) at z = cos(theta) + j sin(theta) (the two floats), evaluated exactly in rationals."""
    c, s = Fraction(float(np.cos(theta))), Fraction(float(np.sin(theta)))

    def horner(p):
        re, im = Fraction(0), Fraction(0)
        for x in p:
            re, im = re * c - im * s + Fraction(float(x)), re * s + im * c
        return re, im
    (nr, ni), (dr, di) = horner(num), horner(den)
    d2 = dr * dr + di * di
    return complex(float((nr * dr + ni * di) / d2), float((ni * dr - nr * di) / d2))


@pytest.mark.parametrize("k, b", [(0.5, 0.5), (1.5, -0.5), (0.25, 0.75)])
def test_a_gain_crossover_at_the_nyquist_frequency_is_reported_there(k, b):
    # L = k/(z + b) with k = 1 - b: L(-1) = -1, |L| = 1 only at theta = pi (|L| is monotonic in
    # cos theta): gain and phase crossover at pi/Ts, gain margin 1, phase and delay margin 0.
    # np.roots puts the root exactly at z = -1, so the crossover is pi/Ts to the ulp; the phase
    # margin is 180 + angle(L(exp(j pi))), whose imaginary part is k sin(pi)/|.|^2 ~ 1e-16: ~1e-14 deg
    Ts = 0.01
    m = discrete_margins([k], [1.0, b], Ts)
    assert m.crossover_rad_s == pytest.approx(np.pi / Ts, rel=EPS, abs=0)
    assert m.phase_crossover_rad_s == pytest.approx(np.pi / Ts, rel=EPS, abs=0)
    assert m.gain_margin == pytest.approx(1.0, rel=4 * EPS, abs=0)
    assert m.phase_margin_deg == pytest.approx(0.0, abs=1e-13)
    assert m.delay_margin_s == pytest.approx(0.0, abs=1e-13 * Ts)


@pytest.mark.parametrize("k, b", [(-0.5, 0.5), (-1.5, -0.5)])
def test_a_gain_crossover_where_l_is_plus_one_has_phase_margin_plus_180(k, b):
    # L = k/(z + b), k = b - 1 < 0: L(-1) = +1 and |L| = 1 only at theta = pi; 180 + angle L is
    # 180 + 0 = -180 + 360: the margin is reported in (-180, 180], i.e. +180 (a delay of one half
    # period, pi/omega = Ts, reverses the sign). L(1) = k/(1 + b): the gain margin 1/|L(1)| at DC.
    Ts = 0.01
    m = discrete_margins([k], [1.0, b], Ts)
    assert m.crossover_rad_s == pytest.approx(np.pi / Ts, rel=EPS, abs=0)
    assert m.phase_margin_deg == pytest.approx(180.0, abs=1e-13)
    assert m.delay_margin_s == pytest.approx(Ts, rel=4 * EPS)
    assert m.gain_margin == pytest.approx((1 + b) / -k, rel=4 * EPS) and m.phase_crossover_rad_s == 0.0


@pytest.mark.parametrize("k", [1e-20, 1e-26, 1e-28])
def test_a_crossover_of_a_double_integrator_at_theta_1e_13(k):
    # L = k/(z - 1)^2: |L| = k/(2 sin(theta/2))^2 = 1 at theta_c = 2 asin(sqrt(k)/2) (1e-10 .. 1e-14
    # rad), where L = -k/|.|^2 e^{-j theta_c}: phase margin -theta_c [deg] (180 + angle L is computed
    # near 180, to ~ulp(360) = 6e-14 deg absolute). Found in w = z - 1 and polished on theta itself.
    Ts = 0.01
    m = discrete_margins([k], [1.0, -2.0, 1.0], Ts)
    th = 2 * np.arcsin(np.sqrt(k) / 2)
    assert m.crossover_rad_s == pytest.approx(th / Ts, rel=4 * EPS, abs=0)
    assert m.phase_margin_deg == pytest.approx(-np.degrees(th), abs=2e-13)


# a sixth-order loop whose poles crowd z = -1 (-0.99 .. -0.38): its gain crossover at 3.12 rad sits
# among them, where np.roots of the crossover polynomial misses |L| = 1 by more than the 1e-6 the
# crossover must meet until the secant polishes it from its own angle
_CROWDED_NUM = [6.022189537826699e-06]
_CROWDED_DEN = [1.0, 4.718475205122368, 9.15726238641859, 9.332844818193335, 5.249778548316124,
                1.5373376995420687, 0.18162014373863225]


def _horner_error(p, x):
    """Running error bound of Horner's rule for p(x), relative to |p(x)|: 4 eps mu with
    mu = sum_k |b_k| |x|^(n-k) over the partial sums b_k (a complex multiply rounds by
    sqrt(2) gamma_2 < 3 eps, the addition after it by eps of its result; for |x| = 1 it is
    4 eps sum_k |b_k|)."""
    b, mu = 0j, 0.0
    for a in p:
        b = b * x + a
        mu = mu * abs(x) + abs(b)
    return 4 * EPS * mu / abs(b)


def test_a_gain_crossover_among_poles_crowding_z_minus_1_matches_the_exact_one():
    num, den, Ts = _CROWDED_NUM, _CROWDED_DEN, 1.0
    m = discrete_margins(num, den, Ts)
    assert np.isfinite(m.crossover_rad_s)  # np.roots' root alone fails the |L| = 1 test
    th = _exact_gain_crossover(num, den, 3.12, 3.125)
    # the computed L = N/D is off by at most rel (running error bounds of N and D, 2e-9 here)
    z = np.exp(1j * th)
    rel = _horner_error(num, z) + _horner_error(den, z)
    # the polished crossover is where the computed |N|^2 - |D|^2 vanishes: |L|^2 - 1 there is
    # within 2 (2 rel) of 0 (|N| = |D|), i.e. within 4 rel / (d|L|^2/dtheta) of theta (exact slopes)
    h = 1e-7
    lp, lm = _exact_loop(num, den, th + h), _exact_loop(num, den, th - h)
    d_th = 4 * rel / (abs(abs(lp) ** 2 - abs(lm) ** 2) / (2 * h))
    d_pm = np.degrees(rel + abs(np.angle(lp / lm)) / (2 * h) * d_th)
    pm = (np.degrees(np.angle(_exact_loop(num, den, th))) + 360.0) % 360.0 - 180.0
    assert abs(pm) > 80 and d_th < 1e-9 and d_pm < 1e-6  # bounds far below the margins themselves
    assert m.crossover_rad_s == pytest.approx(th / Ts, rel=0, abs=d_th / Ts)
    assert m.phase_margin_deg == pytest.approx(pm, abs=d_pm)
    assert m.delay_margin_s == pytest.approx(np.radians(pm) / (th / Ts), rel=1e-6)


# ('rand', 256) of tools/margins_loops.py: poles 0.97, 0.92, 0.82, 0.35, 0.35, 0.15; its gain crossover
# at 0.267 rad lies where the z form has lost digits to the three poles near 1 and the w form not
_NEAR_ONE_NUM = [-0.00025315715502330377, -0.003769194373025752, -0.010374256797921734, 0.01786704627863859,
                 0.023666160496221826, -0.014563668041241144, -0.014764022128513474]
_NEAR_ONE_DEN = [1.0, -3.55226457488502, 4.94855724457054, -3.412670036636099, 1.21026846093496,
                 -0.2067068218380615, 0.012967541650405345]


def _w_form_error(p, th):
    """Error bound of p(e^{j theta}) evaluated as q(w), w = expm1(j theta), q the computed Taylor
    coefficients at 1, relative to |p|: Horner's running bound at w, plus q's own error against
    the exact Taylor coefficients of the float p (rationals), plus the rounding of w (2 eps |w| |p'|)."""
    p = [float(x) for x in p]
    q, exact = _taylor_at_one(p), [Fraction(x) for x in p]
    for k in range(len(exact), 1, -1):  # exact synthetic divisions by z - 1
        for i in range(1, k):
            exact[i] += exact[i - 1]
    w = np.expm1(1j * th)
    n = len(p) - 1
    dq = sum(abs(float(Fraction(float(a)) - e)) * abs(w) ** (n - i) for i, (a, e) in enumerate(zip(q, exact)))
    value = abs(np.polyval(p, np.exp(1j * th)))
    dw = 2 * EPS * abs(w) * abs(np.polyval(np.polyder(p), np.exp(1j * th)))
    return _horner_error(q, w) + (dq + dw) / value


def test_a_gain_crossover_beside_poles_near_one_is_as_accurate_as_the_better_form_allows():
    # where the w form's error bound is 75 times smaller than the z form's, the margins must meet
    # the w form's: a fixed switch at 0.25 rad evaluated this crossover in z and put the phase
    # margin 3.2e-12 deg off the exact one (the tolerance here is 1.9e-12 deg)
    num, den, Ts = _NEAR_ONE_NUM, _NEAR_ONE_DEN, 0.04664175573913527
    m = discrete_margins(num, den, Ts)
    th = _exact_gain_crossover(num, den, 0.26, 0.275)
    z = np.exp(1j * th)
    rel_z = _horner_error(num, z) + _horner_error(den, z)
    rel = _w_form_error(num, th) + _w_form_error(den, th)
    assert rel < rel_z / 50
    # the polished crossover is where the computed |N|^2 - |D|^2 is 0 up to its own rounding
    # (5 eps of |D|^2): |L|^2 - 1 is within 2 rel + 5 eps of 0 there (exact slopes), and the
    # phase margin is off by rel plus its slope times that, plus the rounding of 180 + angle (2 ulp(360))
    h = 1e-7
    lp, lm = _exact_loop(num, den, th + h), _exact_loop(num, den, th - h)
    d_th = (2 * rel + 5 * EPS) / (abs(abs(lp) ** 2 - abs(lm) ** 2) / (2 * h))
    d_pm = np.degrees(rel + abs(np.angle(lp / lm)) / (2 * h) * d_th) + 2 * np.spacing(360.0)
    pm = (np.degrees(np.angle(_exact_loop(num, den, th))) + 360.0) % 360.0 - 180.0
    assert -14 < pm < -13 and d_pm < 2e-12
    assert m.crossover_rad_s == pytest.approx(th / Ts, rel=0, abs=d_th / Ts)
    assert m.phase_margin_deg == pytest.approx(pm, abs=d_pm)
    assert m.delay_margin_s == pytest.approx(np.radians(pm) / (th / Ts), rel=d_pm / abs(pm) + d_th / th)


# ------------------------------------- phase crossovers near z = 1 against an exact reference
def _z_coefficients(q):
    """Exact coefficients in z, lowest power first, of sum_k q_k (z - 1)^k (q highest power first)."""
    q = [Fraction(float(x)) for x in q][::-1]
    c = [Fraction(0)] * len(q)
    for k, qk in enumerate(q):
        for j in range(k + 1):
            c[j] += qk * comb(k, j) * (-1) ** (k - j)
    return c


def _exact_loop_in_s(qn, qd):
    """L on the circle as a function of s = sin^2(theta/2), exactly (rationals): with n, d the z
    coefficients, N conj(D) = sum n_i d_j e^{j (i - j) theta}, whose real part is sum n_i d_j T_|i-j|(c)
    and imaginary part sin(theta) sum n_i d_j U_(i-j-1)(c), c = cos(theta) = 1 - 2 s (Chebyshev
    polynomials); |D|^2 likewise. Returns s -> (Im(N conj D)/sin(theta), Re(N conj D), |D|^2)."""
    n, d = _z_coefficients(qn), _z_coefficients(qd)
    pairs = [(n[i] * d[j], i - j) for i in range(len(n)) for j in range(len(d)) if n[i] and d[j]]
    squares = [(d[i] * d[j], i - j) for i in range(len(d)) for j in range(len(d)) if d[i] and d[j]]

    def parts(s):
        c = 1 - 2 * s
        T, U = [Fraction(1), c], [Fraction(0), Fraction(1)]  # T_m, U_(m-1)
        for _ in range(len(n) + len(d)):
            T.append(2 * c * T[-1] - T[-2])
            U.append(2 * c * U[-1] - U[-2])
        im = sum(a * (U[m] if m >= 0 else -U[-m]) for a, m in pairs)
        return im, sum(a * T[abs(m)] for a, m in pairs), sum(a * T[abs(m)] for a, m in squares)
    return parts


@pytest.mark.parametrize("d", [2, 3])
def test_a_phase_crossover_near_one_is_polished_to_the_exact_one(d):
    # filtered Tustin at Ts = 1e-5 (reduced loop h (z + 1) C(z) / ((z - 1)^2 (z - c) z^d)): the phase
    # crossover at 0.0063..0.0075 rad is a root of the crossover polynomial in w, among the roots at
    # w = 0 of the double pole; np.roots alone puts the gain margin 4.7e-12 (d = 2) and 7.9e-12 (d = 3)
    # off. The reference is exact for the Taylor coefficients the margins evaluate (the float loop's,
    # its rounding at z = 1 set to 0): bisection of Im(N conj D) = 0 in s = sin^2(theta/2), rationals.
    Ts = 1e-5
    a = analyze_loop(discretize_pd(gains_direct(7.69, 4.98, n_joints=1), Ts, "filtered_tustin"), 0, d)
    m = a.margins
    num, den = np.asarray(a.reduced_open_loop_num, float), np.asarray(a.reduced_open_loop_den, float)
    qn, qd = _taylor_at_one(np.concatenate([np.zeros(len(den) - len(num)), num])), _taylor_at_one(den)
    parts = _exact_loop_in_s(qn, qd)
    th0 = m.phase_crossover_rad_s * Ts
    lo, hi = Fraction(float(np.sin(th0 * (1 - 1e-6) / 2) ** 2)), Fraction(float(np.sin(th0 * (1 + 1e-6) / 2) ** 2))
    f_lo = parts(lo)[0]
    assert (f_lo > 0) != (parts(hi)[0] > 0)
    for _ in range(80):  # the bracket shrinks to 2^-80 of 2e-6 relative
        mid = (lo + hi) / 2
        f_mid = parts(mid)[0]
        if (f_mid > 0) == (f_lo > 0):
            lo, f_lo = mid, f_mid
        else:
            hi = mid
    s = (lo + hi) / 2
    th = 2 * np.arcsin(np.sqrt(float(s)))
    _, re, dd = parts(s)
    k = float(-dd / re)

    def L(t):
        im_, re_, dd_ = parts(Fraction(float(np.sin(t / 2) ** 2)))
        return complex(float(re_ / dd_), float(np.sin(t) * im_ / dd_))
    # the computed L in w = expm1(j theta) is off by at most rel (running bounds of both Horner
    # evaluations, 7e-15 here, and the rounding of w, 2 eps |w| |p'|/|p|); Im(N conj D) computed from it by
    # rel + 4 eps of |N| |D|: the polished crossover is within (rel + 4 eps) |L| / |dIm L/dtheta| of
    # theta (plus its ulp), and the crossing gain off by rel + |dRe L/dtheta| / |L| times that, plus eps
    w = np.expm1(1j * th)
    rel = sum(_horner_error(q, w) + 2 * EPS * abs(w) * abs(np.polyval(np.polyder(q), w) / np.polyval(q, w))
              for q in (qn, qd))
    h = 1e-6 * th
    slope = (L(th + h) - L(th - h)) / (2 * h)
    d_th = (rel + 4 * EPS) * abs(L(th)) / abs(slope.imag) + np.spacing(th)
    d_k = rel + abs(slope.real) / abs(L(th)) * d_th + EPS
    assert 4e3 < k < 7e3 and d_k < 5e-13  # a tenth of what np.roots' root alone misses by
    assert m.gain_margin == pytest.approx(k, rel=d_k, abs=0) and m.gain_margin_upper == m.gain_margin
    assert m.phase_crossover_rad_s == pytest.approx(th / Ts, rel=0, abs=d_th / Ts)
