"""Benchmark: how long dfl takes to start, to compile its loops, and to reproduce the paper.

Every figure is a fresh process (``python -m dfl ...`` or ``python -c ...``), so
nothing is warm that a user's first command would not find warm:

* ``dfl --help`` and ``dfl validate`` (the built-in study): median of ``--repeats``;
* the first call of each compiled loop with an *empty* numba cache
  (``NUMBA_CACHE_DIR`` set to a new temporary directory): compile time of the
  digital loop and of the continuous loop, each in its own process;
* the two-process compile of a cold ``dfl reproduce`` (the precompile child and the
  handshake of :mod:`dfl.simulate._precompile`): CPU time of each process;
* ``dfl reproduce`` cold (empty numba cache) and then warm (the cache the cold run
  wrote), wall time of the whole command, and of the warm run's figure stage
  (``figures_and_report`` of its ``summary.json``).

Every figure is printed as wall time and as CPU time (user + system of the process and
its children, from ``getrusage``). On a loaded machine wall time is inflated by the
other jobs; CPU time is not, and for the two-process compile the larger of the two
CPU times is what the wall time would be on two idle cores.

Run: ``python benchmarks/bench_startup.py [--repeats N] [--skip-reproduce]``.
The machine is shared and noisy: compare figures from one run.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path


def _children_cpu() -> float:
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def run(args, env=None, timeout=900) -> tuple[float, float]:
    """Wall and CPU time of one subprocess (and its children), s (raises if it fails)."""
    c0 = _children_cpu()
    t0 = time.perf_counter()
    subprocess.run(args, env=env, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, timeout=timeout)
    return time.perf_counter() - t0, _children_cpu() - c0


def environment(cache_dir: str | None) -> dict:
    env = dict(os.environ)
    env.pop("NUMBA_CACHE_DIR", None)
    # an installed package has its bytecode compiled (pip does it); without this a sandbox's
    # PYTHONDONTWRITEBYTECODE=1 would make every start compile dfl's ~100 modules from source
    env.pop("PYTHONDONTWRITEBYTECODE", None)
    if cache_dir is not None:
        env["NUMBA_CACHE_DIR"] = cache_dir
    return env


COMPILE_DIGITAL = """
import time
from dfl.study import builtin_study_path, load_study
s = load_study(builtin_study_path("puma560"))
t0 = time.perf_counter()
c0 = time.process_time()
s.simulate_digital(duration=0.05)
print(time.perf_counter() - t0, time.process_time() - c0)
"""

COMPILE_CONTINUOUS = COMPILE_DIGITAL.replace("simulate_digital", "simulate_continuous")

#: The compile of a cold ``dfl reproduce``: the precompile child (digital loop) and this
#: process (handshake, then the continuous loop), as run_paper_scenario does it.
COMPILE_BOTH = """
import resource, time
from dfl.report.reproduce import start_digital_precompile
from dfl.simulate._precompile import parent_handshake
from dfl.study import builtin_study_path, load_study
t0 = time.perf_counter()
path = builtin_study_path("puma560")
child = start_digital_precompile(path)
s = load_study(path)
parent_handshake(child, s)
s.simulate_continuous(duration=0.05)
child.wait()
wall = time.perf_counter() - t0
me = resource.getrusage(resource.RUSAGE_SELF)
ch = resource.getrusage(resource.RUSAGE_CHILDREN)
print(wall, me.ru_utime + me.ru_stime, ch.ru_utime + ch.ru_stime)
"""


def first_call(code: str, cache_dir: str) -> list[float]:
    out = subprocess.run([sys.executable, "-c", code], env=environment(cache_dir), check=True,
                         capture_output=True, text=True, timeout=900)
    return [float(v) for v in out.stdout.strip().splitlines()[-1].split()]


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=5, help="repeats of the start-up figures (default 5)")
    ap.add_argument("--skip-reproduce", action="store_true", help="only start-up and compile times")
    args = ap.parse_args(argv)
    dfl = [sys.executable, "-m", "dfl"]
    import compileall

    import dfl as _dfl
    compileall.compile_dir(os.path.dirname(_dfl.__file__), quiet=1)   # as pip install does
    from dfl.study import builtin_study_path
    study = str(builtin_study_path("puma560"))

    with tempfile.TemporaryDirectory(prefix="dfl-bench-") as tmp:
        warm = environment(os.path.join(tmp, "warm-cache"))
        for label, cmd in (("dfl --help", dfl + ["--help"]), ("dfl validate (built-in study)",
                                                            dfl + ["validate", study])):
            times = [run(cmd, warm) for _ in range(args.repeats)]
            walls, cpus = [t[0] for t in times], [t[1] for t in times]
            print(f"{label:34s}: {statistics.median(walls):6.3f} s wall, {statistics.median(cpus):6.3f} s CPU "
                  f"(medians of {args.repeats}; min wall {min(walls):.3f} s)")

        digital = first_call(COMPILE_DIGITAL, os.path.join(tmp, "cold-digital"))
        continuous = first_call(COMPILE_CONTINUOUS, os.path.join(tmp, "cold-continuous"))
        print(f"{'first digital run, empty cache':34s}: {digital[0]:6.2f} s wall, {digital[1]:6.2f} s CPU "
              "(compile of the digital loop)")
        print(f"{'first continuous run, empty cache':34s}: {continuous[0]:6.2f} s wall, {continuous[1]:6.2f} s CPU "
              "(compile of the continuous loop)")
        both = first_call(COMPILE_BOTH, os.path.join(tmp, "cold-both"))
        print(f"{'both loops, two processes, empty':34s}: {both[0]:6.2f} s wall; CPU {both[1]:.2f} s this process "
              f"(incl. imports), {both[2]:.2f} s the child: {max(both[1:]):.2f} s on two idle cores")

        if not args.skip_reproduce:
            cache = os.path.join(tmp, "reproduce-cache")
            cold = run(dfl + ["reproduce", "--out", str(Path(tmp) / "cold")], environment(cache))
            hot = run(dfl + ["reproduce", "--out", str(Path(tmp) / "warm")], environment(cache))
            print(f"{'dfl reproduce, cold cache':34s}: {cold[0]:6.2f} s wall, {cold[1]:6.2f} s CPU (both processes)")
            print(f"{'dfl reproduce, warm cache':34s}: {hot[0]:6.2f} s wall, {hot[1]:6.2f} s CPU")
            stages = json.loads((Path(tmp) / "warm" / "summary.json").read_text())["timings_s"]
            print(f"{'  of it: CSV files and figures':34s}: {stages['figures_and_report']:6.2f} s wall "
                  "(summary.json timings_s; per figure: benchmarks/bench_figures.py)")
            print(f"{'cold / warm (wall)':34s}: {cold[0] / hot[0]:6.2f}x")


if __name__ == "__main__":
    main()
