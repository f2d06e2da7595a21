"""Benchmark: the figure stage of ``dfl reproduce``, figure by figure.

The scenario (design, the six runs of the paper at 2 s and 10 s, the drive-loop
analysis and the inductance section's data) is computed once; then the 12 figures of
``dfl reproduce`` (``fig03`` ... ``fig15``) are built and saved as PNG ``--repeats``
times, as :func:`dfl.report.reproduce_figures._write_figures` and
:func:`dfl.report.inductance.add_to_report` do. Printed per figure: CPU time to build
it (the :class:`matplotlib.figure.Figure`), CPU time to save it (layout, drawing, PNG),
medians over the repeats, and how many times it was drawn (``draw_event`` callbacks);
then the stage's total (median of the repeats' sums).

Times are CPU time of this process (``time.process_time``): on the shared machine wall
time is inflated by the other jobs, CPU time much less. The first repeat pays for the
fonts and matplotlib's caches that ``dfl reproduce`` pays for once.

``--plain-savefig`` saves with ``Figure.savefig`` instead of
:func:`dfl.report.figures.save_figure` (matplotlib's two draws per figure: the figures
before the draw-once save, for a comparison in one run).

Run: ``python benchmarks/bench_figures.py [--repeats N] [--plain-savefig]``.
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time
from pathlib import Path


def scenario():
    """The built-in study, its design, runs, drive-loop analyses and inductance data."""
    from dfl.design import analyze_drive_loops
    from dfl.report.inductance import inductance_study
    from dfl.report.reproduce import hold_pose, run_paper_scenario
    from dfl.study import builtin_study_path, load_study

    study = load_study(builtin_study_path("puma560"))
    design, runs, _ = run_paper_scenario(study, precompile=None)
    drive = analyze_drive_loops(design, study.plant(), hold_pose(study, float(runs["continuous"].t[-1])),
                                velocity=study.simulation_options().velocity)
    return study, design, runs, drive, inductance_study(study)


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=3, help="repeats of the figure stage (default 3)")
    ap.add_argument("--plain-savefig", action="store_true", help="save with Figure.savefig (two draws per figure)")
    args = ap.parse_args(argv)
    from dfl.report import figures as simfig
    from dfl.report.inductance import FIGURE_FILE, inductance_figure
    from dfl.report.reproduce_figures import _figure_builders

    study, design, runs, drive, inductance = scenario()
    save = simfig.save_figure
    if args.plain_savefig:
        def save(fig, path, dpi=110):
            fig.savefig(path, dpi=dpi)
    build_s: dict[str, list[float]] = {}
    save_s: dict[str, list[float]] = {}
    draws: dict[str, int] = {}
    totals = []

    def timed_save(fig, path, **kw):
        name = Path(path).name
        count = [0]
        fig.canvas.mpl_connect("draw_event", lambda _event: count.__setitem__(0, count[0] + 1))
        c0 = time.process_time()
        save(fig, path, **kw)
        save_s.setdefault(name, []).append(time.process_time() - c0)
        draws[name] = count[0]

    builders = _figure_builders(study, design, runs, drive)
    builders[FIGURE_FILE] = lambda: inductance_figure(inductance)
    with tempfile.TemporaryDirectory(prefix="dfl-bench-figures-") as tmp:
        for _ in range(args.repeats):
            c_stage = time.process_time()
            for name, build in builders.items():
                c0 = time.process_time()
                fig = build()
                build_s.setdefault(name, []).append(time.process_time() - c0)
                timed_save(fig, Path(tmp) / name)
            totals.append(time.process_time() - c_stage)
    print(f"{'figure':38s} {'build (s)':>9s} {'save (s)':>9s} draws")
    for name in builders:
        print(f"{name:38s} {statistics.median(build_s[name]):9.3f} {statistics.median(save_s[name]):9.3f} "
              f"{draws[name]:5d}")
    print(f"{'figure stage, 12 figures':38s} {statistics.median(totals):9.3f} s CPU (median of {args.repeats}; "
          f"repeats {', '.join(f'{t:.3f}' for t in totals)})")


if __name__ == "__main__":
    main()
