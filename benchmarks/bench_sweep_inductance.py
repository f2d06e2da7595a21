"""Benchmark: CPU time per run of a ``dfl sweep`` batch with armature inductance against without.

Scenario: the built-in PUMA 560 study (2 s simulated, Ts = 0.01 s) with the Monte Carlo of
``benchmarks/bench_sweep.py`` (link masses, payload, km, kb, R), once on the paper's motors
(``L = 0``: ``dfl.simulate.kernels.digital_run``) and once with the assumed inductance of
``docs/puma560-inductance.md`` (L/R about 1 ms: ``dfl.simulate.electric.digital_run_electric``).
Both run ``dfl.sweep.batch.run_batch`` serially in this process after a warm-up batch (the
kernels loaded or compiled, the configuration prepared); CPU time (``time.process_time``)
of ``--runs`` runs, median of ``--repeats``. Prints the CPU per run of each and their ratio.

Run: ``python benchmarks/bench_sweep_inductance.py [--runs 20] [--repeats 3]``.
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402  (after the thread settings above, which must precede numpy's import)
import statistics  # noqa: E402
import time  # noqa: E402

from bench_sweep import SWEEP  # noqa: E402  (the Monte Carlo of bench_sweep.py; this folder is on sys.path)

#: L/R = 1 ms on every joint (the study's R: 2.1 ohm on joints 1-3, 4.0 ohm on 4-6; docs/puma560-inductance.md)
L_H = "L = [2.1e-3, 2.1e-3, 2.1e-3, 4.0e-3, 4.0e-3, 4.0e-3]"


def cpu_per_run(inductance: bool, runs: int, repeats: int) -> tuple[float, list[float]]:
    from dfl.study import builtin_study_path, parse_study
    from dfl.sweep import batch, plan_sweep
    from dfl.sweep.runner import sweep_context

    path = builtin_study_path("puma560")
    text = path.read_text()
    if inductance:
        assert "L = 0.0" in text
        text = text.replace("L = 0.0", L_H)
    study = parse_study(text + SWEEP.format(runs=runs + 1), path.parent, "puma560 + bench")
    plan = plan_sweep(study)
    ctx = sweep_context(study, plan)
    table = batch.run_batch(ctx, 0, 1).to_pandas()            # warm: kernels, configuration
    assert set(table["status"]) == {"ok"}, table["message"].tolist()
    times = []
    for _ in range(repeats):
        t0 = time.process_time()
        table = batch.run_batch(ctx, 1, runs + 1).to_pandas()
        times.append((time.process_time() - t0) / runs)
        assert set(table["status"]) == {"ok"}
    return statistics.median(times), times


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=20)
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args()
    rigid, rt = cpu_per_run(False, args.runs, args.repeats)
    elec, et = cpu_per_run(True, args.runs, args.repeats)
    print(f"L = 0   : {1e3 * rigid:.1f} ms CPU per run (median of {[round(1e3 * t, 1) for t in rt]})")
    print(f"L/R 1 ms: {1e3 * elec:.1f} ms CPU per run (median of {[round(1e3 * t, 1) for t in et]})")
    print(f"ratio   : {elec / rigid:.2f}")


if __name__ == "__main__":
    main()
