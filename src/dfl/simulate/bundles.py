"""The argument bundles of the compiled simulation loops (:mod:`dfl.simulate.kernels`).

Every bundle is a :class:`typing.NamedTuple` of arrays and scalars: numba compiles a
field read (``P.voltage_gain``) to the same machine code as a tuple index, and the
bundles are built here, in Python, in one place. Shapes are for ``n`` joints; the state
is ``x = (q, qd)``, shape ``(2n,)``, rad and rad/s. Names follow the field: ``q_*`` a
position (rad), ``qd_*`` a velocity (rad/s), ``qdd_*`` an acceleration (rad/s^2).

:class:`ElectricBundle`, :class:`ElectricScratch` and :class:`ElectricDynamics` are those of
the plant with armature inductance (:mod:`dfl.simulate.electric`, state ``x = (q, qd, i)``,
shape ``(3n,)``; its :class:`Integrator` holds ``(3n,)`` vectors).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

__all__ = [
    "PlantBundle",
    "ControllerModel",
    "TrajectorySpec",
    "Scratch",
    "Dynamics",
    "Integrator",
    "ExponentialIntegrator",
    "ContinuousLaw",
    "ContinuousOutput",
    "DigitalLoop",
    "ControllerState",
    "SampleRecord",
    "DigitalOutput",
    "ElectricBundle",
    "ElectricScratch",
    "ElectricDynamics",
    "plant_bundle",
    "controller_model",
    "scratch",
    "integrator",
    "exponential_integrator",
    "sample_record",
]

#: Runge-Kutta stages kept by the integrator: the 12 of DOP853, f at the new point and the
#: three extra stages of its dense output.
N_STAGE_ROWS = 16
#: Rows of the exponential integrator's phi table: the 12 stage nodes and the step's end.
N_PHI_ROWS = 13

#: Rows of :attr:`Integrator.work`, each (2n,).
WORK_STAGE_INPUT = 0    #: the RK variables of a stage
WORK_X_NEW = 1          #: the new state
WORK_F_NEW = 2          #: its derivative
WORK_ERROR_5 = 3        #: exponential variant: the mapped 5th-order error
WORK_STAGE_STATE = 4    #: exponential variant: a stage's true state
WORK_V_START = 5        #: the RK variables at the start of a step, then the 5th-order error estimate
WORK_V_NEW = 6          #: the RK variables at the end of a step, then the 3rd-order error estimate
WORK_ERROR_3 = 7        #: exponential variant: the mapped 3rd-order error
N_WORK_ROWS = 8


class PlantBundle(NamedTuple):
    """The simulated plant: rigid chain, motors reflected to the joints, Coulomb friction.

    The first nine fields are :class:`dfl.models.compiled.ChainArgs` of the plant's arm.
    """

    parent: np.ndarray
    placement_rotation: np.ndarray
    placement_translation: np.ndarray
    axis: np.ndarray
    mass: np.ndarray
    com: np.ndarray
    inertia_com: np.ndarray
    gravity: np.ndarray
    work: np.ndarray
    reflected_inertia: np.ndarray   #: (n,) ``Jr = Jm / r^2``, kg m^2 (the ABA's armature)
    reflected_damping: np.ndarray   #: (n,) ``Dm = (bm + kb km / R) / r^2``, N m s/rad
    voltage_gain: np.ndarray        #: (n,) ``km / (R r)``, N m/V
    coulomb_pos: np.ndarray         #: (n,) Coulomb level for ``qd > 0``, joint side, N m
    coulomb_neg: np.ndarray         #: (n,) Coulomb level for ``qd < 0``, joint side, N m
    coulomb_band: float             #: rad/s, tanh smoothing band (0: sign function)


class ControllerModel(NamedTuple):
    """The controller's model of the plant: the first twelve fields of :class:`PlantBundle`
    (no friction: the controller does not know it)."""

    parent: np.ndarray
    placement_rotation: np.ndarray
    placement_translation: np.ndarray
    axis: np.ndarray
    mass: np.ndarray
    com: np.ndarray
    inertia_com: np.ndarray
    gravity: np.ndarray
    work: np.ndarray
    reflected_inertia: np.ndarray
    reflected_damping: np.ndarray
    voltage_gain: np.ndarray


class TrajectorySpec(NamedTuple):
    """A desired trajectory for the compiled evaluator (:meth:`dfl.simulate.Trajectory.kernel_spec`).

    ``kind`` :data:`~dfl.simulate.trajectories.KIND_PIECEWISE` uses ``breaks`` (m+1,), s,
    and ``coefficients`` (m, 6, n), ascending powers of the local time;
    :data:`~dfl.simulate.trajectories.KIND_SINUSOID` uses ``amplitude`` (rad), ``omega``
    (``2 pi f``, rad/s), ``offset`` (rad), ``phase`` (rad), each (n,). Unused fields are
    dummies of the right dtype.
    """

    kind: int
    breaks: np.ndarray
    coefficients: np.ndarray
    amplitude: np.ndarray
    omega: np.ndarray
    offset: np.ndarray
    phase: np.ndarray


class Scratch(NamedTuple):
    """Work vectors of the loops, overwritten as they go (no meaning between calls).

    At every sample instant the digital loop puts ``D(q_k)`` (upper
    triangle) with its Cholesky factor below in ``inertia``, its diagonal in
    ``inertia_diagonal`` and ``c + g`` in ``bias``.
    """

    inertia: np.ndarray            #: (n, n) ``D(q_k)`` and its Cholesky factor (digital loop)
    bias: np.ndarray               #: ``c(q_k, qd_k) + g(q_k)``, N m
    v: np.ndarray                  #: outer-loop acceleration command, rad/s^2
    u: np.ndarray                  #: inner-loop torque, N m
    q_measured: np.ndarray         #: rad
    qd_estimate: np.ndarray        #: rad/s
    V_command: np.ndarray          #: unclipped voltage of the continuous law inside the RHS, V
    qdd: np.ndarray                #: plant acceleration of the RHS; the restart's jump of qdd
    q: np.ndarray                  #: contiguous copy of the state's positions
    qd: np.ndarray                 #: contiguous copy of the state's velocities
    inertia_diagonal: np.ndarray   #: diagonal of ``D(q_k)``, kg m^2
    model_inertia: np.ndarray      #: (n, n) the controller model's ``M(q)``
    model_bias: np.ndarray         #: the controller model's ``c + g``, N m
    V_previous: np.ndarray         #: the held voltage before this sample, V
    exponential_work: np.ndarray   #: (4n,) ``c_z`` and scratch of the exponential integrator
    q_desired: np.ndarray          #: continuous law: desired position, rad
    qd_desired: np.ndarray         #: continuous law: desired velocity, rad/s
    qdd_desired: np.ndarray        #: continuous law: desired acceleration, rad/s^2
    dense_polynomial: np.ndarray   #: (7, 2n) digital loop: the dense output's polynomial over a step
    dense_phi: np.ndarray          #: (4, 4, n) digital loop: the phi functions at the dense output's nodes


class Dynamics(NamedTuple):
    """The right-hand side's plant, its voltages and work vectors.

    ``V`` (n,): the held voltage (digital loop, :func:`~dfl.simulate.kernels.integrate_held`),
    or the law's applied voltage, set at every evaluation (continuous loop).
    """

    plant: PlantBundle
    V: np.ndarray
    scratch: Scratch


class Integrator(NamedTuple):
    """State, tolerances, buffers and counters of the DOP853 integrator.

    ``x`` (2n,) the state and ``f`` (2n,) its derivative are carried from one call to the
    next (the digital loop's FSAL evaluation); ``step_proposals`` (2,): ``[0]`` the next
    step, ``[1]`` the first step after a restart (<= 0: none yet). ``stages`` (16, 2n): the
    stage derivatives (the 12 stages, f at the new point, the dense output's 3). ``work``
    (8, 2n): one row per vector of a step (:data:`WORK_STAGE_INPUT` ... :data:`WORK_ERROR_3`;
    the dense output reuses them: :data:`WORK_V_START` the start, :data:`WORK_V_NEW` the
    increment, :data:`WORK_ERROR_3` / :data:`WORK_ERROR_5` scratch); one array rather than
    eight fields, so that every kernel taking the bundle has fewer arguments to compile.
    ``counters`` (3,) int64: right-hand-side evaluations, steps, rejected steps
    (accumulated). On failure ``failure`` (4,) int64 = ``[status, joint, sample,
    n_output_done]`` and ``failure_time[0]`` the time, s.
    """

    x: np.ndarray
    f: np.ndarray
    step_proposals: np.ndarray
    rtol: float
    atol: float
    q_bound: float                 #: rad, divergence bound on ``|q|``
    qd_bound: float                #: rad/s, divergence bound on ``|qd|``
    stages: np.ndarray
    work: np.ndarray
    counters: np.ndarray
    failure: np.ndarray
    failure_time: np.ndarray


class ExponentialIntegrator(NamedTuple):
    """The exponential (Lawson-type) variant of the digital loop's integrator.

    ``B = -D(q_ref)^-1 Dm = modes diag(lam) modes_inverse`` (see
    :func:`~dfl.simulate.kernels._damping_modes`). ``q_ref`` (n+1,): the pose ``B`` was
    built at; ``q_ref[n] == 0``: not built yet. ``phi_table`` (13, 4, n): the phi functions
    at the stage nodes for the step ``phi_key[0]`` (valid if ``phi_key[1] == 1``).
    ``enabled`` False: plain DOP853 (the buffers are then unused).
    """

    enabled: bool
    lam: np.ndarray
    modes: np.ndarray
    modes_inverse: np.ndarray
    q_ref: np.ndarray
    phi_table: np.ndarray
    phi_key: np.ndarray


class ContinuousLaw(NamedTuple):
    """The continuous computed-torque law evaluated at every stage of the continuous loop."""

    model: ControllerModel
    trajectory: TrajectorySpec
    Kp: np.ndarray                 #: (n,) 1/s^2
    Kd: np.ndarray                 #: (n,) 1/s
    V_max: np.ndarray              #: (n,) V
    saturate: bool


class ContinuousOutput(NamedTuple):
    """The continuous loop's output grid ``t`` (k,), s, and what is recorded there:
    ``x`` (k, 2n), ``qdd`` (k, n), applied ``V`` and unclipped ``V_command`` (k, n), V."""

    t: np.ndarray
    x: np.ndarray
    qdd: np.ndarray
    V: np.ndarray
    V_command: np.ndarray


class DigitalLoop(NamedTuple):
    """What the digital loop's samples share (read only).

    ``n_samples`` = K samples ``t_k = k Ts`` (``Ts``, s) up to ``t_end`` (s). ``num``,
    ``den`` (n, m): ``D(z)`` per joint. ``q_desired``, ``qd_desired``, ``qdd_desired``
    (K, n): the trajectory at the samples. ``delay``: samples. ``q_resolution`` (n,):
    encoder resolution, rad (0: exact). ``velocity_mode`` 0: sampled velocity, 1: backward
    difference. ``V_max`` (n,), V; ``saturate``: clip at ``+-V_max``. ``points_per_interval``
    output points per sample interval. ``reuse_plant_factor``: the controller model is the
    plant, with exact position and sampled velocity (the controller reuses the plant's
    ``D(q_k)`` and ``c + g``). ``record_acceleration`` False: the output points inside a
    sample interval get ``qdd`` NaN instead of a right-hand-side evaluation each (their
    state and voltage are the same; a runtime switch, not a compiled variant).
    """

    n_samples: int
    Ts: float
    t_end: float
    model: ControllerModel
    num: np.ndarray
    den: np.ndarray
    q_desired: np.ndarray
    qd_desired: np.ndarray
    qdd_desired: np.ndarray
    delay: int
    q_resolution: np.ndarray
    velocity_mode: int
    V_max: np.ndarray
    saturate: bool
    points_per_interval: int
    reuse_plant_factor: bool
    record_acceleration: bool = True


class ControllerState(NamedTuple):
    """What the digital controller carries from sample to sample.

    ``errors`` (n, m) past errors, ``outputs`` (n, max(m-1, 1)) past compensator outputs,
    ``q_previous`` (n,) the previous measurement, ``qd_initial`` (n,) the velocity used at
    ``k = 0`` by the backward difference; the delay line (max(delay, 1) slots):
    ``V_line`` (.., n) issued commands, ``saturated_line`` (.., n) their flags,
    ``index_line`` (..,) their sample indices (-1: the hold voltage).
    """

    errors: np.ndarray
    outputs: np.ndarray
    q_previous: np.ndarray
    qd_initial: np.ndarray
    V_line: np.ndarray
    saturated_line: np.ndarray
    index_line: np.ndarray


class SampleRecord(NamedTuple):
    """Per-sample records of the digital loop, each (K, n) (``applied_index`` (K,) int64: the
    sample whose command is applied, -1 the hold voltage)."""

    q_measured: np.ndarray
    qd_estimate: np.ndarray
    error: np.ndarray
    compensator_output: np.ndarray
    v: np.ndarray
    u: np.ndarray
    V_command: np.ndarray
    V: np.ndarray
    V_applied: np.ndarray
    saturated: np.ndarray
    applied_index: np.ndarray


class DigitalOutput(NamedTuple):
    """The digital loop's output points: ``t`` (k,), s, ``x`` (k, 2n), ``qdd`` (k, n), the
    held ``V`` (k, n) and ``sample`` (k,) int64, the sample interval of each point."""

    t: np.ndarray
    x: np.ndarray
    qdd: np.ndarray
    V: np.ndarray
    sample: np.ndarray


class ElectricBundle(NamedTuple):
    """The motors' electrical side reflected to the joints, each (n,)
    (:func:`dfl.simulate.electric.electric_bundle`)."""

    inductance: np.ndarray         #: ``L``, H (0: no current state)
    resistance: np.ndarray         #: ``R``, ohm
    back_emf: np.ndarray           #: ``kb / r``, V s/rad
    torque_gain: np.ndarray        #: ``km / r``, N m/A
    viscous: np.ndarray            #: ``bm / r^2``, N m s/rad
    current_weight: np.ndarray     #: ``(km/r)(L/R) / D_jj``, rad/s per A: weighs a current's error


class ElectricScratch(NamedTuple):
    """Work vectors of the inductance integrator, each (n,) (:func:`dfl.simulate.electric.electric_scratch`).

    ``rate`` ``-R/L`` (1/s, 0 for ``L = 0``), ``amplitude`` the current's jump at the start
    of a held interval (A) and ``transient`` its exactly integrated part at a stage (A),
    ``torque`` the joint torque of an evaluation (N m), ``qdd_start`` the accelerations at
    the start of the last held interval (rad/s^2).
    """

    torque: np.ndarray
    rate: np.ndarray
    amplitude: np.ndarray
    transient: np.ndarray
    qdd_start: np.ndarray


class ElectricDynamics(NamedTuple):
    """The right-hand side of the plant with currents: rigid ``plant``, its ``electric`` side,
    the voltage ``V`` (n,) (held, or set by the continuous law), the loops' ``scratch``
    (:class:`Scratch`), the integrator's ``electric_scratch`` (:class:`ElectricScratch`) and
    ``exact_transient``: integrate the current's transient after each voltage step exactly."""

    plant: PlantBundle
    electric: ElectricBundle
    V: np.ndarray
    scratch: Scratch
    electric_scratch: ElectricScratch
    exact_transient: bool


# --------------------------------------------------------------------------- builders
def controller_model(plant) -> ControllerModel:
    """The :class:`ControllerModel` of a :class:`~dfl.models.plant.Plant`."""
    m = plant.motors
    return ControllerModel._make((*plant.arm.chain_parameters().kernel_args(),
                                  np.array(m.reflected_inertia, dtype=float),
                                  np.array(m.reflected_damping, dtype=float),
                                  np.array(m.voltage_gain, dtype=float)))


def plant_bundle(plant) -> PlantBundle:
    """The :class:`PlantBundle` of a :class:`~dfl.models.plant.Plant` (its Coulomb friction included)."""
    m = plant.motors
    return PlantBundle._make((*controller_model(plant),
                              np.array(m.coulomb_pos / m.r, dtype=float),
                              np.array(m.coulomb_neg / m.r, dtype=float),
                              float(plant.coulomb_velocity_band)))


def scratch(n: int) -> Scratch:
    """Zeroed :class:`Scratch` for ``n`` joints."""
    sizes = {"inertia": (n, n), "model_inertia": (n, n), "exponential_work": (4 * n,),
             "dense_polynomial": (7, 2 * n), "dense_phi": (4, 4, n)}
    return Scratch(*(np.zeros(sizes.get(name, (n,))) for name in Scratch._fields))


def integrator(x, rtol: float, atol: float, q_bound: float = 1e300, qd_bound: float = 1e300) -> Integrator:
    """An :class:`Integrator` on the state ``x`` (2n,; used in place, not copied), counters at zero."""
    n2 = x.shape[0]
    return Integrator(x, np.zeros(n2), np.zeros(2), float(rtol), float(atol), float(q_bound), float(qd_bound),
                      np.zeros((N_STAGE_ROWS, n2)), np.zeros((N_WORK_ROWS, n2)), np.zeros(3, dtype=np.int64),
                      np.zeros(4, dtype=np.int64), np.zeros(1))


def exponential_integrator(n: int, enabled: bool = True) -> ExponentialIntegrator:
    """An :class:`ExponentialIntegrator` for ``n`` joints, not built yet."""
    return ExponentialIntegrator(bool(enabled), np.zeros(n), np.eye(n), np.eye(n), np.zeros(n + 1),
                                 np.zeros((N_PHI_ROWS, 4, n)), np.zeros(2))


def sample_record(K: int, n: int) -> SampleRecord:
    """Zeroed :class:`SampleRecord` for ``K`` samples."""
    arrays: dict[str, np.ndarray] = {name: np.zeros((K, n)) for name in SampleRecord._fields}
    arrays["saturated"] = np.zeros((K, n), dtype=bool)
    arrays["applied_index"] = np.zeros(K, dtype=np.int64)
    return SampleRecord(**arrays)
