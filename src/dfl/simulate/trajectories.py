"""Desired joint trajectories ``q_d(t)`` with their first two derivatives.

Every trajectory is an immutable (frozen dataclass) object holding its
parameters. :meth:`Trajectory.evaluate` maps times ``t`` (s, shape ``(k,)``) to
``(q_d, qd_d, qdd_d)``, each of shape ``(k, n)`` in rad, rad/s and rad/s^2.

Kinds
-----
:func:`quintic`
    Rest-to-rest fifth-order polynomial ``q0 -> q1`` in ``move_time`` seconds
    (zero velocity and acceleration at both ends), then hold.
:func:`via_points`
    Piecewise quintic through ``m`` points. ``continuity="rest"`` stops at every
    point (each segment is a rest-to-rest quintic); ``continuity="c2"`` passes
    through the points with continuous velocity and acceleration (see the
    function for the construction).
:func:`sinusoid`
    ``offset + amplitude * sin(2 pi f t + phase)``, defined for every ``t``.
:func:`from_csv`
    Samples of ``q_d`` read from a CSV file, interpolated by a cubic spline.
:func:`paper_trajectory`
    The default scenario of the paper (docs/method.md §7): every joint moves
    0 -> 0.7 rad in 1.0 s with a quintic and holds until 2.0 s.

Piecewise-polynomial trajectories (all but the sinusoid) are stored as
breakpoints and per-segment coefficients in the local time ``tau = t - t_i``;
the compiled simulator (:mod:`dfl.simulate.kernels`) evaluates the very same
coefficients. Outside ``[t_first, t_last]`` they *hold*: before the first
breakpoint the first position, after the last one the final position, both with
zero velocity and acceleration.

This module has the factories; the types and their evaluation are in
:mod:`~dfl.simulate.trajectory_types`, :func:`from_csv` in
:mod:`~dfl.simulate.trajectory_csv` and :func:`check_limits` in
:mod:`~dfl.simulate.trajectory_limits`. Every name of theirs is importable from here.
"""

from __future__ import annotations

import math

import numpy as np

from .trajectory_csv import from_csv
from .trajectory_limits import check_limits
from .trajectory_types import (KIND_PIECEWISE, KIND_SINUSOID, PiecewisePolynomialTrajectory, QuinticTrajectory,
                               SampledTrajectory, SinusoidTrajectory, Trajectory, ViaPointTrajectory,
                               _as_joint_array, _check_n_joints, _frozen, _positive_time, quintic_hermite)

# The names that lived here before the split, still importable from this module.
from .trajectory_csv import _BC_TYPES  # noqa: F401
from .trajectory_limits import _pp_candidate_times  # noqa: F401
from .trajectory_types import _NCOEF, _pp_evaluate, _times  # noqa: F401

__all__ = [
    "Trajectory",
    "PiecewisePolynomialTrajectory",
    "QuinticTrajectory",
    "ViaPointTrajectory",
    "SinusoidTrajectory",
    "SampledTrajectory",
    "quintic",
    "via_points",
    "sinusoid",
    "from_csv",
    "paper_trajectory",
    "check_limits",
    "PAPER_MOVE_RAD",
    "PAPER_MOVE_TIME_S",
    "PAPER_DURATION_S",
    "KIND_PIECEWISE",
    "KIND_SINUSOID",
]

#: The paper's default scenario: target angle of every joint [rad].
PAPER_MOVE_RAD = 0.7
#: Duration of the move [s].
PAPER_MOVE_TIME_S = 1.0
#: Simulated duration (move + hold) [s].
PAPER_DURATION_S = 2.0


# ---------------------------------------------------------------------------- factories
def quintic(q0, q1, move_time: float = PAPER_MOVE_TIME_S, n_joints: int | None = None,
            hold_until: float | None = None) -> QuinticTrajectory:
    """Rest-to-rest quintic from ``q0`` to ``q1``.

    ``q(t) = q0 + (q1 - q0) (10 s^3 - 15 s^4 + 6 s^5)``, ``s = t / move_time``:
    zero velocity and acceleration at ``t = 0`` and ``t = move_time``; peak velocity
    ``1.875 |q1 - q0| / move_time``, peak acceleration ``5.774 |q1 - q0| / move_time^2``.

    Parameters
    ----------
    q0, q1 : float or array_like, shape (n,)
        Start and end angles, rad.
    move_time : float
        s, > 0.
    n_joints : int, optional
        Needed when ``q0`` and ``q1`` are both scalars.
    hold_until : float, optional
        s, >= ``move_time``: the trajectory's :attr:`~Trajectory.duration`
        (it holds ``q1`` after the move anyway).

    Returns
    -------
    QuinticTrajectory
    """
    n = None if n_joints is None else _check_n_joints(n_joints)
    if n is None:
        for v in (q0, q1):
            if np.ndim(v):
                n = int(np.size(v))
                break
    a = _as_joint_array("q0", q0, n)
    b = _as_joint_array("q1", q1, a.size)
    T = _positive_time("move_time", move_time)
    if hold_until is not None:
        H = _positive_time("hold_until", hold_until)
        if H < T:
            raise ValueError(f"hold_until must be >= move_time = {T:g} s, got {H:g} s")
    else:
        H = None
    z = np.zeros(a.size)
    seg = quintic_hermite(a, z, z, b, z, z, T)
    breaks = [0.0, T]
    coefs = [seg]
    if H is not None and H > T:
        hold = np.zeros_like(seg)
        hold[0] = b
        breaks.append(H)
        coefs.append(hold)
    return QuinticTrajectory(breaks=np.array(breaks), coefs=np.array(coefs), q0=_frozen(a), q1=_frozen(b),
                             move_time=T, hold_until=H)


def via_points(points, durations, continuity: str = "rest") -> ViaPointTrajectory:
    """Piecewise quintic through via points.

    Parameters
    ----------
    points : array_like, shape (m, n)
        Joint angles at the via points, rad, m >= 2 (first row: start).
    durations : float or array_like, shape (m - 1,)
        Time between consecutive points, s, each > 0.
    continuity : {"rest", "c2"}
        ``"rest"``: every segment is a rest-to-rest quintic (the arm stops at each
        point; velocity and acceleration zero there). ``"c2"``: the arm passes
        through the points without stopping; the knot velocities and accelerations
        are those of the cubic spline through the points with clamped (zero-velocity)
        ends (``scipy.interpolate.CubicSpline(bc_type="clamped")``), except that the
        accelerations at the first and last point are set to zero, and each segment is
        the quintic matching position, velocity and acceleration at its ends. The result
        is C2 (continuous acceleration) and starts and ends at rest. Between the points
        it may overshoot them: check it with :func:`check_limits`.

    Returns
    -------
    ViaPointTrajectory
    """
    P = np.asarray(points, dtype=float)
    if P.ndim == 1:
        raise ValueError(f"points must have shape (m, n) with m >= 2, got shape {P.shape}")
    if P.ndim != 2 or P.shape[0] < 2 or P.shape[1] < 1:
        raise ValueError(f"points must have shape (m, n) with m >= 2, got shape {P.shape}")
    if not np.all(np.isfinite(P)):
        i, j = np.argwhere(~np.isfinite(P))[0]
        raise ValueError(f"points[{i}, {j}] (point {i}, joint {j + 1}) must be finite, got {P[i, j]}")
    m, n = P.shape
    d = np.asarray(durations, dtype=float)
    if d.ndim == 0:
        d = np.full(m - 1, float(d))
    if d.shape != (m - 1,):
        raise ValueError(f"durations must be a number or an array of shape ({m - 1},), got shape {d.shape}")
    bad = np.flatnonzero(~np.isfinite(d) | (d <= 0))
    if bad.size:
        i = int(bad[0])
        raise ValueError(f"durations[{i}] must be a finite number > 0 s, got {d[i]}")
    if continuity not in ("rest", "c2"):
        raise ValueError(f"continuity must be 'rest' or 'c2', got {continuity!r}")
    breaks = np.concatenate([[0.0], np.cumsum(d)])
    if continuity == "rest":
        vel = np.zeros_like(P)
        acc = np.zeros_like(P)
    else:
        from scipy.interpolate import CubicSpline

        cs = CubicSpline(breaks, P, bc_type="clamped", axis=0)
        vel = cs(breaks, 1)
        acc = cs(breaks, 2)
        vel[0] = vel[-1] = 0.0
        acc[0] = acc[-1] = 0.0
    coefs = np.array([quintic_hermite(P[i], vel[i], acc[i], P[i + 1], vel[i + 1], acc[i + 1], d[i])
                      for i in range(m - 1)])
    return ViaPointTrajectory(breaks=breaks, coefs=coefs, points=_frozen(P), durations=_frozen(d),
                              continuity=continuity)


def sinusoid(amplitude, frequency_hz, offset=0.0, phase=0.0, *, n_joints: int | None = None,
             duration: float = math.inf) -> SinusoidTrajectory:
    """Sinusoidal trajectory ``offset + amplitude * sin(2 pi frequency_hz t + phase)``.

    Parameters
    ----------
    amplitude : float or array_like, shape (n,)
        rad.
    frequency_hz : float or array_like, shape (n,)
        Hz, >= 0.
    offset, phase : float or array_like, shape (n,)
        rad.
    n_joints : int, optional
        Needed when every parameter is a scalar.
    duration : float
        Nominal duration, s (default ``inf``).

    Notes
    -----
    With ``phase = 0`` the motion starts with velocity ``2 pi f A``: the default
    initial state of the simulators (``x0 = (q_d(0), qd_d(0))``) matches it.
    """
    n = None if n_joints is None else _check_n_joints(n_joints)
    if n is None:
        for v in (amplitude, frequency_hz, offset, phase):
            if np.ndim(v):
                n = int(np.size(v))
                break
    amp = _as_joint_array("amplitude", amplitude, n)
    n = amp.size
    return SinusoidTrajectory(amplitude=amp, frequency_hz=_as_joint_array("frequency_hz", frequency_hz, n),
                              offset=_as_joint_array("offset", offset, n),
                              phase=_as_joint_array("phase", phase, n), end_time=duration)


def paper_trajectory(n_joints: int = 6) -> QuinticTrajectory:
    """The default scenario (docs/method.md §7): every joint 0 -> 0.7 rad in 1.0 s, held until 2.0 s.

    Peak velocity 1.31 rad/s, peak acceleration 4.04 rad/s^2.
    """
    n = _check_n_joints(n_joints)
    return quintic(np.zeros(n), np.full(n, PAPER_MOVE_RAD), PAPER_MOVE_TIME_S, hold_until=PAPER_DURATION_S)

