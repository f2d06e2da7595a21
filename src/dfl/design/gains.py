"""Step 1 of the digital design: the continuous outer-loop PD gains.

After feedback linearization every joint is the double integrator ``q'' = v``
(docs/method.md §2). The outer loop

    v = qdd_d + Kd (qd_d - qd) + Kp (q_d - q)

makes the tracking error obey ``e'' + Kd e' + Kp e = 0``. This module holds the
gains (:class:`OuterLoopGains`) and three ways to obtain them: LQR on the
double integrator (:func:`lqr_gains`, the paper's way), natural frequency and
damping (:func:`gains_from_natural_frequency`), or given directly
(:func:`gains_direct`).

Note on the paper's weights
---------------------------
The paper prints ``Q = 10000 * diag(I6, 0)`` and ``R = 100 * I6`` but states
``K = [1000 I6, 44.7 I6]``. With ``Q = diag(q1, 0)``, ``R = rho`` the LQR gain is
``K = [sqrt(q1/rho), sqrt(2 sqrt(q1/rho))]``, so the printed weights
(``q1/rho = 100``) would give ``K = [10, 4.47]``. The printed ``K`` needs
``q1/rho = 1e6``; we take the stated ``K`` and use ``q1 = 1e6, rho = 1`` as the
default (docs/method.md §2).
"""

from __future__ import annotations

from dataclasses import dataclass
from numbers import Integral

import numpy as np

__all__ = [
    "PAPER_Q1",
    "PAPER_Q2",
    "PAPER_RHO",
    "OuterLoopGains",
    "lqr_gains",
    "lqr_double_integrator_closed_form",
    "gains_from_natural_frequency",
    "gains_direct",
    "double_integrator",
]

#: Default LQR weights reproducing the paper's K = [1000, 44.72] (q1/rho = 1e6).
PAPER_Q1 = 1.0e6
PAPER_Q2 = 0.0
PAPER_RHO = 1.0


def _check_n_joints(n_joints) -> int:
    if isinstance(n_joints, bool) or not isinstance(n_joints, Integral) or n_joints < 1:
        raise ValueError(f"n_joints must be an integer >= 1, got {n_joints!r}")
    return int(n_joints)


#: Largest position gain accepted, 1/s^2: wn = 1e6 rad/s, far beyond any sampled loop (Ts of microseconds).
MAX_KP = 1e12
#: Largest velocity gain accepted, 1/s.
MAX_KD = 1e7
#: Largest natural frequency accepted, rad/s (``Kp = wn^2 <= MAX_KP``).
MAX_WN = 1e6


def _check_upper(name: str, arr: np.ndarray, upper: float | None, unit: str, why: str) -> None:
    if upper is not None and np.any(arr > upper):
        shown = float(arr[arr > upper][0])
        raise ValueError(f"{name} must be at most {upper:g} {unit} ({why}), got {shown:g}".replace("  ", " "))


def _per_joint(name: str, value, n_joints: int, *, lower: float, strict: bool, hint: str = "",
               upper: float | None = None, unit: str = "", why: str = "") -> np.ndarray:
    """Broadcast a scalar or length-n array to shape (n,) and check its range.

    Raises ValueError naming ``name`` and the allowed range (``upper``: an upper bound
    in ``unit``, with ``why`` it exists).
    """
    rel = ">" if strict else ">="
    allowed = f"a finite number {rel} {lower:g}" + (f" ({hint})" if hint else "")
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be {allowed}, scalar or one per joint, got {value!r}") from None
    if arr.ndim == 0:
        arr = np.full(n_joints, float(arr))
    elif arr.shape != (n_joints,):
        raise ValueError(
            f"{name} must be a scalar or an array of shape ({n_joints},) (one per joint), "
            f"got shape {arr.shape}"
        )
    bad = ~np.isfinite(arr) | ((arr <= lower) if strict else (arr < lower))
    if np.any(bad):
        shown = float(arr[bad][0])
        raise ValueError(f"{name} must be {allowed}, got {shown:g}")
    _check_upper(name, arr, upper, unit, why)
    return arr


_WHY_KP = "wn = 1e6 rad/s, far beyond any sampled loop"


def double_integrator() -> tuple[np.ndarray, np.ndarray]:
    """State-space matrices of one linearized joint, ``q'' = v``.

    Returns
    -------
    A : ndarray, shape (2, 2)
        ``[[0, 1], [0, 0]]``; state ``(q [rad], qd [rad/s])``.
    B : ndarray, shape (2, 1)
        ``[[0], [1]]``; input ``v`` [rad/s^2].
    """
    return np.array([[0.0, 1.0], [0.0, 0.0]]), np.array([[0.0], [1.0]])


@dataclass(frozen=True, eq=False)
class OuterLoopGains:
    """Per-joint PD gains of the outer (linear) loop.

    Parameters
    ----------
    Kp : ndarray, shape (n,)
        Position gains [1/s^2]; finite, > 0.
    Kd : ndarray, shape (n,)
        Velocity gains [1/s]; finite, > 0.

    Notes
    -----
    The error dynamics of joint i are ``s^2 + Kd[i] s + Kp[i]``, i.e.
    natural frequency ``sqrt(Kp)`` [rad/s] and damping ``Kd / (2 sqrt(Kp))``.
    The arrays are stored read-only.
    """

    Kp: np.ndarray
    Kd: np.ndarray

    def __post_init__(self):
        try:
            kp = np.array(self.Kp, dtype=float, ndmin=1)
            kd = np.array(self.Kd, dtype=float, ndmin=1)
        except (TypeError, ValueError):
            raise ValueError(f"Kp and Kd must be arrays of finite numbers > 0, one per joint, "
                             f"got Kp={self.Kp!r}, Kd={self.Kd!r}") from None
        if kp.ndim != 1 or kp.size < 1:
            raise ValueError(f"Kp must be a 1-D array of shape (n,) with n >= 1, got shape {kp.shape}")
        if kd.shape != kp.shape:
            raise ValueError(f"Kd must have the same shape as Kp {kp.shape}, got {kd.shape}")
        for name, arr in (("Kp", kp), ("Kd", kd)):
            bad = ~np.isfinite(arr) | (arr <= 0)
            if np.any(bad):
                raise ValueError(f"{name} must be finite numbers > 0, got {float(arr[bad][0]):g}")
        kp.setflags(write=False)
        kd.setflags(write=False)
        object.__setattr__(self, "Kp", kp)
        object.__setattr__(self, "Kd", kd)

    @property
    def n_joints(self) -> int:
        """Number of joints ``n``."""
        return int(self.Kp.size)

    @property
    def natural_frequency(self) -> np.ndarray:
        """Natural frequency of the error dynamics, shape (n,) [rad/s]."""
        return np.sqrt(self.Kp)

    @property
    def damping(self) -> np.ndarray:
        """Damping ratio of the error dynamics, shape (n,) [-]."""
        return self.Kd / (2.0 * np.sqrt(self.Kp))

    def as_matrix(self) -> np.ndarray:
        """The paper's state-feedback matrix ``K = [diag(Kp), diag(Kd)]``, shape (n, 2n)."""
        return np.hstack([np.diag(self.Kp), np.diag(self.Kd)])

    def controller_tf(self, joint: int = 0):
        """Continuous PD acting on the error, ``C(s) = Kd s + Kp``, as ``control.TransferFunction``.

        This is improper (no derivative filter); python-control can evaluate it
        but cannot discretize it (see :mod:`dfl.design.discretize`).
        """
        import control

        j = _check_joint(joint, self.n_joints)
        return control.tf([self.Kd[j], self.Kp[j]], [1.0])


def _check_joint(joint, n_joints: int) -> int:
    if isinstance(joint, bool) or not isinstance(joint, Integral) or not 0 <= int(joint) < n_joints:
        raise ValueError(f"joint must be an integer in [0, {n_joints - 1}], got {joint!r}")
    return int(joint)


def lqr_double_integrator_closed_form(q1, q2, rho) -> tuple[np.ndarray, np.ndarray]:
    """Closed-form LQR gain of the double integrator.

    For ``A = [[0,1],[0,0]], B = [0,1]^T, Q = diag(q1, q2), R = rho`` the
    algebraic Riccati equation solves by hand to

        Kp = sqrt(q1 / rho),   Kd = sqrt(2 sqrt(q1 / rho) + q2 / rho).

    Parameters
    ----------
    q1, q2, rho : float or ndarray
        Weights (broadcast together); no validation beyond numpy's.

    Returns
    -------
    Kp, Kd : ndarray
        Gains [1/s^2], [1/s] with the broadcast shape.
    """
    q1, q2, rho = np.broadcast_arrays(np.asarray(q1, float), np.asarray(q2, float), np.asarray(rho, float))
    kp = np.sqrt(q1 / rho)
    kd = np.sqrt(2.0 * kp + q2 / rho)
    return kp, kd


def lqr_gains(q1=PAPER_Q1, rho=PAPER_RHO, n_joints: int = 6, q2=PAPER_Q2) -> OuterLoopGains:
    """LQR outer-loop gains, one double integrator per joint.

    Minimizes ``int (q1 e^2 + q2 e'^2 + rho v^2) dt`` for each joint. The
    algebraic Riccati equation of the double integrator has the closed-form
    solution of :func:`lqr_double_integrator_closed_form`, which is used here: it
    is exact to rounding, costs microseconds and needs neither python-control nor
    scipy (so that ``dfl validate`` starts fast). The tests check it against
    ``control.lqr`` (a Schur-method Riccati solver) over a range of weights.

    Parameters
    ----------
    q1 : float or array_like, shape (n,)
        Position-error weight [1/rad^2]; must be > 0 (``Q = diag(q1, q2)``
        positive semidefinite, and ``q1 > 0`` makes the design stabilizing).
        Default 1e6 (with ``rho = 1``: the paper's K = [1000, 44.72]).
    rho : float or array_like, shape (n,)
        Input weight [s^4/rad^2]; must be > 0. Default 1.
    n_joints : int
        Number of joints n >= 1. Default 6.
    q2 : float or array_like, shape (n,)
        Velocity-error weight [s^2/rad^2]; must be >= 0. Default 0.

    Returns
    -------
    OuterLoopGains

    Notes
    -----
    The paper's printed ``Q = 10000, R = 100`` is a typo: it gives
    ``K = [10, 4.47]``; the K the paper states, ``[1000, 44.7]``, needs
    ``q1/rho = 1e6`` (docs/method.md §2).

    Raises
    ------
    ValueError
        If a weight is out of range or has the wrong shape.
    """
    n = _check_n_joints(n_joints)
    q1a = _per_joint("q1", q1, n, lower=0.0, strict=True,
                     hint="Q = diag(q1, q2) must be positive semidefinite and q1 > 0 for a stabilizing design")
    q2a = _per_joint("q2", q2, n, lower=0.0, strict=False, hint="Q = diag(q1, q2) must be positive semidefinite")
    rhoa = _per_joint("rho", rho, n, lower=0.0, strict=True, hint="R = rho must be positive definite")
    with np.errstate(over="ignore", divide="ignore", invalid="ignore"):
        kp, kd = lqr_double_integrator_closed_form(q1a, q2a, rhoa)
    for i in range(n):
        if not (np.isfinite(kp[i]) and kp[i] <= MAX_KP and np.isfinite(kd[i]) and kd[i] <= MAX_KD):
            raise ValueError(f"q1 = {q1a[i]:g}, q2 = {q2a[i]:g}, rho = {rhoa[i]:g} give Kp = sqrt(q1/rho) = "
                             f"{kp[i]:.3g} 1/s^2 and Kd = {kd[i]:.3g} 1/s; the gains must be at most "
                             f"Kp = {MAX_KP:g} 1/s^2 and Kd = {MAX_KD:g} 1/s ({_WHY_KP}): "
                             "lower q1 (or q2) or raise rho")
    return OuterLoopGains(kp, kd)


def gains_from_natural_frequency(wn, zeta, n_joints: int = 6) -> OuterLoopGains:
    """Gains placing the error dynamics at ``s^2 + 2 zeta wn s + wn^2``.

    Parameters
    ----------
    wn : float or array_like, shape (n,)
        Natural frequency [rad/s], > 0.
    zeta : float or array_like, shape (n,)
        Damping ratio [-], > 0.
    n_joints : int
        Number of joints n >= 1.

    Returns
    -------
    OuterLoopGains
        ``Kp = wn^2``, ``Kd = 2 zeta wn``.
    """
    n = _check_n_joints(n_joints)
    w = _per_joint("wn", wn, n, lower=0.0, strict=True, hint="rad/s", upper=MAX_WN, unit="rad/s",
                   why="far beyond any sampled loop")
    z = _per_joint("zeta", zeta, n, lower=0.0, strict=True)
    kd = 2.0 * z * w
    if np.any(kd > MAX_KD):
        i = int(np.argmax(kd > MAX_KD))
        raise ValueError(f"zeta = {z[i]:g} with wn = {w[i]:g} rad/s gives Kd = 2 zeta wn = {kd[i]:.3g} 1/s, above "
                         f"the largest allowed {MAX_KD:g} 1/s: lower zeta or wn")
    return OuterLoopGains(w**2, kd)


def gains_direct(Kp, Kd, n_joints: int = 6) -> OuterLoopGains:
    """Gains given directly.

    Parameters
    ----------
    Kp : float or array_like, shape (n,)
        Position gain [1/s^2], > 0.
    Kd : float or array_like, shape (n,)
        Velocity gain [1/s], > 0.
    n_joints : int
        Number of joints n >= 1.
    """
    n = _check_n_joints(n_joints)
    return OuterLoopGains(
        _per_joint("Kp", Kp, n, lower=0.0, strict=True, hint="1/s^2", upper=MAX_KP, unit="1/s^2", why=_WHY_KP),
        _per_joint("Kd", Kd, n, lower=0.0, strict=True, hint="1/s", upper=MAX_KD, unit="1/s",
                   why="far beyond any sampled loop"),
    )
