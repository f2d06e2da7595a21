"""``dfl design``: the four-step digital design and its stability analysis, with the gain options."""

from __future__ import annotations

from .common import _add_config, _load_study
from .overrides import overridden_study

__all__ = ["design_spec_from_args"]


def _add_design_options(p) -> None:
    g = p.add_argument_group("design (override the study's [design])")
    g.add_argument("--Ts", type=float, metavar="S", help="sampling period, s (default 0.01, the paper's)")
    g.add_argument("--prewarp", type=float, metavar="W", help="prewarping frequency, rad/s (default 20)")
    g.add_argument("--delay", type=int, metavar="D",
                   help="computation delay, samples; the design analyses d = 0 and d = D (default 0 and 1)")
    _add_gain_options(g)
    g.add_argument("--factor-range", type=float, nargs=2, metavar=("LO", "HI"),
                   help="allowed sampling-to-bandwidth ratio omega_s/omega_b (default 10 20)")


def _add_gain_options(g) -> None:
    """The outer-loop gain options, shared by ``dfl design`` and ``dfl simulate``."""
    g.add_argument("--kp", type=float, nargs="+", metavar="KP", help="direct gain Kp, 1/s^2 (one or per joint)")
    g.add_argument("--kd", type=float, nargs="+", metavar="KD", help="direct gain Kd, 1/s (one or per joint)")
    g.add_argument("--q1", type=float, nargs="+", help="LQR position weight q1 (with --rho)")
    g.add_argument("--q2", type=float, nargs="+", help="LQR velocity weight q2 (default 0)")
    g.add_argument("--rho", type=float, nargs="+", help="LQR input weight rho > 0")
    g.add_argument("--wn", type=float, nargs="+", metavar="WN", help="natural frequency, rad/s (with --zeta)")
    g.add_argument("--zeta", type=float, nargs="+", help="damping ratio (with --wn)")


def _design_study(study, args):
    """The study with the options of ``dfl design`` applied (:func:`~dfl.cli.overrides.overridden_study`)."""
    def build(s):
        s.design_spec()
        s.simulation_options()
    return overridden_study(study, args, "design", build=build)


def design_spec_from_args(study, args):
    """Deprecated: ``DesignSpec`` of the study with the options of ``dfl design`` applied.

    Use :func:`dfl.cli.overrides.overridden_study` (``(study, args, "design").design_spec()``).
    """
    import warnings

    warnings.warn("dfl.cli.design_spec_from_args is deprecated; use dfl.cli.overrides.overridden_study("
                  "study, args, 'design').design_spec()", DeprecationWarning, stacklevel=2)
    return _design_study(study, args).design_spec()


def _add_design(sub) -> None:
    p = sub.add_parser("design", help="the four-step digital design and its stability analysis",
                       description="LQR gains, closed-loop bandwidth, sampling period, digitized compensator "
                                   "(Tustin, prewarped Tustin, backward difference, filtered PD) and the "
                                   "stability of the unreduced sampled-data loop (Jury test, hidden modes, "
                                   "gain/phase/delay margins).")
    _add_config(p)
    _add_design_options(p)
    p.add_argument("--json", action="store_true", help="print one JSON object instead of the report")
    p.set_defaults(func=_run_design)


def _run_design(args) -> int:
    import json

    from ..design import analyze_drive_loops, format_design_report, format_drive_loop_table, run_design
    from ..report.reproduce import hold_pose

    study = _design_study(_load_study(args), args)
    result = run_design(study.design_spec())
    plant = study.plant()
    drive = analyze_drive_loops(result, plant, hold_pose(study), velocity=study.simulation_options().velocity)
    if args.json:
        out = result.to_dict()
        out["drive_stability"] = [a.to_dict() for a in drive]
        print(json.dumps(out, indent=2, allow_nan=False))
    else:
        print(format_design_report(result))
        print()
        print(f"Stability on the electrically driven arm ({plant.name}): the controller holds the voltage, "
              "so between samples")
        print("the motors' back-EMF and friction act on the current velocity (not a double integrator)")
        print(format_drive_loop_table(drive))
    return 0
