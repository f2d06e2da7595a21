"""Diagnostic: the scaled error estimate of one step of the inductance integrator against its length.

Why a run with ``L > 0`` takes several steps per 10 ms interval: from the state of the paper's
digital run (PUMA 560, backward D(z), Ts = 0.01 s) at the samples ``--samples``, one DOP853 step
of :mod:`dfl.simulate.electric` (exact current transient, error norm of the engine, rtol 1e-10,
atol 1e-12) is tried with lengths ``h`` = 10, 5, 2, 1, 0.5 ms and its scaled error norm is printed
(< 1: accepted). The step without inductance takes the whole 10 ms interval (norm < 1).

Run: ``python benchmarks/diag_inductance_step.py [--taus 1e-4,1e-3,3e-3] [--samples 20,50,90]``.
"""

from __future__ import annotations

import argparse

import numpy as np

import dfl
from dfl.design.discretize import discretize_pd
from dfl.design.gains import lqr_gains
from dfl.simulate import electric as el
from dfl.simulate import paper_trajectory, simulate_digital
from dfl.simulate.bundles import integrator
from dfl.simulate.engine import _plant_bundle

STEPS_S = (1e-2, 5e-3, 2e-3, 1e-3, 5e-4)


def step_norms(plant, P, x0, V, rtol=1e-10, atol=1e-12):
    """Scaled error norms of one step of each length in STEPS_S from ``x0`` (3n,) under ``V``."""
    n = plant.n
    dyn = el.electric_dynamics(P, el.electric_bundle(plant.motors, np.diag(plant.D(x0[:n]))), V)
    x = x0.copy()
    it = integrator(x, rtol, atol, 1e3, 1e4)
    # span 0: sets up the transient (a, lam) and the slot's derivative it.f, restores x
    el.integrate_held_electric(0.0, 0.0, dyn, it)
    a = dyn.electric_scratch.amplitude
    x[2 * n:] -= a                   # the RK variables of the step: the current without the transient
    return [el._step(0.0, 0.0, h, dyn, None, it)[0] for h in STEPS_S], a


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--taus", default="1e-4,1e-3,3e-3", help="electrical time constants L/R, s")
    ap.add_argument("--samples", default="20,50,90", help="sample indices of the paper's run (< 100)")
    args = ap.parse_args(argv)
    plant0 = dfl.puma560()
    gains = lqr_gains(1e6, 1.0, 6)
    Dz = discretize_pd(gains, 0.01, "backward")
    traj = paper_trajectory(6)
    print(f"{'L/R [ms]':>8s} {'k':>4s} {'max|a| [A]':>10s} " + " ".join(f"{'h=' + format(1e3 * h, 'g') + 'ms':>10s}"
                                                                     for h in STEPS_S))
    for tau in (float(s) for s in args.taus.split(",")):
        plant = plant0.with_motors(plant0.motors.replace(L=plant0.motors.R * tau))
        run = simulate_digital(plant, Dz, gains, traj, 1.0, controller_plant=plant0)
        P = _plant_bundle(plant)
        for k in (int(s) for s in args.samples.split(",")):
            x0 = np.concatenate([run.q[k], run.qd[k], run.metadata["current_A"][k]])
            V = np.ascontiguousarray(run.V_applied_samples[k])
            norms, a = step_norms(plant, P, x0, V)
            print(f"{1e3 * tau:>8g} {k:>4d} {np.abs(a).max():>10.3g} " + " ".join(f"{e:>10.2g}" for e in norms))


if __name__ == "__main__":
    main()
