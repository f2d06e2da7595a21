"""What the digital design computed, :class:`DesignResult`, and its plain-data form.

:meth:`DesignResult.to_dict` is the design as JSON-serialisable data (``dfl design
--json``, ``summary.json["design"]``): lists per joint, polynomials highest power
first, complex numbers as ``[re, im]``, infinite or undefined values as ``null``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from numbers import Integral

import numpy as np

from .discretize import DISCRETIZATION_METHODS
from .gains import OuterLoopGains
from .jury_table import JuryResult
from .sampling import SamplingChoice
from .spec import DesignSpec
from .stability import LoopAnalysis

__all__ = ["DesignResult"]


@dataclass(frozen=True, eq=False)
class DesignResult:
    """Everything :func:`run_design` computed.

    Attributes
    ----------
    spec : DesignSpec
    gains : OuterLoopGains
    bandwidth_rad_s : ndarray, shape (n,)
        Closed-loop bandwidth per joint [rad/s].
    sampling : SamplingChoice
    controllers : dict
        method name -> DiscreteController at ``sampling.Ts_s``.
    stability : tuple of LoopAnalysis
        For every method in ``spec.methods`` and delay in ``spec.delays`` (in
        that order) and every group of joints with identical gains.
    comparisons : tuple of LoopAnalysis
        The same at each of ``spec.compare_Ts``.
    joint_groups : tuple of tuple of int
        Joints sharing identical gains; each analysis is done for the first
        joint of a group and holds for all of it.
    warnings : tuple of str
    """

    spec: DesignSpec
    gains: OuterLoopGains
    bandwidth_rad_s: np.ndarray
    sampling: SamplingChoice
    controllers: dict
    stability: tuple
    comparisons: tuple
    joint_groups: tuple
    warnings: tuple = field(default_factory=tuple)

    def analysis(self, method: str = "tustin", delay_samples: int = 0, joint: int = 0,
                 Ts: float | None = None) -> LoopAnalysis:
        """The LoopAnalysis of ``(method, delay_samples)`` covering ``joint``.

        ``Ts=None`` looks in :attr:`stability` (the design's Ts), otherwise in
        :attr:`comparisons`.
        """
        pool = self.stability if Ts is None else self.comparisons
        rep = self._representative(joint)
        for a in pool:
            if a.method == method and a.delay_samples == delay_samples and a.joint == rep and (
                Ts is None or math.isclose(a.Ts, Ts, rel_tol=1e-12)
            ):
                return a
        raise ValueError(
            f"no analysis for method={method!r}, delay_samples={delay_samples!r}, joint={joint!r}, Ts={Ts!r}; "
            f"methods {list(self.spec.methods)}, delays {list(self.spec.delays)}, "
            f"compare_Ts {list(self.spec.compare_Ts)}"
        )

    def _representative(self, joint) -> int:
        for g in self.joint_groups:
            if joint in g:
                return g[0]
        raise ValueError(f"joint must be an integer in [0, {self.gains.n_joints - 1}], got {joint!r}")

    def joints_of(self, analysis: LoopAnalysis) -> tuple:
        """The joints an analysis holds for."""
        for g in self.joint_groups:
            if analysis.joint == g[0]:
                return g
        return (analysis.joint,)

    @property
    def paper_case(self) -> LoopAnalysis | None:
        """Tustin, no delay, at the design Ts (the paper's Section VI), if analysed."""
        try:
            return self.analysis("tustin", 0)
        except ValueError:
            return None

    def to_dict(self) -> dict:
        """Plain JSON-serialisable data.

        Conventions: arrays per joint are lists (index = joint); polynomials
        are coefficient lists, highest power of z first; complex numbers are
        ``[re, im]``; infinite or undefined values (no crossover, NaN) are
        ``null``. Keys: ``gains.Kp``, ``gains.Kd``, ``bandwidth_rad_s``,
        ``sampling.factor_range``, ``sampling.Ts_range_s`` (n x [shortest,
        longest]), ``sampling.Ts_s``, ``controllers.<method>.num`` /
        ``.den`` (n x m), ``stability`` (list; each with ``method``,
        ``delay_samples``, ``char_poly``, ``poles``, ``jury_stable``,
        ``hidden_modes``, ``gain_margin``, ``phase_margin_deg``,
        ``delay_margin_s``, ``reduced_char_poly``, ``verdict``, ...),
        ``comparisons`` (same form), ``warnings``.
        """
        s = self.spec
        g = self.gains
        sc = self.sampling
        spec = {
            "gain_source": s.gain_source,
            "lqr_weights": _jsonify(s.lqr_weights()),
            "Kp": _jsonify(s.Kp), "Kd": _jsonify(s.Kd), "wn": _jsonify(s.wn), "zeta": _jsonify(s.zeta),
            "n_joints": s.n_joints, "factor_range": _jsonify(s.factor_range), "Ts": _jsonify(s.Ts),
            "methods": list(s.methods), "prewarp_rad_s": _jsonify(s.prewarp_rad_s),
            "derivative_filter_tau_s": _jsonify(s.derivative_filter_tau_s), "delays": list(s.delays),
            "compare_Ts": _jsonify(s.compare_Ts), "bandwidth_dbdrop": _jsonify(s.bandwidth_dbdrop),
        }
        return {
            "spec": spec,
            "gains": {
                "Kp": _jsonify(g.Kp), "Kd": _jsonify(g.Kd),
                "natural_frequency_rad_s": _jsonify(g.natural_frequency), "damping": _jsonify(g.damping),
            },
            "bandwidth_rad_s": _jsonify(self.bandwidth_rad_s),
            "bandwidth_definition": ("half-power |T(jw)| = 1/sqrt(2) (-3.0103 dB)" if s.bandwidth_dbdrop is None
                                     else f"|T(jw)| = {s.bandwidth_dbdrop:g} dB"),
            "sampling": {
                "factor_range": _jsonify(sc.factor_range), "omega_s_range_rad_s": _jsonify(sc.omega_s_range),
                "Ts_range_s": _jsonify(sc.Ts_range_s), "Ts_common_range_s": _jsonify(sc.Ts_common_range_s),
                "Ts_s": sc.Ts_s, "Ts_given": sc.Ts_given, "sampling_factor": _jsonify(sc.sampling_factor),
                "warnings": list(sc.warnings),
            },
            "controllers": {
                m: {
                    "num": _jsonify(c.num), "den": _jsonify(c.den), "Ts_s": c.Ts,
                    "description": DISCRETIZATION_METHODS[m], "params": _jsonify(c.params),
                    "difference_equation": [c.difference_equation(j) for j in range(c.n_joints)],
                }
                for m, c in self.controllers.items()
            },
            "stability": [self._analysis_dict(a) for a in self.stability],
            "comparisons": [self._analysis_dict(a) for a in self.comparisons],
            "warnings": list(self.warnings),
            "conventions": {
                "polynomials": "coefficients, highest power of z first",
                "complex": "[re, im]",
                "null": "infinite or undefined (e.g. no crossover)",
                "joints": "0-based indices",
            },
        }

    def _analysis_dict(self, a: LoopAnalysis) -> dict:
        m = a.margins
        return {
            "method": a.method, "Ts_s": a.Ts, "joint": a.joint, "joints": list(self.joints_of(a)),
            "delay_samples": a.delay_samples,
            "controller_num": _jsonify(a.controller_num), "controller_den": _jsonify(a.controller_den),
            "open_loop_num": _jsonify(a.open_loop_num), "open_loop_den": _jsonify(a.open_loop_den),
            "char_poly": _jsonify(a.char_poly), "poles": _jsonify(a.poles), "zeros": _jsonify(a.zeros),
            "max_pole_magnitude": a.max_pole_magnitude,
            "jury_stable": a.jury_stable, "jury": _jury_dict(a.jury),
            "hidden_modes": [
                {"location": _jsonify(h.location), "magnitude": h.magnitude, "kind": h.kind,
                 "on_or_outside_unit_circle": h.on_or_outside_unit_circle, "description": h.description}
                for h in a.hidden_modes
            ],
            "reduced_open_loop_num": _jsonify(a.reduced_open_loop_num),
            "reduced_open_loop_den": _jsonify(a.reduced_open_loop_den),
            "reduced_char_poly": _jsonify(a.reduced_char_poly), "reduced_poles": _jsonify(a.reduced_poles),
            "reduced_max_pole_magnitude": a.reduced_max_pole_magnitude,
            "reduced_jury_stable": a.reduced_jury_stable, "reduced_jury": _jury_dict(a.reduced_jury),
            "gain_margin": _jsonify(m.gain_margin), "gain_margin_db": _jsonify(a.gain_margin_db),
            "gain_margin_upper": _jsonify(m.gain_margin_upper), "gain_margin_lower": _jsonify(m.gain_margin_lower),
            "phase_crossover_rad_s": _jsonify(m.phase_crossover_rad_s),
            "phase_margin_deg": _jsonify(m.phase_margin_deg), "crossover_rad_s": _jsonify(m.crossover_rad_s),
            "delay_margin_s": _jsonify(m.delay_margin_s), "delay_margin_samples": _jsonify(a.delay_margin_samples),
            "asymptotically_stable": a.asymptotically_stable, "marginally_stable": a.marginally_stable,
            "verdict": a.verdict,
        }


def _jury_dict(j: JuryResult) -> dict:
    return {
        "poly": _jsonify(j.poly), "table": [_jsonify(r) for r in j.table],
        "conditions": [{"condition": t, "passed": ok} for t, ok in j.conditions],
        "stable": j.stable, "singular": j.singular, "notes": list(j.notes),
    }


def _jsonify(x):
    """numpy/complex/inf -> plain JSON types (complex -> [re, im], inf/nan -> None)."""
    if x is None or isinstance(x, (bool, str)):
        return x
    if isinstance(x, dict):
        return {str(k): _jsonify(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_jsonify(v) for v in x]
    if isinstance(x, np.ndarray):
        return [_jsonify(v) for v in x.tolist()] if x.ndim else _jsonify(x.item())
    if isinstance(x, (complex, np.complexfloating)):
        return [_jsonify(float(x.real)), _jsonify(float(x.imag))]
    if isinstance(x, (np.bool_,)):
        return bool(x)
    if isinstance(x, (Integral,)):
        return int(x)
    f = float(x)
    return f if math.isfinite(f) else None

