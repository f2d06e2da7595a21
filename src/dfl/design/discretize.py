"""Step 4: digitizing the PD outer-loop controller.

The controller acting on the tracking error ``e = q_d - q`` is the PD
``C(s) = Kd s + Kp`` (docs/method.md §4). It is improper, so ``control.sample_system``
/ ``c2d`` refuse it ("Improper transfer function"); the substitutions below are
done by hand on the two coefficients. The filtered variant is proper and is
cross-checked against ``control.sample_system(..., method='tustin')`` in the
tests.

Methods (``DISCRETIZATION_METHODS``), per joint, ``c = 2/Ts``:

``tustin``
    ``s = c (z-1)/(z+1)``:
    ``D(z) = ((Kp + c Kd) z + (Kp - c Kd)) / (z + 1)``.
    Paper, Ts = 0.01 s: ``(9944.27 z - 7944.27)/(z + 1)``.
``prewarp``
    ``s = (w / tan(w Ts/2)) (z-1)/(z+1)``: Tustin with the frequency axis
    matched at ``w`` (``D(e^{j w Ts}) = Kp + j w Kd`` exactly); needs
    ``0 < w Ts < pi``. Paper: w = 20 rad/s, ``(9914.44 z - 7914.44)/(z + 1)``.
``backward``
    ``s = (z-1)/(Ts z)``: ``D(z) = ((Kp + Kd/Ts) z - Kd/Ts)/z``; no pole at
    z = -1 (so no cancellation with the ZOH zero, see
    :mod:`dfl.design.stability`).
``filtered_tustin``
    ``C_f(s) = Kp + Kd s / (tau s + 1)`` then Tustin. Default
    ``tau = Td / N`` with ``Td = Kd/Kp`` and ``N = 10`` (the usual PID
    derivative-filter rule, Astrom & Hagglund; Astrom & Wittenmark,
    Computer-Controlled Systems §8): for the paper's gains
    ``tau = 4.47 ms``, filter corner ``1/tau = 224 rad/s``, above the
    closed-loop bandwidth (65 rad/s) and below the Nyquist frequency
    ``pi/Ts = 314 rad/s`` at Ts = 0.01 s. Its Tustin pole is
    ``z = (tau c - 1)/(tau c + 1)`` (-0.056 for the paper's case), i.e. not at
    -1. Identity: ``tau = Ts/2`` puts that pole at z = 0 and gives exactly
    the ``backward`` controller.

Difference equation of a controller ``D(z) = (b0 z^m + ... + bm)/(z^m + a1 z^(m-1) + ... + am)``::

    u[k] = -a1 u[k-1] - ... - am u[k-m] + b0 e[k] + b1 e[k-1] + ... + bm e[k-m]
"""

from __future__ import annotations

from dataclasses import dataclass, field
from types import MappingProxyType

import numpy as np

from .gains import OuterLoopGains, _check_joint, _per_joint
from .sampling import check_sampling_period

__all__ = [
    "DISCRETIZATION_METHODS",
    "DEFAULT_PREWARP_RAD_S",
    "DEFAULT_DERIVATIVE_FILTER_N",
    "DiscreteController",
    "discretize_pd",
    "check_prewarp",
]

#: Registry: method name -> one-line description (for the CLI and reports).
DISCRETIZATION_METHODS = MappingProxyType(
    {
        "tustin": "bilinear s = (2/Ts)(z-1)/(z+1); controller pole at z = -1",
        "prewarp": "bilinear with frequency prewarping at w: s = (w/tan(w Ts/2))(z-1)/(z+1)",
        "backward": "backward difference s = (z-1)/(Ts z); controller pole at z = 0",
        "filtered_tustin": "PD with derivative filter Kp + Kd s/(tau s + 1), then bilinear",
    }
)

#: The paper's prewarping frequency (Fig. 11) [rad/s].
DEFAULT_PREWARP_RAD_S = 20.0
#: Default derivative-filter ratio N in tau = (Kd/Kp)/N.
DEFAULT_DERIVATIVE_FILTER_N = 10.0

#: What :func:`check_prewarp` says when it refuses, by default (the words of :func:`discretize_pd`).
PREWARP_MESSAGE = ("prewarp must be a finite frequency with 0 < prewarp * Ts < pi, i.e. 0 < prewarp < "
                   "pi/Ts = {limit:.6g} rad/s for Ts = {Ts:g} s, got prewarp = {w!r} rad/s")


def check_prewarp(prewarp, Ts: float, message: str = PREWARP_MESSAGE) -> float:
    """The rule of prewarped Tustin: ``0 < prewarp * Ts < pi`` (``tan(prewarp Ts / 2)`` finite and > 0).

    The one definition of the rule; the design spec, the pipeline, :func:`discretize_pd`
    and the study validation all call it, each naming the values its own way.

    Parameters
    ----------
    prewarp : float
        Prewarping frequency ``w`` [rad/s].
    Ts : float
        Sampling period [s], finite, > 0 (checked by the caller).
    message : str
        Format of the refusal, with the fields ``w`` (the value given), ``Ts``,
        ``limit`` (``pi/Ts``, rad/s) and ``product`` (``w Ts``).

    Returns
    -------
    float
        ``prewarp`` as a float.

    Raises
    ------
    ValueError
        ``prewarp`` not a finite number with ``0 < prewarp * Ts < pi`` (``pi`` itself
        refused: ``tan(pi/2)`` is infinite).
    """
    try:
        wf = float(prewarp)
    except (TypeError, ValueError):
        wf = float("nan")
    if isinstance(prewarp, bool) or not np.isfinite(wf) or wf <= 0 or wf * Ts >= np.pi:
        raise ValueError(message.format(w=prewarp, Ts=Ts, limit=np.pi / Ts, product=wf * Ts))
    return wf


@dataclass(frozen=True, eq=False)
class DiscreteController:
    """Per-joint discrete controller ``D(z) = num(z)/den(z)`` acting on the error.

    Attributes
    ----------
    num : ndarray, shape (n, m)
        Numerator coefficients per joint, highest power of z first.
    den : ndarray, shape (n, m)
        Denominator coefficients per joint, highest power of z first, monic
        (``den[:, 0] == 1``). Same width as ``num`` (``num`` is left-padded
        with zeros when its degree is lower).
    Ts : float
        Sampling period [s].
    method : str
        Key of :data:`DISCRETIZATION_METHODS`.
    params : dict
        Method parameters, e.g. ``{"Kp": ..., "Kd": ..., "prewarp_rad_s": 20.0}``
        or ``{"derivative_filter_tau_s": ndarray (n,)}``.
    """

    num: np.ndarray
    den: np.ndarray
    Ts: float
    method: str
    params: dict = field(default_factory=dict)

    def __post_init__(self):
        num = np.array(self.num, dtype=float, ndmin=2)
        den = np.array(self.den, dtype=float, ndmin=2)
        if num.ndim != 2 or den.ndim != 2 or num.shape[0] != den.shape[0]:
            raise ValueError(f"num and den must be (n, m) arrays with the same n, got {num.shape} and {den.shape}")
        if num.shape[1] > den.shape[1]:
            raise ValueError("num must not have a higher degree than den (the controller must be causal)")
        if num.shape[1] < den.shape[1]:
            num = np.hstack([np.zeros((num.shape[0], den.shape[1] - num.shape[1])), num])
        if not np.allclose(den[:, 0], 1.0, rtol=0, atol=1e-14):
            raise ValueError("den must be monic (den[:, 0] == 1)")
        if not (np.all(np.isfinite(num)) and np.all(np.isfinite(den))):
            raise ValueError("num and den must be finite")
        check_sampling_period(self.Ts)
        num.setflags(write=False)
        den.setflags(write=False)
        object.__setattr__(self, "num", num)
        object.__setattr__(self, "den", den)
        object.__setattr__(self, "Ts", float(self.Ts))

    @property
    def n_joints(self) -> int:
        return int(self.num.shape[0])

    def tf(self, joint: int = 0):
        """``D(z)`` of one joint as ``control.TransferFunction`` with ``dt = Ts``."""
        import control

        j = _check_joint(joint, self.n_joints)
        return control.tf(self.num[j], self.den[j], self.Ts)

    def evaluate(self, omega) -> np.ndarray:
        """Frequency response ``D(e^{j omega Ts})``.

        Parameters
        ----------
        omega : array_like, shape (k,)
            Frequencies [rad/s].

        Returns
        -------
        ndarray, complex, shape (n, k)
        """
        w = np.array(omega, dtype=float, ndmin=1)
        z = np.exp(1j * w * self.Ts)
        return np.array([np.polyval(self.num[j], z) / np.polyval(self.den[j], z) for j in range(self.n_joints)])

    def difference_equation(self, joint: int = 0, digits: int = 6) -> str:
        """The controller as a difference equation from error ``e`` to output ``u``.

        Example (paper, Tustin): ``u[k] = -1 u[k-1] + 9944.27 e[k] - 7944.27 e[k-1]``.
        """
        j = _check_joint(joint, self.n_joints)
        a, b = self.den[j], self.num[j]
        terms = []
        for i in range(1, a.size):
            if a[i] != 0:
                terms.append((-a[i], f"u[k-{i}]"))
        for i in range(b.size):
            if b[i] != 0:
                terms.append((b[i], "e[k]" if i == 0 else f"e[k-{i}]"))
        if not terms:
            return "u[k] = 0"
        out = []
        for idx, (c, sym) in enumerate(terms):
            mag = f"{abs(c):.{digits}g}"
            if idx == 0:
                out.append(("-" if c < 0 else "") + f"{mag} {sym}")
            else:
                out.append(("- " if c < 0 else "+ ") + f"{mag} {sym}")
        return "u[k] = " + " ".join(out)


def _tustin_pd(kp, kd, c):
    num = np.column_stack([kp + c * kd, kp - c * kd])
    den = np.column_stack([np.ones_like(kp), np.ones_like(kp)])
    return num, den


def discretize_pd(
    gains: OuterLoopGains,
    Ts: float,
    method: str = "tustin",
    prewarp: float | None = None,
    derivative_filter_tau=None,
) -> DiscreteController:
    """Discretize the PD ``C(s) = Kd s + Kp`` of every joint.

    Parameters
    ----------
    gains : OuterLoopGains
        Continuous gains, n joints.
    Ts : float
        Sampling period [s], finite, > 0.
    method : str
        One of :data:`DISCRETIZATION_METHODS`: ``"tustin"`` (default),
        ``"prewarp"``, ``"backward"``, ``"filtered_tustin"``.
    prewarp : float, optional
        Only for ``method="prewarp"``: matching frequency ``w`` [rad/s] with
        ``0 < w Ts < pi``. Default 20 rad/s (the paper's Fig. 11).
    derivative_filter_tau : float or array_like, shape (n,), optional
        Only for ``method="filtered_tustin"``: filter time constant ``tau``
        [s], > 0. Default ``(Kd/Kp)/10`` per joint.

    Returns
    -------
    DiscreteController

    Raises
    ------
    ValueError
        Unknown method (the message lists the allowed names), ``Ts`` not a
        finite number > 0, ``prewarp`` out of ``(0, pi/Ts)``, ``tau <= 0``, or
        a parameter given to a method that does not use it.
    """
    if not isinstance(gains, OuterLoopGains):
        raise ValueError(f"gains must be an OuterLoopGains, got {type(gains).__name__}")
    if method not in DISCRETIZATION_METHODS:
        raise ValueError(f"method must be one of {sorted(DISCRETIZATION_METHODS)}, got {method!r}")
    ts = check_sampling_period(Ts)
    if prewarp is not None and method != "prewarp":
        raise ValueError(f"prewarp is only used by method='prewarp', got method={method!r}")
    if derivative_filter_tau is not None and method != "filtered_tustin":
        raise ValueError(
            f"derivative_filter_tau is only used by method='filtered_tustin', got method={method!r}"
        )
    kp, kd = np.array(gains.Kp), np.array(gains.Kd)
    params: dict = {"Kp": kp, "Kd": kd}

    if method == "tustin":
        num, den = _tustin_pd(kp, kd, 2.0 / ts)
    elif method == "prewarp":
        wf = check_prewarp(DEFAULT_PREWARP_RAD_S if prewarp is None else prewarp, ts)
        c = wf / np.tan(wf * ts / 2.0)
        num, den = _tustin_pd(kp, kd, c)
        params["prewarp_rad_s"] = wf
        params["bilinear_constant"] = float(c)
    elif method == "backward":
        num = np.column_stack([kp + kd / ts, -kd / ts])
        den = np.column_stack([np.ones_like(kp), np.zeros_like(kp)])
    else:  # filtered_tustin
        if derivative_filter_tau is None:
            tau = (kd / kp) / DEFAULT_DERIVATIVE_FILTER_N
            params["derivative_filter_N"] = DEFAULT_DERIVATIVE_FILTER_N
        else:
            tau = _per_joint("derivative_filter_tau", derivative_filter_tau, gains.n_joints,
                             lower=0.0, strict=True, hint="s")
        c = 2.0 / ts
        b1 = (kp * tau + kd) * c + kp
        b0 = kp - (kp * tau + kd) * c
        a1 = tau * c + 1.0
        a0 = 1.0 - tau * c
        num = np.column_stack([b1 / a1, b0 / a1])
        den = np.column_stack([np.ones_like(kp), a0 / a1])
        params["derivative_filter_tau_s"] = np.array(tau)
    for v in params.values():
        if isinstance(v, np.ndarray):
            v.setflags(write=False)
    return DiscreteController(num=num, den=den, Ts=ts, method=method, params=params)
