"""Setup of the worker processes of dfl's local Dask cluster (a Dask preload module).

Ctrl-C in a terminal sends SIGINT to every process of the foreground process group: the
worker processes of :func:`dfl.sweep.local_cluster` too. Each died on it with a
``KeyboardInterrupt`` traceback printed under the sweep's own message. The driver alone
handles the interrupt (it keeps the runs done so far for ``--resume`` and closes the cluster,
which stops the workers), so the workers ignore SIGINT.
"""

from __future__ import annotations

import signal

__all__ = ["dask_setup"]


def dask_setup(worker) -> None:
    """Called by Dask in each worker process as it starts: ignore SIGINT (see the module)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
