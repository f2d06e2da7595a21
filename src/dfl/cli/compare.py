"""``dfl compare``: PID against feedback linearization as the motion gets faster."""

from __future__ import annotations

import sys

from .common import _Progress, _add_config, _add_force

__all__: list[str] = []


# ----------------------------------------------------------------------------- compare
def _add_compare(sub) -> None:
    from ..compare.controllers import CONTROLLERS, DEFAULT_CONTROLLERS

    p = sub.add_parser("compare", help="PID against feedback linearization as the motion gets faster",
                       description="Run every controller on the study's motion played at each move time and "
                                   "compare max/RMS error, peak voltage, saturation and the run verdict. With "
                                   "--out: report.md, compare.json, table.csv and figures, written atomically. "
                                   f"Controllers: {', '.join(CONTROLLERS)}.")
    p.add_argument("study", nargs="?", metavar="STUDY.toml", help="study file (default: the built-in PUMA 560)")
    _add_config(p)
    p.add_argument("--controllers", metavar="A,B,...",
                   help=f"comma-separated (default: {','.join(DEFAULT_CONTROLLERS)})")
    p.add_argument("--move-times", metavar="S,S,...", help="comma-separated move times, s (default: five, from twice "
                                                           "the study's down to just above the velocity limits)")
    p.add_argument("--compensate-inductance", action="store_true",
                   help="first-order inductance compensation in every digital controller (needs motors.L > 0)")
    p.add_argument("--out", metavar="DIR", help="write report.md, compare.json, table.csv and figures here")
    _add_force(p)
    p.add_argument("--json", action="store_true", help="print one JSON object instead of the table")
    p.add_argument("--workers", type=int, metavar="N",
                   help="worker processes for the runs (default: one per core; 0: in this process); "
                        "the results do not depend on it")
    p.set_defaults(func=_run_compare)


def _run_compare(args) -> int:
    import json

    from ..compare.engine import check_compare_inputs, run_compare
    from .._io import check_output_dir
    from ..compare.report import NEGATIVE_KD_NOTE, _jsonable, compare_dict, findings, format_table, write_compare
    from ..study import builtin_study_path, load_study

    if args.study and args.config and args.study != args.config:
        raise ValueError("give the study once: as STUDY.toml or as --config, not both")
    if args.out is not None:
        check_output_dir(args.out, "--out", force=args.force)
    if args.workers is not None and args.workers < 0:
        raise ValueError(f"--workers must be an integer >= 0, got {args.workers}")
    path = args.study or args.config
    study = load_study(path) if path else load_study(builtin_study_path("puma560"))
    ctrls = None if args.controllers is None else [c.strip() for c in args.controllers.split(",") if c.strip()]
    times = None
    if args.move_times is not None:
        times = []
        for tok in args.move_times.split(","):
            try:
                times.append(float(tok))
            except ValueError:
                raise ValueError(f"--move-times: {tok.strip()!r} is not a number (s)") from None
    spec = check_compare_inputs(study, ctrls, times, compensate_inductance=args.compensate_inductance)
    progress = _Progress(stream=sys.stderr, enabled=not args.json)
    results = run_compare(study, spec, progress=lambda f: progress("compare", f), workers=args.workers)
    if args.out is not None:
        files = write_compare(study, spec, results, args.out, force=args.force, command=args.command_line)
    if args.json:
        print(json.dumps(_jsonable(compare_dict(study, spec, results)), indent=1))
        return 0
    print(format_table(results))
    print()
    pid = next((r for r in results if r.controller.startswith("pid")), None)
    if pid is not None:
        g = pid.gains
        q_nom = ", ".join(f"{v:.4g}" for v in g["design"]["q_nom_rad"])
        print(f"PID gains ({g['design']['rule']}; q_nom = {q_nom} rad):")
        for key, unit in (("Kp_V_per_rad", "V/rad"), ("Ki_V_per_rad_s", "V/(rad*s)"), ("Kd_V_s_per_rad", "V*s/rad")):
            print(f"  {key.split('_')[0]} [{unit}] = " + ", ".join(f"{v:.4g}" for v in g[key]))
        if any(v < 0 for v in g["Kd_V_s_per_rad"]):
            print(NEGATIVE_KD_NOTE)
        print()
    for sentence in findings(results)["sentences"]:
        print(f"- {sentence}")
    if args.out is not None:
        print(f"wrote {len(files)} files to {args.out}: {', '.join(files)}")
    return 0
