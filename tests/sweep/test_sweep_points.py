"""Grid points run as study runs (dfl.sweep.points): the engine of dfl reproduce's perturbation table."""

import ast
import dataclasses
from pathlib import Path

import numpy as np
import pytest

from dfl.report.sensitivity import _options, default_perturbations
from dfl.study import StudyError, builtin_study_path, load_study
from dfl.study.options import option_study_keys
from dfl.sweep.points import point_study, points_context, run_points, start_points

STUDY = load_study(builtin_study_path("puma560"))
SRC = Path(__file__).resolve().parents[2] / "src" / "dfl" / "sweep"


def _max_error(study, i, outcomes):
    """A reduce: per horizon the worst joint's max |e| (or the divergence message)."""
    return tuple(str(r) if isinstance(r, Exception) else float(np.max(r.summary().max_abs_error_rad))
                 for r in outcomes)


def test_every_cell_of_the_table_has_the_options_of_its_changes():
    # the study rebuilt with the keys of a cell's changes simulates exactly the options the
    # table's cell stands for (dataclasses.replace of the study's): every perturbation x design x delay
    base = STUDY.simulation_options()
    fields = [f.name for f in dataclasses.fields(base) if f.name != "duration_s"]
    points, expected = [], []
    for p in default_perturbations(STUDY.n):
        for m in STUDY.design_spec().methods:
            for d in p.delays:
                opts = _options(STUDY, base, {**p.changes, "method": m, "delay_samples": d})
                points.append(option_study_keys({f: getattr(opts, f) for f in fields
                                                 if getattr(opts, f) != getattr(base, f)}))
                expected.append(opts)
    ctx = points_context(STUDY, points, [[2.0]] * len(points))
    assert len(points) == 60
    for i, opts in enumerate(expected):
        assert point_study(ctx, i).simulation_options() == opts, points[i]


def test_option_keys_of_quantization_and_motor_constants():
    keys = option_study_keys({"encoder_counts": (4096.0, 2048.0), "motor_scale": (("km", (0.9, 0.8)),),
                              "velocity": "backward_difference", "prewarp_rad_s": None})
    assert keys == {"simulation.quantize": True, "simulation.encoder_counts": [4096.0, 2048.0],
                    "simulation.mismatch.Jm_scale": 1.0, "simulation.mismatch.bm_scale": 1.0,
                    "simulation.mismatch.km_scale": [0.9, 0.8], "simulation.mismatch.kb_scale": 1.0,
                    "simulation.mismatch.R_scale": 1.0, "simulation.velocity_source": "backward_difference"}
    assert option_study_keys({"encoder_counts": None}) == {"simulation.quantize": False}
    with pytest.raises(ValueError, match="not fields of SimulationOptions: gain"):
        option_study_keys({"gain": 1.0})
    with pytest.raises(ValueError, match="no motor constant L"):
        option_study_keys({"motor_scale": (("L", (1.0,) * 6),)})


def test_a_point_is_the_run_of_its_study_at_every_horizon():
    points = [{"simulation.method": "backward"}, {"simulation.delay_samples": 1, "simulation.mismatch.coulomb": True}]
    ctx = points_context(STUDY, points, [[0.3, 0.2], [0.2]])
    got = run_points(ctx, 0, 2, _max_error)
    assert [i for i, _ in got] == [0, 1]
    # each horizon equals its own run of the same study (built here through with_changes, as the CLI does)
    a = STUDY.with_changes({"simulation": {"method": "backward"}})
    b = STUDY.with_changes({"simulation": {"delay_samples": 1, "mismatch": {"coulomb": True}}})
    want = [(float(np.max(a.simulate_digital(duration=0.3, output="dense").summary().max_abs_error_rad)),
             float(np.max(a.simulate_digital(duration=0.2, output="dense").summary().max_abs_error_rad))),
            (float(np.max(b.simulate_digital(duration=0.2, output="dense").summary().max_abs_error_rad)),)]
    assert [row for _, row in got] == want


def test_workers_give_the_rows_of_this_process_in_point_order():
    points = [{"simulation.method": m, "simulation.delay_samples": d} for m in ("tustin", "backward") for d in (0, 1)]
    ctx = points_context(STUDY, points, [[0.2]] * 4)
    serial = start_points(ctx, _max_error, workers=0).result()
    seen = []
    forked = start_points(ctx, _max_error, workers=2, cost=lambda i: float(i)).result(progress=seen.append)
    assert forked == serial and len(serial) == 4
    assert seen == [0.25, 0.5, 0.75, 1.0]


def test_bad_points_and_arguments():
    ctx = points_context(STUDY, [{"simulation.delay_samples": -1}], [[0.1]])
    with pytest.raises(StudyError, match="simulation.delay_samples"):
        point_study(ctx, 0)
    with pytest.raises(ValueError, match="workers must be an integer >= 0"):
        start_points(ctx, _max_error, workers=-1)
    with pytest.raises(ValueError, match="at least one horizon"):
        points_context(STUDY, [{}], [[]])


def test_the_engine_imports_neither_dask_nor_pandas_nor_the_report():
    for name in ("spec.py", "plan.py", "points.py"):
        tree = ast.parse((SRC / name).read_text())
        mods = {a.name for n in ast.walk(tree) if isinstance(n, ast.Import) for a in n.names}
        mods |= {n.module or "" for n in ast.walk(tree) if isinstance(n, ast.ImportFrom) and not n.level}
        mods |= {"dfl." + (n.module or "") for n in ast.walk(tree) if isinstance(n, ast.ImportFrom) and n.level == 2}
        assert not {m for m in mods if m.split(".")[0] in ("dask", "pandas", "distributed")}, name
        assert not {m for m in mods if m.startswith(("dfl.report", "dfl.cli", "dfl.compare"))}, name


def _power(x, *, p):
    return x ** p, __import__("os").getpid()


def test_a_call_in_a_forked_process_is_the_call_here():
    import os

    from dfl.sweep.points import start_call

    there, here = start_call(_power, 3, p=4), start_call(_power, 3, p=4, workers=0)
    (a, pid_there), (b, pid_here) = there.result(), here.result()
    assert a == b == 81 and pid_here == os.getpid() != pid_there
    with pytest.raises(ValueError, match="workers must be 0 or 1"):
        start_call(_power, 3, p=4, workers=2)
    failing = start_call(_power, "x", p=2)
    with pytest.raises(TypeError):
        failing.result()


def _killed(how):
    import os
    import signal

    if how == "exit":
        os._exit(3)   # as a crash that skips the interpreter's clean-up
    os.kill(os.getpid(), getattr(signal, how))


def _unpicklable():
    return lambda: None


def _open_fds():
    import os

    return sorted(os.listdir("/proc/self/fd"))


def _result_or_hang(job):
    """``job.result()``'s exception, or None when it has not returned within a minute (the call ends in
    milliseconds: a minute without an answer is a wait without end)."""
    import threading

    out = []

    def wait():
        try:
            job.result()
        except BaseException as exc:   # noqa: BLE001
            out.append(exc)

    thread = threading.Thread(target=wait, daemon=True)
    thread.start()
    thread.join(60.0)
    return out[0] if out else None


@pytest.mark.skipif(not Path("/proc/self/fd").is_dir(), reason="counts open files in /proc")
def test_a_forked_call_that_dies_or_fails_reaches_the_caller_and_leaves_nothing_open():
    import multiprocessing
    import signal

    from dfl.sweep.points import start_call

    fds = _open_fds()
    # killed (the OOM killer, a crash in compiled code): an error with its signal, not a wait without end
    for how, code in (("SIGKILL", -signal.SIGKILL), ("exit", 3)):
        err = _result_or_hang(start_call(_killed, how))
        assert isinstance(err, ChildProcessError) and f"exit code {code})" in str(err), err
    # a value that cannot be sent back, and the function's own exception with the forked traceback
    err = _result_or_hang(start_call(_unpicklable))
    assert isinstance(err, RuntimeError) and "value cannot be sent back" in str(err), err
    err = _result_or_hang(start_call(_power, "x", p=2))
    assert isinstance(err, TypeError) and "_power" in str(err.__cause__), err
    # cancelled while it runs: the process ends
    sleeping = start_call(__import__("time").sleep, 600.0)
    sleeping.cancel()
    sleeping.cancel()
    assert multiprocessing.active_children() == [] and _open_fds() == fds


def _dies_at_point_1(study, i, outcomes):
    if i == 1:
        _killed("SIGKILL")
    return _max_error(study, i, outcomes)


def test_a_killed_points_worker_reaches_the_caller():
    # a worker killed while it runs a point: the pool replaces it and loses the point; result() raises
    # instead of waiting for it without end, and the workers are ended
    import multiprocessing

    ctx = points_context(STUDY, [{}, {}, {}], [[0.05]] * 3)
    err = _result_or_hang(start_points(ctx, _dies_at_point_1, workers=2))
    assert isinstance(err, ChildProcessError) and f"exit code {-__import__('signal').SIGKILL})" in str(err), err
    assert multiprocessing.active_children() == []


_CALLS: list = []


def _record_call(x):
    _CALLS.append(x)
    return [x, len(_CALLS)]


def _fail_call():
    _CALLS.append("failed")
    raise ValueError("bad value of the forked call")


@pytest.mark.parametrize("workers", [0, 1])
def test_a_call_gives_its_result_once_and_a_cancelled_call_none(workers):
    # a second result() is the first one's value (or exception), the function not run again (forked:
    # it never runs in this process); a call cancelled before its result was asked for says so
    # instead of running the function here
    from dfl.sweep.points import start_call

    _CALLS.clear()
    job = start_call(_record_call, 7, workers=workers)
    first = job.result()
    assert job.result() is first and first == [7, 1]
    assert _CALLS == ([7] if workers == 0 else [])
    _CALLS.clear()
    job = start_call(_fail_call, workers=workers)
    with pytest.raises(ValueError, match="bad value") as first_error:
        job.result()
    with pytest.raises(ValueError) as second_error:
        job.result()
    assert second_error.value is first_error.value
    assert _CALLS == (["failed"] if workers == 0 else [])
    _CALLS.clear()
    job = start_call(_record_call, 8, workers=workers)
    job.cancel()
    with pytest.raises(RuntimeError, match="_record_call was cancelled"):
        job.result()
    assert _CALLS == []


def test_a_study_error_in_a_forked_point_reaches_the_caller():
    """A point whose study is invalid raises StudyError in the worker. StudyError(path, message) did not
    unpickle (its args were the joined text alone), the pool's result thread died on it and result()
    waited without end at 100 % CPU: `dfl reproduce` of a study with such a cell in its perturbation
    table hung (SIGTERM too). Now the caller gets the worker's StudyError and the workers are ended."""
    import multiprocessing

    ctx = points_context(STUDY, [{}, {"simulation.delay_samples": -1}], [[0.05]] * 2)
    err = _result_or_hang(start_points(ctx, _max_error, workers=1))
    assert isinstance(err, StudyError), err
    assert (err.path, err.message) == ("simulation.delay_samples", point_error(ctx, 1).message)
    assert multiprocessing.active_children() == []


def point_error(ctx, i):
    """The StudyError that building point ``i``'s study raises in this process."""
    with pytest.raises(StudyError) as info:
        point_study(ctx, i)
    return info.value


class _TwoArgError(ValueError):
    """An exception that pickles but does not unpickle (like StudyError before it had __reduce__)."""

    def __init__(self, where, what):
        super().__init__(f"{where}: {what}")


def _raises_unpicklable_at_point_1(study, i, outcomes):
    if i == 1:
        raise _TwoArgError("point 1", "something a library raised")
    return _max_error(study, i, outcomes)


def test_an_exception_that_does_not_unpickle_reaches_the_caller_as_its_text():
    """Any exception of a worker that does not unpickle (a library's, say) killed the pool's result
    thread and the caller waited without end; it now arrives as a RuntimeError with its type and text."""
    import multiprocessing

    ctx = points_context(STUDY, [{}, {}, {}], [[0.05]] * 3)
    err = _result_or_hang(start_points(ctx, _raises_unpicklable_at_point_1, workers=2))
    assert isinstance(err, RuntimeError), err
    assert "_TwoArgError: point 1: something a library raised" in str(err), err
    assert multiprocessing.active_children() == []

