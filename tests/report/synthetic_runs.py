"""Synthetic runs for the report tests: a SimulationResult on a grid of Ts with constant (or given) error,
voltage and load torques, built without simulating (plain module: imported by name from tests/report)."""

import numpy as np

from dfl.simulate import SimulationResult

TS = 0.01


def make_run(T=2.0, *, error=0.0, V=1.0, tau=(10.0, 10.0, 10.0, 0.01, 0.01, 0.01), q_shift=0.0, sat_from=None,
             kind="digital", Ts=TS, method="tustin", error_fn=None, n=6):
    """A synthetic run of ``n`` joints on a grid of Ts: constant error/voltage/torques (``tau`` cut to ``n``),
    saturating from ``sat_from`` s."""
    t = np.round(np.arange(0.0, T + 1e-9, Ts), 12)
    K = len(t)
    e = np.full((K, n), float(error)) if error_fn is None else np.column_stack([error_fn(t)] * n)
    q_d = np.zeros((K, n))
    q = q_d - e + q_shift
    Vv = np.full((K, n), float(V))
    sat = np.zeros((K, n), bool)
    if sat_from is not None:
        sat[t >= sat_from - 1e-12, :] = True
        Vv[sat] = 40.0
    z = np.zeros((K, n))
    tau_l = np.tile(np.asarray(tau, float)[:n], (K, 1))
    digital = kind == "digital"
    return SimulationResult(t=t, q=q, qd=z, qdd=z, q_d=q_d, qd_d=z, qdd_d=z, error=e, V=Vv, u=z, tau_l=tau_l,
                            saturated=sat, kind=kind, Ts=Ts if digital else None, method=method if digital else None,
                            t_samples=t if digital else None, error_samples=e if digital else None,
                            V_applied_samples=Vv if digital else None, V_samples=Vv if digital else None,
                            saturated_samples=sat if digital else None)


def good_runs(T=2.0):
    return {"continuous": make_run(T, kind="continuous"), "digital_tustin": make_run(T, error=0.002),
            "digital_prewarp": make_run(T, error=0.002, method="prewarp")}
