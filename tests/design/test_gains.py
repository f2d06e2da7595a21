"""Step 1: outer-loop gains (docs/method.md §2)."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import control

from dfl.design import (OuterLoopGains, gains_direct, gains_from_natural_frequency, lqr_double_integrator_closed_form,
                        lqr_gains)


def test_paper_default_gives_printed_K():
    g = lqr_gains()
    assert g.n_joints == 6
    # printed digits of the paper / docs/method.md: K = [1000, 44.72]
    np.testing.assert_array_equal(np.round(g.Kp, 2), 1000.0)
    np.testing.assert_array_equal(np.round(g.Kd, 2), 44.72)
    # and the exact values sqrt(1e6) and sqrt(2000); control.lqr is accurate to ~1e-12 here
    np.testing.assert_allclose(g.Kp, 1000.0, rtol=1e-12)
    np.testing.assert_allclose(g.Kd, np.sqrt(2000.0), rtol=1e-12)


def test_paper_printed_weights_are_a_typo():
    # Q = 10000, R = 100 as printed give q1/rho = 100 -> K = [10, 4.47], not the stated [1000, 44.7]
    g = lqr_gains(q1=10000.0, rho=100.0, n_joints=6)
    np.testing.assert_allclose(g.Kp, 10.0, rtol=1e-12)
    np.testing.assert_allclose(np.round(g.Kd, 2), 4.47)


@settings(max_examples=150, deadline=None)
@given(
    lq1=st.floats(-3, 8),
    lq2=st.floats(-3, 6),
    zero_q2=st.booleans(),
    lrho=st.floats(-3, 3),
)
def test_closed_form_matches_control_lqr(lq1, lq2, zero_q2, lrho):
    q1, rho = 10.0**lq1, 10.0**lrho
    q2 = 0.0 if zero_q2 else 10.0**lq2
    g = lqr_gains(q1, rho, n_joints=1, q2=q2)
    kp, kd = lqr_double_integrator_closed_form(q1, q2, rho)
    # lqr_gains is the closed form; python-control's Schur-method Riccati solver is the
    # independent computation. It is backward stable; over these weight ranges its relative
    # error stays below ~1e-11 (checked), so 1e-10 catches any formula slip.
    K, _, _ = control.lqr(np.array([[0.0, 1.0], [0.0, 0.0]]), np.array([[0.0], [1.0]]), np.diag([q1, q2]),
                          np.array([[rho]]))
    K = np.asarray(K, dtype=float).ravel()
    np.testing.assert_allclose(g.Kp, K[0], rtol=1e-10)
    np.testing.assert_allclose(g.Kd, K[1], rtol=1e-10)
    np.testing.assert_array_equal(g.Kp, kp)
    np.testing.assert_array_equal(g.Kd, kd)


def test_lqr_closed_loop_is_the_pd_error_dynamics():
    g = lqr_gains(q1=4e4, rho=2.0, n_joints=1, q2=3.0)
    A = np.array([[0.0, 1.0], [-g.Kp[0], -g.Kd[0]]])
    _, _, E = control.lqr(np.array([[0, 1], [0, 0]]), np.array([[0], [1]]), np.diag([4e4, 3.0]), 2.0)
    np.testing.assert_allclose(np.sort_complex(np.linalg.eigvals(A)), np.sort_complex(E), rtol=1e-10)


def test_per_joint_weights():
    q1 = np.array([1e6, 4e6, 1e4])
    g = lqr_gains(q1=q1, rho=1.0, n_joints=3)
    np.testing.assert_allclose(g.Kp, np.sqrt(q1), rtol=1e-12)
    np.testing.assert_allclose(g.Kd, np.sqrt(2 * np.sqrt(q1)), rtol=1e-12)


def test_natural_frequency_and_direct():
    g = gains_from_natural_frequency(wn=np.sqrt(1000.0), zeta=1 / np.sqrt(2), n_joints=2)
    np.testing.assert_allclose(g.Kp, 1000.0, rtol=1e-14)
    np.testing.assert_allclose(g.Kd, np.sqrt(2000.0), rtol=1e-14)
    np.testing.assert_allclose(g.natural_frequency, np.sqrt(1000.0), rtol=1e-14)
    np.testing.assert_allclose(g.damping, 1 / np.sqrt(2), rtol=1e-14)
    d = gains_direct([1.0, 2.0], 3.0, n_joints=2)
    np.testing.assert_array_equal(d.Kp, [1.0, 2.0])
    np.testing.assert_array_equal(d.Kd, [3.0, 3.0])
    K = d.as_matrix()
    assert K.shape == (2, 4)
    np.testing.assert_array_equal(K, [[1, 0, 3, 0], [0, 2, 0, 3]])


def test_gains_are_immutable():
    g = lqr_gains(n_joints=2)
    with pytest.raises(ValueError):
        g.Kp[0] = 1.0  # read-only array
    with pytest.raises(AttributeError):
        g.Kp = np.ones(2)


@pytest.mark.parametrize(
    "kwargs, match",
    [
        (dict(rho=0.0), "rho must be a finite number > 0"),
        (dict(rho=-1.0), "rho"),
        (dict(q1=-1.0), r"q1 must be a finite number > 0 .*positive semidefinite"),
        (dict(q1=0.0), r"q1 .*stabilizing"),
        (dict(q2=-1e-3), r"q2 must be a finite number >= 0 .*positive semidefinite"),
        (dict(q1=float("nan")), "q1"),
        (dict(rho=float("inf")), "rho"),
        (dict(q1=[1.0, 2.0]), r"q1 must be a scalar or an array of shape \(6,\)"),
        (dict(n_joints=0), "n_joints must be an integer >= 1"),
        (dict(n_joints=2.5), "n_joints"),
    ],
)
def test_lqr_bad_input(kwargs, match):
    with pytest.raises(ValueError, match=match):
        lqr_gains(**kwargs)


@pytest.mark.parametrize(
    "call, match",
    [
        (lambda: gains_from_natural_frequency(-1.0, 0.7), "wn must be a finite number > 0"),
        (lambda: gains_from_natural_frequency(10.0, 0.0), "zeta must be a finite number > 0"),
        (lambda: gains_direct(0.0, 1.0), "Kp must be a finite number > 0"),
        (lambda: gains_direct(1.0, float("nan")), "Kd must be a finite number > 0"),
        (lambda: OuterLoopGains([1.0, -2.0], [1.0, 1.0]), "Kp must be finite numbers > 0"),
        (lambda: OuterLoopGains([1.0, 2.0], [1.0]), "Kd must have the same shape as Kp"),
    ],
)
def test_other_constructors_bad_input(call, match):
    with pytest.raises(ValueError, match=match):
        call()


@pytest.mark.parametrize("kp, kd, match", [
    ([], [], r"Kp must be a 1-D array of shape \(n,\) with n >= 1, got shape \(0,\)"),
    ([[1.0, 2.0]], [[1.0, 2.0]], r"Kp must be a 1-D array .*got shape \(1, 2\)"),
    (np.ones((2, 2)), np.ones((2, 2)), r"Kp must be a 1-D array .*got shape \(2, 2\)"),
    ([1.0, 2.0], [[1.0, 2.0]], r"Kd must have the same shape as Kp \(2,\), got \(1, 2\)"),
    ("stiff", "soft", "Kp and Kd must be arrays of finite numbers > 0, one per joint"),
    ([1.0, None], [1.0, 1.0], "Kp must be finite numbers > 0, got .*nan"),  # None -> nan
    ([1.0, 1.0], [1.0, float("inf")], "Kd must be finite numbers > 0, got .*inf"),
    ([1.0, 1.0], [0.0, 1.0], "Kd must be finite numbers > 0, got 0"),
])
def test_outer_loop_gains_reject_empty_2d_and_non_numeric(kp, kd, match):
    with pytest.raises(ValueError, match=match):
        OuterLoopGains(kp, kd)


def test_outer_loop_gains_scalar_is_one_joint_and_derived_quantities():
    g = OuterLoopGains(1000.0, np.sqrt(2000.0))
    assert g.n_joints == 1 and g.Kp.shape == (1,)
    # wn = sqrt(Kp), zeta = Kd/(2 sqrt(Kp)) = sqrt(2000)/(2 sqrt(1000)) = 1/sqrt(2)
    assert g.natural_frequency[0] == pytest.approx(np.sqrt(1000.0), rel=1e-15)
    assert g.damping[0] == pytest.approx(1 / np.sqrt(2), rel=1e-15)
    np.testing.assert_array_equal(OuterLoopGains([1.0, 4.0], [2.0, 3.0]).as_matrix(),
                                  [[1, 0, 2, 0], [0, 4, 0, 3]])


def test_per_joint_input_that_is_not_numeric_names_the_quantity():
    with pytest.raises(ValueError, match=r"q1 must be a finite number > 0 .*scalar or one per joint, got 'x'"):
        lqr_gains(q1="x")
    with pytest.raises(ValueError, match=r"wn must be a finite number > 0.*got \[1.0, 'a'\]"):
        gains_from_natural_frequency([1.0, "a"], 0.7, n_joints=2)


@pytest.mark.parametrize("joint", [-1, 2, 2.0, True])
def test_controller_tf_joint_range(joint):
    g = gains_direct([1.0, 4.0], [2.0, 3.0], n_joints=2)
    with pytest.raises(ValueError, match=r"joint must be an integer in \[0, 1\]"):
        g.controller_tf(joint)


def test_controller_tf_is_kd_s_plus_kp_of_that_joint():
    g = gains_direct([1.0, 4.0], [2.0, 3.0], n_joints=2)
    tf = g.controller_tf(1)
    np.testing.assert_array_equal(np.ravel(tf.num[0][0]), [3.0, 4.0])
    np.testing.assert_array_equal(np.ravel(tf.den[0][0]), [1.0])


# ------------------------------------------------ the upper bounds, exactly at and just past them
def test_largest_gains_are_accepted_and_the_next_float_is_not():
    from dfl.design.gains import MAX_KD, MAX_KP, MAX_WN

    assert (MAX_KP, MAX_KD, MAX_WN) == (1e12, 1e7, 1e6) and MAX_WN**2 == MAX_KP
    g = gains_direct(MAX_KP, MAX_KD, n_joints=2)  # at the bound: accepted
    np.testing.assert_array_equal(g.Kp, [1e12, 1e12])
    with pytest.raises(ValueError, match=r"Kp must be at most 1e\+12 1/s\^2"):
        gains_direct(np.nextafter(MAX_KP, np.inf), 1.0)
    with pytest.raises(ValueError, match=r"Kd must be at most 1e\+07 1/s"):
        gains_direct(1.0, np.nextafter(MAX_KD, np.inf))
    # the message shows the first joint beyond the bound, not one at it or a later one
    with pytest.raises(ValueError, match=r"got 3e\+12$"):
        gains_direct([1e12, 3e12, 4e12], 1.0, n_joints=3)
    with pytest.raises(ValueError, match=r"got 2e\+12$"):
        gains_direct([2e12, 5e12], 1.0, n_joints=2)


def test_natural_frequency_at_its_bounds():
    # wn = 1e6 rad/s and zeta = 5: Kp = 1e12, Kd = 2 * 5 * 1e6 = 1e7, both exactly at the bounds
    g = gains_from_natural_frequency(1e6, 5.0, n_joints=1)
    assert g.Kp[0] == 1e12 and g.Kd[0] == 1e7
    with pytest.raises(ValueError, match=r"Kd = 2 zeta wn = 1e\+07 1/s, above"):
        gains_from_natural_frequency(1e6, np.nextafter(5.0, np.inf), n_joints=1)


def test_lqr_gains_exactly_at_the_bounds():
    # q1/rho = 1e24: Kp = sqrt(1e24) = 1e12 exactly (in floating point too)
    assert np.sqrt(1e24) == 1e12
    g = lqr_gains(q1=1e24, rho=1.0, n_joints=1)
    assert g.Kp[0] == pytest.approx(1e12, rel=1e-6)
    with pytest.raises(ValueError, match="the gains must be at most"):
        lqr_gains(q1=np.nextafter(1e24, np.inf) * 1.0000001, rho=1.0, n_joints=1)
    # q1 = rho = 1, q2 = 1e14 - 2: Kd = sqrt(2 * 1 + 1e14 - 2) = 1e7 exactly
    assert np.sqrt(2.0 + (1e14 - 2.0)) == 1e7
    g = lqr_gains(q1=1.0, rho=1.0, q2=1e14 - 2.0, n_joints=1)
    assert g.Kd[0] == pytest.approx(1e7, rel=1e-6) and g.Kp[0] == pytest.approx(1.0, rel=1e-6)
    with pytest.raises(ValueError, match="the gains must be at most"):
        lqr_gains(q1=1.0, rho=1.0, q2=1e14, n_joints=1)


def test_controller_tf_default_is_the_first_joint():
    g = gains_direct([1.0, 4.0], [2.0, 3.0], n_joints=2)
    np.testing.assert_array_equal(np.ravel(g.controller_tf().num[0][0]), [2.0, 1.0])
