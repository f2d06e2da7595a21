"""The armature voltage a plant needs to follow a desired trajectory exactly: :func:`required_voltage`.

Along the desired motion ``(q_d, qd_d, qdd_d)`` the motors must deliver the arm's inverse
dynamics through the gear; :meth:`dfl.models.plant.Plant.required_voltage` gives the voltage
at one instant (resistive drop, back-EMF and, with ``L > 0``, ``L di/dt``). This module
evaluates it on a time grid of the trajectory and reports its peak per joint against the
amplifiers' limit ``V_max``: beyond it no controller can make the plant follow the motion.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, NamedTuple

import numpy as np

if TYPE_CHECKING:  # annotations only
    from ..models.plant import Plant
    from .trajectory_types import Trajectory

__all__ = ["RequiredVoltage", "required_voltage", "required_voltage_grid", "DEFAULT_POINTS", "CURRENT_STEP_S"]

#: Points of the grid over the motion (:func:`required_voltage_grid`).
DEFAULT_POINTS = 2000
#: Time step of the one-sided differences of the required current (``L > 0`` only), s: their
#: truncation error ~ h^2 |i'''| is negligible for motions slower than a millisecond, their rounding
#: ~ 1e-16 |i| / h gives ``L di/dt`` to 7e-9 of its peak on the PUMA 560 (1 to 3 mH, a 0.8 s move;
#: tests/simulate/test_required.py, against pinocchio's analytic RNEA derivatives).
CURRENT_STEP_S = 1e-6


class RequiredVoltage(NamedTuple):
    """The voltage that makes a plant follow a trajectory exactly, on a time grid.

    Attributes
    ----------
    t_s : ndarray, shape (k,)
        Grid times, s.
    V_V : ndarray, shape (k, n)
        Required armature voltage per joint, V (at an instant where the desired jerk jumps,
        with ``L > 0``: the one-sided value of larger magnitude).
    V_max_V : ndarray, shape (n,)
        The amplifiers' limit, V.
    inductive : bool
        Whether ``V_V`` includes ``L di/dt`` (some motor has ``L > 0``).
    """

    t_s: np.ndarray
    V_V: np.ndarray
    V_max_V: np.ndarray
    inductive: bool

    @property
    def peak_V(self) -> np.ndarray:
        """``max |V_req|`` per joint over the grid, V, shape (n,)."""
        return np.abs(self.V_V).max(axis=0)

    @property
    def peak_time_s(self) -> np.ndarray:
        """The first grid time of each joint's peak, s, shape (n,)."""
        return self.t_s[np.argmax(np.abs(self.V_V), axis=0)]

    @property
    def peak_fraction(self) -> np.ndarray:
        """``peak_V / V_max`` per joint, shape (n,)."""
        return self.peak_V / self.V_max_V

    @property
    def worst_joint(self) -> int:
        """The joint (0-based) of the largest :attr:`peak_fraction`."""
        return int(np.argmax(self.peak_fraction))

    @property
    def exceeds_V_max(self) -> bool:
        """True if some joint needs more than its ``V_max``: no controller makes the plant follow the motion."""
        return bool(np.any(self.peak_V > self.V_max_V))

    def to_dict(self) -> dict:
        """The peaks as plain data (``peak_V``, ``peak_time_s``, ``V_max_V``, ``peak_fraction``,
        ``exceeds_V_max``, ``inductive``, ``points``); no time series."""
        return {"peak_V": self.peak_V.tolist(), "peak_time_s": self.peak_time_s.tolist(),
                "V_max_V": np.asarray(self.V_max_V, dtype=float).tolist(),
                "peak_fraction": self.peak_fraction.tolist(), "exceeds_V_max": self.exceeds_V_max,
                "inductive": self.inductive, "points": int(self.t_s.size)}


def _span(trajectory: Trajectory, duration: float) -> tuple[float, float]:
    """``(start, end)`` of the trajectory's motion within ``[0, duration]``, s: a piecewise polynomial
    holds its end positions outside its breakpoints; a sinusoid moves over all of it."""
    breaks = getattr(trajectory, "breaks", None)
    if breaks is None:
        return 0.0, float(duration)
    return min(float(breaks[0]), duration), min(float(breaks[-1]), duration)


def required_voltage_grid(trajectory: Trajectory, duration: float, points: int = DEFAULT_POINTS) -> np.ndarray:
    """The time grid of :func:`required_voltage`, s, increasing.

    ``points`` equally spaced times over the motion (a piecewise polynomial's first to last
    breakpoint, a sinusoid's ``[0, duration]``), its breakpoints within it, and ``duration``
    itself when the trajectory holds before it (one point of the hold, where the required
    voltage is constant).

    Parameters
    ----------
    trajectory : Trajectory
    duration : float
        Simulated time, s, > 0.
    points : int
        >= 2.
    """
    if not (math.isfinite(duration) and duration > 0):
        raise ValueError(f"duration must be a finite number > 0 s, got {duration!r}")
    if points < 2:
        raise ValueError(f"points must be >= 2, got {points}")
    start, end = _span(trajectory, float(duration))
    t = [np.linspace(start, end, points), np.array([0.0, float(duration)])]
    breaks = getattr(trajectory, "breaks", None)
    if breaks is not None:
        b = np.asarray(breaks, dtype=float)
        t.append(b[b <= duration])
    return np.unique(np.concatenate(t))


def _currents_of(plant: Plant, q: np.ndarray, qd: np.ndarray, qdd: np.ndarray) -> np.ndarray:
    """:meth:`Plant.required_current` at each row of the desired states ``(k, n)``, A, shape (k, n)."""
    k = q.shape[0]
    return np.array([plant.required_current(q[j], qd[j], qdd[j]) for j in range(k)]).reshape(k, plant.n)


def _currents(plant: Plant, trajectory: Trajectory, t: np.ndarray) -> np.ndarray:
    return _currents_of(plant, *trajectory.evaluate(t))


def required_voltage(plant: Plant, trajectory: Trajectory, duration: float, *,
                     points: int = DEFAULT_POINTS) -> RequiredVoltage:
    """The armature voltage that makes ``plant`` follow ``trajectory`` exactly over ``[0, duration]``.

    At each time of :func:`required_voltage_grid`, :meth:`Plant.required_voltage` of the desired
    state: ``V = R i + (kb / r) qd_d + L di/dt`` with ``i`` the current the motors need for the
    arm's inverse dynamics plus the rotors' inertia, viscous and Coulomb friction (the plant's own
    parameters: give the simulated, true plant for what the motors must deliver).

    With ``L > 0`` the rate ``di/dt`` is the second-order one-sided difference of the required
    current (step :data:`CURRENT_STEP_S`) from each side that stays within the motion (the hold
    before and after it needs none), and the voltage is the one of larger magnitude where the two
    differ (where the desired jerk jumps, e.g. at a quintic's ends). A jump of the desired
    acceleration at the start or end of the motion (a CSV spline's end condition may leave one)
    would need an infinite ``L di/dt``: it is left out, the voltages on either side are counted.

    Parameters
    ----------
    plant : Plant
        The plant that has to follow the motion (``n`` joints).
    trajectory : Trajectory
        Desired motion, ``n`` joints.
    duration : float
        Simulated time, s, > 0.
    points : int
        Grid points over the motion (:func:`required_voltage_grid`).

    Returns
    -------
    RequiredVoltage
        The voltages on the grid and their peaks against ``plant.motors.V_max``.
    """
    t = required_voltage_grid(trajectory, duration, points)
    q, qd, qdd = trajectory.evaluate(t)
    m = plant.motors
    cur = _currents_of(plant, q, qd, qdd)
    V = m.R * cur + (m.kb / m.r) * qd
    inductive = plant.has_inductance
    if inductive:
        h = CURRENT_STEP_S
        start, end = _span(trajectory, float(duration))
        sides = []
        for sign in (1.0, -1.0):   # the right (forward) and the left (backward) difference
            side = np.full_like(V, np.nan)
            ok = (t >= start) & (t <= end) & (t + 2 * sign * h <= end) & (t + 2 * sign * h >= start)
            if np.any(ok):
                tk = t[ok]
                i1, i2 = _currents(plant, trajectory, tk + sign * h), _currents(plant, trajectory, tk + 2 * sign * h)
                side[ok] = V[ok] + m.L * (sign * (-3.0 * cur[ok] + 4.0 * i1 - i2) / (2.0 * h))
            sides.append(side)
        right, left = sides
        V_L = np.where(np.isnan(right) | (np.abs(left) > np.abs(right)), left, right)
        V = np.where(np.isnan(V_L), V, V_L)   # the holds: no change of the current
    return RequiredVoltage(t_s=t, V_V=V, V_max_V=np.asarray(m.V_max, dtype=float).copy(), inductive=inductive)
