"""What a simulation backend receives and gives back: the checked runs and their results.

:func:`dfl.simulate.simulate_digital` and :func:`dfl.simulate.simulate_continuous` check
their arguments and describe the run (:class:`DigitalRun`, :class:`ContinuousRun`); a
backend (:mod:`dfl.simulate.backend_compiled`, :mod:`dfl.simulate.backend_reference`)
simulates it, filling the records of :mod:`dfl.simulate.bundles`, and turns them into a
:class:`~dfl.simulate.results.SimulationResult` with the builders here.

The defaults every loop shares (integrator tolerances, divergence bounds) and the check of a
plant argument live here too: the fronts (:mod:`dfl.simulate.engine`) and the loop of any
sampled law (:mod:`dfl.simulate.sampled`) both use them.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from ..models.plant import Plant
from . import loop_status as _status
from .bundles import DigitalOutput, SampleRecord, sample_record
from .results import SimulationDiverged, SimulationResult
from .trajectories import Trajectory

if TYPE_CHECKING:   # the design layer imports dfl.simulate: names for the annotations only
    from ..control.laws import DigitalComputedTorqueLaw
    from ..design.discretize import DiscreteController
    from ..design.gains import OuterLoopGains

__all__ = ["DigitalRun", "ContinuousRun", "digital_records", "digital_result", "interior_points", "post_process",
           "diverged", "check_plant", "DEFAULT_RTOL", "DEFAULT_ATOL", "DEFAULT_Q_BOUND", "DEFAULT_QD_BOUND"]

#: Default integrator tolerances (per state component, as in scipy).
DEFAULT_RTOL = 1e-10
DEFAULT_ATOL = 1e-12
#: Default divergence bounds: |q| [rad] and |qd| [rad/s].
DEFAULT_Q_BOUND = 1e3
DEFAULT_QD_BOUND = 1e4


def check_plant(name: str, plant, n: int | None = None) -> Plant:
    """``plant`` if it is a :class:`~dfl.models.plant.Plant` (with ``n`` joints when given); else ValueError."""
    if not isinstance(plant, Plant):
        raise ValueError(f"{name} must be a dfl Plant (e.g. dfl.puma560()), got {type(plant).__name__}")
    if n is not None and plant.n != n:
        raise ValueError(f"{name} has {plant.n} joints but the plant has {n}")
    return plant


@dataclass(frozen=True, eq=False)
class DigitalRun:
    """A checked digital run (see :func:`dfl.simulate.simulate_digital` for the meaning).

    ``K`` samples at ``t_samples`` (K,), s; ``q_d``, ``qd_d``, ``qdd_d`` (K, n): the
    desired position, velocity and acceleration there. ``N`` output points per interval.
    ``quantization`` (n,) rad or None; ``law`` the Python law (hold voltage, measurement,
    and the reference backend's samples); ``V_hold``/``sat_hold`` the hold voltage and its
    saturation flags; ``meta`` the metadata shared by the backends. ``record_acceleration``
    False: ``qdd`` NaN at the :func:`interior_points`.
    """

    plant: Plant
    controller: DiscreteController
    controller_plant: Plant
    gains: OuterLoopGains | None
    trajectory: Trajectory
    duration: float
    x0: np.ndarray
    delay_samples: int
    encoder_counts: object
    quantization: np.ndarray | None
    velocity: str
    saturate: bool
    output: str
    N: int
    rtol: float
    atol: float
    q_bound: float
    qd_bound: float
    integrator: str
    progress: Callable[[float], object] | None
    K: int
    t_samples: np.ndarray
    q_d: np.ndarray
    qd_d: np.ndarray
    qdd_d: np.ndarray
    V_max: np.ndarray
    law: DigitalComputedTorqueLaw
    V_hold: np.ndarray
    sat_hold: np.ndarray
    meta: dict
    record_acceleration: bool = True

    @property
    def n(self) -> int:
        """Number of joints."""
        return self.plant.n

    @property
    def Ts(self) -> float:
        """Sample time, s."""
        return float(self.controller.Ts)

    @property
    def n_out(self) -> int:
        """Number of output points, ``K N + 1``."""
        return self.K * self.N + 1


@dataclass(frozen=True, eq=False)
class ContinuousRun:
    """A checked continuous run (see :func:`dfl.simulate.simulate_continuous`): output grid
    ``t_out`` (k,), s, gains ``Kp``, ``Kd`` (n,), ``meta`` the shared metadata."""

    plant: Plant
    gains: OuterLoopGains
    trajectory: Trajectory
    duration: float
    x0: np.ndarray
    controller_plant: Plant
    saturate: bool
    rtol: float
    atol: float
    q_bound: float
    qd_bound: float
    progress: Callable[[float], object] | None
    t_out: np.ndarray
    V_max: np.ndarray
    Kp: np.ndarray
    Kd: np.ndarray
    meta: dict


def digital_records(run: DigitalRun) -> tuple[SampleRecord, DigitalOutput]:
    """Zeroed per-sample records and output points of ``run``."""
    n, n_out = run.n, run.n_out
    out = DigitalOutput(np.zeros(n_out), np.zeros((n_out, 2 * n)), np.zeros((n_out, n)), np.zeros((n_out, n)),
                        np.zeros(n_out, dtype=np.int64))
    return sample_record(run.K, n), out


def interior_points(n_out: int, N: int) -> np.ndarray:
    """(n_out,) bool: the digital loop's output points inside a sample interval (neither a
    sample instant ``t_k``, point ``k N``, nor the end, point ``K N``), ``N`` points per interval.

    With ``record_acceleration=False`` (:func:`dfl.simulate.simulate_digital`) their ``qdd``
    is NaN, not evaluated.
    """
    return np.arange(n_out) % N != 0


def post_process(plant: Plant, trajectory: Trajectory, t, q, qd, qdd, V):
    """Trajectory, error, u and tau_l on the output grid (vectorised Plant.load_torque)."""
    q_d, qd_d, qdd_d = trajectory.evaluate(t)
    m = plant.motors
    u = V * m.voltage_gain[None, :]
    fric = m.coulomb_torque(qd, plant.coulomb_velocity_band) if m.has_coulomb else 0.0
    tau_l = u - m.reflected_inertia[None, :] * qdd - m.reflected_damping[None, :] * qd - fric
    return q_d, qd_d, qdd_d, q_d - q, u, tau_l


def digital_result(run: DigitalRun, rec: SampleRecord, out: DigitalOutput, n_done_out: int, k_done: int,
                   meta: dict) -> SimulationResult:
    """The :class:`SimulationResult` of the first ``n_done_out`` output points and ``k_done`` samples."""
    n = run.n
    tt = out.t[:n_done_out]
    q, qd = out.x[:n_done_out, :n], out.x[:n_done_out, n:]
    Vo = out.V[:n_done_out]
    QDD = out.qdd[:n_done_out]
    q_d, qd_d, qdd_d, err, u, tau_l = post_process(run.plant, run.trajectory, tt, q, qd, QDD, Vo)
    app = rec.applied_index[out.sample[:n_done_out]]
    sat_out = np.where((app >= 0)[:, None], rec.saturated[np.maximum(app, 0)], run.sat_hold[None, :])
    ks = slice(0, k_done)
    return SimulationResult(
        t=tt, q=q, qd=qd, qdd=QDD, q_d=q_d, qd_d=qd_d, qdd_d=qdd_d, error=err, V=Vo, u=u,
        tau_l=tau_l, saturated=sat_out, kind="digital", Ts=run.Ts, method=run.controller.method,
        delay_samples=run.delay_samples, t_samples=run.t_samples[ks], q_measured_samples=rec.q_measured[ks],
        qd_estimate_samples=rec.qd_estimate[ks], error_samples=rec.error[ks],
        compensator_output_samples=rec.compensator_output[ks], v_samples=rec.v[ks], u_samples=rec.u[ks],
        V_command_samples=rec.V_command[ks], V_samples=rec.V[ks], V_applied_samples=rec.V_applied[ks],
        saturated_samples=rec.saturated[ks], metadata=dict(meta))


def diverged(kind, status, t_fail, joint, x_last, n, q_bound, qd_bound, partial):
    """The :class:`SimulationDiverged` of a failed run (``status`` of :mod:`dfl.simulate.loop_status`,
    0-based ``joint`` or None/-1 for the fastest one), with the partial result attached."""
    if joint is None or joint < 0:
        qd = np.abs(np.nan_to_num(x_last[n:], nan=np.inf))
        joint = int(np.argmax(qd)) if qd.size else 0
    reason = _status.STATUS_TEXT.get(status, f"status {status}")
    if status == _status.STATUS_Q_BOUND:
        reason += f" {q_bound:g} rad"
    elif status == _status.STATUS_QD_BOUND:
        reason += f" {qd_bound:g} rad/s"
    last = partial.t[-1] if partial is not None and partial.t.size else float("nan")
    msg = (f"{kind} simulation diverged at t = {t_fail:.6g} s, joint {joint + 1}: {reason}. "
           f"The partial result (up to t = {last:.6g} s) is attached as .partial_result")
    return SimulationDiverged(msg, time=t_fail, joint=joint + 1, reason=reason, partial_result=partial)
