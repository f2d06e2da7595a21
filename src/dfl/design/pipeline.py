"""The four-step digital design as one call, plus its plain-data and text forms.

Steps (docs/method.md §2-6): (1) continuous outer-loop gains, (2) bandwidth and
sampling period, (3)-(4) digitized controllers for each requested method,
then the stability analysis of every (method, computation delay) pair on the
unreduced loop, with the paper's reduced view next to it.

Entry points for the CLI: :func:`run_design`, :meth:`DesignResult.to_dict`,
:func:`format_design_report`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from numbers import Integral

import numpy as np

from .discretize import DEFAULT_PREWARP_RAD_S, DISCRETIZATION_METHODS, check_prewarp, discretize_pd
from .frequency import bandwidth as _bandwidth
from .gains import (PAPER_Q1, PAPER_Q2, PAPER_RHO, OuterLoopGains, _check_n_joints, gains_direct,
                    gains_from_natural_frequency, lqr_gains)
from .sampling import PAPER_TS, SamplingChoice, check_sampling_period, choose_sampling
from .stability import JuryResult, LoopAnalysis, analyze_loop

__all__ = ["DesignSpec", "DesignResult", "run_design", "format_design_report", "format_poly", "format_tf"]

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


def _joint_groups(gains: OuterLoopGains) -> tuple:
    groups: dict[tuple[float, float], list[int]] = {}
    for j in range(gains.n_joints):
        groups.setdefault((float(gains.Kp[j]), float(gains.Kd[j])), []).append(j)
    return tuple(tuple(v) for v in groups.values())


def _controllers(spec: DesignSpec, gains: OuterLoopGains, Ts: float) -> dict:
    out = {}
    for m in spec.methods:
        kw = {}
        if m == "prewarp":
            kw["prewarp"] = spec.prewarp_rad_s
        if m == "filtered_tustin" and spec.derivative_filter_tau_s is not None:
            kw["derivative_filter_tau"] = spec.derivative_filter_tau_s
        out[m] = discretize_pd(gains, Ts, m, **kw)
    return out


def run_design(spec: DesignSpec | None = None) -> DesignResult:
    """Run the four design steps and the stability analysis.

    Parameters
    ----------
    spec : DesignSpec, optional
        Default: the paper's design (q1/rho = 1e6, Ts = 0.01 s, four methods,
        delays 0 and 1, comparison at Ts = 0.02 s).

    Returns
    -------
    DesignResult
    """
    spec = DesignSpec() if spec is None else spec
    if not isinstance(spec, DesignSpec):
        raise ValueError(f"spec must be a DesignSpec, got {type(spec).__name__}")
    gains = spec.gains()
    wb = _bandwidth(gains, spec.bandwidth_dbdrop)
    sampling = choose_sampling(wb, spec.factor_range, spec.Ts)
    if "prewarp" in spec.methods and spec.Ts is None:  # the period just chosen (a given one: checked by the spec)
        check_prewarp(spec.prewarp_rad_s, sampling.Ts_s, _PREWARP_MESSAGE)
    groups = _joint_groups(gains)
    reps = [g[0] for g in groups]
    controllers = _controllers(spec, gains, sampling.Ts_s)

    def analyses(ctrl: dict) -> tuple:
        return tuple(analyze_loop(ctrl[m], j, d) for m in spec.methods for d in spec.delays for j in reps)

    stability = analyses(controllers)
    comparisons = tuple(a for ts in spec.compare_Ts for a in analyses(_controllers(spec, gains, ts)))

    notes = list(sampling.warnings)
    for a in stability + comparisons:
        where = f"{a.method}, Ts = {a.Ts:g} s, d = {a.delay_samples}" + (
            f", joint {a.joint + 1}" if len(groups) > 1 else "")
        if not a.asymptotically_stable:
            extra = ""
            if a.reduced_jury_stable and a.hidden_modes:
                extra = " (the Jury test on the reduced polynomial passes: the cancellation hides it)"
            notes.append(f"{where}: {a.verdict}{extra}")
    return DesignResult(spec=spec, gains=gains, bandwidth_rad_s=wb, sampling=sampling,
                        controllers=controllers, stability=stability, comparisons=comparisons,
                        joint_groups=groups, warnings=tuple(notes))


# ------------------------------------------------------------------ text form
def format_poly(p, var: str = "z", digits: int = 6, decimals: int | None = None) -> str:
    """Polynomial (highest power first) as text, e.g. ``z^2 - 1.5028 z + 0.6028``.

    ``digits`` significant digits, or ``decimals`` fixed decimals when given.
    """
    p = np.asarray(p, float)
    nz = np.flatnonzero(p)
    if nz.size == 0:
        return "0"
    p = p[nz[0]:]
    n = p.size - 1
    out: list[str] = []
    for i, c in enumerate(p):
        if c == 0:
            continue
        k = n - i
        mag = abs(c)
        coef = f"{mag:.{decimals}f}" if decimals is not None else f"{mag:.{digits}g}"
        if k == 0:
            term = coef
        else:
            pw = var if k == 1 else f"{var}^{k}"
            term = pw if math.isclose(mag, 1.0, rel_tol=0, abs_tol=1e-15) else f"{coef} {pw}"
        if not out:
            out.append(("-" if c < 0 else "") + term)
        else:
            out.append(("- " if c < 0 else "+ ") + term)
    return " ".join(out)


def format_tf(num, den, var: str = "z", digits: int = 6, decimals: int | None = None) -> str:
    """``(num)/(den)`` as text."""
    return f"({format_poly(num, var, digits, decimals)}) / ({format_poly(den, var, digits, decimals)})"


def _fz(z, digits: int = 4) -> str:
    z = complex(z)
    if abs(z.imag) < 1e-12:
        return f"{z.real:.{digits}f}"
    return f"{z.real:.{digits}f} {'+' if z.imag >= 0 else '-'} {abs(z.imag):.{digits}f}j"


def _poles_text(poles, digits: int = 4) -> str:
    shown = []
    for z in sorted(poles, key=lambda z: (-abs(z), z.real, -z.imag)):
        if z.imag < -1e-12 and any(abs(np.conj(z) - w) < 1e-9 for w in poles):
            continue
        if z.imag > 1e-12:
            shown.append(f"{z.real:.{digits}f} ± {z.imag:.{digits}f}j")
        else:
            shown.append(f"{z.real:.{digits}f}")
    return ", ".join(shown)


def _num(x, fmt: str = ".4g") -> str:
    return "inf" if x is None or (isinstance(x, float) and math.isinf(x)) else (
        "n/a" if isinstance(x, float) and math.isnan(x) else format(x, fmt))


def _table(headers, rows) -> str:
    widths = [max(len(str(h)), *(len(str(r[i])) for r in rows)) if rows else len(str(h))
              for i, h in enumerate(headers)]
    line = "  ".join(str(h).ljust(w) for h, w in zip(headers, widths)).rstrip()
    sep = "  ".join("-" * w for w in widths)
    body = ["  ".join(str(c).ljust(w) for c, w in zip(r, widths)).rstrip() for r in rows]
    return "\n".join([line, sep, *body])


def _joints_label(joints) -> str:
    """1-based joint numbers for the text report."""
    joints = [j + 1 for j in joints]
    if len(joints) > 1 and joints == list(range(joints[0], joints[-1] + 1)):
        return f"{joints[0]}-{joints[-1]}"
    return ",".join(str(j) for j in joints)


def format_design_report(result: DesignResult) -> str:
    """A readable plain-text report of a design (tables with units, verdicts in words)."""
    if not isinstance(result, DesignResult):
        raise ValueError(f"result must be a DesignResult, got {type(result).__name__}")
    s, g, sc = result.spec, result.gains, result.sampling
    out: list[str] = []
    add = out.append
    add("DIGITAL FEEDBACK-LINEARIZATION DESIGN")
    add("=" * 37)
    add("(joints numbered 1..n in this report)")
    add("")
    add("Step 1 - continuous outer loop  v = qdd_d + Kd (qd_d - qd) + Kp (q_d - q)")
    src = s.gain_source
    if src == "lqr":
        w = s.lqr_weights()
        assert w is not None
        add(f"  LQR on each double integrator, Q = diag(q1, q2), R = rho: q1 = {w['q1']}, q2 = {w['q2']}, "
            f"rho = {w['rho']}")
        add("  (the paper prints Q = 10000, R = 100, a typo: that gives K = [10, 4.47]; its K = [1000, 44.7]"
            " needs q1/rho = 1e6)")
    else:
        add(f"  gains given as {src.replace('_', ' ')}")
    rows = [[_joints_label(grp), f"{g.Kp[grp[0]]:.6g}", f"{g.Kd[grp[0]]:.6g}",
             f"{g.natural_frequency[grp[0]]:.4g}", f"{g.damping[grp[0]]:.4g}"] for grp in result.joint_groups]
    add(_table(["joints", "Kp [1/s^2]", "Kd [1/s]", "wn [rad/s]", "zeta [-]"], rows))
    add("")
    add("Step 2 - closed-loop bandwidth and sampling period")
    bwdef = "half-power, |T| = 1/sqrt(2)" if s.bandwidth_dbdrop is None else f"{s.bandwidth_dbdrop:g} dB"
    add(f"  T(s) = (Kd s + Kp)/(s^2 + Kd s + Kp); bandwidth: {bwdef}; rule {sc.factor_range[0]:g} < ws/wb < "
        f"{sc.factor_range[1]:g}, Ts = 2 pi / ws")
    rows = []
    for grp in result.joint_groups:
        j = grp[0]
        rows.append([_joints_label(grp), f"{result.bandwidth_rad_s[j]:.4f}",
                     f"{sc.omega_s_range[j, 0]:.1f} - {sc.omega_s_range[j, 1]:.1f}",
                     f"{sc.Ts_range_s[j, 0]:.5f} - {sc.Ts_range_s[j, 1]:.5f}", f"{sc.sampling_factor[j]:.3f}"])
    add(_table(["joints", "wb [rad/s]", "ws range [rad/s]", "Ts range [s]", "ws/wb at Ts"], rows))
    add(f"  Ts = {sc.Ts_s:g} s ({'given' if sc.Ts_given else 'chosen: the longest inside every range'})")
    for wtxt in sc.warnings:
        add(f"  WARNING: {wtxt}")
    add("")
    add("Steps 3-4 - digitized controllers D(z) = U(z)/E(z) (e = q_d - q), per joint")
    rows = []
    for m, c in result.controllers.items():
        for grp in result.joint_groups:
            j = grp[0]
            rows.append([m, _joints_label(grp), format_tf(c.num[j], c.den[j]), c.difference_equation(j)])
    add(_table(["method", "joints", "D(z)", "difference equation"], rows))
    for m, c in result.controllers.items():
        if m == "prewarp":
            add(f"  prewarp: matched at w = {c.params['prewarp_rad_s']:g} rad/s")
        if m == "filtered_tustin":
            tau = np.atleast_1d(c.params["derivative_filter_tau_s"])
            add(f"  filtered_tustin: derivative filter tau = {tau[0] * 1e3:.4g} ms"
                + (" (Kd/Kp/10)" if "derivative_filter_N" in c.params else ""))
    add("")
    add("Stability - loop D(z) G(z) z^-d with the ZOH double integrator G(z) = Ts^2 (z+1) / (2 (z-1)^2)")
    add("  'reduced' = after the pole-zero cancellations (what the paper solves); the verdict is on the")
    add("  unreduced loop, which keeps every cancelled (hidden) mode.")

    def paper_rows(pool):
        return [[a.method, f"{a.Ts:g}", str(a.delay_samples), _joints_label(result.joints_of(a)),
                 format_poly(a.reduced_char_poly, decimals=4), _poles_text(a.reduced_poles),
                 f"{a.reduced_max_pole_magnitude:.4f}", "pass" if a.reduced_jury_stable else "FAIL"]
                for a in pool]

    def honest_rows(pool):
        rows = []
        for a in pool:
            dm = a.delay_margin_s * 1e3 if math.isfinite(a.delay_margin_s) else a.delay_margin_s
            rows.append([
                a.method, f"{a.Ts:g}", str(a.delay_samples),
                ", ".join(_fz(h.location) for h in a.hidden_modes) or "-",
                f"{a.max_pole_magnitude:.4f}", "pass" if a.jury_stable else "FAIL",
                _num(a.gain_margin, ".3f"), _num(a.phase_margin_deg, ".2f"), _num(a.crossover_rad_s, ".2f"),
                _num(dm, ".2f"), a.verdict,
            ])
        return rows

    hdr_p = ["method", "Ts [s]", "d", "joints", "reduced char. poly", "reduced poles", "max|z|", "Jury"]
    hdr_h = ["method", "Ts [s]", "d", "hidden modes", "max|z|", "Jury", "GM [-]", "PM [deg]", "wc [rad/s]",
             "DM [ms]", "verdict"]
    pools = [("at the design Ts", result.stability)]
    if result.comparisons:
        pools.append(("at other sampling periods", result.comparisons))
    add("")
    add("  (a) the paper's view: reduced loop")
    for title, pool in pools:
        add(f"  {title}:")
        add(_table(hdr_p, paper_rows(pool)))
    add("")
    add("  (b) the full loop: hidden modes, Jury on the unreduced polynomial, margins, verdict")
    for title, pool in pools:
        add(f"  {title}:")
        add(_table(hdr_h, honest_rows(pool)))
    add("  GM: factor the loop gain may grow (< 1: already unstable); PM at the gain crossover wc;")
    add("  DM = PM/wc: extra continuous-time delay the loop absorbs (one sample = Ts).")

    paper = result.paper_case
    if paper is not None:
        add("")
        add(f"The paper's case (Tustin, Ts = {paper.Ts:g} s, no computation delay) next to the honest one")
        add(f"  open loop (reduced)   L(z) = "
            f"{format_tf(paper.reduced_open_loop_num, paper.reduced_open_loop_den, decimals=4)}")
        add(f"  paper's char. poly    {format_poly(paper.reduced_char_poly, decimals=4)} = 0")
        add(f"  its poles             {_poles_text(paper.reduced_poles)}  (|z| = "
            f"{paper.reduced_max_pole_magnitude:.4f}; the paper prints 0.7514 ± 0.1956j)")
        add("  Jury table (reduced polynomial):")
        add(paper.reduced_jury.format())
        add(f"  unreduced char. poly  {format_poly(paper.char_poly, decimals=4)} = 0")
        add(f"  all closed-loop modes {_poles_text(paper.poles)}")
        for h in paper.hidden_modes:
            add(f"  hidden mode z = {_fz(h.location)} ({h.kind}): {h.description}")
        add("  Jury table (unreduced polynomial):")
        add(paper.jury.format())
        add(f"  verdict: {paper.verdict}")
        for d in s.delays:
            if d == 0:
                continue
            try:
                a = result.analysis("tustin", d)
            except ValueError:
                continue
            add(f"  with a {d}-sample computation delay: PM = {_num(a.phase_margin_deg, '.1f')} deg, "
                f"GM = {_num(a.gain_margin, '.2f')}; {a.verdict}")
        for ts in s.compare_Ts:
            for d in s.delays:
                try:
                    a = result.analysis("tustin", d, Ts=ts)
                except ValueError:
                    continue
                add(f"  at Ts = {ts:g} s, d = {d}: PM = {_num(a.phase_margin_deg, '.1f')} deg; {a.verdict}")
    if result.warnings:
        add("")
        add("Warnings")
        for wtxt in result.warnings:
            add(f"  - {wtxt}")
    return "\n".join(out) + "\n"
