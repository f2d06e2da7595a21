"""The four-step digital design as one call, :func:`run_design`.

Steps (docs/method.md §2-6): (1) continuous outer-loop gains, (2) bandwidth and
sampling period, (3)-(4) digitized controllers for each requested method,
then the stability analysis of every (method, computation delay) pair on the
unreduced loop, with the paper's reduced view next to it.

Its inputs are a :class:`~dfl.design.spec.DesignSpec`, its output a
:class:`~dfl.design.result.DesignResult` (plain data: :meth:`DesignResult.to_dict`),
its text form :func:`~dfl.design.design_report.format_design_report`; all of them
are importable from here too. Entry points for the CLI: :func:`run_design`,
:meth:`DesignResult.to_dict`, :func:`format_design_report`.
"""

from __future__ import annotations


from .design_report import format_design_report, format_poly, format_tf
from .discretize import check_prewarp, discretize_pd
from .frequency import bandwidth as _bandwidth
from .gains import OuterLoopGains
from .result import DesignResult
from .sampling import choose_sampling
from .spec import _PREWARP_MESSAGE, DesignSpec
from .stability import analyze_loop

# The names that lived here before the split, still importable from this module.
from .design_report import _fz, _joints_label, _num, _poles_text, _table  # noqa: F401
from .result import _jsonify, _jury_dict  # noqa: F401
from .spec import DEFAULT_METHODS, _arr, _tuple  # noqa: F401

__all__ = ["DesignSpec", "DesignResult", "run_design", "format_design_report", "format_poly", "format_tf"]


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

