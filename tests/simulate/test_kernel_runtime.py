"""The kernels compiled without numba's reference counting
(``dfl._numba_cache.njit_borrowed``): every allocation is freed."""

_COUNT_ALLOCATIONS = """
import json
import dfl
from numba.core.runtime import rtsys
from dfl.design.discretize import discretize_pd
from dfl.design.gains import lqr_gains
from dfl.simulate import mismatched_plant, paper_trajectory, simulate_continuous, simulate_digital

p = dfl.puma560()
K = lqr_gains(1e6, 1.0, 6)
D = discretize_pd(K, 0.01, "backward")
tr = paper_trajectory(6)
mm = mismatched_plant(p, mass_scale=1.1, payload_kg=2.0, motor_scale={"km": 0.95})
runs = [
    lambda: simulate_digital(p, D, K, tr, 0.3, output="dense"),
    lambda: simulate_digital(mm, D, K, tr, 0.3, controller_plant=p, delay_samples=1),
    lambda: simulate_continuous(p, K, tr, 0.05),
]
for run in runs:
    run()                     # compiled or loaded before counting
before = rtsys.get_allocation_stats()
for run in runs:
    run()
after = rtsys.get_allocation_stats()
print(json.dumps({k: getattr(after, k) - getattr(before, k) for k in ("alloc", "free", "mi_alloc", "mi_free")}))
"""


def test_the_loops_free_every_allocation_they_make():
    # numba counts its runtime's allocations only when NUMBA_NRT_STATS is set at start-up
    import json
    import os
    import subprocess
    import sys

    env = dict(os.environ, NUMBA_NRT_STATS="1")
    done = subprocess.run([sys.executable, "-c", _COUNT_ALLOCATIONS], env=env, check=True, capture_output=True,
                          text=True, timeout=900)
    counts = json.loads(done.stdout.strip().splitlines()[-1])
    # digital_run's dense scratch (2 arrays) per digital run at least: the counters see this code
    assert counts["alloc"] >= 4
    assert counts["free"] == counts["alloc"]
    assert counts["mi_free"] == counts["mi_alloc"]
