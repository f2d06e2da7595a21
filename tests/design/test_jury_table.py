"""The exact refinement of the Jury test (_jury_exact_margins) against a second computation.

The second computation builds Ogata's table in exact rationals without any rescaling and
takes each margin's derivatives by an exact finite difference (a step of 2^-200 in one
coefficient); the margins and their first-order rounding errors of the refinement are
scaled per level, so what is compared is the sign of each margin and the ratio
error / margin, which any positive scaling of a level leaves unchanged.
"""

from fractions import Fraction

import numpy as np
import pytest

from dfl.design import jury
from dfl.design.jury_table import _jury_exact_margins

EPS = Fraction(float(np.finfo(float).eps))


def _levels(a):
    """Table margins |t_(m-1)| - |t_0| level by level, and the (t_(m-1), t_0) pairs, exact."""
    s, out = list(a), []
    m = len(a) - 1
    while m > 2:
        t = [s[m] * s[k + 1] - s[m - 1 - k] * s[0] for k in range(m)]
        out.append((t[m - 1], t[0]))
        s, m = t, m - 1
    return out


def _reference(poly):
    """(margins, errors) of every Jury condition of the float coefficients ``poly`` (a0 > 0)."""
    a = [Fraction(float(v)) for v in poly]
    n = len(a) - 1
    absa = [abs(v) for v in a]
    p1 = sum(a)
    pm1 = sum(v if (n - j) % 2 == 0 else -v for j, v in enumerate(a))
    margins = [a[0] - absa[n], p1, (-1) ** n * pm1]
    errs = [EPS * max(absa), EPS * sum(absa), EPS * sum(absa)]
    base = _levels(a)
    step = Fraction(1, 2**200)
    sens = [Fraction(0)] * len(base)
    for j in range(n + 1):
        if a[j] == 0:
            continue
        b = list(a)
        b[j] += step
        for i, ((hi, lo), (hi2, lo2)) in enumerate(zip(base, _levels(b))):
            dhi, dlo = (hi2 - hi) / step, (lo2 - lo) / step
            if hi == 0 or lo == 0:  # |x| at x = 0 contributes |dx|
                d = abs(dhi) + abs(dlo)
            else:
                d = abs((1 if hi > 0 else -1) * dhi - (1 if lo > 0 else -1) * dlo)
            sens[i] += absa[j] * d
    margins += [abs(hi) - abs(lo) for hi, lo in base]
    errs += [EPS * s for s in sens]
    return margins, errs


POLYS = {
    "stable quartic (Ogata)": [1.0, -1.2, 0.07, 0.3, -0.08],
    "stable sextic": np.real(np.poly([0.5, 0.8j, -0.8j, 0.6j, -0.6j, 0.1])),
    "unstable quintic": np.real(np.poly([1.05, 0.2, -0.4, 0.3 + 0.5j, 0.3 - 0.5j])),
    # a level entry exactly 0, with derivatives of both signs (|x| at 0 contributes |dx|)
    "first level t0 = 0": [1.0, -2.0, 3.0, -4.0, 2.0],       # a4 a1 - a3 a0 = -4 + 4
    "first level t0 = 0, same signs": [1.0, 2.0, 3.0, 4.0, 2.0],
    "first level t(m-1) = 0": [1.0, -0.5, 0.3, 0.2, 1.0],    # a4^2 - a0^2 = 0
    "odd coefficients": [3.0, -1.7, 0.4, 0.9, -0.35, 0.11],
    # integers 31 29 28 -29 (5 bits): t = (-1709, -1711, -120), gcd 1, 11 bits = 2 * 5 + 1
    "level one bit longer than the squares": np.array([31.0, 29.0, 28.0, -29.0]) / 32,
    # t = (36, -27, 9) has gcd 9: divided by it, t(m-1) = 1 (its sign still +)
    "level's last entry equal to its gcd": [4.0, 8.0, 1.0, 5.0],
    # t = (40, -40, 80) has gcd 40: divided by it, t0 = 1
    "level's first entry equal to its gcd": [1.0, -5.0, 5.0, -9.0],
}


@pytest.mark.parametrize("name", list(POLYS))
def test_exact_margins_have_the_signs_and_relative_errors_of_a_second_computation(name):
    poly = np.asarray(POLYS[name], float)
    margins, errs = _jury_exact_margins(poly)
    ref_m, ref_e = _reference(poly)
    n = poly.size - 1
    assert len(margins) == len(errs) == len(ref_m) == 3 + max(0, n - 2)
    for i, (mg, er, rm, re) in enumerate(zip(margins, errs, ref_m, ref_e)):
        assert (mg > 0) == (rm > 0) and (mg == 0) == (rm == 0), i
        if rm != 0:
            # the refinement carries the derivatives in floats: 1e-12 of rounding, relative
            assert float(er / mg) == pytest.approx(float(re / rm), rel=1e-12, abs=0), i


def test_a_vanishing_level_makes_every_later_condition_an_exact_equality():
    # z^5 + 2 z^4 + 3 z^3 + 3 z^2 + 2 z + 1 is palindromic: the first level vanishes identically
    poly = np.array([1.0, 2.0, 3.0, 3.0, 2.0, 1.0])
    margins, errs = _jury_exact_margins(poly)
    assert len(margins) == len(errs) == 3 + 3
    assert margins[3:] == [0, 0, 0] and errs[3:] == [0, 0, 0]
    assert margins[0] == 0  # |a5| = a0
    res = jury(poly)
    assert not res.stable and res.singular and len(res.conditions) == 6


def test_jury_results_compare_by_identity():
    # eq=False: the fields are arrays (no meaningful ==); results stay hashable
    p = [1.0, -0.5, 0.06]
    a, b = jury(p), jury(p)
    assert a != b and a == a and len({a, b}) == 2



@pytest.mark.parametrize("th, other", [(2.3773, [0.71]), (2.0981, [0.73]), (1.4699, [-0.64])])
@pytest.mark.parametrize("d", [1e-13, 1.2e-13, 1.5e-13])
def test_a_pair_within_rounding_inside_the_circle_is_singular_not_stable(th, other, d):
    # (1 - d) e^{+-j th}: inside the circle, but the exact margin of the last table level is below
    # safety (1000) times its rounding error: an equality, so singular; the float screen's error
    # estimate must be large enough to send it to the exact refinement
    p = np.real(np.poly([(1 - d) * np.exp(1j * th), (1 - d) * np.exp(-1j * th)] + other))
    res = jury(p)
    margins, errs = _jury_exact_margins(np.asarray(res.poly))
    assert 0 < margins[-1] <= 1000 * errs[-1]
    assert not res.stable and res.singular


@pytest.mark.parametrize("scale", [1e-300, 1e-200, 2.0**-450, 1e300, 2.0**450])
def test_a_scaled_polynomial_has_the_same_table_up_to_a_factor_per_row(monkeypatch, scale):
    # the power-of-two rescaling keeps every row in the float range: each row of the scaled
    # polynomial's table is the unscaled row times a positive factor, and the float screen
    # decides without the exact refinement (underflowed rows would be 0 = 0, equalities)
    import dfl.design.jury_table as jt

    calls = []
    orig = jt._jury_exact_margins
    monkeypatch.setattr(jt, "_jury_exact_margins", lambda a: calls.append(a) or orig(a))
    p = np.real(np.poly([0.9, 0.3 + 0.9j, 0.3 - 0.9j, -0.2, 0.5]))
    ref, res = jury(p), jury(scale * p)
    assert not calls and res.stable and ref.stable
    for r0, r1 in zip(ref.table, res.table):
        c = r1[np.argmax(np.abs(r0))] / r0[np.argmax(np.abs(r0))]
        assert c > 0
        np.testing.assert_allclose(r1, c * r0, rtol=1e-12, atol=0)


def test_format_shows_six_significant_digits_by_default():
    text = jury([1.0, -0.123456789, 0.0123456789]).format()
    assert "-0.123457" in text and "-0.1234568" not in text and "0.0123457" in text


def test_safety_above_1e8_is_refused():
    with pytest.raises(ValueError, match=r"safety must be a number in \[1, 1e8\], got 150000000.0"):
        jury([1.0, 0.5], safety=1.5e8)


@pytest.mark.parametrize("safety, singular", [(4096.0, True), (4095.0, False)])
def test_a_margin_of_exactly_safety_times_its_error_is_an_equality(safety, singular):
    # z^2 + z/2 + (1 - 2^-40): roots of modulus sqrt(1 - 2^-40), inside. |a2| < a0 holds by
    # 2^-40 exactly (1 - a2 has no rounding), its error estimate is eps max|a_i| = 2^-52: at
    # safety 2^12 the margin equals safety * error, "within rounding", so an equality (singular,
    # not stable) -- decided the same by the exact refinement; at 4095 it holds. P(1) = 2.5 - 2^-40
    # and P(-1) = 1.5 - 2^-40 hold by far.
    res = jury([1.0, 0.5, 1.0 - 2.0**-40], safety=safety)
    assert res.singular is singular and res.stable is not singular
    assert [ok for _, ok in res.conditions] == [not singular, True, True]
    note = "singular table: |a2| < a0 holds with equality (roots on or symmetric about the unit circle)"
    assert res.notes == ((note,) if singular else ())


def test_coefficients_inside_the_float_range_keep_ogatas_unscaled_rows():
    # 1024 (z - 0.5)(z - 0.25)(z + 0.5) (max |a_i| = 1024, far inside [2^-400, 2^400]): no
    # rescaling, the rows are Ogata's own numbers, b_k = a3 a(k+1) - a(2-k) a0 in exact rationals
    p = 1024.0 * np.poly([0.5, 0.25, -0.5])
    a = [Fraction(float(v)) for v in p]
    b = [a[3] * a[k + 1] - a[2 - k] * a[0] for k in range(3)]
    res = jury(p)
    assert len(res.table) == 3
    np.testing.assert_array_equal(res.table[0], p[::-1])
    np.testing.assert_array_equal(res.table[1], p)
    np.testing.assert_array_equal(res.table[2], [float(v) for v in b[::-1]])
