"""Sweeps on a dask.distributed LocalCluster: 1 and 2 worker processes give the serial table
bit for bit, and a worker process killed mid-sweep is replaced, its tasks run again, and the
final table equals an uninterrupted one."""

import os
import signal
import threading
import time

import pandas as pd
from sweep_studies import sweep_study
from dask.distributed import Client

from dfl.sweep import local_cluster, run_sweep

MANY = '''
[sweep]
seed = 11
runs = 40
[sweep.grid]
"simulation.method" = ["backward", "filtered_tustin"]
[sweep.random]
"simulation.mismatch.mass_scale" = { uniform = [0.8, 1.2] }
"simulation.mismatch.payload_kg" = { uniform = [0.0, 5.0] }
'''


def test_one_and_two_workers_give_the_serial_table(small_study, tmp_path):
    from sweep_studies import PUMA, SMALL

    from dfl.cli import main

    serial = run_sweep(small_study, tmp_path / "serial", batch_runs=3, figures=False).table()
    for n in (1, 2):
        with local_cluster(n) as cluster, Client(cluster) as client:
            assert len(client.scheduler_info()["workers"]) == n
            env = client.run(lambda: (os.environ.get("OMP_NUM_THREADS"), os.environ.get("OPENBLAS_NUM_THREADS")))
            assert set(env.values()) == {("1", "1")}
            res = run_sweep(small_study, tmp_path / f"w{n}", client=client, figures=False)
            if n == 2:     # the command line on an existing cluster
                path = tmp_path / "study.toml"
                path.write_text(PUMA.read_text().replace("duration_s = 2.0", "duration_s = 0.5", 1) + SMALL)
                assert main(["sweep", str(path), "--out", str(tmp_path / "cli"), "--scheduler",
                             cluster.scheduler_address, "--quiet"]) == 0
        pd.testing.assert_frame_equal(serial, res.table(), check_exact=True)
    pd.testing.assert_frame_equal(serial, pd.read_parquet(tmp_path / "cli" / "runs.parquet"), check_exact=True)


def test_a_killed_worker_is_replaced_and_the_table_is_unchanged(tmp_path):
    study = sweep_study(MANY, duration_s=2.0)
    serial = run_sweep(study, tmp_path / "serial", figures=False).table()
    killed = {}
    with local_cluster(2) as cluster, Client(cluster) as client:
        pids = client.run(os.getpid)
        stop = threading.Event()

        def kill_a_busy_worker():
            """SIGKILL the first worker seen running a batch of the sweep (not the warm-up)."""
            while not stop.is_set():
                for w, keys in client.processing().items():
                    batches = [k for k in keys if str(k).startswith("dfl-sweep-") and "warm" not in str(k)]
                    if batches and w in pids:
                        killed["worker"], killed["tasks"] = w, batches
                        os.kill(pids[w], signal.SIGKILL)
                        return
                time.sleep(0.001)

        killer = threading.Thread(target=kill_a_busy_worker, daemon=True)
        killer.start()
        try:
            res = run_sweep(study, tmp_path / "killed", client=client, batch_runs=2)
        finally:
            stop.set()
            killer.join()
        after = client.run(os.getpid)
    assert killed, "no worker was seen running a batch"
    assert pids[killed["worker"]] not in after.values()          # that process is gone ...
    assert len(after) == 2                                         # ... and the nanny started a new one
    story = res.summary["run_info"]
    assert story["runs_executed"] == 2 * 40
    pd.testing.assert_frame_equal(serial, res.table(), check_exact=True)


def test_local_workers_leave_ctrl_c_to_the_driver_and_the_dashboard_port_alone():
    """Ctrl-C in a terminal reaches every process of the foreground group: each local worker
    died on it with a KeyboardInterrupt traceback (two per worker) printed under the sweep's own
    "interrupted ... --resume" message. The scheduler's HTTP server took port 8787 even without a
    dashboard, and warned "Port 8787 is already in use" whenever another Dask cluster (another
    sweep, a notebook) held it. Now a SIGINT sent to a worker leaves it running (the driver
    stops the sweep and closes the cluster) and a held port 8787 gives no warning."""
    import socket
    import warnings

    held = socket.socket()
    try:
        held.bind(("127.0.0.1", 8787))
        held.listen(1)
    except OSError:        # someone else holds it: the condition of the test all the same
        pass
    try:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            with local_cluster(1) as cluster, Client(cluster) as client:
                before = client.run(os.getpid)
                assert set(client.run(lambda: signal.getsignal(signal.SIGINT) is signal.SIG_IGN).values()) == {True}
                for pid in before.values():
                    os.kill(pid, signal.SIGINT)
                time.sleep(1.0)
                assert client.run(os.getpid) == before       # the same process, still serving
                assert client.submit(sum, [1, 2, 3]).result(timeout=30) == 6
    finally:
        held.close()
    assert not [w for w in caught if "8787" in str(w.message)], [str(w.message) for w in caught]
