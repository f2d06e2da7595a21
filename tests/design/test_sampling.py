"""Step 2: sampling period from the bandwidth (docs/method.md §3)."""

import numpy as np
import pytest

from dfl.design import bandwidth, check_sampling_period, choose_sampling, lqr_gains


@pytest.fixture(scope="module")
def wb():
    return bandwidth(lqr_gains())


def test_paper_range_and_warning(wb):
    sc = choose_sampling(wb, (10, 20), Ts=0.01)
    assert sc.Ts_range_s.shape == (6, 2) and sc.omega_s_range.shape == (6, 2)
    # printed digits: Ts = 0.0048 .. 0.0097 s (paper eq. 24)
    np.testing.assert_array_equal(np.round(sc.Ts_range_s, 4), [[0.0048, 0.0097]] * 6)
    np.testing.assert_allclose(sc.Ts_range_s[0], [2 * np.pi / (20 * wb[0]), 2 * np.pi / (10 * wb[0])], rtol=1e-15)
    np.testing.assert_allclose(sc.omega_s_range[0], [10 * wb[0], 20 * wb[0]], rtol=1e-15)
    assert sc.Ts_s == 0.01 and sc.Ts_given and not sc.in_range
    assert len(sc.warnings) == 1
    # 0.01 / (2 pi / 650.08) - 1 = 3.46 %
    assert "Ts = 0.01 s is 3.5 % longer than the longest allowed 0.009665 s" in sc.warnings[0]
    assert "factor 10 x bandwidth 65.01 rad/s" in sc.warnings[0]
    np.testing.assert_allclose(sc.sampling_factor, 2 * np.pi / (0.01 * wb), rtol=1e-15)


def test_chosen_period_is_longest_in_every_range(wb):
    sc = choose_sampling(wb)
    assert not sc.Ts_given and sc.in_range and sc.warnings == ()
    np.testing.assert_allclose(sc.Ts_s, 2 * np.pi / (10 * wb[0]), rtol=1e-15)


def test_common_period_for_different_joints():
    sc = choose_sampling([60.0, 80.0, 70.0])
    # longest common: set by the fastest joint, 2 pi/(10*80); it is inside every range
    np.testing.assert_allclose(sc.Ts_s, 2 * np.pi / 800.0, rtol=1e-15)
    np.testing.assert_allclose(sc.Ts_common_range_s, [2 * np.pi / 1200.0, 2 * np.pi / 800.0], rtol=1e-15)
    assert sc.in_range and sc.warnings == ()


def test_no_common_range_is_reported():
    sc = choose_sampling([10.0, 100.0])  # ratio 10 > f_hi/f_lo = 2
    assert sc.Ts_common_range_s[0] > sc.Ts_common_range_s[1]
    np.testing.assert_allclose(sc.Ts_s, 2 * np.pi / 1000.0, rtol=1e-15)
    assert len(sc.warnings) == 1 and "no single Ts" in sc.warnings[0] and "joint 1" in sc.warnings[0]


def test_too_short_period_warns(wb):
    sc = choose_sampling(wb, Ts=0.001)
    assert len(sc.warnings) == 1 and "shorter than the shortest suggested" in sc.warnings[0]
    pct = 100 * (1 - 0.001 / (2 * np.pi / (20 * wb[0])))
    assert f"{pct:.1f} %" in sc.warnings[0]


@pytest.mark.parametrize("Ts", [0.0, -0.01, float("nan"), float("inf"), True, "0.01"])
def test_bad_Ts(wb, Ts):
    with pytest.raises(ValueError, match="Ts must be a finite number > 0 s"):
        choose_sampling(wb, Ts=Ts)
    with pytest.raises(ValueError, match="Ts must be a finite number > 0 s"):
        check_sampling_period(Ts)


@pytest.mark.parametrize("fr", [(20, 10), (1, 20), (10,), (10, float("nan")), "ab"])
def test_bad_factor_range(wb, fr):
    with pytest.raises(ValueError, match="factor_range must be two finite numbers"):
        choose_sampling(wb, fr)


@pytest.mark.parametrize("bw", [[-1.0], [0.0], [], [np.inf]])
def test_bad_bandwidth(bw):
    with pytest.raises(ValueError, match="bandwidth must be finite numbers > 0 rad/s"):
        choose_sampling(bw)


@pytest.mark.parametrize("spread", [0.0, 1.0, 4.0])  # bandwidths equal, or a few ulps apart
@pytest.mark.parametrize("f", [10.0, 12.5])
def test_single_point_range_does_not_warn(f, spread):
    # f_lo == f_hi: each joint's range is the single point 2 pi/(f wb); six joints of (nearly) the same
    # bandwidth share it, so neither the chosen nor the same period imposed may warn
    wb = 65.00793907 * (1 + spread * np.finfo(float).eps * np.arange(6))
    sc = choose_sampling(wb, (f, f))
    assert sc.warnings == () and sc.in_range
    np.testing.assert_allclose(sc.Ts_range_s[:, 0], sc.Ts_range_s[:, 1], rtol=0, atol=0)
    assert sc.Ts_s == pytest.approx(2 * np.pi / (f * 65.00793907), rel=1e-14)
    given = choose_sampling(wb, (f, f), Ts=sc.Ts_s)
    assert given.warnings == () and given.in_range and given.Ts_given
    np.testing.assert_allclose(given.sampling_factor, f, rtol=1e-14)


def test_single_point_range_still_warns_for_really_different_joints():
    sc = choose_sampling([65.0, 65.0 * (1 + 1e-9)], (10.0, 10.0))  # 1e-9 apart: no common point
    assert len(sc.warnings) == 1 and "no single Ts" in sc.warnings[0] and "joint 1" in sc.warnings[0]
    assert sc.Ts_s == pytest.approx(2 * np.pi / (10 * 65.0 * (1 + 1e-9)), rel=1e-15)
    assert not sc.in_range


def test_warning_thresholds_at_the_ends_of_the_range():
    # Ts exactly at either end of the range is inside it; 1e-9 beyond is outside, with the right words
    wb = 50.0
    lo, hi = 2 * np.pi / (20 * wb), 2 * np.pi / (10 * wb)
    for ts in (lo, hi, 0.5 * (lo + hi)):
        assert choose_sampling(wb, Ts=ts).warnings == ()
    slow = choose_sampling(wb, Ts=hi * (1 + 1e-9))
    assert len(slow.warnings) == 1 and "longer than the longest allowed" in slow.warnings[0]
    assert "0.0 % longer" in slow.warnings[0] and "for joint 1" in slow.warnings[0]
    fast = choose_sampling(wb, Ts=lo * (1 - 1e-9))
    assert len(fast.warnings) == 1 and "shorter than the shortest suggested" in fast.warnings[0]
    # the worst joint is named: the slowest-allowed one for "longer", the one with the longest lower end for "shorter"
    sc = choose_sampling([40.0, 80.0, 60.0], Ts=2 * np.pi / (10 * 50.0))
    assert "joints 2, 3" in sc.warnings[0] and "bandwidth 80 rad/s" in sc.warnings[0]
    sc = choose_sampling([40.0, 80.0, 60.0], Ts=2 * np.pi / (20 * 50.0))
    assert "for joint 1:" in sc.warnings[-1] and "bandwidth 40 rad/s" in sc.warnings[-1]  # 60 rad/s: 2 pi/1200 < Ts
    assert choose_sampling([40.0, 40.0], Ts=1.0).warnings[0].count("all 2 joints") == 1


def test_rounding_tolerance_of_the_range_is_1e12_relative():
    # the range ends are computed, so Ts within 1e-12 (relative) of an end counts as on it: 0.5e-12
    # beyond an end is inside, 1.5e-12 beyond is outside -- for in_range and for the warnings alike
    wb = 50.0
    lo, hi = 2 * np.pi / (20 * wb), 2 * np.pi / (10 * wb)
    for ts, inside in ((hi * (1 + 0.5e-12), True), (hi * (1 + 1.5e-12), False),
                       (lo * (1 - 0.5e-12), True), (lo * (1 - 1.5e-12), False)):
        sc = choose_sampling(wb, Ts=ts)
        assert sc.in_range is inside and (sc.warnings == ()) is inside, ts
    # the no-common-range test has the same tolerance
    f = 12.0
    assert choose_sampling([65.0, 65.0 * (1 + 0.5e-12)], (f, f)).warnings == ()
    assert len(choose_sampling([65.0, 65.0 * (1 + 1.5e-12)], (f, f)).warnings) == 1
    # and the "faster than the rule needs" part of that warning names only the joints below their range
    sc = choose_sampling([65.0, 65.0 * (1 + 1.5e-12), 65.0 * (1 + 1.0e-12)], (f, f))  # joint 3: 0.5e-12 off
    assert "joint 1 sampled faster" in sc.warnings[0]


def test_paper_ts_and_the_result_is_read_only():
    from dfl.design import PAPER_TS

    assert PAPER_TS == 0.01  # paper, Section VI
    sc = choose_sampling([65.0, 70.0])
    for a in (sc.factor_range, sc.bandwidth_rad_s, sc.omega_s_range, sc.Ts_range_s, sc.Ts_common_range_s,
              sc.sampling_factor):
        assert not a.flags.writeable
    np.testing.assert_array_equal(sc.factor_range, [10.0, 20.0])  # the default (method.md §3)
    import dataclasses
    with pytest.raises(dataclasses.FrozenInstanceError):
        sc.Ts_s = 1.0


@pytest.mark.parametrize("fr", [(2.0, 10.0), (2.0 + 1e-9, 2.0 + 1e-9), (10.0, 10.0)])
def test_factor_range_ends(fr):
    if fr[0] == 2.0:
        with pytest.raises(ValueError, match="factor_range"):
            choose_sampling([50.0], fr)  # 2 < f_lo: the bare Nyquist limit is excluded
    else:
        sc = choose_sampling([50.0], fr)
        assert sc.Ts_s == pytest.approx(2 * np.pi / (fr[0] * 50.0), rel=1e-15)
        np.testing.assert_allclose(sc.omega_s_range, [[fr[0] * 50.0, fr[1] * 50.0]], rtol=1e-15)


def test_no_common_range_names_only_the_joints_sampled_too_fast():
    # f = (10, 20), Ts ranges [2 pi/(20 wb), 2 pi/(10 wb)]: wb = 1 -> [0.314, 0.628] s, wb = 2 ->
    # [0.157, 0.314] s, wb = 3 -> [0.105, 0.209] s. The chosen Ts = 2 pi/30 = 0.209 s (the fastest joint's
    # longest) is shorter than joint 1's shortest only; joint 2 has it inside its range
    sc = choose_sampling([1.0, 2.0, 3.0])
    assert sc.Ts_s == pytest.approx(2 * np.pi / 30, rel=1e-15)
    assert len(sc.warnings) == 1 and sc.warnings[0].endswith("; joint 1 sampled faster than 20 x bandwidth")
    in_range = (sc.Ts_range_s[:, 0] <= sc.Ts_s) & (sc.Ts_s <= sc.Ts_range_s[:, 1])
    np.testing.assert_array_equal(in_range, [False, True, True])


def test_sampling_choice_is_frozen_and_compares_by_identity():
    import dataclasses

    a, b = choose_sampling([60.0, 80.0]), choose_sampling([60.0, 80.0])
    with pytest.raises(dataclasses.FrozenInstanceError):
        a.Ts_s = 1.0
    assert a == a and a != b and len({a, b}) == 2
