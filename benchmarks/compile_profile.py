"""Diagnostic: where the cold numba compile goes, per process and per compiled function.

Runs one job in fresh processes with an *empty* numba cache and numba's event API
(:mod:`numba.core.event`) listening in every process, the forked ones included (a
``sitecustomize`` on ``PYTHONPATH`` registers the listener when numba is imported):

* ``numba:compile`` (one event per specialization compiled; nested: a callee compiles
  inside its caller's type inference), giving per function the number of
  specializations, the inclusive and the *exclusive* CPU time (minus the nested compiles);
* ``numba:run_pass`` (the compiler passes of each function, exclusive of nested compiles:
  type inference, lowering to LLVM IR, the inlining passes, ...);
* ``numba:llvm_lock`` (held by every call into LLVM: parsing, optimizing and generating
  machine code for a function's module, which links in the modules of every function it
  calls), per function exclusive of nested compiles: the rest of a compile is numba's own
  Python (bytecode analysis, typing, lowering to LLVM IR text);
* loads from numba's on-disk cache (``Cache.load_overload``: CPU time, hits).

Jobs: ``digital`` (the first digital run of the built-in study, as ``bench_startup.py``),
``continuous``, ``reproduce`` (``dfl reproduce`` cold: the precompile child, the parent, the
sensitivity table's forked workers), or ``code:<python>`` (any code).

Run: ``python benchmarks/compile_profile.py digital [--top 25] [--json out.json]``.
CPU times (``time.process_time`` of each process); the machine is shared, so compare
figures from one run. Not a test: nothing is asserted.
"""

from __future__ import annotations

import argparse
import collections
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

#: Installed as ``sitecustomize`` in every process of the job (DFL_COMPILE_LOG names the folder).
SITECUSTOMIZE = r'''
import atexit, json, os, sys, time

_LOG = os.environ["DFL_COMPILE_LOG"]
_start_cpu = time.process_time()


def _write(rec):
    rec["pid"] = os.getpid()
    with open(os.path.join(_LOG, f"{os.getpid()}.jsonl"), "a") as fh:
        fh.write(json.dumps(rec) + "\n")


def _install():
    from numba.core import caching, event

    stack = []   # [kind, key, cpu0, wall0, nested_compile_cpu, llvm_cpu]
    compiles = []   # the open compile frames (for the LLVM time)

    class Listener(event.Listener):
        def on_start(self, ev):
            if ev.kind == "numba:llvm_lock":
                if compiles:
                    compiles[-1][5] -= time.process_time()
                return
            frame = [ev.kind, ev.data, time.process_time(), time.perf_counter(), 0.0, 0.0]
            stack.append(frame)
            if ev.kind == "numba:compile":
                compiles.append(frame)

        def on_end(self, ev):
            # a frame's nested time: the compiles inside it (a callee compiles inside its caller's
            # type inference pass, so a pass hands its nested compiles on to the enclosing compile)
            if ev.kind == "numba:llvm_lock":
                if compiles:
                    compiles[-1][5] += time.process_time()
                return
            kind, data, c0, w0, nested, llvm = stack.pop()
            incl = time.process_time() - c0
            if kind == "numba:compile":
                compiles.pop()
                fn = data["dispatcher"].py_func
                _write({"kind": "compile", "name": f"{fn.__module__}.{fn.__qualname__}",
                        "args": str(tuple(data["args"])), "incl": incl, "excl": incl - nested,
                        "llvm": llvm, "wall": time.perf_counter() - w0, "depth": len(stack)})
                if stack:
                    stack[-1][4] += incl
            elif kind == "numba:run_pass":
                _write({"kind": "pass", "pass": data["name"].split(" [", 1)[0],
                        "fn": f"{data['module']}.{data['qualname']}", "excl": incl - nested})
                if stack:
                    stack[-1][4] += nested

    listener = Listener()
    event.register("numba:compile", listener)
    event.register("numba:run_pass", listener)
    event.register("numba:llvm_lock", listener)

    load = caching.Cache.load_overload

    def timed_load(self, sig, target_context):
        c0 = time.process_time()
        cres = load(self, sig, target_context)
        _write({"kind": "load", "name": self._name, "hit": cres is not None, "cpu": time.process_time() - c0})
        return cres

    caching.Cache.load_overload = timed_load


class _Hook:
    """Install the listener once numba is imported (not before: no process imports numba for it)."""

    def find_spec(self, name, path=None, target=None):
        if name != "numba":
            return None
        sys.meta_path.remove(self)
        from importlib.machinery import PathFinder
        spec = PathFinder.find_spec(name, path)
        exec_module = spec.loader.exec_module

        def exec_then_install(module):
            exec_module(module)
            _install()

        spec.loader.exec_module = exec_then_install
        return spec


sys.meta_path.insert(0, _Hook())


@atexit.register
def _at_exit():
    _write({"kind": "exit", "cpu": time.process_time() - _start_cpu, "argv": sys.argv[:3]})
'''

JOBS = {
    "digital": ("from dfl.study import builtin_study_path, load_study\n"
                "load_study(builtin_study_path('puma560')).simulate_digital(duration=0.05)\n"),
    "continuous": ("from dfl.study import builtin_study_path, load_study\n"
                   "load_study(builtin_study_path('puma560')).simulate_continuous(duration=0.05)\n"),
}


def run_job(job: str, src: str | None) -> list[dict]:
    """Run ``job`` with an empty numba cache and the listener; every process's records."""
    with tempfile.TemporaryDirectory(prefix="dfl-compile-profile-") as tmp:
        site, log, cache = (Path(tmp) / d for d in ("site", "log", "cache"))
        for d in (site, log, cache):
            d.mkdir()
        (site / "sitecustomize.py").write_text(SITECUSTOMIZE)
        env = dict(os.environ, DFL_COMPILE_LOG=str(log), NUMBA_CACHE_DIR=str(cache))
        env.pop("PYTHONDONTWRITEBYTECODE", None)
        env["PYTHONPATH"] = os.pathsep.join([str(site)] + ([src] if src else []) +
                                            ([env["PYTHONPATH"]] if env.get("PYTHONPATH") else []))
        if job == "reproduce":
            cmd = [sys.executable, "-m", "dfl", "reproduce", "--out", str(Path(tmp) / "out")]
        else:
            code = job[5:] if job.startswith("code:") else JOBS[job]
            cmd = [sys.executable, "-c", code]
        subprocess.run(cmd, env=env, check=True, stdout=subprocess.DEVNULL, timeout=3600)
        records = []
        for path in sorted(log.glob("*.jsonl")):
            records += [json.loads(line) for line in path.read_text().splitlines()]
        return records


def report(records: list[dict], top: int) -> None:
    by_pid: dict[int, list[dict]] = collections.defaultdict(list)
    for r in records:
        by_pid[r["pid"]].append(r)
    for pid, recs in by_pid.items():
        comp = [r for r in recs if r["kind"] == "compile"]
        loads = [r for r in recs if r["kind"] == "load"]
        exit_ = [r for r in recs if r["kind"] == "exit"]
        total = sum(r["excl"] for r in comp)
        what = f"{exit_[0]['argv']}, CPU {exit_[0]['cpu']:.2f} s" if exit_ else "(a forked worker: no atexit)"
        print(f"\n=== process {pid} {what}")
        print(f"    compiled: {len(comp)} specializations, {total:.2f} s CPU (sum of exclusive); "
              f"cache loads: {sum(r['hit'] for r in loads)} hits / {len(loads)} lookups, "
              f"{sum(r['cpu'] for r in loads):.2f} s CPU")
        if not comp:
            continue
        per: dict[str, list] = collections.defaultdict(lambda: [0, 0.0, 0.0, 0.0, set()])
        for r in comp:
            p = per[r["name"]]
            p[0] += 1
            p[1] += r["excl"]
            p[2] += r["llvm"]
            p[3] = max(p[3], r["incl"])
            p[4].add(r["args"])
        print(f"    LLVM (optimize + machine code, exclusive): {sum(p[2] for p in per.values()):.2f} s CPU")
        print(f"    {'function':58s} {'sigs':>4s} {'excl s':>7s} {'LLVM s':>7s} {'max incl s':>10s}")
        for name, (count, excl, llvm, incl, _) in sorted(per.items(), key=lambda kv: -kv[1][1])[:top]:
            print(f"    {name[-58:]:58s} {count:4d} {excl:7.2f} {llvm:7.2f} {incl:10.2f}")
        passes: dict[str, float] = collections.Counter()
        for r in recs:
            if r["kind"] == "pass":
                passes[r["pass"]] += r["excl"]
        print("    compiler passes (exclusive of nested compiles), s CPU: " +
              ", ".join(f"{k} {v:.2f}" for k, v in sorted(passes.items(), key=lambda kv: -kv[1])[:8]))
        multi = {n: p[4] for n, p in per.items() if len(p[4]) > 1}
        for name, sigs in sorted(multi.items()):
            print(f"    {len(sigs)} specializations of {name}:")
            for s in sorted(sigs):
                print(f"        {s[:300]}")


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("job", help="digital, continuous, reproduce or code:<python>")
    ap.add_argument("--src", help="a source tree to put first on PYTHONPATH (default: as installed)")
    ap.add_argument("--top", type=int, default=25, help="functions listed per process")
    ap.add_argument("--json", help="also write every record to this file")
    args = ap.parse_args(argv)
    records = run_job(args.job, args.src)
    if args.json:
        Path(args.json).write_text(json.dumps(records))
    report(records, args.top)


if __name__ == "__main__":
    main()
