"""analyze_loop and its verdict on loops built by hand (dfl.design.stability)."""

import dataclasses

import numpy as np
import pytest

from dfl.design import analyze_loop, discretize_pd, lqr_gains, zoh_double_integrator
from dfl.design.discretize import DiscreteController
from dfl.design.stability import _verdict


def _ctrl(num, den, Ts=0.01):
    return DiscreteController(num=[num], den=[den], Ts=Ts, method="tustin")


def test_loop_analyses_are_frozen_and_compare_by_identity():
    c = discretize_pd(lqr_gains(), 0.01, "tustin")
    a, b = analyze_loop(c), analyze_loop(c)
    with pytest.raises(dataclasses.FrozenInstanceError):
        a.verdict = "stable"  # type: ignore[misc]
    assert a != b and a == a and len({a, b}) == 2  # eq=False: array fields, identity semantics


def test_the_characteristic_polynomial_is_monic_exactly():
    # DiscreteController accepts den[0] within 1e-14 of 1: D(z) = (6 z - 4)/((1 + 8e-15) z - 0.5);
    # char = (den_D den_G + num_D num_G) / den_D[0], leading coefficient exactly 1
    Ts, lead = 0.01, 1.0 + 8e-15
    a = analyze_loop(_ctrl([6.0, -4.0], [lead, -0.5], Ts))
    num_g, den_g = zoh_double_integrator(Ts)
    char = np.polyadd(np.polymul([lead, -0.5], den_g), np.polymul([6.0, -4.0], num_g))
    np.testing.assert_allclose(a.char_poly, char / lead, rtol=1e-15, atol=1e-17)
    assert a.char_poly[0] == 1.0 and a.reduced_char_poly[0] == 1.0 and a.jury.poly[0] == 1.0
    np.testing.assert_allclose(a.reduced_char_poly, a.char_poly, rtol=1e-15)  # nothing cancels


def test_a_first_order_reduced_loop_gets_its_own_jury_test():
    # D(z) = (z - 1)/(z + 1): its zero cancels a plant pole at 1 and its pole the ZOH zero at -1;
    # the reduced loop h/(z - 1) has the characteristic polynomial z - 1 + h (h = Ts^2/2)
    Ts = 0.01
    a = analyze_loop(_ctrl([1.0, -1.0], [1.0, 1.0], Ts))
    h = 0.5 * Ts * Ts
    assert sorted(m.location.real for m in a.hidden_modes) == [-1.0, 1.0]
    np.testing.assert_allclose(a.reduced_char_poly, [1.0, -1.0 + h], rtol=1e-15)
    np.testing.assert_array_equal(a.reduced_jury.poly, a.reduced_char_poly)
    assert a.reduced_jury_stable and len(a.reduced_jury.conditions) == 3
    assert not a.jury_stable  # the full loop keeps both modes on the circle
    np.testing.assert_allclose(a.reduced_poles, [1.0 - h], rtol=1e-15)


def test_reduced_max_pole_magnitude_of_no_poles_is_zero():
    a = analyze_loop(discretize_pd(lqr_gains(), 0.01, "backward"))
    assert dataclasses.replace(a, reduced_poles=np.empty(0, complex)).reduced_max_pole_magnitude == 0.0


def test_two_poles_on_the_circle_closer_than_1e_6_are_a_repeated_pole():
    # e^{+-0.5j} and e^{+-(0.5 + d)j}: 1e-6 apart they count as one repeated pole (unstable),
    # 1.5e-6 apart as two simple poles (marginally stable)
    def poles(d):
        th = np.array([0.5, -0.5, 0.5 + d, -0.5 - d])
        return np.exp(1j * th)

    ok, marg, text = _verdict(poles(1.5e-6), False, ())
    assert (ok, marg) == (False, True) and text.count("pole on the unit circle") == 2
    ok, marg, text = _verdict(poles(0.9e-6), False, ())
    assert (ok, marg) == (False, False) and text.startswith("unstable (repeated pole on the unit circle")


@pytest.mark.parametrize("poles, verdict", [
    ([1.0, 0.5], "marginally stable (pole on the unit circle at z = 1)"),
    ([1.5, 0.5], "unstable (pole at z = 1.5, |z| = 1.5)"),
    ([0.999, 0.5], "asymptotically stable"),
])
def test_a_passed_jury_test_is_trusted_only_with_every_computed_pole_inside(poles, verdict):
    # the Jury test and np.roots answer from the same polynomial; should they disagree (a pole
    # computed on or outside the circle), the poles decide: no "asymptotically stable" then
    ok, marg, text = _verdict(np.array(poles, dtype=complex), True, ())
    assert text == verdict and ok is (verdict == "asymptotically stable")
    assert marg is verdict.startswith("marginally")
