"""The loops of a sweep's batch: one compiled digital-loop call per run, every carried buffer reset.

:func:`digital_batch` runs the paper's motors (``L = 0``, state ``(q, qd)``) by
:func:`dfl.simulate.kernels.digital_run`, :func:`digital_batch_electric` motors with an
armature inductance (``L > 0``, state ``(q, qd, i)``) by
:func:`dfl.simulate.electric.digital_run_electric`: in each case the loop of ``dfl simulate``
with the argument types of its call (one compiled specialization, one entry of numba's cache).
The runs of a batch differ only in the simulated plant (:class:`BatchPlants`, and with
inductance each run's :class:`~dfl.simulate.bundles.ElectricBundle` and initial currents).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from ..simulate import kernels as _k
from ..simulate.bundles import (
    ControllerState,
    DigitalLoop,
    DigitalOutput,
    Dynamics,
    ElectricBundle,
    ElectricDynamics,
    ElectricScratch,
    ExponentialIntegrator,
    Integrator,
    PlantBundle,
    SampleRecord,
    Scratch,
    exponential_integrator,
    integrator,
    sample_record,
    scratch,
)

__all__ = ["BatchPlants", "BatchStart", "BatchOutput", "BatchWork", "batch_work", "digital_batch",
           "ElectricBatchWork", "electric_batch_work", "digital_batch_electric"]

class BatchPlants(NamedTuple):
    """The simulated plants of a batch of ``B`` runs, the parameters that differ between runs.

    ``mass`` (B, n), kg; ``com`` (B, n, 3), m; ``inertia_com`` (B, n, 3, 3), kg m^2 (in the
    z-aligned joint frames); ``reflected_inertia``, ``reflected_damping``, ``voltage_gain``
    (B, n): the motor terms of :class:`~dfl.simulate.bundles.PlantBundle`.
    """

    mass: np.ndarray
    com: np.ndarray
    inertia_com: np.ndarray
    reflected_inertia: np.ndarray
    reflected_damping: np.ndarray
    voltage_gain: np.ndarray


class BatchStart(NamedTuple):
    """Where every run of a batch starts: state ``x0`` (2n,), measurement ``q_previous`` (n,),
    hold voltage ``V_hold`` (n,), V, and its saturation flags ``saturated_hold`` (n,)."""

    x0: np.ndarray
    q_previous: np.ndarray
    V_hold: np.ndarray
    saturated_hold: np.ndarray


class BatchOutput(NamedTuple):
    """Per run ``b``: ``error``, ``V_applied``, ``saturated`` (B, K, n) at the samples, ``x``
    (B, K + 1, 2n) at the sample instants and the end, ``status`` (B,) (0 ok), ``failure``
    (B, 4), ``failure_time`` (B, 1) and ``counters`` (B, 3) as in
    :class:`~dfl.simulate.bundles.Integrator`."""

    error: np.ndarray
    V_applied: np.ndarray
    saturated: np.ndarray
    x: np.ndarray
    status: np.ndarray
    failure: np.ndarray
    failure_time: np.ndarray
    counters: np.ndarray


class BatchWork(NamedTuple):
    """The buffers one run of :func:`digital_batch` uses, reset before each run (from
    :func:`batch_work`): those of :func:`dfl.simulate.kernels.digital_run` for one run."""

    ctrl: ControllerState
    V: np.ndarray
    scratch: Scratch
    it: Integrator
    IF: ExponentialIntegrator
    rec: SampleRecord
    out: DigitalOutput


def batch_work(K: int, n: int, m: int, delay: int, rtol: float, atol: float, q_bound: float,
               qd_bound: float) -> BatchWork:
    """The :class:`BatchWork` of runs with ``K`` samples, ``n`` joints, ``m`` compensator
    coefficients and a ``delay`` of samples (the exponential integrator enabled)."""
    ctrl = _controller_state(n, m, delay)
    out = _digital_output(K, n)
    return BatchWork(ctrl, np.zeros(n), scratch(n), integrator(np.zeros(2 * n), rtol, atol, q_bound, qd_bound),
                     exponential_integrator(n, True), sample_record(K, n), out)


def _controller_state(n: int, m: int, delay: int) -> ControllerState:
    """A :class:`~dfl.simulate.bundles.ControllerState` of ``n`` joints, ``m`` compensator
    coefficients and a ``delay`` line of samples (its contents: set by :func:`_reset_controller`)."""
    L = max(delay, 1)
    return ControllerState(np.zeros((n, m)), np.zeros((n, max(m - 1, 1))), np.zeros(n), np.zeros(n),
                           np.zeros((L, n)), np.zeros((L, n), dtype=np.bool_), np.zeros(L, dtype=np.int64))


def _digital_output(K: int, n: int) -> DigitalOutput:
    """A :class:`~dfl.simulate.bundles.DigitalOutput` of ``K + 1`` points (one per interval and the end)."""
    return DigitalOutput(np.zeros(K + 1), np.zeros((K + 1, 2 * n)), np.zeros((K + 1, n)), np.zeros((K + 1, n)),
                         np.zeros(K + 1, dtype=np.int64))


def _reset_controller(ctrl: ControllerState, start: BatchStart, P: PlantBundle, C) -> None:
    """The controller's carried state as a run starts (the hold voltage in the delay line), the
    plant's and the controller's model's work arrays zeroed."""
    n = start.V_hold.shape[0]
    ctrl.errors.fill(0.0)
    ctrl.outputs.fill(0.0)
    ctrl.q_previous[:] = start.q_previous
    ctrl.qd_initial[:] = start.x0[n:]
    ctrl.V_line[:] = start.V_hold
    ctrl.saturated_line[:] = start.saturated_hold
    ctrl.index_line.fill(-1)
    P.work.fill(0.0)
    C.work.fill(0.0)


def _reset_integrator(it: Integrator) -> None:
    """The integrator's carried step proposals and its work rows zeroed (its state: set by the caller)."""
    it.step_proposals.fill(0.0)
    it.stages.fill(0.0)
    it.work.fill(0.0)
    it.f.fill(0.0)


def _reset(work: BatchWork, start: BatchStart, P: PlantBundle, C) -> None:
    """Every buffer that digital_run carries between samples starts afresh."""
    n = start.V_hold.shape[0]
    _reset_controller(work.ctrl, start, P, C)
    work.it.x[:] = start.x0
    _reset_integrator(work.it)
    for array in work.scratch:
        array.fill(0.0)
    IF = work.IF
    IF.lam.fill(0.0)
    IF.modes[:] = np.eye(n)
    IF.modes_inverse[:] = np.eye(n)
    IF.q_ref.fill(0.0)
    IF.phi_table.fill(0.0)
    IF.phi_key.fill(0.0)
    work.V.fill(0.0)


def _run_plant(base: PlantBundle, plants: BatchPlants, b: int) -> PlantBundle:
    """``base`` with run ``b``'s inertial parameters and motor terms (its chain and Coulomb friction kept)."""
    return base._replace(mass=plants.mass[b], com=plants.com[b], inertia_com=plants.inertia_com[b],
                         reflected_inertia=plants.reflected_inertia[b],
                         reflected_damping=plants.reflected_damping[b], voltage_gain=plants.voltage_gain[b])


def digital_batch(base: PlantBundle, plants: BatchPlants, loop: DigitalLoop, start: BatchStart, work: BatchWork,
                  out: BatchOutput) -> None:
    """Run ``B`` digital-loop runs that differ only in the plant's inertial and motor parameters.

    ``base``: the :class:`~dfl.simulate.bundles.PlantBundle` of the plant before the
    mismatch; its mass, centre of mass and inertia entries (z-aligned joint frames) and its
    motor terms are replaced per run by those of ``plants`` (:class:`BatchPlants`), its
    chain and Coulomb friction are every run's. ``loop``: the :class:`~dfl.simulate.bundles.DigitalLoop` (one output
    point per interval, no reuse of the plant's evaluation) for one run starting at
    ``start`` (:class:`BatchStart`); ``work`` (:class:`BatchWork`) is reset before each run.
    Outputs per run in ``out`` (:class:`BatchOutput`).

    A loop in Python over calls of the compiled :func:`dfl.simulate.kernels.digital_run`
    (about 30 us of Python per run, against milliseconds of the run itself): a compiled
    loop around it would be one more compiled module that links, optimizes and generates
    machine code for the whole digital loop again (5.5 s of CPU of a cold start). With the
    inertial parameters passed read-only, as :func:`dfl.simulate.bundles.plant_bundle` gives
    them, the call has the argument types of ``dfl simulate``'s: both use one compiled
    specialization (and one entry of numba's cache).
    """
    r = work.rec
    o = work.out
    t = work.it
    for b in range(plants.mass.shape[0]):
        _reset(work, start, base, loop.model)
        P = _run_plant(base, plants, b)
        rec = r._replace(error=out.error[b], V_applied=out.V_applied[b], saturated=out.saturated[b])
        it = t._replace(counters=out.counters[b], failure=out.failure[b], failure_time=out.failure_time[b])
        out.status[b] = _k.digital_run(0, loop.n_samples, loop, work.ctrl, Dynamics(P, work.V, work.scratch), it,
                                       work.IF, rec, o._replace(x=out.x[b]))


# --------------------------------------------------------------------------- motors with inductance
class ElectricBatchWork(NamedTuple):
    """The buffers one run of :func:`digital_batch_electric` uses, reset before each run (from
    :func:`electric_batch_work`): those of :func:`dfl.simulate.electric.digital_run_electric`,
    the integrator on the ``(q, qd, i)`` state (3n,)."""

    ctrl: ControllerState
    V: np.ndarray
    scratch: Scratch
    electric_scratch: ElectricScratch
    it: Integrator
    rec: SampleRecord
    out: DigitalOutput


def electric_batch_work(K: int, n: int, m: int, delay: int, rtol: float, atol: float, q_bound: float,
                        qd_bound: float) -> ElectricBatchWork:
    """The :class:`ElectricBatchWork` of runs with ``K`` samples, ``n`` joints, ``m`` compensator
    coefficients and a ``delay`` of samples."""
    from ..simulate import electric as _el

    return ElectricBatchWork(_controller_state(n, m, delay), np.zeros(n), scratch(n), _el.electric_scratch(n),
                             integrator(np.zeros(3 * n), rtol, atol, q_bound, qd_bound), sample_record(K, n),
                             _digital_output(K, n))


def digital_batch_electric(base: PlantBundle, plants: BatchPlants, electric: list[ElectricBundle],
                           currents_initial: np.ndarray, loop: DigitalLoop, start: BatchStart,
                           work: ElectricBatchWork, out: BatchOutput, currents: np.ndarray) -> None:
    """:func:`digital_batch` on motors with armature inductance: ``B`` runs of
    :func:`dfl.simulate.electric.digital_run_electric` (the loop of ``dfl simulate`` for ``L > 0``).

    ``base``, ``plants``, ``loop``, ``start``, ``out`` as for :func:`digital_batch` (``start.x0``
    the ``(q, qd)`` part, (2n,)); per run ``b``: ``electric[b]`` its
    :class:`~dfl.simulate.bundles.ElectricBundle` (its motors' constants, the current's error
    weight at its plant's ``D(q0)``) and ``currents_initial[b]`` (n,) its currents at ``t = 0``, A.
    ``work`` (:class:`ElectricBatchWork`) is reset before each run; the armature currents at
    the sample instants and the end go to ``currents`` (B, K + 1, n), A. The transient of each
    voltage step is integrated exactly, as ``dfl simulate`` does.
    """
    from ..simulate import electric as _el

    r = work.rec
    o = work.out
    t = work.it
    n = start.V_hold.shape[0]
    for b in range(plants.mass.shape[0]):
        _reset_controller(work.ctrl, start, base, loop.model)
        t.x[:2 * n] = start.x0
        t.x[2 * n:] = currents_initial[b]
        _reset_integrator(t)
        for array in (*work.scratch, *work.electric_scratch):
            array.fill(0.0)
        work.V[:] = start.V_hold
        dyn = ElectricDynamics(_run_plant(base, plants, b), electric[b], work.V, work.scratch,
                               work.electric_scratch, True)
        rec = r._replace(error=out.error[b], V_applied=out.V_applied[b], saturated=out.saturated[b])
        it = t._replace(counters=out.counters[b], failure=out.failure[b], failure_time=out.failure_time[b])
        out.status[b] = _el.digital_run_electric(loop, work.ctrl, dyn, it, rec, o._replace(x=out.x[b]), currents[b])
