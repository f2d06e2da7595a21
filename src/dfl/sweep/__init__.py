"""``dfl sweep``: thousands of runs of one study on Dask (robustness Monte Carlo, sampling-period maps).

The ``[sweep]`` section of a study file names fields of the file itself by their
dotted key path (:mod:`dfl.sweep.spec`); :func:`plan_sweep` validates it and
expands the grid times the random draws (:mod:`dfl.sweep.plan`);
:func:`run_sweep` executes the runs in batches, one compiled call per run
(:mod:`dfl.sweep.batch`) in this process or on a ``dask.distributed.Client``,
writes chunk files as they arrive and, at the end, ``runs.parquet``,
``summary.json``, figures and ``report.md`` into an atomically created directory
(:mod:`dfl.sweep.store`, :mod:`dfl.sweep.report`). See ``docs/sweep.md``.

Typical use::

    from dask.distributed import Client, LocalCluster
    from dfl.study import load_study
    from dfl.sweep import run_sweep, local_cluster

    study = load_study("examples/puma560-robustness/study.toml")
    with local_cluster(2) as cluster, Client(cluster) as client:
        result = run_sweep(study, "out/robustness", client=client)
    result.table()            # pandas.DataFrame, one row per run
"""

from .plan import SweepPlan, plan_sweep
from .spec import DISTRIBUTIONS, FAST_KEYS, Distribution, SweepSection, check_sweep

__all__ = ["SweepPlan", "plan_sweep", "DISTRIBUTIONS", "FAST_KEYS", "Distribution", "SweepSection", "check_sweep",
           "run_sweep", "SweepResult", "SweepInterrupted", "SweepComplete", "local_cluster", "template_text"]


def __getattr__(name):   # the runner imports dask and pandas: only when it is used
    if name in ("run_sweep", "SweepResult", "SweepInterrupted", "SweepComplete", "local_cluster"):
        from . import runner
        return getattr(runner, name)
    if name == "template_text":
        from .spec import template_text
        return template_text
    raise AttributeError(f"module 'dfl.sweep' has no attribute {name!r}")
