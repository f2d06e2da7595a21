"""The polynomial helpers of the stability analysis (dfl.design.zplane), on hand-computed values."""

import numpy as np
import pytest

from dfl.design.stability import _verdict
from dfl.design.zplane import UNIT_CIRCLE_TOL, _clean, _fmt_z, _root_distance, _roots, _trim


def test_trim_keeps_one_coefficient_of_a_zero_polynomial():
    np.testing.assert_array_equal(_trim([0.0, 0.0, 0.0]), [0.0])
    np.testing.assert_array_equal(_trim([0.0, 2.0, 0.0]), [2.0, 0.0])


def test_clean_threshold_is_inclusive_and_relative():
    # 1e-13 * max|p| = 1e-13 exactly: zeroed; 1.5e-13 of the largest is information, kept
    np.testing.assert_array_equal(_clean([1.0, 1e-13, 1.0]), [1.0, 0.0, 1.0])
    np.testing.assert_array_equal(_clean([1.0, 1.5e-13, 1.0]), [1.0, 1.5e-13, 1.0])
    np.testing.assert_array_equal(_clean([2.0, -3e-13, 1.0]), [2.0, -3e-13, 1.0])  # 3e-13 > 2e-13


def test_root_distance_is_n_newton_steps():
    # p = (z - 1)(z - 3) = z^2 - 4 z + 3 at z = 0: |p| = 3, |p'| = 4, n = 2 -> 1.5 (the root 1 is 1 away)
    assert _root_distance(np.array([1.0, -4.0, 3.0]), 0.0) == pytest.approx(1.5, rel=1e-15)
    # p = z - 2 at z = 0.5: one Newton step is exact
    assert _root_distance(np.array([1.0, -2.0]), 0.5) == pytest.approx(1.5, rel=1e-15)
    assert _root_distance(np.array([1.0, -2.0]), 2.0) == 0.0
    # p = z^2 + 1 at z = 0: p' = 0 there, no bound (and no division by zero)
    assert _root_distance(np.array([1.0, 0.0, 1.0]), 0.0) == np.inf


@pytest.mark.parametrize("z, text", [(0.5 + 1e-12j, "0.5"),          # |imag| = 1e-12 max(1, |z|): real
                                     (0.5 + 1.5e-12j, "0.5 + 1.5e-12j"),
                                     (3.0 + 2e-12j, "3"),              # the tolerance grows with |z|
                                     (3.0 - 4e-12j, "3 - 4e-12j")])
def test_fmt_z_calls_real_what_is_within_1e_12_relative(z, text):
    assert _fmt_z(z) == text


def test_roots_of_constants_and_of_a_linear_polynomial():
    assert _roots([3.0]).size == 0 and _roots([0.0, 0.0, 2.0]).size == 0
    r = _roots([2.0, -1.0])
    assert r.dtype == complex and r.tolist() == [0.5 + 0j]
    np.testing.assert_allclose(np.sort_complex(_roots([0.0, 1.0, 0.0, 0.25])), [-0.5j, 0.5j], atol=1e-15)


def test_unit_circle_tolerance_separates_on_from_outside():
    # the documented 1e-8: a pole 5e-9 outside is on the circle (marginally stable), 1.5e-8 outside is not
    assert UNIT_CIRCLE_TOL == 1e-8
    on = _verdict(np.array([1.0 + 5e-9 + 0j, 0.5 + 0j]), False, ())
    out = _verdict(np.array([1.0 + 1.5e-8 + 0j, 0.5 + 0j]), False, ())
    assert on[:2] == (False, True) and on[2].startswith("marginally stable (pole on the unit circle")
    assert out[:2] == (False, False) and out[2].startswith("unstable (pole at z = 1")
