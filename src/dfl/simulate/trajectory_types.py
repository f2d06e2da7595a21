"""The desired-trajectory types: a :class:`Trajectory` maps times to ``(q_d, qd_d, qdd_d)``.

Every trajectory is an immutable (frozen dataclass) object holding its
parameters. :meth:`Trajectory.evaluate` maps times ``t`` (s, shape ``(k,)``) to
``(q_d, qd_d, qdd_d)``, each of shape ``(k, n)`` in rad, rad/s and rad/s^2.

Piecewise-polynomial trajectories (all but the sinusoid) are stored as
breakpoints and per-segment coefficients in the local time ``tau = t - t_i``;
the compiled simulator (:mod:`dfl.simulate.kernels`) evaluates the very same
coefficients (:meth:`Trajectory.kernel_spec`). Outside ``[t_first, t_last]`` they
*hold*: before the first breakpoint the first position, after the last one the
final position, both with zero velocity and acceleration.

The factories that make them are in :mod:`dfl.simulate.trajectories` (and
:mod:`dfl.simulate.trajectory_csv`); every name here is importable from there too.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:  # imported where a kernel spec is made: a trajectory checked by `dfl validate` needs none
    from .bundles import TrajectorySpec

__all__ = ["Trajectory", "PiecewisePolynomialTrajectory", "QuinticTrajectory", "ViaPointTrajectory",
           "SinusoidTrajectory", "SampledTrajectory", "quintic_hermite", "KIND_PIECEWISE", "KIND_SINUSOID"]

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
        from .bundles import TrajectorySpec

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
        from .bundles import TrajectorySpec

        n = self.n_joints
        return TrajectorySpec(KIND_SINUSOID, np.zeros(2), np.zeros((1, _NCOEF, n)), np.array(self.amplitude),
                np.array(self.omega), np.array(self.offset), np.array(self.phase))

