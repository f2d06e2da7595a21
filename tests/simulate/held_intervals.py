"""A digital run's held-voltage intervals integrated again by scipy, as an independent reference."""

import numpy as np
from scipy.integrate import solve_ivp


def interval_errors(r, plant, N: int, samples, *, method: str, rtol: float, atol: float) -> tuple:
    """Largest ``|q - q_ref|`` (rad) and ``|qd - qd_ref|`` (rad/s) over the intervals ``samples``.

    Each interval ``k`` of the dense run ``r`` (``N`` output points per interval) is solved
    again by :func:`scipy.integrate.solve_ivp` (``method``, ``rtol``, ``atol``) from the run's
    state at ``t_k`` under its held voltage ``r.V_applied_samples[k]``, with
    ``plant.state_derivative``, and compared at the run's output points.
    """
    n = r.q.shape[1]
    dq = dqd = 0.0
    for k in samples:
        rows = slice(k * N, (k + 1) * N + 1)
        x0 = np.concatenate([r.q[k * N], r.qd[k * N]])
        V = r.V_applied_samples[k]
        t = r.t[rows]
        sol = solve_ivp(lambda _, y: plant.state_derivative(y, V), (t[0], t[-1]), x0, method=method,
                        rtol=rtol, atol=atol, t_eval=t)
        dq = max(dq, float(np.abs(sol.y[:n].T - r.q[rows]).max()))
        dqd = max(dqd, float(np.abs(sol.y[n:].T - r.qd[rows]).max()))
    return dq, dqd
