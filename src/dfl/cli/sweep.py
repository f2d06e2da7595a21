"""``dfl sweep``: many runs of a study on Dask (Monte Carlo, sampling-period maps)."""

from __future__ import annotations

import sys

__all__: list[str] = []


# ----------------------------------------------------------------------------- sweep
def _add_sweep(sub) -> None:
    p = sub.add_parser("sweep", help="many runs of a study on Dask: Monte Carlo, sampling-period maps",
                       description="Run the [sweep] section of a study file (grid x random draws of any of its "
                                   "keys) on Dask: a local cluster of one single-threaded worker process per "
                                   "core, an existing cluster (--scheduler), or serially (--workers 0). Writes "
                                   "runs.parquet (one row per run), summary.json, figures, report.md and "
                                   "report.html (one self-contained page, `dfl report DIR` renders it again); the "
                                   "output directory appears atomically when every run is done, and an "
                                   "interrupted sweep continues with --resume. Without STUDY.toml: the template "
                                   "of `dfl init --sweep` (PUMA 560 robustness, 200 runs).")
    p.add_argument("config", nargs="?", metavar="STUDY.toml", help="study file with a [sweep] section")
    p.add_argument("--out", default="out-sweep", metavar="DIR", help="output directory (default: out-sweep)")
    p.add_argument("--workers", type=int, metavar="N",
                   help="local worker processes (default: one per core); 0 runs in this process, serially")
    p.add_argument("--scheduler", metavar="ADDRESS", help="use an existing Dask cluster, e.g. tcp://host:8786")
    p.add_argument("--runs", type=int, metavar="N", help="random draws per grid point (overrides sweep.runs)")
    p.add_argument("--seed", type=int, metavar="S", help="seed of the draws (overrides sweep.seed)")
    p.add_argument("--resume", action="store_true", help="continue an interrupted sweep into --out")
    p.add_argument("--batch-runs", type=int, metavar="N", help="runs per task (default: automatic; the table "
                                                               "does not depend on it)")
    p.add_argument("--quiet", action="store_true", help="no progress display")
    p.set_defaults(func=_run_sweep)


def _runs(n: int) -> str:
    """``"1 run"``, ``"32 runs"``."""
    return f"{n} run{'' if n == 1 else 's'}"


def _finished_line(result) -> str:
    """The sweep's first line on stdout: its runs, where, how long (and how many a resumed sweep ran now)."""
    wall = f"{result.wall_time_s:.1f} s"
    if result.runs_executed != result.total_runs:
        wall = (f"{_runs(result.runs_executed)} done now in {wall}, "
                f"{result.total_runs - result.runs_executed} by the interrupted sweep")
    return f"dfl sweep: {_runs(result.total_runs)} in {result.out_dir} ({wall}): {', '.join(result.files)}"


def _interrupted_text(exc: KeyboardInterrupt, args, *, finished: bool) -> str:
    """What an interrupted ``dfl sweep`` says: what is on disk, how to continue (``finished``: the sweep
    had returned, the cluster was closing)."""
    from ..sweep.runner import SweepInterrupted
    from ..sweep.store import partial_dir

    if finished or (isinstance(exc, SweepInterrupted) and exc.complete):
        return f"dfl sweep: interrupted as the sweep finished; {args.out} is complete"
    if partial_dir(args.out).exists():
        again = " ".join(["dfl sweep", *([args.config] if args.config else []), "--out", str(args.out), "--resume"])
        return (f"dfl sweep: interrupted; {args.out} was not written. The runs done so far are in "
                f"{partial_dir(args.out)}: continue with `{again}`")
    return f"dfl sweep: interrupted before any run; {args.out} was not written"


class _SweepProgress:
    """Runs done, runs/s and time left on stderr (one updating line on a terminal)."""

    def __init__(self, enabled: bool = True, stream=None):
        self.stream = stream or sys.stderr
        self.enabled = enabled
        self.tty = getattr(self.stream, "isatty", lambda: False)()
        self.first: int | None = None
        self.last_tenth = -1

    def __call__(self, done: int, total: int, elapsed: float) -> None:
        if not self.enabled:
            return
        if self.first is None:
            self.first = done
        new = done - self.first
        rate = new / elapsed if elapsed > 0 and new > 0 else 0.0
        left = f"{(total - done) / rate:.0f} s left" if rate > 0 else "starting"
        text = f"[{done / total:4.0%}] {done}/{total} runs, {rate:.0f} runs/s, {left}"
        if self.tty:
            self.stream.write(f"\r{text:<60s}" + ("\n" if done == total else ""))
            self.stream.flush()
        elif int(10 * done / total) != self.last_tenth:
            self.last_tenth = int(10 * done / total)
            self.stream.write(text + "\n")
            self.stream.flush()


def _run_sweep(args) -> int:
    import contextlib
    import os

    from ..study import load_study
    from ..sweep.runner import SweepComplete, local_cluster, preflight, run_sweep
    from ..sweep.spec import template_text

    if args.workers is not None and args.workers < 0:
        raise ValueError(f"--workers must be an integer >= 0, got {args.workers}")
    if args.workers is not None and args.scheduler:
        raise ValueError("give --workers (a local cluster) or --scheduler (an existing one), not both")
    if args.batch_runs is not None and args.batch_runs < 1:
        raise ValueError(f"--batch-runs must be an integer >= 1, got {args.batch_runs}")
    if args.config:
        study = load_study(args.config)
    else:
        from ..study import builtin_study_path, parse_study
        study = parse_study(template_text(), builtin_study_path("puma560").parent, "dfl init --sweep template")
    try:
        plan = preflight(study, args.out, runs=args.runs, seed=args.seed, resume=args.resume)   # before any work
    except SweepComplete as done:                   # --resume of a finished sweep: nothing to run
        print(f"dfl sweep: the sweep in {done.out} is already complete ({_runs(done.summary.get('runs', 0))}); "
              f"nothing to resume. Its report: {done.out / 'report.md'}, {done.out / 'report.html'}")
        return 0
    workers = (os.cpu_count() or 1) if args.workers is None and not args.scheduler else args.workers
    where = (f"scheduler {args.scheduler}" if args.scheduler else "this process" if workers == 0 else
             f"{workers} local worker process{'es' if workers != 1 else ''}")
    if not args.quiet:
        print(f"dfl sweep: {_runs(plan.total)} ({plan.n_grid_points} grid point(s) x {plan.runs_per_point} "
              f"draw(s)) on {where}", file=sys.stderr)
        from .._numba_cache import COLD_START_NOTICE, configure
        from ..simulate.engine import kernels_cached

        if not args.scheduler and not kernels_cached(continuous=False, inductance=study.motors().has_inductance):
            print(f"dfl sweep: {COLD_START_NOTICE.format(dir=configure())}", file=sys.stderr)
    progress = _SweepProgress(enabled=not args.quiet)
    result = None
    try:
        with contextlib.ExitStack() as stack:
            client = None
            if args.scheduler or workers:
                from dask.distributed import Client
                if args.scheduler:
                    client = stack.enter_context(Client(args.scheduler))
                else:
                    cluster = stack.enter_context(local_cluster(workers))
                    client = stack.enter_context(Client(cluster))
            result = run_sweep(study, args.out, client=client, runs=args.runs, seed=args.seed, resume=args.resume,
                               batch_runs=args.batch_runs, progress=progress, plan=plan)
    except KeyboardInterrupt as exc:       # at any point, the cluster's start and stop included
        print("\n" + _interrupted_text(exc, args, finished=result is not None), file=sys.stderr)
        return 130
    assert result is not None
    s = result.summary
    print(_finished_line(result))
    print("  status:   " + ", ".join(f"{k} {v}" for k, v in s["status_counts"].items()))
    print("  verdicts: " + ", ".join(f"{k} {v}" for k, v in s["verdict_counts"].items()))
    print(f"  report   {result.out_dir / 'report.md'}, {result.out_dir / 'report.html'}")
    return 0
