"""Closed-loop frequency response and bandwidth (docs/method.md §3)."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import control

from dfl.design import (HALF_POWER_DB, bandwidth, closed_loop_frequency_response, closed_loop_tf, gains_direct,
                        gains_from_natural_frequency, lqr_gains)


def _T(kp, kd, w):
    s = 1j * w
    return (kd * s + kp) / (s * s + kd * s + kp)


def test_paper_bandwidth():
    g = lqr_gains()
    wb = bandwidth(g)
    assert wb.shape == (6,)
    # default: the literal -3 dB (python-control's convention), 65.008 rad/s, the "65.0" of
    # docs/method.md and the issue; exact half power |T| = 1/sqrt(2) is 65.085 rad/s; the paper
    # reads "about 64.9" off its plot.
    assert round(float(wb[0]), 1) == 65.0
    np.testing.assert_allclose(np.abs(_T(1000.0, np.sqrt(2000.0), wb[0])), 10 ** (-3 / 20), rtol=1e-13)
    half = bandwidth(g, dbdrop=None)
    assert round(float(half[0]), 2) == 65.09
    np.testing.assert_allclose(np.abs(_T(1000.0, np.sqrt(2000.0), half[0])), 1 / np.sqrt(2), rtol=1e-13)


def test_bandwidth_against_dense_sweep():
    g = lqr_gains(n_joints=1)
    w = np.linspace(1.0, 200.0, 2_000_001)  # spacing 1e-4 rad/s
    mag = np.abs(_T(g.Kp[0], g.Kd[0], w))
    for drop, level in ((None, 1 / np.sqrt(2)), (-3.0, 10 ** (-3 / 20))):
        below = np.flatnonzero(mag < level)[0]  # first grid point under the level
        # the exact crossing lies between the last grid point above and the first below
        assert w[below - 1] <= bandwidth(g, drop)[0] <= w[below]


@settings(max_examples=60, deadline=None)
@given(wn=st.floats(0.1, 2000.0), zeta=st.floats(0.05, 5.0), drop=st.sampled_from([None, -1.0, -3.0, -6.0, -20.0]))
def test_bandwidth_is_the_unique_crossing(wn, zeta, drop):
    g = gains_from_natural_frequency(wn, zeta, n_joints=1)
    wb = float(bandwidth(g, drop)[0])
    level = 1 / np.sqrt(2) if drop is None else 10 ** (drop / 20)
    kp, kd = g.Kp[0], g.Kd[0]
    # exact: |T(j wb)| equals the level (quadratic solved in closed form, no cancellation)
    np.testing.assert_allclose(abs(_T(kp, kd, wb)), level, rtol=1e-12)
    # sweep: |T| stays above the level before wb and below it after (unique crossing)
    w = wb * np.logspace(-4, 4, 4001)
    m = np.abs(_T(kp, kd, w))
    assert np.all(m[w < wb * (1 - 1e-9)] > level) and np.all(m[w > wb * (1 + 1e-9)] < level)


@settings(max_examples=40, deadline=None)
@given(wn=st.floats(0.1, 2000.0), zeta=st.floats(0.05, 5.0))
def test_bandwidth_matches_control_bandwidth(wn, zeta):
    g = gains_from_natural_frequency(wn, zeta, n_joints=1)
    # control.bandwidth uses dbdrop = -3 dB and a numerical root find (observed rel. error < 1e-11)
    np.testing.assert_allclose(bandwidth(g, dbdrop=-3.0)[0], control.bandwidth(closed_loop_tf(g)), rtol=1e-9)


def test_frequency_response_shapes_and_values():
    g = gains_direct([1000.0, 400.0], [44.72, 30.0], n_joints=2)
    w = np.logspace(0, 3, 50)
    fr = closed_loop_frequency_response(g, w)
    assert fr.magnitude.shape == (2, 50) and fr.phase.shape == (2, 50)
    for j in range(2):
        T = _T(g.Kp[j], g.Kd[j], w)
        np.testing.assert_allclose(fr.magnitude[j], np.abs(T), rtol=1e-12)
        np.testing.assert_allclose(fr.phase[j], np.unwrap(np.angle(T)), atol=1e-12)
    np.testing.assert_allclose(fr.magnitude_db, 20 * np.log10(fr.magnitude))
    wb = bandwidth(g)
    at = closed_loop_frequency_response(g, wb[:1])
    np.testing.assert_allclose(at.magnitude_db[0, 0], -3.0, atol=1e-11)
    half = closed_loop_frequency_response(g, bandwidth(g, None)[:1])
    np.testing.assert_allclose(half.magnitude_db[0, 0], HALF_POWER_DB, atol=1e-11)


@pytest.mark.parametrize("omega", [[-1.0, 2.0], [0.0], [], [np.nan]])
def test_bad_omega(omega):
    with pytest.raises(ValueError, match="omega must be"):
        closed_loop_frequency_response(lqr_gains(n_joints=1), omega)


@pytest.mark.parametrize("drop", [0.0, 3.0, float("nan"), "x"])
def test_bad_dbdrop(drop):
    with pytest.raises(ValueError, match="dbdrop must be a finite number < 0 dB"):
        bandwidth(lqr_gains(n_joints=1), drop)


def test_bad_gains_type():
    with pytest.raises(ValueError, match="gains must be an OuterLoopGains"):
        bandwidth((1000.0, 44.7))


def test_results_are_read_only():
    from dfl.design import bandwidth, closed_loop_frequency_response, lqr_gains

    g = lqr_gains(n_joints=2)
    assert not bandwidth(g).flags.writeable
    r = closed_loop_frequency_response(g, [1.0, 10.0])
    assert not r.omega.flags.writeable and not r.magnitude.flags.writeable and not r.phase.flags.writeable


def test_frequency_response_is_frozen_and_compares_by_identity():
    import dataclasses

    g = lqr_gains(n_joints=1)
    r1 = closed_loop_frequency_response(g, [1.0, 10.0])
    r2 = closed_loop_frequency_response(g, [1.0, 10.0])
    with pytest.raises(dataclasses.FrozenInstanceError):
        r1.omega = np.ones(2)
    # eq=False: equal arrays do not make equal results (no ambiguous array comparison), and each is
    # hashable by identity
    assert r1 == r1 and r1 != r2 and len({r1, r2}) == 2


def test_frequency_response_is_python_controls_to_the_last_bit():
    # evaluated without python-control: the same numbers as control.frequency_response
    w = np.logspace(-1, 4, 400)
    for g in (lqr_gains(n_joints=2), gains_direct([1000.0, 5.0, 0.3], [44.72, 3.0, 20.0], n_joints=3)):
        fr = closed_loop_frequency_response(g, w)
        for j in range(g.n_joints):
            ref = control.frequency_response(closed_loop_tf(g, j), w)
            assert np.array_equal(fr.magnitude[j], np.asarray(ref.magnitude).reshape(-1)), j
            assert np.array_equal(fr.phase[j], np.asarray(ref.phase).reshape(-1)), j
