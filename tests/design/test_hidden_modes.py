"""Pole-zero cancellations (dfl.design.hidden_modes) on polynomials with known common roots."""

import dataclasses

import numpy as np
import pytest

from dfl.design.hidden_modes import CANCELLATION_DISTANCE, CANCELLATION_TOL, _describe_roots, _find_cancellations


def test_hidden_modes_are_frozen():
    modes, _, _ = _find_cancellations([1.0, -0.5], np.poly([0.5, 0.2]), {}, {})
    with pytest.raises(dataclasses.FrozenInstanceError):
        modes[0].kind = "outside"  # type: ignore[misc]


@pytest.mark.parametrize("r, th", [(0.6, 0.9), (1.3, 2.0), (1.0, 0.4)])
def test_a_common_complex_pair_leaves_the_exact_quotients(r, th):
    # num = pair (z - 0.3), den = pair (z - 0.2)(z - 0.7): the reduced loop is (z - 0.3)/((z - 0.2)(z - 0.7))
    pair = [1.0, -2 * r * np.cos(th), r * r]
    modes, num, den = _find_cancellations(np.polymul(pair, [1.0, -0.3]), np.polymul(pair, np.poly([0.2, 0.7])), {}, {})
    np.testing.assert_allclose(num, [1.0, -0.3], rtol=1e-13, atol=1e-14)
    np.testing.assert_allclose(den, np.poly([0.2, 0.7]), rtol=1e-13, atol=1e-14)
    locs = sorted((m.location for m in modes), key=lambda z: z.imag)
    np.testing.assert_allclose(locs, [r * np.exp(-1j * th), r * np.exp(1j * th)], rtol=1e-13)
    kind = "inside" if r < 1 else "outside" if r > 1 else "on unit circle"
    assert all(m.kind == kind and m.magnitude == pytest.approx(r, rel=1e-13) for m in modes)


def test_only_z_minus_one_is_described_as_an_alternating_control_signal():
    # a common root at z = -1 and one at z = +1 (both on the circle), simple in num and den
    def mode(z0):
        modes, _, _ = _find_cancellations(np.poly([z0, 0.3]), np.poly([z0, 0.2, 0.6]), {}, {})
        assert len(modes) == 1 and modes[0].location == z0 and modes[0].kind == "on unit circle"
        return modes[0].description

    assert mode(-1.0).endswith("marginally stable (at z = -1 it shows as a control signal alternating sign "
                               "every sample)")
    assert mode(1.0).endswith("on the unit circle: marginally stable")


def test_describe_roots_lists_only_elements_that_have_the_root():
    parts = {"zero polynomial": [0.0], "constant": [2.0], "none": None, "linear": [1.0, -0.5],
             "other": [1.0, -0.4]}
    assert _describe_roots(0.5, parts) == ["linear"]


@pytest.mark.parametrize("z0, delta, cancels", [(0.5, 5e-7, True), (0.5, 1.5e-6, False),
                                                (3.0, 2e-6, True), (3.0, 4e-6, False)])
def test_a_double_pole_beside_a_zero_cancels_within_cancellation_distance(z0, delta, cancels):
    # den = (z - z0 - delta)^2: at z0 the residual is ~delta^2 (far below CANCELLATION_TOL) and the
    # distance bound n |p/p'| = 2 delta/2 = delta; it cancels iff delta <= 1e-6 max(1, |z0|)
    assert CANCELLATION_DISTANCE == 1e-6
    modes, num, den = _find_cancellations([1.0, -z0], np.poly([z0 + delta, z0 + delta]), {}, {})
    assert (len(modes) == 1) is cancels
    assert len(den) == (2 if cancels else 3)


@pytest.mark.parametrize("delta, cancels", [(1e-9, True), (3.5e-9, False)])
def test_a_simple_pole_beside_a_zero_cancels_below_the_residual_tolerance(delta, cancels):
    # den = (z - 0.5 - delta)(z - 0.2) at z = 0.5: |den| = 0.3 delta over 0.25 + 0.35 + 0.1 = 0.7,
    # a relative residual 0.43 delta: 4.3e-10 (cancels) or 1.5e-9 (> CANCELLATION_TOL = 1e-9, does not)
    assert CANCELLATION_TOL == 1e-9
    modes, _, _ = _find_cancellations([1.0, -0.5], np.poly([0.5 + delta, 0.2]), {}, {})
    assert (len(modes) == 1) is cancels


@pytest.mark.parametrize("d, alternating", [(5e-7, True), (1.5e-6, False), (3e-6, False)])
def test_the_alternating_sign_text_is_for_modes_within_1e_6_of_minus_one(d, alternating):
    # a common pair e^{+-j (pi - d)} on the circle, |z0 + 1| = d; the pair is 2 d apart, nearly
    # double: np.roots resolves it to ~eps / d (5e-10 at d = 5e-7)
    pair = [1.0, -2 * np.cos(np.pi - d), 1.0]
    modes, num, den = _find_cancellations(np.polymul(pair, [1.0, -0.3]), np.polymul(pair, np.poly([0.2, 0.6])), {}, {})
    assert len(modes) == 2 and all(m.kind == "on unit circle" for m in modes)
    assert all(abs(abs(m.location + 1) - d) < 1e-9 for m in modes)
    assert all(("alternating sign" in m.description) is alternating for m in modes)
    np.testing.assert_allclose(num, [1.0, -0.3], rtol=1e-9)


@pytest.mark.parametrize("z0, others", [(1.0, [-0.9, -0.9]), (1.0, [-0.9, -0.8]), (-1.0, [0.3, 0.6])])
def test_a_common_root_within_4_ulp_of_an_integer_is_deflated_exactly(z0, others):
    # np.roots puts the root at 1 of (z - 1)(z + 0.9)^2 at 1 + 2.2e-16 (and of (z - 1)(z + 0.9)(z + 0.8)
    # at 1 + 8.9e-16): the mode is recorded at exactly 1 and the quotients are those of the exact factor
    num = np.poly([z0] + others)
    den = np.poly([z0, 0.25, -0.4])
    modes, rnum, rden = _find_cancellations(num, den, {}, {})
    assert len(modes) == 1 and modes[0].location == z0
    np.testing.assert_array_equal(rnum, np.polydiv(num, [1.0, -z0])[0])
    np.testing.assert_array_equal(rden, np.polydiv(den, [1.0, -z0])[0])


@pytest.mark.parametrize("ulps, location", [(4, 1.0), (5, 1.0 + 5 * np.finfo(float).eps)])
def test_only_a_root_within_4_ulp_of_an_integer_is_snapped_to_it(ulps, location):
    # the common root of a linear numerator is np.roots' exact 1 + k eps (the 1x1 companion
    # matrix): 4 ulp (of 1) from 1 it is recorded at exactly 1, 5 ulp off where it is
    z0 = 1.0 + ulps * np.finfo(float).eps
    modes, rnum, rden = _find_cancellations([1.0, -z0], np.polymul([1.0, -z0], [1.0, -0.25]), {}, {})
    assert len(modes) == 1 and modes[0].location == location and modes[0].kind == "on unit circle"
    # deflated by exactly 1 instead of the root: the quotient's constant is off by z0 - 1 (<= 5 eps)
    np.testing.assert_allclose(rden, [1.0, -0.25], rtol=0, atol=5 * np.finfo(float).eps)


@pytest.mark.parametrize("b", [1.5e-9, 3e-9])
def test_a_common_pair_near_zero_with_an_imaginary_part_above_1e_9_is_a_complex_pair(b):
    # z^2 + b^2 (roots +-jb) times z - 0.3 over the same pair times (z - 0.5)(z - 0.2): |Im| = b
    # is above the 1e-9 absolute band (|z| < 1) within which a root counts as real, so the pair
    # cancels as the quadratic factor and leaves the exact quotients
    pair = [1.0, 0.0, b * b]
    modes, rnum, rden = _find_cancellations(np.polymul(pair, [1.0, -0.3]), np.polymul(pair, np.poly([0.5, 0.2])),
                                            {}, {})
    np.testing.assert_allclose(sorted(m.location.imag for m in modes), [-b, b], rtol=1e-6)
    assert all(abs(m.location.real) < 1e-15 and m.kind == "inside" for m in modes)
    np.testing.assert_allclose(rnum, [1.0, -0.3], rtol=1e-14)
    np.testing.assert_allclose(rden, np.poly([0.5, 0.2]), rtol=1e-14)


# ----------------------------------------------------------------------------- roots given by hand, boundaries
def _linear_pair_at_residual(target):
    """(a, b) with ``_rel_residual([1, -a], b) == target`` exactly, b - a = 2 target b (a, b ~ 0.5).

    The residual is fl(b - a) / fl(b + a): b - a is exact (Sterbenz) and a multiple of 2^-53,
    and a step of a by one ulp moves fl(b + a), so the ratio, by about one ulp of the target:
    solve for a in exact rationals and search the ulps around it.
    """
    from fractions import Fraction

    from dfl.design.zplane import _rel_residual

    gap = round(target / 2.0**-53) * 2.0**-53           # b - a, exactly representable
    a = float((Fraction(gap) / Fraction(target) - Fraction(gap)) / 2)
    for k in range(-300, 301):
        ak = a + k * np.spacing(a)
        b = ak + gap
        if b - ak == gap and _rel_residual(np.array([1.0, -ak]), b) == target:
            return ak, b
    raise AssertionError("no pair found")


def test_a_residual_of_exactly_cancellation_tol_cancels():
    # CANCELLATION_TOL is the largest relative residual that cancels (<=), for den, num and the
    # naming of the elements alike: a linear den whose root is ~1e-9 from the zero, at exactly the tolerance
    from dfl.design.hidden_modes import _cancel_roots

    a, b = _linear_pair_at_residual(CANCELLATION_TOL)
    modes, num, den = _find_cancellations([1.0, -b], [1.0, -a], {}, {})
    assert len(modes) == 1 and modes[0].location == b             # np.roots of a linear num: b exactly
    assert list(num) == [1.0] and list(den) == [1.0]
    assert _describe_roots(b, {"den": [1.0, -a], "other": [1.0, -0.25]}) == ["den"]
    # the numerator's own residual at a root handed in (b is den's root, ~1e-9 from num's)
    modes, _, _ = _cancel_roots([1.0, -a], [1.0, -b], [b], {}, {})
    assert len(modes) == 1 and modes[0].location == b
    # one ulp of gap more (a one ulp lower): above the tolerance, nothing cancels
    a_out = np.nextafter(a, 0.0)
    assert _find_cancellations([1.0, -b], [1.0, -a_out], {}, {})[0] == []
    assert _describe_roots(b, {"den": [1.0, -a_out]}) == []


@pytest.mark.parametrize("x, b", [(1e-3, 5e-10), (-2e-3, 9e-10), (0.01, 8e-10)])
def test_a_pair_close_to_the_real_axis_cancels_as_one_quadratic(x, b):
    # a common pair x +- jb with b within the band of earlier versions that took a root as real
    # (|imag| <= 1e-9 max(1, |z|)); b^2 is still resolved in x^2 + b^2 (relative 2.5e-13..6.4e-15).
    # Both members cancel and the reduced loop is the exact quotient. Taken as the real root x, the
    # derivative of den vanishes there (distance 0.6 > 1e-6): nothing cancelled; where it passed, one
    # factor (z - x) came off each side and the pair's other member stayed (its conjugate is skipped)
    from dfl.design.hidden_modes import _cancel_roots

    pair = [1.0, -2.0 * x, x * x + b * b]
    num = np.polymul(pair, [1.0, -0.3])
    den = np.polymul(pair, np.poly([0.2, 0.7]))
    modes, rnum, rden = _cancel_roots(num, den, [complex(x, b), complex(x, -b), 0.3], {}, {})
    assert sorted((m.location for m in modes), key=lambda z: z.imag) == [complex(x, -b), complex(x, b)]
    np.testing.assert_allclose(rnum, [1.0, -0.3], rtol=1e-13, atol=1e-14)
    np.testing.assert_allclose(rden, np.poly([0.2, 0.7]), rtol=1e-13, atol=1e-14)
    # the same through np.roots, which resolves this pair as complex with |imag| within 1e-9
    modes, rnum, rden = _find_cancellations(num, den, {}, {})
    assert len(modes) == 2 and all(abs(m.location - x) < 2 * b for m in modes)
    np.testing.assert_allclose(rnum, [1.0, -0.3], rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(rden, np.poly([0.2, 0.7]), rtol=1e-12, atol=1e-14)


def test_a_complex_pair_is_not_divided_out_of_a_linear_side():
    # a pair x +- 1e-12 j handed in against a linear den (or num) z - x: residual and distance pass
    # (the pair is 1e-12 from x; the other side has roots x and x + 1e-7, so its Newton bound at the
    # pair is ~2e-12), but a quadratic factor cannot come out of a first-degree polynomial: nothing
    # cancels and both sides stay as given
    from dfl.design.hidden_modes import _cancel_roots

    x, b = 0.5, 1e-12
    near = np.poly([x, x + 1e-7, 0.2])
    for num, den in ((near, [1.0, -x]), ([1.0, -x], near)):
        modes, rnum, rden = _cancel_roots(num, den, [complex(x, b), complex(x, -b)], {}, {})
        assert modes == []
        np.testing.assert_array_equal(rnum, num)
        np.testing.assert_array_equal(rden, den)


def test_the_alternating_sign_text_is_for_modes_strictly_within_1e_6_of_minus_one():
    # a pair -1 +- 1e-6 j handed in: |z0 + 1| is exactly 1e-6 (z0 + 1 = 1e-6 j), on the circle
    # (|z0| - 1 = 5e-13): the text is for modes closer than 1e-6
    from dfl.design.hidden_modes import _cancel_roots

    z0 = complex(-1.0, 1e-6)
    assert abs(z0 + 1) == 1e-6
    pair = [1.0, 2.0, abs(z0) ** 2]
    modes, _, _ = _cancel_roots(np.polymul(pair, [1.0, -0.3]), np.polymul(pair, np.poly([0.2, 0.6])),
                                [z0, z0.conjugate(), 0.3], {}, {})
    assert len(modes) == 2 and all(m.kind == "on unit circle" for m in modes)
    assert not any("alternating sign" in m.description for m in modes)



@pytest.mark.parametrize("x, other", [(0.01792766530686518, 0.57933146), (0.00882475008138961, 0.50689308)])
def test_a_double_zero_that_np_roots_gives_as_a_near_real_pair_cancels_a_single_pole_once(x, other):
    # num = (z - x)^2 (z - other), den = (z - x)(z - 0.2)(z + 0.7): one common root x. np.roots gives
    # num's double root as x +- jb with b = 4.3e-10, 1.4e-10 (<= 1e-9); den holds one root there, not
    # the pair (den(x + jb) ~ jb den'(x) passes a residual test at b ~ 1e-10, but the quadratic leaves a
    # remainder ~ den'(x)). One factor z - x comes off each side: the reduced loop is
    # (z - x)(z - other) / ((z - 0.2)(z + 0.7)), as for the double root handed in as a pair 1e-10 apart
    from dfl.design.hidden_modes import _cancel_roots

    num, den = np.poly([x, x, other]), np.poly([x, 0.2, -0.7])
    r = np.roots(num)
    assert 0 < np.max(np.abs(r.imag)) <= 1e-9
    for zeros in ([complex(x, 1e-10), complex(x, -1e-10), other], list(r)):
        modes, rnum, rden = _cancel_roots(num, den, zeros, {}, {})
        assert len(modes) == 1 and abs(modes[0].location - x) <= 1e-9 and modes[0].location.imag == 0
        np.testing.assert_allclose(rden, np.poly([0.2, -0.7]), rtol=1e-9, atol=1e-12)
        # num's other root x, as the double root's split leaves it (sqrt of the rounding: ~1e-8)
        np.testing.assert_allclose(np.sort(np.roots(rnum).real), np.sort([x, other]), rtol=0, atol=2e-8)


def test_a_pair_that_den_holds_one_root_of_does_not_come_off_as_a_quadratic():
    # num's double root -0.5 comes out of np.roots as -0.5 +- 2.9e-9 j; den = (z + 0.5)(z - 0.2)(z + 0.7)
    # passes the residual (8e-10) and distance tests there, but holds one root, not the pair: the quadratic
    # would leave den = z (its roots 0.2 and -0.7 lost in the discarded remainder). Nothing comes off
    num, den = np.poly([-0.5, -0.5, 0.3]), np.poly([-0.5, 0.2, -0.7])
    assert 1e-9 < np.max(np.abs(np.roots(num).imag)) < 1e-8
    modes, rnum, rden = _find_cancellations(num, den, {}, {})
    assert modes == []
    np.testing.assert_array_equal(rnum, num)
    np.testing.assert_array_equal(rden, den)


@pytest.mark.parametrize("x, b, cancels", [(0.5, 0.9e-9, True), (0.5, 1.5e-9, False),
                                           (3.0, 2.0e-9, True), (3.0, 3.5e-9, False)])
def test_a_near_real_pair_is_tried_as_a_double_real_root_only_within_near_real(x, b, cancels):
    # num = (z - x)^2 (z - 0.3) with its double root handed in as the pair x +- jb, den = (z - x)(z - 0.2)
    # (z + 0.7): den holds one root x, not the pair, so the pair itself does not come off. Within
    # NEAR_REAL max(1, |x|) of the axis (1e-9 at |x| = 0.5, 3e-9 at |x| = 3) the pair is num's double root
    # to rounding and one factor z - x cancels; beyond it the pair is a complex pair and nothing cancels
    from dfl.design.hidden_modes import NEAR_REAL, _cancel_roots

    assert (b <= NEAR_REAL * max(1.0, x)) == cancels
    num, den = np.poly([x, x, 0.3]), np.poly([x, 0.2, -0.7])
    modes, rnum, rden = _cancel_roots(num, den, [complex(x, b), complex(x, -b), 0.3], {}, {})
    if cancels:
        assert [m.location for m in modes] == [complex(x, 0.0)]
        np.testing.assert_allclose(rnum, np.poly([x, 0.3]), rtol=1e-13, atol=1e-14)
        np.testing.assert_allclose(rden, np.poly([0.2, -0.7]), rtol=1e-13, atol=1e-14)
    else:
        assert modes == []
        np.testing.assert_array_equal(rnum, num)
        np.testing.assert_array_equal(rden, den)


@pytest.mark.parametrize("scale_num, scale_den", [(1e6, 1e3), (1e-6, 1e-3), (1e6, 1e-6)])
def test_a_common_pair_cancels_whatever_the_scale_of_num_and_den(scale_num, scale_den):
    # a loop's transfer function is the same with num and den scaled: the pair's cancellation (residual,
    # distance and the quadratic's remainder, each relative to the polynomial's size) must not depend on it
    from dfl.design.hidden_modes import _cancel_roots

    z0 = 0.8 * np.exp(0.7j)
    pair = [1.0, -2.0 * z0.real, abs(z0) ** 2]
    num = scale_num * np.polymul(pair, [1.0, -0.3])
    den = scale_den * np.polymul(pair, np.poly([0.2, 0.7]))
    # the roots as np.roots computes them: the pair's quadratic then differs from num's and den's
    # factor by rounding, and the remainder of the division is that rounding times the scale
    modes, rnum, rden = _cancel_roots(num, den, np.roots(num), {}, {})
    assert len(modes) == 2 and all(abs(m.location - z) < 1e-14 for m, z in
                                   zip(sorted(modes, key=lambda m: m.location.imag), (z0.conjugate(), z0)))
    np.testing.assert_allclose(rnum, scale_num * np.array([1.0, -0.3]), rtol=1e-13)
    np.testing.assert_allclose(rden, scale_den * np.poly([0.2, 0.7]), rtol=1e-13)
