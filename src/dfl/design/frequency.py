"""Step 2a: closed-loop frequency response and bandwidth of the continuous design.

With the outer PD loop around ``q'' = v`` the reference-to-output transfer of
joint i is (docs/method.md §2)

    T(s) = (Kd s + Kp) / (s^2 + Kd s + Kp).

Its bandwidth drives the choice of the sampling period (docs/method.md §3).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .gains import OuterLoopGains, _check_joint

__all__ = [
    "ClosedLoopFrequencyResponse",
    "closed_loop_tf",
    "closed_loop_frequency_response",
    "bandwidth",
    "HALF_POWER_DB",
]

#: The half-power level 20 log10(1/sqrt(2)) = -3.0103 dB.
HALF_POWER_DB = 20.0 * np.log10(1.0 / np.sqrt(2.0))


def _check_gains(gains) -> OuterLoopGains:
    if not isinstance(gains, OuterLoopGains):
        raise ValueError(f"gains must be an OuterLoopGains, got {type(gains).__name__}")
    return gains


def closed_loop_tf(gains: OuterLoopGains, joint: int = 0):
    """``T(s) = (Kd s + Kp)/(s^2 + Kd s + Kp)`` of one joint as ``control.TransferFunction``."""
    import control

    g = _check_gains(gains)
    j = _check_joint(joint, g.n_joints)
    return control.tf([g.Kd[j], g.Kp[j]], [1.0, g.Kd[j], g.Kp[j]])


@dataclass(frozen=True, eq=False)
class ClosedLoopFrequencyResponse:
    """Frequency response of ``T(j omega)`` for every joint.

    Attributes
    ----------
    omega : ndarray, shape (k,)
        Frequencies [rad/s].
    magnitude : ndarray, shape (n, k)
        ``|T(j omega)|`` (absolute, not dB).
    phase : ndarray, shape (n, k)
        ``angle T(j omega)`` [rad], unwrapped along omega.
    """

    omega: np.ndarray
    magnitude: np.ndarray
    phase: np.ndarray

    @property
    def magnitude_db(self) -> np.ndarray:
        """``20 log10 |T|``, shape (n, k) [dB]."""
        return 20.0 * np.log10(self.magnitude)

    @property
    def phase_deg(self) -> np.ndarray:
        """Phase in degrees, shape (n, k)."""
        return np.degrees(self.phase)


def closed_loop_frequency_response(gains: OuterLoopGains, omega) -> ClosedLoopFrequencyResponse:
    """Evaluate ``T(j omega)`` for each joint.

    The numbers of ``control.frequency_response(closed_loop_tf(gains, j), omega)`` (the same
    Horner evaluation of numerator and denominator at ``s = j omega``), without importing
    python-control and scipy.signal (0.7 s at the start of ``dfl reproduce``);
    tests/design/test_frequency.py compares them.

    Parameters
    ----------
    gains : OuterLoopGains
        Outer-loop gains, n joints.
    omega : array_like, shape (k,)
        Frequencies [rad/s], finite and > 0.

    Returns
    -------
    ClosedLoopFrequencyResponse
        magnitude and phase of shape (n, k).
    """
    g = _check_gains(gains)
    w = np.array(omega, dtype=float, ndmin=1)
    if w.ndim != 1 or w.size == 0 or not np.all(np.isfinite(w)) or np.any(w <= 0):
        raise ValueError("omega must be a non-empty 1-D array of finite frequencies > 0 rad/s")
    mag = np.empty((g.n_joints, w.size))
    ph = np.empty((g.n_joints, w.size))
    done: dict[tuple[float, float], int] = {}
    for j in range(g.n_joints):
        key = (g.Kp[j], g.Kd[j])
        if key in done:
            mag[j], ph[j] = mag[done[key]], ph[done[key]]
            continue
        s = (1j * w).astype(complex)
        resp = np.polyval(np.array([g.Kd[j], g.Kp[j]], dtype=float), s) / np.polyval(
            np.array([1.0, g.Kd[j], g.Kp[j]], dtype=float), s)
        mag[j] = np.abs(resp)
        ph[j] = np.angle(resp)
        done[key] = j
    for a in (w, mag, ph):
        a.setflags(write=False)
    return ClosedLoopFrequencyResponse(w, mag, ph)


def bandwidth(gains: OuterLoopGains, dbdrop: float | None = -3.0) -> np.ndarray:
    """Exact closed-loop bandwidth of each joint.

    The bandwidth is the frequency where ``|T(j w)|`` falls to ``g`` (DC gain
    is 1). With ``x = w^2`` and ``beta = 1/g^2 - 1``,
    ``|T|^2 = g^2`` is the quadratic

        x^2 - (2 Kp + beta Kd^2) x - beta Kp^2 = 0,

    whose roots have product ``-beta Kp^2 < 0``: exactly one is positive, so
    ``|T|`` crosses ``g`` exactly once and

        w_b = sqrt( (p + sqrt(p^2 + 4 beta Kp^2)) / 2 ),  p = 2 Kp + beta Kd^2.

    Parameters
    ----------
    gains : OuterLoopGains
        Outer-loop gains, n joints.
    dbdrop : float or None
        Level in dB (< 0). The default -3 is python-control's
        ``control.bandwidth`` convention (``g = 10^(-3/20)``) and gives the
        65.0 rad/s of docs/method.md §3; ``None`` is the exact half-power point
        ``g = 1/sqrt(2)`` (-3.0103 dB).

    Returns
    -------
    ndarray, shape (n,)
        Bandwidth [rad/s]. Paper gains (Kp = 1000, Kd = 44.72): 65.085 rad/s at
        half power, 65.008 rad/s at -3 dB (the paper reads ~64.9 off its plot).
    """
    g = _check_gains(gains)
    if dbdrop is None:
        beta = 1.0
    else:
        try:
            db = float(dbdrop)
        except (TypeError, ValueError):
            raise ValueError(f"dbdrop must be a finite number < 0 dB, got {dbdrop!r}") from None
        if not np.isfinite(db) or db >= 0:
            raise ValueError(f"dbdrop must be a finite number < 0 dB, got {dbdrop!r}")
        beta = 10.0 ** (-db / 10.0) - 1.0  # 1/g^2 - 1
    kp, kd = g.Kp, g.Kd
    p = 2.0 * kp + beta * kd**2
    x = 0.5 * (p + np.sqrt(p**2 + 4.0 * beta * kp**2))
    wb = np.sqrt(x)
    wb.setflags(write=False)
    return wb
