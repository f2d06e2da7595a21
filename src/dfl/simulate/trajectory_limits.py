"""Whether a desired trajectory stays inside the joint limits: :func:`check_limits`.

Piecewise polynomials are checked exactly (at their breakpoints and at the roots of
their velocity), a sinusoid on a fine grid.
"""

from __future__ import annotations

import math

import numpy as np

from .trajectory_types import PiecewisePolynomialTrajectory, Trajectory, _pp_evaluate, _times

__all__ = ["check_limits"]


def _pp_candidate_times(breaks: np.ndarray, coefs: np.ndarray, until: float) -> np.ndarray:
    """Times in ``[0, until]`` at which some joint's position can be extreme, s.

    ``0``, ``until``, the breakpoints and the real roots of every joint's ``qd_d`` on
    every piece; outside the breakpoints the trajectory holds, so these include the
    minimum and the maximum of each joint over the interval.

    The roots are the eigenvalues of the companion matrices of all pieces' velocity
    polynomials at once (the method of ``numpy.roots`` and of ``scipy.interpolate.PPoly.roots``,
    batched; numpy only, so that ``dfl validate`` does not import scipy). A pair of complex
    roots whose imaginary part is within 1e-6 of the piece length of the real axis is kept
    too (a double root splits into such a pair): extra times cost one evaluation each and
    cannot hide an extreme.
    """
    m, ncoef, n = coefs.shape
    lengths = np.repeat(np.diff(breaks), n)                           # (m n,)
    starts = np.repeat(breaks[:-1], n)
    # qd_d on each piece, ascending powers of the local time: d_p = (p + 1) c_(p+1)
    d = (coefs[:, 1:, :] * np.arange(1, ncoef)[None, :, None]).transpose(0, 2, 1).reshape(m * n, ncoef - 1)
    nonzero = d != 0.0
    degree = np.where(nonzero.any(axis=1), ncoef - 2 - np.argmax(nonzero[:, ::-1], axis=1), 0)
    parts = [np.array([0.0, until]), breaks]
    for k in range(1, ncoef - 1):
        sel = np.flatnonzero(degree == k)
        if sel.size == 0:
            continue
        monic = d[sel, :k] / d[sel, k][:, None]
        companion = np.zeros((sel.size, k, k))
        companion[:, np.arange(1, k), np.arange(k - 1)] = 1.0
        companion[:, :, -1] = -monic
        roots = np.linalg.eigvals(companion)                          # (s, k)
        h = lengths[sel][:, None]
        keep = (np.abs(roots.imag) <= 1e-6 * h) & (roots.real >= -1e-12 * h) & (roots.real <= h * (1 + 1e-12))
        x = np.clip(roots.real, 0.0, h)
        parts.append((starts[sel][:, None] + x)[keep])
    t = np.concatenate(parts)
    t = t[np.isfinite(t)]
    return _sorted_unique(t[(t >= 0.0) & (t <= until)])


def _sorted_unique(t: np.ndarray) -> np.ndarray:
    """``np.unique(t)`` of a 1-D array without NaN, computed as np.unique does (sort, drop repeats),
    without its import of ``numpy.ma`` (~8 ms of ``dfl validate``)."""
    t = np.sort(t)
    return t[np.concatenate(([True], t[1:] != t[:-1]))] if t.size else t


def check_limits(trajectory: Trajectory, joint_limits, t=None, *, until: float | None = None) -> None:
    """Raise if the desired positions leave the joint limits.

    Parameters
    ----------
    trajectory : Trajectory
    joint_limits : array_like, shape (n, 2)
        ``[lower, upper]`` per joint, rad.
    t : array_like, shape (k,), optional
        Check exactly these times, s.
    until : float, optional
        Without ``t``: check the interval ``[0, until]`` (s; default the trajectory's
        duration, required when that is infinite). Piecewise polynomials are checked
        exactly (at the breakpoints and the roots of ``qd_d``); a sinusoid on a grid of
        ``max(2001, 1000 until + 1)`` points.

    Raises
    ------
    ValueError
        Naming the first joint (1-based) and time that violate a limit, the value
        and the limits; or bad shapes.
    """
    if not isinstance(trajectory, Trajectory):
        raise ValueError(f"trajectory must be a dfl.simulate.Trajectory, got {type(trajectory).__name__}")
    lim = np.asarray(joint_limits, dtype=float)
    n = trajectory.n_joints
    if lim.shape != (n, 2):
        raise ValueError(f"joint_limits must have shape ({n}, 2), got shape {lim.shape}")
    if t is None:
        span = trajectory.duration if until is None else until
        try:
            span = float(span)
        except (TypeError, ValueError):
            raise ValueError(f"until must be a finite number >= 0 s, got {until!r}") from None
        if not math.isfinite(span) or span < 0:
            if until is None:
                raise ValueError("t or until must be given to check a trajectory with infinite duration")
            raise ValueError(f"until must be a finite number >= 0 s, got {until!r}")
        grid = np.linspace(0.0, span, max(2001, int(min(span, 1e4) * 1000) + 1))
        if isinstance(trajectory, PiecewisePolynomialTrajectory):
            # the trajectory is immutable: keep its candidate times per interval for the next check
            memo = trajectory.__dict__.setdefault("_limit_check_times", {})
            exact = memo.get(span)
            if exact is None:
                exact = memo[span] = _pp_candidate_times(trajectory.breaks, trajectory.coefs, span)
            q = _pp_evaluate(trajectory.breaks, trajectory.coefs, exact, positions_only=True)
            if not np.any((q < lim[None, :, 0]) | (q > lim[None, :, 1])):
                return
            # outside somewhere: name the first grid time (or extreme) at which it is
            t = np.union1d(grid, exact)
        else:
            t = grid
    t = _times(t)
    if isinstance(trajectory, PiecewisePolynomialTrajectory):
        q = _pp_evaluate(trajectory.breaks, trajectory.coefs, t, positions_only=True)
    else:
        q, _, _ = trajectory.evaluate(t)
    bad = (q < lim[None, :, 0]) | (q > lim[None, :, 1])
    if np.any(bad):
        k, j = np.argwhere(bad)[0]
        raise ValueError(f"the desired trajectory leaves the joint limits: joint {j + 1} has q_d = {q[k, j]:.6g} rad "
                         f"at t = {t[k]:.6g} s, outside [{lim[j, 0]:.6g}, {lim[j, 1]:.6g}] rad")
