"""Run a sweep: in this process, or as Dask tasks on a ``dask.distributed.Client``.

:func:`run_sweep` validates the whole ``[sweep]`` before anything else (no file is
written for an invalid sweep), splits the runs into batches (one task and one
compiled call each, :func:`dfl.sweep.batch.run_batch`), writes each batch's rows
as soon as it arrives (:class:`dfl.sweep.store.ChunkStore`), and at the end builds
the output directory atomically: ``runs.parquet``, ``summary.json``, figures,
``report.md`` and ``report.html`` (:mod:`dfl.sweep.report`).

Faults: a run that diverges or raises is a row with its status; a worker process
that dies is replaced by its nanny and the scheduler runs its tasks again (they
are pure functions of the run indices, so the table is the same); an interrupted
sweep (Ctrl-C) leaves only the partial folder, which ``resume=True`` continues.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import math
import time
from dataclasses import dataclass, field
from pathlib import Path

from .batch import SweepContext, run_batch, warm
from .interrupt import InterruptLatch
from .plan import SweepPlan, plan_sweep
from .spec import study_data
from .store import ChunkStore, partial_dir

__all__ = ["run_sweep", "preflight", "SweepResult", "SweepComplete", "SweepInterrupted", "local_cluster", "WORKER_ENV",
           "CLUSTER_CONFIG", "default_batch_runs", "sweep_context"]

#: Environment of local worker processes: one BLAS/OpenMP/numba thread each (with the default
#: OpenBLAS threading two worker processes on a 2-core machine run slower than one).
WORKER_ENV = {"OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1", "MKL_NUM_THREADS": "1",
              "NUMBA_NUM_THREADS": "1", "MALLOC_TRIM_THRESHOLD_": "65536"}
#: Dask settings of the local cluster's scheduler, nannies and workers. Their defaults poll for a
#: dashboard this cluster does not have: every worker samples its stacks every 10 ms for the
#: profile page, every process checks its event loop every 20 ms and its system load every 0.5 s,
#: every nanny the memory of its worker every 0.1 s. On a 2-core machine that is ~30 ms of CPU per
#: second in the driver and ~20 ms per second in each idle worker, taken from the runs; with these
#: ~7 and ~3 ms. The memory limits still apply (checked every second).
CLUSTER_CONFIG = {"distributed.worker.profile.enabled": False, "distributed.admin.tick.interval": "1s",
                  "distributed.admin.system-monitor.interval": "5s",
                  "distributed.worker.memory.monitor-interval": "1s"}
#: Largest batch (runs per task): about 0.25 s of work for the paper's 2 s scenario.
MAX_BATCH_RUNS = 64


@dataclass
class SweepResult:
    """A finished sweep.

    Attributes
    ----------
    out_dir : Path
        The output directory.
    files : list of str
        Files written there.
    total_runs : int
    summary : dict
        The content of ``summary.json``.
    wall_time_s : float
        Wall time of the runs (this call), s.
    runs_executed : int
        Runs executed by this call (fewer than ``total_runs`` when resumed).
    """

    out_dir: Path
    files: list
    total_runs: int
    summary: dict
    wall_time_s: float
    runs_executed: int = 0
    extra: dict = field(default_factory=dict)

    def table(self, columns=None):
        """``runs.parquet`` as a :class:`pandas.DataFrame` (optionally only ``columns``)."""
        import pandas as pd
        return pd.read_parquet(self.out_dir / "runs.parquet", columns=columns)


class SweepComplete(ValueError):
    """``resume`` of a sweep that is already complete: its output directory holds this very sweep
    (the same study, seed, runs and dfl: ``sweep_fingerprint`` in its ``summary.json``), finished.

    Attributes
    ----------
    out : Path
        The output directory.
    summary : dict
        Its ``summary.json``.
    """

    def __init__(self, out, summary: dict):
        self.out = Path(out)
        self.summary = summary
        super().__init__(f"--resume: the sweep in {self.out} is already complete ({summary.get('runs')} runs); "
                         "there is no partial sweep to continue")

    def __reduce__(self):
        return type(self), (self.out, self.summary)


class SweepInterrupted(KeyboardInterrupt):
    """Ctrl-C during :func:`run_sweep` (a ``KeyboardInterrupt``).

    Attributes
    ----------
    out : Path
        The output directory.
    complete : bool
        False: ``out`` is untouched and the runs done so far are in ``partial_dir(out)``
        (``resume=True`` continues). True: the interrupt arrived while ``out`` was moved into
        place, which it waited for: ``out`` is complete.
    """

    def __init__(self, out, complete: bool = False):
        self.out = Path(out)
        self.complete = bool(complete)
        super().__init__(f"the sweep into {self.out} was interrupted"
                         + (f" as it finished: {self.out} is complete" if self.complete else
                            f"; its runs so far are in {partial_dir(self.out)}"))

    def __reduce__(self):
        return type(self), (self.out, self.complete)


@contextlib.contextmanager
def local_cluster(n_workers: int, **kwargs):
    """A :class:`dask.distributed.LocalCluster` of ``n_workers`` single-threaded worker processes.

    Each worker process gets :data:`WORKER_ENV` (one BLAS/OpenMP thread) and inherits this
    process's environment (``PYTHONPATH`` ...) and ignores SIGINT (:mod:`dfl.sweep.worker`: a
    Ctrl-C is the driver's to handle). No dashboard is started; the scheduler's HTTP server
    (health and metrics routes) takes a free port, not 8787, which another cluster may hold. The
    dask settings :data:`CLUSTER_CONFIG` (no profiling, slower health polls) apply. ``kwargs`` go
    to ``LocalCluster``.
    """
    import logging

    import dask
    from dask.distributed import LocalCluster

    if isinstance(n_workers, bool) or not isinstance(n_workers, int) or n_workers < 1:
        raise ValueError(f"n_workers must be an integer >= 1, got {n_workers!r}")
    pre = dict(dask.config.get("distributed.nanny.pre-spawn-environ", {}) or {})
    pre.update(WORKER_ENV)
    opts = dict(n_workers=n_workers, threads_per_worker=1, processes=True, dashboard_address=None,
                scheduler_kwargs={"dashboard_address": ":0"}, preload=["dfl.sweep.worker"],
                silence_logs=logging.ERROR, env=dict(WORKER_ENV))
    opts.update(kwargs)
    with dask.config.set({"distributed.nanny.pre-spawn-environ": pre, **CLUSTER_CONFIG}):
        cluster = LocalCluster(**opts)
    try:
        yield cluster
    finally:
        cluster.close()


def default_batch_runs(total: int, workers: int) -> int:
    """Runs per task: about 16 tasks per worker, at most :data:`MAX_BATCH_RUNS`."""
    return max(1, min(MAX_BATCH_RUNS, math.ceil(total / (16 * max(1, workers)))))


def _fingerprint(ctx_data: dict, base_dir: str, plan: SweepPlan) -> str:
    from .. import __version__
    blob = json.dumps({"data": ctx_data, "base_dir": base_dir, "plan": plan.fingerprint_data(),
                       "dfl": __version__}, sort_keys=True, default=str)
    return hashlib.sha256(blob.encode()).hexdigest()


def sweep_context(study, plan: SweepPlan) -> SweepContext:
    """The picklable description of a sweep that every task receives."""
    data = study_data(study)
    base_dir = str(Path(study.base_dir).resolve())
    return SweepContext(data, base_dir, str(study.source), plan, _fingerprint(data, base_dir, plan))


def _batches(gaps, size: int):
    for a, b in gaps:
        for s in range(a, b, size):
            yield s, min(b, s + size)


def _workers(client) -> list[str]:
    return sorted(client.scheduler_info(n_workers=-1)["workers"]) if client is not None else []


def _nothing_to_resume(out: Path, fingerprint: str) -> ValueError:
    """The error of ``resume`` when there is no partial folder: :class:`SweepComplete` when ``out``
    holds this sweep finished, else a ValueError (saying so when ``out`` holds another sweep)."""
    from ..report.html import is_sweep_summary

    try:
        summary = json.loads((out / "summary.json").read_text())
    except (OSError, ValueError):
        summary = None
    if not isinstance(summary, dict) or not is_sweep_summary(summary):
        return ValueError(f"--resume: there is no partial sweep into {out} (looked for {partial_dir(out)})")
    if summary.get("sweep_fingerprint") == fingerprint and (out / "runs.parquet").is_file():
        return SweepComplete(out, summary)
    return ValueError(f"--resume: there is no partial sweep into {out} (looked for {partial_dir(out)}), and the "
                      f"finished sweep in {out} is not this one (another study, seed, number of runs or dfl "
                      "version): run without --resume to replace it")


def preflight(study, out, *, runs: int | None = None, seed: int | None = None, resume: bool = False) -> SweepPlan:
    """Everything :func:`run_sweep` checks before it starts, without writing anything.

    Validates the sweep (:func:`plan_sweep`), the output directory and the partial folder
    (a partial sweep without ``resume``, ``resume`` without one or for another sweep;
    :class:`SweepComplete` for ``resume`` of a sweep that is already complete in ``out``).
    Returns the plan, to be passed on as ``run_sweep(..., plan=plan)``.
    """
    import json as _json

    from .._io import check_output_dir
    from .store import STATE_FILE

    out = check_output_dir(out, "--out")
    plan = plan_sweep(study, runs=runs, seed=seed)
    root = partial_dir(out)
    if root.exists():
        if not (root / STATE_FILE).is_file():
            raise ValueError(f"{root} exists but is not a partial dfl sweep (no {STATE_FILE}); move it away, dfl "
                             "does not delete folders it did not write")
        if not resume:
            raise ValueError(f"a partial sweep into {out} is in {root}; continue it with --resume, or delete that "
                             "folder to start again")
        state = _json.loads((root / STATE_FILE).read_text())
        if state.get("fingerprint") != sweep_context(study, plan).fingerprint:
            raise ValueError(f"--resume: the partial sweep in {root} was started from a different study, seed or "
                             "number of runs; delete that folder to start this sweep")
    elif resume:
        raise _nothing_to_resume(out, sweep_context(study, plan).fingerprint)
    return plan


def run_sweep(study, out, *, client=None, runs: int | None = None, seed: int | None = None, resume: bool = False,
              batch_runs: int | None = None, progress=None, figures: bool = True,
              plan: SweepPlan | None = None) -> SweepResult:
    """Run the study's ``[sweep]`` and write its results to the directory ``out``.

    Parameters
    ----------
    study : dfl.study.Study
        A study with a ``[sweep]`` section.
    out : str or Path
        Output directory (created atomically when every run is done; an existing one is
        replaced as a whole).
    client : dask.distributed.Client, optional
        Where to run the batches; None runs them in this process, one after the other.
    runs, seed : int, optional
        Override ``sweep.runs`` (draws per grid point) and ``sweep.seed``.
    resume : bool
        Continue the interrupted sweep into ``out`` from its chunk files.
    batch_runs : int, optional
        Runs per task (default :func:`default_batch_runs`). The table does not depend on it.
    progress : callable(done, total, elapsed_s), optional
        Called after each batch with the runs done (including resumed ones), the total and
        the wall time so far, s.
    figures : bool
        Write the figures (``fig_*.png``).
    plan : SweepPlan, optional
        The plan from :func:`preflight` or :func:`plan_sweep` with the same ``runs`` and
        ``seed`` (saves validating the sweep twice).

    Returns
    -------
    SweepResult

    Raises
    ------
    StudyError
        An invalid ``[sweep]`` (naming the key path), before any file is written.
    ValueError
        An unusable ``out`` or partial folder (see :meth:`ChunkStore.open`).
    SweepComplete
        ``resume`` when ``out`` holds this sweep, finished (a ValueError): nothing runs.
    SweepInterrupted
        Ctrl-C (a ``KeyboardInterrupt``): the chunks written so far stay in the partial folder,
        ``out`` is untouched; or, when it arrived while ``out`` was moved into place, after that
        (``complete`` true). A Ctrl-C whose ``KeyboardInterrupt`` was lost (raised in a finalizer,
        which Python ignores) is raised after the batch or before ``out`` is committed.
    """
    from .._io import atomic_directory, check_output_dir
    from .report import write_outputs

    out = check_output_dir(out, "--out")
    if batch_runs is not None and (isinstance(batch_runs, bool) or not isinstance(batch_runs, int)
                                   or batch_runs < 1):
        raise ValueError(f"batch_runs must be an integer >= 1, got {batch_runs!r}")
    if progress is not None and not callable(progress):
        raise ValueError(f"progress must be a callable(done, total, elapsed_s) or None, got {progress!r}")
    if plan is None:
        plan = plan_sweep(study, runs=runs, seed=seed)      # every value validated: nothing has run
    ctx = sweep_context(study, plan)
    total = plan.total
    description = {"study": ctx.source, "runs": total, "seed": plan.seed, "keys": plan.keys}
    if resume and not partial_dir(out).exists():
        raise _nothing_to_resume(out, ctx.fingerprint)
    store = ChunkStore.open(out, ctx.fingerprint, total, description, resume=resume)
    gaps = store.missing(total)
    todo = sum(b - a for a, b in gaps)
    done = total - todo
    workers = _workers(client)
    size = batch_runs or default_batch_runs(total, len(workers) or 1)
    batches = list(_batches(gaps, size))
    # a Ctrl-C whose KeyboardInterrupt a finalizer swallowed (dask's Future.__del__) is raised again after
    # each batch and before out is committed; one during the commit waits for it (latch.hold)
    with InterruptLatch() as latch:
        try:
            t0 = time.perf_counter()
            if progress is not None:
                progress(done, total, 0.0)
            if client is None:
                for a, b in batches:
                    store.write(run_batch(ctx, a, b), a, b)
                    latch.check()
                    done += b - a
                    if progress is not None:
                        progress(done, total, time.perf_counter() - t0)
            elif batches:
                done = _run_on_dask(client, ctx, batches, store, done, total, progress, t0, workers, latch)
            wall = time.perf_counter() - t0
            plant = study.plant()
            with atomic_directory(out, "--out") as tmp:
                store.finalize(tmp / "runs.parquet", total)
                summary, files = write_outputs(tmp, plan, ctx, figures=figures,
                                               run_info={"wall_time_s": wall, "runs_executed": todo,
                                                         "workers": len(workers), "batch_runs": size,
                                                         "resumed": bool(resume)},
                                               arm={"robot": plant.name, "n_joints": int(plant.n)})
                latch.check()
                latch.hold()    # out is moved into place and the partial folder removed as a whole
        except BaseException as exc:
            latch.release()
            store.close()       # the chunks stay for --resume; the table begun from them goes
            if isinstance(exc, KeyboardInterrupt) and not isinstance(exc, SweepInterrupted):
                raise SweepInterrupted(out) from exc
            raise
        store.remove()
        latch.release()
        if latch.pending:
            raise SweepInterrupted(out, complete=True)
    return SweepResult(out, ["runs.parquet", *files], total, summary, wall, todo)


def _run_on_dask(client, ctx, batches, store, done, total, progress, t0, workers, latch) -> int:
    from dask.distributed import as_completed

    ctx_future = client.scatter(ctx, broadcast=True, hash=False)
    # every worker first loads (or compiles) the kernel and the first configuration: a warm-up task
    # per worker, first in line there (priority) but never waited for and free to move, so that a
    # worker that dies cannot hold the sweep up
    warmups = [client.submit(warm, ctx_future, workers=[w], allow_other_workers=True, pure=False, priority=10,
                             key=f"dfl-sweep-warm-{ctx.fingerprint[:12]}-{i}") for i, w in enumerate(workers)]
    futures = [client.submit(run_batch, ctx_future, a, b, pure=False,
                             key=f"dfl-sweep-{ctx.fingerprint[:12]}-{a:09d}-{b:09d}") for a, b in batches]
    try:
        for fut, table in as_completed(futures, with_results=True):
            a, b = (int(x) for x in fut.key.rsplit("-", 2)[-2:])
            store.write(table, a, b)
            fut.release()
            latch.check()
            done += b - a
            if progress is not None:
                progress(done, total, time.perf_counter() - t0)
    except BaseException:
        client.cancel(futures + warmups, force=True)
        raise
    client.cancel(warmups)
    return done


def partial_folder(out) -> Path:
    """Where an interrupted sweep into ``out`` keeps its chunks (see :func:`dfl.sweep.store.partial_dir`)."""
    return partial_dir(out)

