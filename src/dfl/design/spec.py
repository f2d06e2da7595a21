"""The inputs of the digital design: :class:`DesignSpec`, checked when it is made.

The outer-loop gains one of three ways (LQR weights, ``Kp``/``Kd`` directly, or
``wn``/``zeta``), the sampling rule and period, the discretization methods, the
computation delays and the further sampling periods to analyse. The defaults are
the paper's design (docs/method.md §2-6); :func:`dfl.design.run_design` runs it.
"""

from __future__ import annotations

from dataclasses import dataclass
from numbers import Integral

import numpy as np

from .discretize import DEFAULT_PREWARP_RAD_S, DISCRETIZATION_METHODS, check_prewarp
from .frequency import bandwidth as _bandwidth
from .gains import (PAPER_Q1, PAPER_Q2, PAPER_RHO, OuterLoopGains, _check_n_joints, gains_direct,
                    gains_from_natural_frequency, lqr_gains)
from .sampling import PAPER_TS, check_sampling_period, choose_sampling

__all__ = ["DesignSpec", "DEFAULT_METHODS"]

DEFAULT_METHODS = ("tustin", "prewarp", "backward", "filtered_tustin")
#: The words of the spec when the prewarp rule (:func:`~dfl.design.discretize.check_prewarp`) fails.
_PREWARP_MESSAGE = ("prewarp_rad_s must satisfy prewarp_rad_s * Ts < pi for every analysed Ts: "
                    "{w:g} rad/s x {Ts:g} s >= pi (limit {limit:.6g} rad/s)")


def _tuple(name, value):
    if isinstance(value, (str, bytes)) or not hasattr(value, "__iter__"):
        raise ValueError(f"{name} must be a sequence, got {value!r}")
    return tuple(value)


@dataclass(frozen=True)
class DesignSpec:
    """Inputs of the digital design.

    The outer-loop gains come from exactly one of three groups (all ``None``
    -> the paper's LQR ``q1 = 1e6, q2 = 0, rho = 1``, K = [1000, 44.72]):

    * LQR: ``q1`` [1/rad^2] (> 0), ``q2`` [s^2/rad^2] (>= 0, default 0),
      ``rho`` [s^4/rad^2] (> 0, default 1);
    * direct: ``Kp`` [1/s^2] and ``Kd`` [1/s] (> 0);
    * natural frequency: ``wn`` [rad/s] and ``zeta`` [-] (> 0).

    Each may be a scalar or a sequence of ``n_joints`` values.

    Attributes
    ----------
    n_joints : int
        Number of joints (default 6, PUMA 560).
    factor_range : (float, float)
        Allowed ``omega_s / omega_b`` (default (10, 20)).
    Ts : float or None
        Sampling period [s]; default the paper's 0.01 s. ``None``: the longest
        period inside every joint's range.
    methods : tuple of str
        Discretization methods (keys of ``DISCRETIZATION_METHODS``).
    prewarp_rad_s : float
        Prewarping frequency for ``"prewarp"`` [rad/s] (default 20).
    derivative_filter_tau_s : float or None
        Filter time constant for ``"filtered_tustin"`` [s] (None: (Kd/Kp)/10).
    delays : tuple of int
        Computation delays analysed [samples] (default (0, 1)).
    compare_Ts : tuple of float
        Further sampling periods [s] analysed with every method and delay
        (default (0.02,): where the one-sample delay destabilizes Tustin).
    bandwidth_dbdrop : float or None
        Level defining the bandwidth, dB (default -3, python-control's
        convention: 65.0 rad/s for the paper's gains); None: the exact
        half-power point (-3.0103 dB, 65.085 rad/s).
    """

    q1: object = None
    q2: object = None
    rho: object = None
    Kp: object = None
    Kd: object = None
    wn: object = None
    zeta: object = None
    n_joints: int = 6
    factor_range: tuple = (10.0, 20.0)
    Ts: float | None = PAPER_TS
    methods: tuple = DEFAULT_METHODS
    prewarp_rad_s: float = DEFAULT_PREWARP_RAD_S
    derivative_filter_tau_s: float | None = None
    delays: tuple = (0, 1)
    compare_Ts: tuple = (0.02,)
    bandwidth_dbdrop: float | None = -3.0

    def __post_init__(self):
        _check_n_joints(self.n_joints)
        groups = {
            "lqr (q1, q2, rho)": any(v is not None for v in (self.q1, self.q2, self.rho)),
            "direct (Kp, Kd)": any(v is not None for v in (self.Kp, self.Kd)),
            "natural frequency (wn, zeta)": any(v is not None for v in (self.wn, self.zeta)),
        }
        given = [k for k, v in groups.items() if v]
        if len(given) > 1:
            raise ValueError(f"give the gains exactly one way, got {' and '.join(given)}")
        if groups["direct (Kp, Kd)"] and (self.Kp is None or self.Kd is None):
            raise ValueError("Kp and Kd must be given together")
        if groups["natural frequency (wn, zeta)"] and (self.wn is None or self.zeta is None):
            raise ValueError("wn and zeta must be given together")
        for name in ("q1", "q2", "rho", "Kp", "Kd", "wn", "zeta"):
            v = getattr(self, name)
            if v is not None and np.ndim(v) > 0:
                object.__setattr__(self, name, tuple(float(x) for x in np.asarray(v, float).ravel()))
        self.gains()  # validates the gain inputs (ValueError naming the parameter)

        fr = _tuple("factor_range", self.factor_range)
        object.__setattr__(self, "factor_range", fr)
        choose_sampling(1.0, fr)  # validates factor_range
        if self.Ts is not None:
            check_sampling_period(self.Ts)
        methods = _tuple("methods", self.methods)
        if not methods:
            raise ValueError(f"methods must name at least one of {sorted(DISCRETIZATION_METHODS)}")
        for m in methods:
            if m not in DISCRETIZATION_METHODS:
                raise ValueError(f"methods: each must be one of {sorted(DISCRETIZATION_METHODS)}, got {m!r}")
        if len(set(methods)) != len(methods):
            raise ValueError(f"methods must not repeat a name, got {methods!r}")
        object.__setattr__(self, "methods", methods)
        delays = _tuple("delays", self.delays)
        if not delays:
            raise ValueError("delays must hold at least one integer >= 0 (samples)")
        for d in delays:
            if isinstance(d, bool) or not isinstance(d, Integral) or d < 0:
                raise ValueError(f"delays: each must be an integer >= 0 (samples), got {d!r}")
        object.__setattr__(self, "delays", tuple(int(d) for d in delays))
        cts = _tuple("compare_Ts", self.compare_Ts)
        for t in cts:
            check_sampling_period(t, "compare_Ts")
        object.__setattr__(self, "compare_Ts", tuple(float(t) for t in cts))
        w = self.prewarp_rad_s
        if isinstance(w, bool) or not isinstance(w, (int, float, np.floating, np.integer)) or not (
            np.isfinite(w) and w > 0
        ):
            raise ValueError(f"prewarp_rad_s must be a finite frequency > 0 rad/s, got {w!r}")
        if "prewarp" in methods:
            for ts in ((self.Ts,) if self.Ts is not None else ()) + tuple(cts):
                check_prewarp(w, ts, _PREWARP_MESSAGE)
        if self.derivative_filter_tau_s is not None:
            t = self.derivative_filter_tau_s
            if isinstance(t, bool) or not isinstance(t, (int, float, np.floating, np.integer)) or not (
                np.isfinite(t) and t > 0
            ):
                raise ValueError(f"derivative_filter_tau_s must be a finite number > 0 s, got {t!r}")
        if self.bandwidth_dbdrop is not None:
            _bandwidth(gains_direct(1.0, 1.0, 1), self.bandwidth_dbdrop)  # validates

    @property
    def gain_source(self) -> str:
        """``"lqr"``, ``"direct"`` or ``"natural_frequency"``."""
        if self.Kp is not None:
            return "direct"
        if self.wn is not None:
            return "natural_frequency"
        return "lqr"

    def lqr_weights(self) -> dict | None:
        """The LQR weights used (defaults filled in), or None for other sources."""
        if self.gain_source != "lqr":
            return None
        return {
            "q1": PAPER_Q1 if self.q1 is None else self.q1,
            "q2": PAPER_Q2 if self.q2 is None else self.q2,
            "rho": PAPER_RHO if self.rho is None else self.rho,
        }

    def gains(self) -> OuterLoopGains:
        """Step 1: the outer-loop gains this spec describes."""
        src = self.gain_source
        if src == "direct":
            return gains_direct(_arr(self.Kp), _arr(self.Kd), self.n_joints)
        if src == "natural_frequency":
            return gains_from_natural_frequency(_arr(self.wn), _arr(self.zeta), self.n_joints)
        w = self.lqr_weights()
        assert w is not None  # the source is "lqr" here
        return lqr_gains(_arr(w["q1"]), _arr(w["rho"]), self.n_joints, q2=_arr(w["q2"]))


def _arr(v):
    return np.asarray(v, float) if isinstance(v, tuple) else v

