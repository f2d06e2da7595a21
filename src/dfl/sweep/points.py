"""Grid points of a sweep run as whole study runs: each point's run exactly as ``dfl simulate`` makes it.

The sweep's batch (:mod:`dfl.sweep.batch`) runs many plants with one buffer set,
at the sample instants and with the sweep's integrator tolerances. Some callers need
each point's run *as a single run*: ``dfl reproduce``'s perturbations x designs table
(:mod:`dfl.report.sensitivity`), whose cells must equal ``dfl simulate`` with the same
options to the last digit (dense output, the study's tolerances). Here:

* a point is ``{"dotted.key": value}`` of the study file (:mod:`dfl.sweep.spec`: the
  keys ``[sweep.grid]`` takes, ``"simulation.method"``, ``"simulation.mismatch.coulomb"``
  ...); its study is the study's data with those values, built as a study file is;
* :func:`run_points` is the batch function: points ``start <= i < stop``, each one digital
  run to the longest of the horizons (:meth:`dfl.study.Study.simulate_digital_horizons`:
  every horizon equals its own run), reduced in the worker by the caller's ``reduce``
  (a small row instead of megabytes of time series);
* :func:`start_points` runs every point in this process or on forked worker processes
  (the compiled kernels are inherited, not loaded again), the costliest first, and
  returns at once: :meth:`PointsJob.result` waits. So the caller can do other work
  (``dfl reproduce``: its figures) while the points run.

Everything a worker receives is plain picklable data and module-level functions, and a
point's result depends on its index alone, so :func:`run_points` is also a valid task for
a ``dask.distributed`` client (as :func:`dfl.sweep.batch.run_batch` is for ``dfl sweep``).

This module, :mod:`dfl.sweep.spec` and :mod:`dfl.sweep.plan` are the sweep's engine: they
import neither dask nor pandas nor the report, and sit a floor below :mod:`dfl.report`
(``docs/architecture.md``).
"""

from __future__ import annotations

import io
import multiprocessing
import os
import pickle
import signal
import traceback
from dataclasses import dataclass
from typing import Any, Callable

from .spec import apply_overrides, build_study, study_data

__all__ = ["PointsContext", "points_context", "point_study", "run_points", "start_points", "start_map", "PointsJob",
           "Pending", "start_call", "CallJob"]


@dataclass(frozen=True)
class PointsContext:
    """What a worker needs to run any point (plain picklable data).

    Attributes
    ----------
    data : dict
        The study file's content without ``[sweep]``.
    base_dir : str
        Folder that the study's relative paths resolve against.
    source : str
        Where the study came from (for messages).
    points : tuple of dict
        ``{"dotted.key": value}`` per point.
    durations : tuple of tuple of float
        Per point, the horizons of its run, s.
    output : str
        ``"samples"`` or ``"dense"`` (:func:`dfl.simulate.simulate_digital`).
    record_acceleration : bool
        False: the runs leave ``qdd`` (and ``tau_l``) NaN inside the sample intervals
        (:func:`dfl.simulate.simulate_digital`), for a ``reduce`` that reads neither.
    """

    data: dict
    base_dir: str
    source: str
    points: tuple
    durations: tuple
    output: str = "dense"
    record_acceleration: bool = True


def points_context(study, points, durations, *, output: str = "dense",
                   record_acceleration: bool = True) -> PointsContext:
    """The :class:`PointsContext` of ``points`` (sequence of ``{"dotted.key": value}``) of ``study``.

    ``durations``: per point, a sequence of horizons (s) of its one run; ``output`` and
    ``record_acceleration`` those of the runs (:class:`PointsContext`).
    """
    points = tuple(dict(p) for p in points)
    durations = tuple(tuple(float(T) for T in Ts) for Ts in durations)
    if len(durations) != len(points) or not all(durations):
        raise ValueError("durations must give every point at least one horizon")
    return PointsContext(study_data(study), str(study.base_dir), str(study.source), points, durations, output,
                         bool(record_acceleration))


def point_study(ctx: PointsContext, i: int):
    """The study of point ``i``: the study's data with the point's values, validated as a study file is.

    Raises
    ------
    StudyError
        A value the study file would refuse (naming its key path).
    """
    return build_study(apply_overrides(ctx.data, ctx.points[i]), ctx.base_dir, ctx.source, check=True)


def run_points(ctx: PointsContext, start: int, stop: int, reduce: Callable) -> list:
    """Points ``start <= i < stop``: ``[(i, reduce(study, i, outcomes)), ...]``.

    ``outcomes`` are, per horizon of ``ctx.durations[i]``, the point's
    :class:`~dfl.simulate.SimulationResult` or the :class:`~dfl.simulate.SimulationDiverged`
    its run raised (:meth:`dfl.study.Study.simulate_digital_horizons`, output ``ctx.output``,
    ``ctx.record_acceleration``).
    ``reduce`` must be a module-level function (it is sent to the workers).
    """
    out = []
    for i in range(start, stop):
        study = point_study(ctx, i)
        outcomes = study.simulate_digital_horizons(ctx.durations[i], output=ctx.output,
                                                   record_acceleration=ctx.record_acceleration)
        out.append((i, reduce(study, i, outcomes)))
    return out


class _PointTask:
    """Task ``i`` of :func:`start_points`: ``run_points(ctx, i, i + 1, reduce)``."""

    def __init__(self, ctx: PointsContext, reduce: Callable) -> None:
        self.ctx, self.reduce = ctx, reduce

    def __call__(self, i: int) -> list:
        return run_points(self.ctx, i, i + 1, self.reduce)


class _MapTask:
    """Task ``i`` of :func:`start_map`: ``[(i, fn(items[i]))]``."""

    def __init__(self, fn: Callable, items: tuple) -> None:
        self.fn, self.items = fn, items

    def __call__(self, i: int) -> list:
        return [(i, self.fn(self.items[i]))]


#: What a forked worker runs task ``i`` with (a :class:`_PointTask` or :class:`_MapTask`).
_WORKER_STATE: tuple = ()


def _worker_init(task: Callable[[int], list]) -> None:
    global _WORKER_STATE
    # a forked worker inherits the parent's signal handlers; the pool stops its workers with
    # SIGTERM, which must end them whatever the parent installed (dfl's CLI turns SIGTERM
    # into SystemExit for its own clean-up)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    _WORKER_STATE = (task,)


def _worker_run(i: int) -> list:
    (task,) = _WORKER_STATE
    try:
        return task(i)
    except Exception as exc:
        # the pool sends the exception back pickled; one that does not unpickle (a class whose
        # __init__ takes other arguments than its args) kills the pool's result thread and the
        # caller waits without end: send such a one as its type and text
        if _unpicklable(exc) is None:
            raise
        failure = RuntimeError(f"point {i}: {type(exc).__name__}: {exc}\n{traceback.format_exc()}")
    raise failure   # raised here, not in the except clause: its __context__ (pickled too) stays empty


def _unpicklable(exc: BaseException) -> Exception | None:
    """Why ``exc`` does not pickle and unpickle by its own reduce alone (None: it does). A process-wide
    registration (tblib's, which dask.distributed installs) is left out: it can pass here and still
    fail where the exception is unpickled."""
    try:
        buf = io.BytesIO()
        pickler = pickle.Pickler(buf)
        pickler.dispatch_table = {}
        pickler.dump(exc)
        pickle.loads(buf.getvalue())
    except Exception as why:   # noqa: BLE001  (whatever makes it unpicklable)
        return why
    return None


#: How often (s) :meth:`PointsJob.result` looks whether a worker died while it waits for the next result.
_POLL_S = 0.2


class PointsJob:
    """Tasks running (or to run, in this process) under :func:`start_points` or :func:`start_map`;
    :meth:`result` waits."""

    def __init__(self, task: Callable[[int], list], total: int, order: list, pool=None, pending=None) -> None:
        self._task, self._total, self._order = task, total, order
        self._pool, self._pending = pool, pending
        self._results: list | None = None

    def result(self, progress: Callable | None = None) -> list:
        """The value per task (``reduce``'s per point, ``fn``'s per item), in task order;
        ``progress(fraction)`` as tasks finish."""
        if self._results is not None:
            return self._results
        total = self._total
        rows: list[Any] = [None] * total
        done = 0
        if self._pool is None:
            for i in self._order:
                for j, row in self._task(i):
                    rows[j] = row
                done += 1
                if progress is not None:
                    progress(done / total)
        else:
            try:
                for part in self._parts():
                    for j, row in part:
                        rows[j] = row
                    done += 1
                    if progress is not None:
                        progress(done / total)
                # let the workers finish on their own (terminate() would kill them)
                self._pool.close()
                self._pool.join()
            finally:
                self._pool.terminate()
                self._pool = None
        self._results = rows
        return rows

    def _parts(self):
        """The workers' results as they come; a worker that ended without its result (killed, a crash
        in compiled code) raises ChildProcessError: the pool starts a new worker but loses the task."""
        workers = list(self._pool._pool)   # the pool's workers as started (a dead one is replaced)
        while True:
            try:
                yield self._pending.next(timeout=_POLL_S)
            except StopIteration:
                return
            except multiprocessing.TimeoutError:
                dead = [w for w in workers if w.exitcode is not None]
                if dead:
                    raise ChildProcessError(f"a worker process of the points ended without its result "
                                            f"(exit code {dead[0].exitcode})") from None

    def cancel(self) -> None:
        """Stop the workers (a job whose result is not wanted any more)."""
        if self._pool is not None:
            self._pool.terminate()
            self._pool.join()
            self._pool = None


def start_points(ctx: PointsContext, reduce: Callable, *, workers: int | None = None,
                 cost: Callable[[int], float] | None = None) -> PointsJob:
    """Start every point of ``ctx``: in this process (``workers`` 0) or on forked worker processes.

    Parameters
    ----------
    ctx : PointsContext
    reduce : callable(study, i, outcomes)
        Module-level function; what it returns for a point is that point's result.
    workers : int or None
        Worker processes (forked, so that they inherit the compiled kernels this process
        holds); 0 runs the points in this process when :meth:`PointsJob.result` is called;
        None: one per core. The results are the same either way.
    cost : callable(i) -> float, optional
        Relative cost of point ``i``: the costliest start first.

    Returns
    -------
    PointsJob
    """
    return _start(_PointTask(ctx, reduce), len(ctx.points), workers, cost)


def start_map(fn: Callable, items, *, workers: int | None = None,
              cost: Callable[[int], float] | None = None) -> PointsJob:
    """Start ``fn(item)`` for every item, as :func:`start_points` starts points (forked workers, or
    this process with ``workers`` 0); :meth:`PointsJob.result` gives the values in item order.

    ``fn``'s results must pickle; an exception it raises reaches the caller (one that does not
    unpickle as a RuntimeError with its type and text). ``dfl compare`` runs its
    controller x move-time jobs with it.
    """
    items = tuple(items)
    return _start(_MapTask(fn, items), len(items), workers, cost)


def _start(task: Callable[[int], list], n: int, workers: int | None, cost) -> PointsJob:
    if workers is None:
        workers = os.cpu_count() or 1
    if isinstance(workers, bool) or not (isinstance(workers, int) and workers >= 0):
        raise ValueError(f"workers must be an integer >= 0 (or None for one per core), got {workers!r}")
    order = list(range(n))
    if cost is not None:
        order.sort(key=lambda i: -cost(i))
    if workers == 0 or n == 0 or "fork" not in multiprocessing.get_all_start_methods():
        return PointsJob(task, n, list(range(n)))
    pool = multiprocessing.get_context("fork").Pool(min(workers, n), initializer=_worker_init, initargs=(task,))
    return PointsJob(task, n, order, pool, pool.imap_unordered(_worker_run, order))


class Pending:
    """What is made of a :class:`PointsJob`'s (or another :class:`Pending`'s) result: ``finish(result)``.

    :meth:`result` waits for the runs and returns ``finish`` of theirs, :meth:`cancel` stops them.
    """

    def __init__(self, job, finish) -> None:
        self._job, self._finish = job, finish

    def result(self, progress=None):
        """What the runs give (``progress(fraction)`` as they finish)."""
        return self._finish(self._job.result(progress))

    def cancel(self) -> None:
        """Stop the worker processes (nothing happens once :meth:`result` has returned)."""
        self._job.cancel()


class _RemoteTraceback(Exception):
    """The traceback of an exception raised in the forked process (the ``__cause__`` of it here)."""

    def __str__(self) -> str:
        return str(self.args[0])


def _call_child(conn, fn: Callable, args: tuple, kwargs: dict) -> None:
    """The forked process of :func:`start_call`: ``fn(*args, **kwargs)``, its value or its exception
    sent back through ``conn`` (the write end of a pipe)."""
    signal.signal(signal.SIGTERM, signal.SIG_DFL)    # as _worker_init
    try:
        message: tuple = ("value", fn(*args, **kwargs))
    except BaseException as exc:   # noqa: BLE001  (any exception of the call is the caller's)
        message = ("error", exc, traceback.format_exc())
    try:
        conn.send(message)          # pickled first: nothing is written when it cannot be pickled
    except Exception as exc:        # noqa: BLE001
        conn.send(("error", RuntimeError(f"the forked call's {message[0]} cannot be sent back: {exc!r}"), ""))
    finally:
        conn.close()


class CallJob:
    """``fn(*args, **kwargs)`` under way in a forked process (:func:`start_call`); :meth:`result` waits.

    The process sends its value (or exception) back through a pipe and ends; a process that ends
    without sending (killed, a crash in compiled code) is an error of :meth:`result`, not a wait
    without end.
    """

    def __init__(self, fn: Callable, args: tuple, kwargs: dict, fork: bool = False) -> None:
        self._call = (fn, args, kwargs)
        self._process: Any = None
        self._conn: Any = None
        self._outcome: tuple | None = None    # ("value", v) or ("error", exc) once result() has run
        self._cancelled = False
        if fork:
            ctx = multiprocessing.get_context("fork")
            self._conn, child_end = ctx.Pipe(duplex=False)
            self._process = ctx.Process(target=_call_child, args=(child_end, fn, args, kwargs), daemon=True)
            try:
                self._process.start()
            except BaseException:
                self._conn.close()
                raise
            finally:
                child_end.close()   # the child holds the only write end: its end is the pipe's end

    def result(self, progress: Callable | None = None):
        """The function's value (its exception is raised here); ``progress`` is not used.

        A second call gives the same value (or raises the same exception) without running
        the function again.

        Raises
        ------
        ChildProcessError
            The forked process ended without sending a value (its exit code in the message).
        RuntimeError
            The job was cancelled before its result was asked for.
        """
        if self._outcome is None:
            try:
                self._outcome = ("value", self._wait())
            except Exception as exc:
                self._outcome = ("error", exc)
        if self._outcome[0] == "error":
            raise self._outcome[1]
        return self._outcome[1]

    def _wait(self):
        fn, args, kwargs = self._call
        if self._cancelled:
            raise RuntimeError(f"the call of {getattr(fn, '__name__', fn)!s} was cancelled before its result "
                               "was asked for")
        if self._process is None:
            return fn(*args, **kwargs)
        try:
            try:
                message = self._conn.recv()
            except EOFError:
                self._process.join()
                raise ChildProcessError(f"the forked process of {getattr(fn, '__name__', fn)!s} ended without "
                                        f"a result (exit code {self._process.exitcode})") from None
            if message[0] == "error":
                exc, remote = message[1], message[2]
                if remote:
                    raise exc from _RemoteTraceback(remote)
                raise exc
            return message[1]
        finally:
            self._stop()

    def cancel(self) -> None:
        """Stop the process (and close the pipe); nothing happens once :meth:`result` has returned."""
        if self._outcome is None:
            self._cancelled = True
        self._stop()

    def _stop(self) -> None:
        if self._process is not None:
            if self._process.is_alive():
                self._process.terminate()
            self._process.join()
            self._process.close()
            self._conn.close()
            self._process = self._conn = None


def start_call(fn: Callable, *args, workers: int = 1, **kwargs) -> CallJob:
    """Start ``fn(*args, **kwargs)`` in a forked process (it inherits everything, nothing is pickled
    but the value it returns) and return at once; ``workers=0``: called in this process by
    :meth:`CallJob.result`. The value is the same either way."""
    if isinstance(workers, bool) or workers not in (0, 1):
        raise ValueError(f"workers must be 0 or 1, got {workers!r}")
    if workers == 0 or "fork" not in multiprocessing.get_all_start_methods():
        return CallJob(fn, args, kwargs)
    return CallJob(fn, args, kwargs, fork=True)
