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
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .bundles import TrajectorySpec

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

#: Kernel codes of the trajectory representation (see :meth:`Trajectory.kernel_spec`).
KIND_PIECEWISE = 0
KIND_SINUSOID = 1

_NCOEF = 6  # quintic: powers 0..5


# ---------------------------------------------------------------------------- helpers
def _as_joint_array(name: str, value, n: int | None, *, allow_nan=False) -> np.ndarray:
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a number or an array of numbers, got {value!r}") from None
    if arr.ndim == 0:
        if n is None:
            raise ValueError(f"{name} is a scalar: give n_joints (or an array of shape (n,))")
        arr = np.full(n, float(arr))
    if arr.ndim != 1 or (n is not None and arr.shape != (n,)):
        want = f"({n},)" if n is not None else "(n,)"
        raise ValueError(f"{name} must be a number or an array of shape {want}, got shape {arr.shape}")
    if arr.size == 0:
        raise ValueError(f"{name} must have at least one joint")
    if not allow_nan and not np.all(np.isfinite(arr)):
        j = int(np.flatnonzero(~np.isfinite(arr))[0])
        raise ValueError(f"{name}[{j}] (joint {j + 1}) must be finite, got {arr[j]}")
    return arr


def _check_n_joints(n_joints) -> int:
    if isinstance(n_joints, bool) or not isinstance(n_joints, (int, np.integer)) or n_joints < 1:
        raise ValueError(f"n_joints must be an integer >= 1, got {n_joints!r}")
    return int(n_joints)


def _positive_time(name: str, value) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a finite number > 0 s, got {value!r}") from None
    if not math.isfinite(v) or v <= 0:
        raise ValueError(f"{name} must be a finite number > 0 s, got {value!r}")
    return v


def _frozen(a: np.ndarray) -> np.ndarray:
    a = np.ascontiguousarray(a, dtype=float).copy()
    a.setflags(write=False)
    return a


def _times(t) -> np.ndarray:
    arr = np.asarray(t, dtype=float)
    arr = np.atleast_1d(arr)
    if arr.ndim != 1:
        raise ValueError(f"t must be a number or an array of shape (k,), got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        i = int(np.flatnonzero(~np.isfinite(arr))[0])
        raise ValueError(f"t[{i}] must be finite, got {arr[i]}")
    return arr


def quintic_hermite(p0, v0, a0, p1, v1, a1, T) -> np.ndarray:
    """Coefficients of the quintic matching position, velocity, acceleration at both ends.

    Parameters
    ----------
    p0, v0, a0, p1, v1, a1 : ndarray, shape (n,)
        rad, rad/s, rad/s^2 at ``tau = 0`` and ``tau = T``.
    T : float
        Segment length, s, > 0.

    Returns
    -------
    ndarray, shape (6, n)
        ``c[p]`` multiplies ``tau**p`` (ascending powers).
    """
    p0, v0, a0, p1, v1, a1 = (np.asarray(x, dtype=float) for x in (p0, v0, a0, p1, v1, a1))
    d = p1 - p0
    c = np.empty((_NCOEF,) + p0.shape)
    c[0] = p0
    c[1] = v0
    c[2] = 0.5 * a0
    c[3] = (20.0 * d - (8.0 * v1 + 12.0 * v0) * T - (3.0 * a0 - a1) * T**2) / (2.0 * T**3)
    c[4] = (-30.0 * d + (14.0 * v1 + 16.0 * v0) * T + (3.0 * a0 - 2.0 * a1) * T**2) / (2.0 * T**4)
    c[5] = (12.0 * d - 6.0 * (v1 + v0) * T + (a1 - a0) * T**2) / (2.0 * T**5)
    return c


def _pp_evaluate(breaks: np.ndarray, coefs: np.ndarray, t: np.ndarray, positions_only: bool = False):
    """Evaluate the piecewise polynomial (ascending powers, local time) with holds outside.

    Returns ``(q, qd, qdd)`` (each (k, n)), or ``q`` only when ``positions_only``.
    """
    m = coefs.shape[0]
    idx = np.clip(np.searchsorted(breaks, t, side="right") - 1, 0, m - 1)
    tau = (t - breaks[idx])[:, None]
    cT = coefs.transpose(1, 0, 2)      # (6, m, n): cT[p][idx] gathers one power at a time
    top = cT[_NCOEF - 1][idx]
    q = top.copy()
    qd = (_NCOEF - 1) * top
    qdd = (_NCOEF - 1) * (_NCOEF - 2) * top
    for p in range(_NCOEF - 2, -1, -1):    # Horner on q, qd, qdd together
        cp = cT[p][idx]
        q = q * tau + cp
        if not positions_only:
            if p >= 1:
                qd = qd * tau + p * cp
            if p >= 2:
                qdd = qdd * tau + (p * (p - 1)) * cp
    before = t < breaks[0]
    after = t > breaks[-1]
    if np.any(before):
        q[before] = coefs[0, 0]
    if np.any(after):
        T = breaks[-1] - breaks[-2]
        end = np.zeros(coefs.shape[2])
        for p in range(_NCOEF - 1, -1, -1):
            end = end * T + coefs[-1, p]
        q[after] = end
    if positions_only:
        return q
    if np.any(before) or np.any(after):
        out = before | after
        qd[out] = 0.0
        qdd[out] = 0.0
    return q, qd, qdd


# ---------------------------------------------------------------------------- classes
@dataclass(frozen=True, eq=False)
class Trajectory:
    """Base class of the desired joint trajectories.

    Subclasses implement :meth:`evaluate`, :attr:`n_joints`, :attr:`duration`
    and :meth:`kernel_spec`.
    """

    @property
    def n_joints(self) -> int:  # pragma: no cover - abstract
        """Number of joints ``n``."""
        raise NotImplementedError

    @property
    def duration(self) -> float:  # pragma: no cover - abstract
        """Natural length of the trajectory, s (``inf`` for a sinusoid without end)."""
        raise NotImplementedError

    def evaluate(self, t):  # pragma: no cover - abstract
        """Desired position, velocity and acceleration.

        Parameters
        ----------
        t : float or array_like, shape (k,)
            Times, s.

        Returns
        -------
        q_d, qd_d, qdd_d : ndarray, shape (k, n)
            rad, rad/s, rad/s^2.
        """
        raise NotImplementedError

    def kernel_spec(self) -> TrajectorySpec:  # pragma: no cover - abstract
        """Arrays for the compiled evaluator, a :class:`~dfl.simulate.bundles.TrajectorySpec`
        ``(kind, breaks, coefficients, amplitude, omega, offset, phase)``.

        ``kind`` is :data:`KIND_PIECEWISE` (``breaks`` (m+1,), ``coefs`` (m, 6, n),
        ascending powers of the local time) or :data:`KIND_SINUSOID`
        (``amplitude``, ``omega`` = 2 pi f in rad/s, ``offset``, ``phase``, each (n,)).
        Unused entries are dummies of the right dtype.
        """
        raise NotImplementedError

    def initial_state(self) -> np.ndarray:
        """``x0 = (q_d(0), qd_d(0))``, shape (2n,): the state that starts with zero error."""
        q, qd, _ = self.evaluate(np.array([0.0]))
        return np.concatenate([q[0], qd[0]])


@dataclass(frozen=True, eq=False)
class PiecewisePolynomialTrajectory(Trajectory):
    """A trajectory given by its breakpoints and quintic (or lower) coefficients.

    Parameters
    ----------
    breaks : array_like, shape (m + 1,)
        Strictly increasing breakpoints, s, ``breaks[0] >= 0``.
    coefs : array_like, shape (m, 6, n)
        ``coefs[i, p, j]`` multiplies ``(t - breaks[i])**p`` for joint ``j`` on segment ``i``.
    """

    breaks: np.ndarray
    coefs: np.ndarray

    def __post_init__(self):
        b = np.asarray(self.breaks, dtype=float)
        c = np.asarray(self.coefs, dtype=float)
        if b.ndim != 1 or b.size < 2:
            raise ValueError(f"breaks must have shape (m + 1,) with m >= 1, got shape {b.shape}")
        if c.ndim != 3 or c.shape[0] != b.size - 1 or c.shape[1] != _NCOEF or c.shape[2] < 1:
            raise ValueError(f"coefs must have shape ({b.size - 1}, {_NCOEF}, n), got shape {c.shape}")
        if not (np.all(np.isfinite(b)) and np.all(np.isfinite(c))):
            raise ValueError("breaks and coefs must be finite")
        if b[0] < 0:
            raise ValueError(f"breaks[0] must be >= 0 s, got {b[0]}")
        bad = np.flatnonzero(np.diff(b) <= 0)
        if bad.size:
            i = int(bad[0]) + 1
            raise ValueError(f"breaks must be strictly increasing: breaks[{i}] = {b[i]} s <= "
                             f"breaks[{i - 1}] = {b[i - 1]} s")
        object.__setattr__(self, "breaks", _frozen(b))
        object.__setattr__(self, "coefs", _frozen(c))

    @property
    def n_joints(self) -> int:
        return int(self.coefs.shape[2])

    @property
    def duration(self) -> float:
        return float(self.breaks[-1])

    def evaluate(self, t):
        return _pp_evaluate(self.breaks, self.coefs, _times(t))

    def kernel_spec(self) -> TrajectorySpec:
        z = np.zeros(self.n_joints)
        # fresh writeable copies: the compiled code is specialised on array flags
        return TrajectorySpec(KIND_PIECEWISE, np.array(self.breaks), np.array(self.coefs), z, z.copy(), z.copy(),
                              z.copy())


@dataclass(frozen=True, eq=False)
class QuinticTrajectory(PiecewisePolynomialTrajectory):
    """Rest-to-rest quintic (see :func:`quintic`); ``breaks``/``coefs`` are derived."""

    q0: np.ndarray | None = None
    q1: np.ndarray | None = None
    move_time: float = 1.0
    hold_until: float | None = None


@dataclass(frozen=True, eq=False)
class ViaPointTrajectory(PiecewisePolynomialTrajectory):
    """Piecewise quintic through via points (see :func:`via_points`)."""

    points: np.ndarray | None = None
    durations: np.ndarray | None = None
    continuity: str = "rest"


@dataclass(frozen=True, eq=False)
class SampledTrajectory(PiecewisePolynomialTrajectory):
    """Cubic spline through samples (see :func:`from_csv`)."""

    t_samples: np.ndarray | None = None
    q_samples: np.ndarray | None = None
    bc_type: str = "clamped"
    source: str = ""


@dataclass(frozen=True, eq=False)
class SinusoidTrajectory(Trajectory):
    """``q_d = offset + amplitude sin(2 pi f t + phase)`` per joint (see :func:`sinusoid`).

    Parameters
    ----------
    amplitude : ndarray, shape (n,)
        rad.
    frequency_hz : ndarray, shape (n,)
        Hz, >= 0.
    offset : ndarray, shape (n,)
        rad.
    phase : ndarray, shape (n,)
        rad.
    end_time : float
        The nominal duration, s (``inf`` by default); the sinusoid is defined for all t.
    """

    amplitude: np.ndarray
    frequency_hz: np.ndarray
    offset: np.ndarray
    phase: np.ndarray
    end_time: float = math.inf

    def __post_init__(self):
        n = np.asarray(self.amplitude).size
        for name in ("amplitude", "frequency_hz", "offset", "phase"):
            object.__setattr__(self, name, _frozen(_as_joint_array(name, getattr(self, name), n)))
        if np.any(self.frequency_hz < 0):
            j = int(np.flatnonzero(self.frequency_hz < 0)[0])
            raise ValueError(f"frequency_hz[{j}] (joint {j + 1}) must be >= 0 Hz, got {self.frequency_hz[j]}")
        d = float(self.end_time)
        if not (d > 0):
            raise ValueError(f"duration must be > 0 s (or inf), got {self.end_time!r}")
        object.__setattr__(self, "end_time", d)

    @property
    def n_joints(self) -> int:
        return int(self.amplitude.size)

    @property
    def duration(self) -> float:
        return self.end_time

    @property
    def omega(self) -> np.ndarray:
        """Angular frequency ``2 pi f``, rad/s, shape (n,)."""
        return 2.0 * np.pi * self.frequency_hz

    def evaluate(self, t):
        t = _times(t)
        w = self.omega
        arg = w[None, :] * t[:, None] + self.phase[None, :]
        s, c = np.sin(arg), np.cos(arg)
        q = self.offset[None, :] + self.amplitude[None, :] * s
        qd = self.amplitude[None, :] * w[None, :] * c
        qdd = -self.amplitude[None, :] * w[None, :] ** 2 * s
        return q, qd, qdd

    def kernel_spec(self) -> TrajectorySpec:
        n = self.n_joints
        return TrajectorySpec(KIND_SINUSOID, np.zeros(2), np.zeros((1, _NCOEF, n)), np.array(self.amplitude),
                np.array(self.omega), np.array(self.offset), np.array(self.phase))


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


_BC_TYPES = ("clamped", "natural", "not-a-knot")


def from_csv(path, n_joints: int, *, bc_type: str = "clamped") -> SampledTrajectory:
    """Read a desired trajectory from a CSV file.

    File format: one header row (column names, not numbers: e.g.
    ``t_s,q1_rad,...,q6_rad``; a first row of numbers is refused, so that a file
    without a header does not silently lose its first sample), then one row per sample with
    exactly ``n_joints + 1`` comma-separated numbers: time ``t`` (s, strictly
    increasing, first value >= 0) and ``q_d`` of each joint (rad). At least two
    sample rows. Blank lines are skipped.

    Velocity and acceleration come from ``scipy.interpolate.CubicSpline`` through
    the samples with boundary condition ``bc_type``: ``"clamped"`` (default: zero
    velocity at the first and last sample, for recorded rest-to-rest motions),
    ``"natural"`` (zero acceleration there) or ``"not-a-knot"``. The spline is C2
    (acceleration continuous, piecewise linear). Before the first sample and after
    the last one the trajectory holds the end positions with zero velocity.

    Parameters
    ----------
    path : str or Path
    n_joints : int
    bc_type : {"clamped", "natural", "not-a-knot"}

    Returns
    -------
    SampledTrajectory

    Raises
    ------
    ValueError
        Missing, unreadable or non-UTF-8 file; a first row of numbers (no header); a row
        with the wrong number of columns, an empty, non-numeric,
        NaN or infinite value (naming the line of the file, the data row and the
        column); time not strictly increasing (naming the line); fewer than two rows.
        Nothing is returned unless the whole file is valid.
    """
    n = _check_n_joints(n_joints)
    if bc_type not in _BC_TYPES:
        raise ValueError(f"bc_type must be one of {list(_BC_TYPES)}, got {bc_type!r}")
    path = Path(path)
    if path.is_dir():
        raise ValueError(f"trajectory CSV {path} is a directory, not a CSV file")
    if not path.is_file():
        raise ValueError(f"trajectory CSV file not found: {path}")
    try:
        with path.open(newline="", encoding="utf-8") as fh:
            rows = [(i + 1, r) for i, r in enumerate(csv.reader(fh)) if any(c.strip() for c in r)]
    except PermissionError:
        raise ValueError(f"trajectory CSV {path} is not readable (permission denied)") from None
    except UnicodeDecodeError:
        raise ValueError(f"trajectory CSV {path} is not UTF-8 text, not a CSV file") from None
    except csv.Error as exc:
        raise ValueError(f"trajectory CSV {path} is not a CSV file: {exc}") from None
    if not rows:
        raise ValueError(f"{path}: the file is empty (expected a header row and >= 2 sample rows)")
    header_line, header = rows[0]
    ncol = n + 1

    def _is_number(cell: str) -> bool:
        try:
            float(cell.strip())
            return True
        except ValueError:
            return False

    if header and all(_is_number(c) for c in header):
        example = ",".join(["t_s"] + [f"q{j + 1}_rad" for j in range(n)])
        raise ValueError(f"{path}: line {header_line} is a row of numbers, but the first row must be the header "
                         f"(column names), e.g. {example}; add that line at the top so that the first sample "
                         f"is not lost")
    if len(header) != ncol:
        raise ValueError(f"{path}: line {header_line} (header) has {len(header)} columns, expected {ncol} "
                         f"(t and q_d of {n} joints)")
    names = [h.strip() or f"column {j + 1}" for j, h in enumerate(header)]
    data = []
    for row_no, (line, r) in enumerate(rows[1:], start=1):
        if len(r) != ncol:
            raise ValueError(f"{path}: line {line} (data row {row_no}) has {len(r)} columns, expected {ncol}")
        vals = []
        for j, cell in enumerate(r):
            s = cell.strip()
            where = f"{path}: line {line} (data row {row_no}), column {j + 1} ({names[j]!r})"
            if s == "":
                raise ValueError(f"{where}: missing value")
            try:
                v = float(s)
            except ValueError:
                raise ValueError(f"{where}: {s!r} is not a number") from None
            if math.isnan(v):
                raise ValueError(f"{where}: value is NaN")
            if not math.isfinite(v):
                raise ValueError(f"{where}: value is infinite")
            vals.append(v)
        data.append(vals)
    if len(data) < 2:
        raise ValueError(f"{path}: need at least 2 sample rows after the header, got {len(data)}")
    arr = np.array(data)
    t, q = arr[:, 0], arr[:, 1:]
    if t[0] < 0:
        raise ValueError(f"{path}: line {rows[1][0]} (data row 1): time must be >= 0 s, got {t[0]}")
    for i in range(1, t.size):
        if not t[i] > t[i - 1]:
            raise ValueError(f"{path}: line {rows[i + 1][0]} (data row {i + 1}): time {t[i]} s is not greater "
                             f"than the previous time {t[i - 1]} s (time must be strictly increasing)")
    from scipy.interpolate import CubicSpline

    bc = "not-a-knot" if (bc_type == "not-a-knot" and t.size < 4) else bc_type
    cs = CubicSpline(t, q, bc_type=bc, axis=0)
    c = np.asarray(cs.c)  # (4, m, n), descending powers
    m = c.shape[1]
    coefs = np.zeros((m, _NCOEF, n))
    for p in range(4):
        coefs[:, p, :] = c[3 - p]
    return SampledTrajectory(breaks=t.copy(), coefs=coefs, t_samples=_frozen(t), q_samples=_frozen(q),
                             bc_type=bc_type, source=str(path))


def paper_trajectory(n_joints: int = 6) -> QuinticTrajectory:
    """The default scenario (docs/method.md §7): every joint 0 -> 0.7 rad in 1.0 s, held until 2.0 s.

    Peak velocity 1.31 rad/s, peak acceleration 4.04 rad/s^2.
    """
    n = _check_n_joints(n_joints)
    return quintic(np.zeros(n), np.full(n, PAPER_MOVE_RAD), PAPER_MOVE_TIME_S, hold_until=PAPER_DURATION_S)


def _pp_candidate_times(breaks: np.ndarray, coefs: np.ndarray, until: float) -> np.ndarray:
    """Times in ``[0, until]`` at which some joint's position can be extreme, s.

    ``0``, ``until``, the breakpoints and the real roots of every joint's ``qd_d``
    (``scipy.interpolate.PPoly``); outside the breakpoints the trajectory holds, so
    these include the minimum and the maximum of each joint over the interval.
    """
    from scipy.interpolate import PPoly

    c = np.ascontiguousarray(coefs[:, ::-1, :].transpose(1, 0, 2))     # descending powers, (6, m, n)
    roots = PPoly(c, breaks, extrapolate=False).derivative().roots(discontinuity=False, extrapolate=False)
    parts = [np.array([0.0, until]), breaks] + [np.asarray(r, dtype=float) for r in roots]
    t = np.concatenate(parts)
    t = t[np.isfinite(t)]
    return np.unique(t[(t >= 0.0) & (t <= until)])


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
