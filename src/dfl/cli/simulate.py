"""``dfl simulate``: the continuous or the digital loop of a study, with its options applied to the study."""

from __future__ import annotations

import sys

from .common import _Progress, _add_config, _add_force, _load_study
from .design import _add_gain_options
from .overrides import given_overrides, option_names, overridden_study

__all__ = ["gains_from_args", "simulation_options_from_args"]

#: The discretization methods, spelled out so that building the parser does not import dfl.design
#: (0.6 s of scipy.signal): bad input is refused in well under a second (tests/test_cli.py checks the list).
_METHODS = ("tustin", "prewarp", "backward", "filtered_tustin")
#: The fields of the run's options that ``summary.json`` records under ``"options"`` (with the method,
#: trajectory, gains and currents), in this order.
_RECORDED = ("Ts_s", "delay_samples", "velocity", "encoder_counts", "mass_scale", "payload_kg", "coulomb",
             "saturate")


def _add_simulate(sub) -> None:
    p = sub.add_parser("simulate", help="simulate the continuous or the digital loop",
                       description="Simulate the electrically driven arm under the continuous or the digital "
                                   "feedback-linearizing controller. Prints per-joint metrics; --out DIR also "
                                   "writes summary.json, timeseries.csv and figures (atomically).")
    _add_config(p)
    p.add_argument("--method", choices=["continuous", *_METHODS],
                   help="'continuous' or the discretization of the PD (default: the study's, tustin)")
    p.add_argument("--Ts", type=float, metavar="S", help="sampling period, s")
    p.add_argument("--prewarp", type=float, metavar="W", help="prewarping frequency for --method prewarp, rad/s")
    p.add_argument("--delay", type=int, metavar="D", help="computation delay, samples")
    p.add_argument("--encoder-counts", type=float, nargs="+", metavar="N",
                   help="quantize positions: encoder counts per motor revolution (one or per joint)")
    p.add_argument("--velocity", choices=["sampled", "backward_difference"],
                   help="velocity used by the controller: sampled, or backward difference of the encoder")
    p.add_argument("--trajectory", metavar="CSV",
                   help="desired trajectory file: a header row, then t_s and q_d per joint (rad); the cubic "
                        "spline through it has the study's end condition trajectory.csv_bc (clamped: zero "
                        "velocity at the ends, unless the study's trajectory is of kind csv and sets it)")
    p.add_argument("--allow-outside-limits", action="store_true",
                   help="do not refuse a trajectory (or state) outside the joint limits")
    p.add_argument("--duration", type=float, metavar="S", help="simulated time, s")
    p.add_argument("--mass-scale", type=float, nargs="+", metavar="F",
                   help="mismatch: true link masses and inertias = F x the controller's (one or per link)")
    p.add_argument("--payload", type=float, metavar="KG", help="mismatch: point mass on the last link, kg")
    p.add_argument("--coulomb", action="store_true", help="mismatch: motor Coulomb friction in the plant only")
    p.add_argument("--no-saturation", action="store_true", help="do not clip the voltages at +-V_max")
    _add_gain_options(p.add_argument_group("outer-loop gains (as dfl design; override the study's [design])"))
    p.add_argument("--out", metavar="DIR", help="write summary.json, timeseries.csv and figures here")
    _add_force(p)
    p.add_argument("--json", action="store_true", help="print the summary as JSON")
    p.set_defaults(func=_run_simulate)


def _simulate_study(study, args):
    """The study with the options of ``dfl simulate`` applied, its objects built (errors name the options).

    A simulation runs one method: its study designs only that one (``design.methods`` is
    the simulated method, no ``design.compare_Ts_s``), so that ``--Ts`` is checked against
    the rules of what runs (the prewarp rule only for ``--method prewarp``).
    """
    continuous = args.method == "continuous"
    method = study.simulation_method if args.method in (None, "continuous") else args.method
    _check_options_used(args, method)

    def build(s):
        s.design_spec()
        s.simulation_options()
        if not continuous:
            s.controller()
        if not args.trajectory:
            s.trajectory()
    return overridden_study(study, args, "simulate", build=build,
                            fixed={"design.methods": [method], "design.compare_Ts_s": []})


def _check_options_used(args, method: str) -> None:
    """Refuse an option that the run would not read (ValueError naming it), before any work.

    The continuous loop reads none of the options that set a field of
    :data:`dfl.study.options.DIGITAL_ONLY_FIELDS`; ``--prewarp`` only the prewarped Tustin
    (``method``: the simulated one, ``--method`` or the study's).
    """
    given = [o for o, _ in given_overrides(args, "simulate")]
    if args.method == "continuous":
        from ..study.options import digital_only_keys

        digital = digital_only_keys()
        unused = list(dict.fromkeys(o.option for o in given if o.key in digital))
        if unused:
            raise ValueError(f"{', '.join(unused)}: the continuous loop (--method continuous) has no sampling "
                             f"period, prewarping, computation delay, encoder or velocity estimate; give "
                             f"{'it' if len(unused) == 1 else 'them'} with a digital --method "
                             f"({', '.join(_METHODS)})")
    elif "--prewarp" in (o.option for o in given) and method != "prewarp":
        source = "--method" if args.method else "the study's simulation.method"
        raise ValueError(f"--prewarp: only --method prewarp reads the prewarping frequency; the simulated method "
                         f"is {method} ({source})")


def simulation_options_from_args(study, args):
    """Deprecated: the study's ``SimulationOptions`` with the options of ``dfl simulate`` applied.

    Use :func:`dfl.cli.overrides.overridden_study` and the study's ``simulation_options()``.
    """
    import warnings

    warnings.warn("dfl.cli.simulation_options_from_args is deprecated; use dfl.cli.overrides.overridden_study",
                  DeprecationWarning, stacklevel=2)
    return _simulate_study(study, args).simulation_options()


def gains_from_args(study, args):
    """Deprecated: the study's outer-loop gains with the gain options applied.

    Use :func:`dfl.cli.overrides.overridden_study` and the study's ``gains()``.
    """
    import warnings

    warnings.warn("dfl.cli.gains_from_args is deprecated; use dfl.cli.overrides.overridden_study",
                  DeprecationWarning, stacklevel=2)
    return overridden_study(study, args, "design").gains()


def _run_simulate(args) -> int:
    import json

    from .._io import check_output_dir
    from .._numba_cache import COLD_START_NOTICE, configure

    if args.out:
        check_output_dir(args.out, "--out", force=args.force)
    from .._validation import check_run_length
    from ..report.reproduce import run_verdict, write_run
    from ..report.tables import format_table
    from ..simulate import SimulationDiverged
    from ..simulate.engine import kernels_cached
    from ..simulate.sampled import current_report
    from ..simulate.trajectories import check_limits
    study = _simulate_study(_load_study(args), args)
    opts, gains = study.simulation_options(), study.gains()
    continuous = args.method == "continuous"
    controller = None if continuous else study.controller()
    if not continuous:
        names = option_names(args, "simulate")
        check_run_length(opts.duration_s, opts.Ts_s, opts.delay_samples,
                         duration_name=names.get("simulation.duration_s", "simulation.duration_s"),
                         Ts_name=names.get("design.Ts_s", "design.Ts_s"),
                         delay_name=names.get("simulation.delay_samples", "simulation.delay_samples"))
    trajectory = None
    if args.trajectory:
        trajectory = study.csv_trajectory(args.trajectory)
        if study.check_joint_limits:   # --allow-outside-limits: trajectory.check_limits = false
            check_limits(trajectory, study.joint_limits, until=opts.duration_s)
    plant, model = study.simulation_plants()
    traj = trajectory if trajectory is not None else study.trajectory()
    progress = _Progress(enabled=not args.json)
    if not kernels_cached(continuous=continuous, inductance=plant.motors.has_inductance):
        print(f"dfl simulate: {COLD_START_NOTICE.format(dir=configure())}", file=sys.stderr)
    try:
        if continuous:
            result = study.simulate_continuous(trajectory=trajectory,
                                               progress=lambda f: progress("simulate continuous", f))
        else:
            result = study.simulate_digital(trajectory=trajectory, output="dense",
                                            progress=lambda f: progress(f"simulate {opts.method}", f))
    except SimulationDiverged as exc:
        verdict = run_verdict(exc.partial_result, plant, controller=controller, trajectory=traj,
                              velocity=opts.velocity, failure=exc, controller_plant=model)
        if args.json:
            print(json.dumps({"verdict": verdict.verdict, "verdict_evidence": verdict.to_dict(),
                              "kind": "continuous" if continuous else "digital",
                              "method": None if continuous else opts.method}, indent=2, allow_nan=False))
        print(f"dfl simulate: the closed loop diverged: {exc}", file=sys.stderr)
        return 1
    progress("done", 1.0)
    verdict = run_verdict(result, plant, controller=controller, trajectory=traj, velocity=opts.velocity,
                          controller_plant=model)
    summary = result.summary().to_dict()
    currents = current_report(result, plant.motors)
    if args.json:
        print(json.dumps({"run": summary, "kind": result.kind, "method": result.method, "Ts_s": result.Ts,
                          "delay_samples": result.delay_samples, "currents": currents, "verdict": verdict.verdict,
                          "verdict_evidence": verdict.to_dict()}, indent=2, allow_nan=False))
    else:
        label = ("continuous" if continuous
                 else f"digital, {opts.method}, Ts = {opts.Ts_s:g} s, d = {opts.delay_samples}")
        print(f"{study.plant().name}: {label}, {result.t[-1]:g} s simulated")
        header = ["joint", "max |e| (rad)", "rms e (rad)", "max |V| (V)", "saturated", "max |tau_l| (N*m)"]
        rows = [[str(j + 1), f"{summary['max_abs_error_rad'][j]:.4g}", f"{summary['rms_error_rad'][j]:.4g}",
                 f"{summary['max_abs_voltage_V'][j]:.4g}", f"{summary['saturated_fraction'][j]:.1%}",
                 f"{summary['max_abs_load_torque_Nm'][j]:.4g}"] for j in range(study.n)]
        print(format_table(header, rows))
        print(f"peak armature current ({currents['current_source']}), A: "
              + ", ".join(f"{v:.4g}" for v in currents["peak_current_A"]))
        if currents["over_I_max_fraction"] is not None:
            over = currents["over_I_max_fraction"]
            print("beyond I_max (reported, not enforced): " + ", ".join(f"{v:.1%}" for v in over))
        print(f"verdict: {verdict.verdict} ({verdict.reason})")
    if not verdict.ok:
        from ..study.advice import voltage_note

        why = voltage_note(plant, traj, float(result.t[-1]))
        print(f"dfl simulate: warning: the run is {verdict.verdict}, not converged: {verdict.reason}"
              + (f"; {why}" if why else ""), file=sys.stderr)
    if args.out:
        # a continuous run records the options only the digital loop reads as null (SimulationOptions.recorded)
        extra = {"method": "continuous" if continuous else opts.method,
                 **opts.recorded(_RECORDED, continuous=continuous),
                 "trajectory": args.trajectory or "study", "Kp": gains.Kp, "Kd": gains.Kd, "currents": currents}
        files = write_run(result, args.out, V_max=study.plant().motors.V_max, extra=extra, force=args.force,
                          command=args.command_line, verdict=verdict)
        print(f"wrote {len(files)} files to {args.out}: {', '.join(files)}")
    return 0
