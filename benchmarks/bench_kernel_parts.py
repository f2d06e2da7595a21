"""Benchmark: CPU time of the pieces of the compiled digital loop, one call each (PUMA 560).

Where a run's time goes: per right-hand-side evaluation (``plant_acceleration``: joint
torque + rotations + ABA; ``_rhs``: the same as the integrator calls it), per sample
(``_plant_factor``: RNEA + CRBA + Cholesky, ``_plant_inertia_factor``: CRBA + Cholesky,
``_model_torque``: the controller's RNEA + CRBA, ``_damping_modes``: the exponential
integrator's eigendecomposition, done when q moved by ``IF_REFRESH_RAD``) and per step
(``_dop853_step`` at a fixed h, phi table cached: 12 evaluations plus the stage sums, and
for the exponential variant the modal maps). A run's cost is about ``steps x step +
samples x (factor + model torque)``; the step's overhead over ``12 x _rhs`` is the
integrator's own.

Each number is the median over repeats of process (CPU) time per call, from compiled code.
Run: ``python benchmarks/bench_kernel_parts.py [--calls N] [--repeats R]``.
"""

from __future__ import annotations

import argparse
import statistics
import time

import numba
import numpy as np

import dfl
from dfl.simulate import bundles as _b
from dfl.simulate import kernels as _k


@numba.njit
def _acc(P, dyn, calls):
    S = dyn.scratch
    for k in range(calls):
        S.q[0] = 1e-3 * (k % 100)          # a different pose each call
        _k.plant_acceleration(P, S.q, S.qd, dyn.V, S.qdd)


@numba.njit
def _rhs(dyn, x, f, calls):
    for k in range(calls):
        x[0] = 1e-3 * (k % 100)
        _k._rhs(0.0, x, dyn, None, f)


@numba.njit
def _factor(P, dyn, calls):
    S = dyn.scratch
    for k in range(calls):
        S.q[0] = 1e-3 * (k % 100)
        _k._plant_factor(P, S.q, S.qd, S.inertia, S.bias, S.inertia_diagonal)


@numba.njit
def _inertia_factor(P, dyn, calls):
    S = dyn.scratch
    for k in range(calls):
        S.q[0] = 1e-3 * (k % 100)
        _k._plant_inertia_factor(P, S.q, S.inertia, S.inertia_diagonal)


@numba.njit
def _model(C, dyn, calls):
    S = dyn.scratch
    for k in range(calls):
        S.q[0] = 1e-3 * (k % 100)
        _k._model_torque(C, S.q, S.qd, S.v, S.model_inertia, S.model_bias, S.u)


@numba.njit
def _modes(P, dyn, IF, calls):
    S = dyn.scratch
    _k._plant_factor(P, S.q, S.qd, S.inertia, S.bias, S.inertia_diagonal)
    for _ in range(calls):
        _k._damping_modes(S.inertia, P.reflected_damping, IF)


@numba.njit
def _step(dyn, IF, it, calls, h):
    _k._rhs(0.0, it.x, dyn, None, it.f)
    for _ in range(calls):
        _k._dop853_step(0.0, h, dyn, None, IF, it)


def _median_us(fn, calls: int, repeats: int) -> float:
    fn(10)                                   # compile
    times = []
    for _ in range(repeats):
        c0 = time.process_time()
        fn(calls)
        times.append((time.process_time() - c0) / calls)
    return statistics.median(times) * 1e6


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--calls", type=int, default=100_000, help="calls per repeat (steps: a fifth)")
    ap.add_argument("--repeats", type=int, default=7)
    args = ap.parse_args(argv)
    plant = dfl.puma560()
    n = plant.n
    P = _b.plant_bundle(plant)
    C = _b.controller_model(plant)
    dyn = _b.Dynamics(P, np.full(n, 1.0), _b.scratch(n))
    dyn.scratch.q[:] = 0.3
    dyn.scratch.qd[:] = 0.2
    x0 = np.concatenate([np.full(n, 0.3), np.full(n, 0.2)])
    it = _b.integrator(x0.copy(), 1e-8, 1e-10)
    N, R = args.calls, args.repeats
    rows = [
        ("plant_acceleration (per evaluation)", _median_us(lambda c: _acc(P, dyn, c), N, R)),
        ("_rhs (per evaluation)", _median_us(lambda c: _rhs(dyn, x0.copy(), np.zeros(2 * n), c), N, R)),
        ("_plant_factor (per sample, reuse)", _median_us(lambda c: _factor(P, dyn, c), N, R)),
        ("_plant_inertia_factor (per sample)", _median_us(lambda c: _inertia_factor(P, dyn, c), N, R)),
        ("_model_torque (per sample, no reuse)", _median_us(lambda c: _model(C, dyn, c), N, R)),
    ]
    IF = _b.exponential_integrator(n, True)
    rows.append(("_damping_modes (per refresh)", _median_us(lambda c: _modes(P, dyn, IF, c), N // 5, R)))
    IF.phi_key[:] = 0.0
    rows.append(("_dop853_step, exponential", _median_us(lambda c: _step(dyn, IF, it, c, 0.01), N // 5, R)))
    plain = _b.exponential_integrator(n, False)
    rows.append(("_dop853_step, plain", _median_us(lambda c: _step(dyn, plain, it, c, 0.01), N // 5, R)))
    for name, us in rows:
        print(f"{name:40s} {us:8.3f} us")
    print(f"(median of {R} repeats of CPU time per call)")


if __name__ == "__main__":
    main()
