"""``dfl reproduce`` (the paper end to end) and ``dfl report`` (its page rendered again)."""

from __future__ import annotations

import sys

from .common import _Progress, _add_config, _add_force, _load_study

__all__: list[str] = []


# ----------------------------------------------------------------------------- reproduce
def _add_reproduce(sub) -> None:
    p = sub.add_parser("reproduce", help="the paper end to end: design, runs, figures, report",
                       description="Design, continuous run, digital runs (Tustin and prewarped Tustin), every "
                                   "figure of the paper, summary.json, time-series CSVs and report.md (each claim "
                                   "of the paper with its value, ours and a verdict). The output directory is "
                                   "written atomically.")
    _add_config(p)
    p.add_argument("--out", default="out", metavar="DIR", help="output directory (default: out)")
    p.add_argument("--duration", type=float, metavar="S",
                   help="the paper's horizon, simulated time, s (default: the study's, 2.0 s)")
    p.add_argument("--long-duration", type=float, metavar="S", default=10.0,
                   help="long horizon, s (> --duration; default 10): each digital design is run again this long "
                        "and every claim about simulated behaviour gets a verdict over it too")
    p.add_argument("--allow-outside-limits", action="store_true",
                   help="do not refuse a trajectory (or state) outside the joint limits "
                        "(as trajectory.check_limits = false)")
    p.add_argument("--workers", type=int, metavar="N",
                   help="worker processes of the perturbation table, which run while the figures are drawn "
                        "(default: one per core; 0: in this process)")
    _add_force(p)
    p.add_argument("--quiet", action="store_true", help="no progress display")
    p.set_defaults(func=_run_reproduce)


def _run_reproduce(args) -> int:
    from .._io import check_output_dir
    from .._validation import check_horizons

    check_output_dir(args.out, "--out", force=args.force)
    check_horizons(args.duration, args.long_duration, 0.0)  # the options alone, before the study is read
    if args.workers is not None and args.workers < 0:
        raise ValueError(f"--workers must be an integer >= 0, got {args.workers}")
    from ..report.reproduce import reproduce, start_digital_precompile
    from ..study import builtin_study_path

    # started before the study is even read: the second core compiles while this one imports and validates
    child = start_digital_precompile(args.config or builtin_study_path("puma560"))
    if child is not None and not args.quiet:
        from .._numba_cache import COLD_START_NOTICE, configure

        print(f"dfl reproduce: {COLD_START_NOTICE.format(dir=configure())}", file=sys.stderr)
    try:
        study = _load_study(args)
        study.check()
        check_horizons(args.duration, args.long_duration, study.simulation_options().duration_s)
        result = reproduce(study, args.out, duration=args.duration, progress=_Progress(enabled=not args.quiet),
                           precompile=child, force=args.force, command=args.command_line,
                           long_duration=args.long_duration,
                           check_joint_limits=False if args.allow_outside_limits else None, workers=args.workers)
    finally:
        if child is not None and child.poll() is None:
            child.kill()
    verdicts = [c.verdict for c in result.claims]
    assert result.out_dir is not None  # reproduce() returns the directory it wrote
    print(f"dfl reproduce: {len(result.files)} files in {result.out_dir.resolve()}")
    print(f"  report   {result.out_dir / 'report.md'}, {result.out_dir / 'report.html'}")
    print(f"  summary  {result.out_dir / 'summary.json'}")
    print(f"  figures  {result.out_dir}/fig*.png")
    print("claims: " + ", ".join(f"{v}: {verdicts.count(v)}" for v in dict.fromkeys(verdicts)))
    longs = [c.verdict_long for c in result.claims if c.verdict_long is not None]
    if longs:
        print(f"  over the long horizon ({len(longs)} claims about simulated behaviour): "
              + ", ".join(f"{v}: {longs.count(v)}" for v in dict.fromkeys(longs)))
    for c in result.claims:
        if c.verdict not in ("agrees", "holds"):
            print(f"  {c.verdict:<22s} {c.claim}: {c.ours}")
        elif c.verdict_long not in (None, "agrees", "holds"):
            when = f", stops holding at t = {c.stops_holding_s:.3g} s" if c.stops_holding_s is not None else ""
            print(f"  {c.verdict_long + ' (long)':<22s} {c.claim}{when}")
    return 0


# ----------------------------------------------------------------------------- report
def _add_report(sub) -> None:
    p = sub.add_parser("report", help="render report.html of an output directory again, without simulating",
                       description="Render DIR/report.html (one self-contained page: summary, design numbers, "
                                   "claims with verdicts, figures with captions, drive-loop findings, sensitivity, "
                                   "parameters with provenance) from DIR/summary.json and the figures in DIR alone "
                                   "(for a dfl compare directory: from compare.json and its figures; for a dfl "
                                   "sweep directory: the sweep's page, from its summary.json and figures). "
                                   "Nothing is simulated; only report.html is written (atomically), and a "
                                   "report.html that dfl did not write is never overwritten.")
    p.add_argument("dir", metavar="DIR", help="an output directory of dfl reproduce, dfl sweep or dfl compare")
    p.set_defaults(func=_run_report)


def _run_report(args) -> int:
    from ..report.html import write_report_html

    path = write_report_html(args.dir)   # ValueError (no summary.json, foreign report.html) -> exit code 2
    print(f"dfl report: wrote {path} ({path.stat().st_size / 1e6:.2f} MB)")
    return 0
