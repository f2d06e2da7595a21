"""Desired trajectories: values, derivatives, CSV input and its errors, joint-limit checks."""

import math

import numpy as np
import pytest

from dfl.simulate import (
    check_limits,
    from_csv,
    paper_trajectory,
    quintic,
    sinusoid,
    via_points,
)
from dfl.simulate import kernels
from dfl.simulate.trajectories import PiecewisePolynomialTrajectory


def numeric_derivative(traj, t, h=1e-5):
    """Central differences of q_d and qd_d (error O(h^2) ~ 1e-10 relative for these smooth curves)."""
    qp, qdp, _ = traj.evaluate(t + h)
    qm, qdm, _ = traj.evaluate(t - h)
    return (qp - qm) / (2 * h), (qdp - qdm) / (2 * h)


def test_paper_trajectory_is_the_documented_quintic():
    tr = paper_trajectory(6)
    assert tr.n_joints == 6 and tr.duration == 2.0
    q, qd, qdd = tr.evaluate(np.array([0.0, 0.5, 1.0, 1.5, 2.0]))
    np.testing.assert_allclose(q[:, 0], [0.0, 0.35, 0.7, 0.7, 0.7], atol=1e-15)
    np.testing.assert_allclose(qd[[0, 2, 3, 4]], 0.0, atol=1e-14)
    np.testing.assert_allclose(qdd[[0, 2, 3, 4]], 0.0, atol=1e-13)
    # peak velocity 1.875 * 0.7 / 1 s at mid-move; peak acceleration 5.7735 * 0.7 at t = 0.2113 s
    assert qd[1, 0] == pytest.approx(1.875 * 0.7, rel=1e-14)
    t = np.linspace(0, 1, 200001)
    _, _, qdd = tr.evaluate(t)
    assert np.abs(qdd[:, 0]).max() == pytest.approx(10 / math.sqrt(3) * 0.7, rel=1e-8)


@pytest.mark.parametrize("make", [
    lambda: quintic([0.1, -0.2], [0.5, 0.4], 0.8, hold_until=1.5),
    lambda: via_points([[0, 0], [0.5, -0.2], [0.2, 0.3], [0, 0]], [1.0, 0.5, 1.2], continuity="rest"),
    lambda: via_points([[0, 0], [0.5, -0.2], [0.2, 0.3], [0, 0]], [1.0, 0.5, 1.2], continuity="c2"),
    lambda: sinusoid([0.2, 0.1], [0.5, 1.5], offset=[0.1, 0.0], phase=[0.3, 1.0]),
])
def test_derivatives_are_consistent(make):
    """qd_d and qdd_d are the time derivatives of q_d (and of qd_d): central differences agree."""
    tr = make()
    t = np.linspace(0.013, 2.6, 157)
    q, qd, qdd = tr.evaluate(t)
    dq, dqd = numeric_derivative(tr, t)
    np.testing.assert_allclose(dq, qd, atol=1e-8)
    np.testing.assert_allclose(dqd, qdd, atol=1e-6)


def test_via_points_pass_through_points_and_c2_is_continuous():
    P = np.array([[0, 0], [0.5, -0.2], [0.2, 0.3], [0, 0]])
    d = [1.0, 0.5, 1.2]
    for cont in ("rest", "c2"):
        tr = via_points(P, d, continuity=cont)
        knots = np.concatenate([[0], np.cumsum(d)])
        q, qd, qdd = tr.evaluate(knots)
        np.testing.assert_allclose(q, P, atol=1e-14)
        np.testing.assert_allclose(qd[[0, -1]], 0.0, atol=1e-13)   # rest at both ends
        np.testing.assert_allclose(qdd[[0, -1]], 0.0, atol=1e-12)
        # continuity of q, qd, qdd across the interior knots (left and right limits)
        eps = 1e-9
        for tk in knots[1:-1]:
            left = tr.evaluate(np.array([tk - eps]))
            right = tr.evaluate(np.array([tk + eps]))
            for a, b, tol in zip(left, right, (1e-8, 1e-6, 1e-5)):
                np.testing.assert_allclose(a, b, atol=tol)
        if cont == "rest":
            np.testing.assert_allclose(qd, 0.0, atol=1e-13)
    # the C2 curve does not stop at the interior points
    _, qd, _ = via_points(P, d, continuity="c2").evaluate(np.array([1.0]))
    assert np.abs(qd).max() > 0.1


def test_hold_outside_the_breakpoints():
    tr = quintic(0.0, 0.3, 0.5, n_joints=2)
    q, qd, qdd = tr.evaluate(np.array([-0.1, 0.7, 10.0]))
    np.testing.assert_allclose(q, [[0, 0], [0.3, 0.3], [0.3, 0.3]], atol=1e-15)
    assert np.all(qd == 0) and np.all(qdd == 0)


def test_kernel_evaluator_matches_numpy():
    """The compiled evaluator (used by the continuous loop) evaluates the same coefficients."""
    trs = [via_points([[0, 0, 0], [0.5, -0.2, 0.1], [0, 0.1, 0.2]], [0.7, 0.9], continuity="c2"),
           sinusoid([0.2, 0.1, 0.05], [0.5, 1.5, 2.0], phase=[0.3, 1.0, 0.0]),
           quintic(0.0, 0.7, 1.0, n_joints=3, hold_until=2.0)]
    for tr in trs:
        spec = tr.kernel_spec()
        for t in (-0.5, 0.0, 0.31, 0.7, 1.2, 1.6, 3.0):
            q, qd, qdd = np.zeros(3), np.zeros(3), np.zeros(3)
            kernels._traj_eval(spec, t, q, qd, qdd)
            a, b, c = tr.evaluate(np.array([t]))
            np.testing.assert_allclose(q, a[0], rtol=1e-13, atol=1e-15)
            np.testing.assert_allclose(qd, b[0], rtol=1e-12, atol=1e-13)
            np.testing.assert_allclose(qdd, c[0], rtol=1e-12, atol=1e-12)


# ------------------------------------------------------------------------------------ CSV
def write_csv(path, rows, header="t,q1,q2"):
    path.write_text(header + "\n" + "\n".join(",".join(str(v) for v in r) for r in rows) + "\n")
    return path


def test_csv_round_trip_follows_the_samples(tmp_path):
    t = np.linspace(0.0, 1.0, 101)
    q = np.column_stack([0.7 * (1 - np.cos(np.pi * t)) / 2, 0.3 * np.sin(np.pi * t) ** 2])
    path = write_csv(tmp_path / "traj.csv", np.column_stack([t, q]).tolist())
    tr = from_csv(path, 2)
    assert tr.n_joints == 2 and tr.duration == 1.0 and tr.bc_type == "clamped"
    qq, qd, _ = tr.evaluate(t)
    np.testing.assert_allclose(qq, q, atol=1e-14)                # interpolates the samples
    tm = np.linspace(0.005, 0.995, 99)
    qm, qdm, _ = tr.evaluate(tm)
    exact = np.column_stack([0.7 * (1 - np.cos(np.pi * tm)) / 2, 0.3 * np.sin(np.pi * tm) ** 2])
    np.testing.assert_allclose(qm, exact, atol=1e-7)             # cubic spline, h = 0.01 s
    exact_qd = np.column_stack([0.35 * np.pi * np.sin(np.pi * tm), 0.3 * np.pi * np.sin(2 * np.pi * tm)])
    np.testing.assert_allclose(qdm, exact_qd, atol=1e-4)
    np.testing.assert_allclose(qd[[0, -1]], 0.0, atol=1e-14)     # clamped ends


@pytest.mark.parametrize("rows, match", [
    ([[0, 0, 0], [0.1, "", 0.2], [0.2, 0.1, 0.2]], r"line 3 \(data row 2\), column 2 \('q1'\): missing value"),
    ([[0, 0, 0], [0.1, 0.1, "nan"], [0.2, 0.1, 0.2]], r"line 3 \(data row 2\), column 3 \('q2'\): value is NaN"),
    ([[0, 0, 0], [0.1, 0.1, "abc"], [0.2, 0.1, 0.2]], r"line 3 .*'abc' is not a number"),
    ([[0, 0, 0], [0.2, 0.1, 0.1], [0.1, 0.1, 0.2]], r"line 4 \(data row 3\): time 0.1 s is not greater"),
    ([[0, 0, 0], [0.0, 0.1, 0.1]], r"line 3 \(data row 2\): time 0.0 s is not greater"),
    ([[0, 0, 0], [0.1, 0.1]], r"line 3 \(data row 2\) has 2 columns, expected 3"),
    ([[0, 0, 0]], r"need at least 2 sample rows"),
    ([[-0.1, 0, 0], [0.1, 0, 0]], r"time must be >= 0 s"),
])
def test_csv_errors_name_row_and_column(tmp_path, rows, match):
    path = write_csv(tmp_path / "bad.csv", rows)
    with pytest.raises(ValueError, match=match):
        from_csv(path, 2)


def test_csv_header_and_file_errors(tmp_path):
    with pytest.raises(ValueError, match="header.*has 2 columns, expected 3"):
        from_csv(write_csv(tmp_path / "h.csv", [[0, 0, 0], [1, 1, 1]], header="t,q1"), 2)
    with pytest.raises(ValueError, match="not found"):
        from_csv(tmp_path / "missing.csv", 2)
    with pytest.raises(ValueError, match="bc_type"):
        from_csv(write_csv(tmp_path / "ok.csv", [[0, 0, 0], [1, 1, 1]]), 2, bc_type="periodic")
    with pytest.raises(ValueError, match="n_joints"):
        from_csv(write_csv(tmp_path / "ok2.csv", [[0, 0, 0], [1, 1, 1]]), 0)


# ------------------------------------------------------------------------------ limits, shapes
def test_check_limits_names_joint_and_time():
    tr = paper_trajectory(6)
    limits = np.tile([-1.0, 1.0], (6, 1))
    check_limits(tr, limits)                     # inside: no error
    limits[4] = [-1.0, 0.5]
    with pytest.raises(ValueError, match=r"joint 5 has q_d = 0.50\d* rad at t = 0.61\d* s, outside \[-1, 0.5\] rad"):
        check_limits(tr, limits)
    with pytest.raises(ValueError, match=r"joint_limits must have shape \(6, 2\)"):
        check_limits(tr, np.zeros((5, 2)))
    with pytest.raises(ValueError, match="infinite duration"):
        check_limits(sinusoid(0.1, 1.0, n_joints=6), np.tile([-1.0, 1.0], (6, 1)))


def _parabola(peak_time, peak, n=2):
    """One segment on [0, 1] s: q = peak - (t - peak_time)^2 on joint 2, zero on the others."""
    coefs = np.zeros((1, 6, n))
    coefs[0, 0, 1] = peak - peak_time**2
    coefs[0, 1, 1] = 2 * peak_time
    coefs[0, 2, 1] = -1.0
    return PiecewisePolynomialTrajectory(breaks=np.array([0.0, 1.0]), coefs=coefs)


def test_check_limits_is_exact_between_grid_points():
    # the peak (0.8 rad at 0.5003 s) overshoots the limit by 1e-9 rad; on the 1 ms grid
    # the largest value is 0.8 - 9e-8 rad, so a grid check passes it
    tr = _parabola(0.5003, 0.8)
    limits = np.array([[-1.0, 1.0], [-1.0, 0.8 - 1e-9]])
    grid = np.linspace(0.0, 1.0, 1001)
    check_limits(tr, limits, t=grid)            # the grid misses it
    with pytest.raises(ValueError, match=r"joint 2 has q_d = 0.8 rad at t = 0.5003 s"):
        check_limits(tr, limits)
    with pytest.raises(ValueError, match=r"joint 2 .* at t = 0.5003 s"):
        check_limits(tr, limits, until=0.6)
    check_limits(tr, limits, until=0.5)         # the peak lies after the checked interval
    check_limits(tr, np.array([[-1.0, 1.0], [-1.0, 0.8]]))     # touching the limit is allowed


def test_check_limits_until_is_validated():
    tr = paper_trajectory(2)
    limits = np.tile([-1.0, 1.0], (2, 1))
    for bad in (-1.0, math.inf, math.nan, "x"):
        with pytest.raises(ValueError, match="until must be a finite number >= 0 s"):
            check_limits(tr, limits, until=bad)
    check_limits(sinusoid(0.1, 1.0, n_joints=2), limits, until=3.0)
    with pytest.raises(ValueError, match=r"joint 1 has q_d = 0.500\d* rad at t = 0.157 s"):
        check_limits(sinusoid(0.6, 1.0, n_joints=2), np.tile([-0.5, 0.5], (2, 1)), until=3.0)


@pytest.mark.parametrize("call, match", [
    (lambda: quintic([0, 0], [1, 1, 1]), r"q1 must be .* shape \(2,\)"),
    (lambda: quintic(0, 1), "n_joints"),
    (lambda: quintic(0, 1, 0.0, n_joints=2), "move_time must be a finite number > 0 s"),
    (lambda: quintic(0, 1, 1.0, n_joints=2, hold_until=0.5), "hold_until must be >= move_time"),
    (lambda: quintic([0, np.nan], [1, 1]), r"q0\[1\] \(joint 2\) must be finite"),
    (lambda: via_points([0, 1, 2], [1, 1]), r"points must have shape \(m, n\)"),
    (lambda: via_points([[0], [1]], [1, 2]), r"durations must be a number or an array of shape \(1,\)"),
    (lambda: via_points([[0], [1]], [-1]), r"durations\[0\] must be a finite number > 0 s"),
    (lambda: via_points([[0], [1]], [1], continuity="c1"), "continuity must be 'rest' or 'c2'"),
    (lambda: sinusoid([0.1, 0.2], [1.0, -1.0]), r"frequency_hz\[1\] \(joint 2\) must be >= 0 Hz"),
    (lambda: paper_trajectory(6).evaluate(np.zeros((2, 2))), r"t must be a number or an array of shape \(k,\)"),
])
def test_bad_trajectory_input(call, match):
    with pytest.raises(ValueError, match=match):
        call()


@pytest.mark.parametrize("seed", range(6))
def test_limit_check_times_contain_every_velocity_root_scipy_finds(seed):
    # the candidate times (batched companion eigenvalues, numpy only) against scipy's PPoly roots,
    # an independent root finder, on random quintic pieces with some pieces of lower degree and
    # some holding still; every root scipy finds must be a candidate to ~1e-12 s (simple roots
    # are well conditioned; the tolerance is a few hundred ulps of the piece times)
    from scipy.interpolate import PPoly

    from dfl.simulate.trajectory_limits import _pp_candidate_times

    rng = np.random.default_rng(seed)
    m, n = 7, 3
    breaks = np.cumsum(np.r_[0.0, rng.uniform(0.2, 1.5, m)])
    coefs = rng.normal(size=(m, 6, n))
    coefs[1, 4:, :] = 0.0           # a cubic piece
    coefs[2, 2:, 1] = 0.0           # a linear piece (constant velocity: no root)
    coefs[3, 1:, 2] = 0.0           # a piece holding still
    until = breaks[-1] - 0.1
    ours = _pp_candidate_times(breaks, coefs, until)
    c = np.ascontiguousarray(coefs[:, ::-1, :].transpose(1, 0, 2))
    ref = PPoly(c, breaks, extrapolate=False).derivative().roots(discontinuity=False, extrapolate=False)
    expected = np.concatenate([np.asarray(r, float) for r in ref])
    expected = expected[np.isfinite(expected) & (expected <= until)]
    assert expected.size > 5
    gaps = np.min(np.abs(expected[:, None] - ours[None, :]), axis=1)
    assert gaps.max() < 1e-12
    assert ours[0] == 0.0 and ours[-1] == until and np.all(np.diff(ours) > 0)
    # every candidate is a breakpoint, an end, or a root of some joint's velocity on its piece
    piece = np.clip(np.searchsorted(breaks, ours, side="right") - 1, 0, m - 1)
    x = ours - breaks[piece]
    qd = sum((p + 1) * coefs[piece, p + 1, :] * x[:, None] ** p for p in range(5))
    scale = sum(np.abs((p + 1) * coefs[piece, p + 1, :]) * np.abs(x[:, None]) ** p for p in range(5)) + 1e-300
    at_root = np.min(np.abs(qd) / scale, axis=1) < 1e-9
    at_break = np.min(np.abs(ours[:, None] - breaks[None, :]), axis=1) == 0.0
    assert np.all(at_root | at_break | (ours == until))


def test_the_candidate_times_deduplication_is_np_unique_to_the_bit():
    # _sorted_unique stands in for np.unique (which imports numpy.ma): the same values, the same
    # signs of zero, on repeats, ties of -0.0 and 0.0, and an empty array
    from dfl.simulate.trajectory_limits import _sorted_unique

    rng = np.random.default_rng(3)
    for t in (rng.choice(rng.uniform(0, 2, 40), 200), np.array([0.0, -0.0, 1.0, -0.0, 0.0, 1.0]),
              np.array([2.0]), np.zeros(0), np.r_[np.linspace(0, 1, 7), np.linspace(0, 1, 13)]):
        ours, ref = _sorted_unique(t.copy()), np.unique(t)
        np.testing.assert_array_equal(ours, ref)
        np.testing.assert_array_equal(np.signbit(ours), np.signbit(ref))
        assert ours.dtype == ref.dtype
