"""Closed-loop simulation of the feedback-linearized arm, continuous and digital.

Two entry points:

:func:`simulate_continuous`
    The continuous computed-torque law (:class:`dfl.control.ComputedTorqueLaw`)
    evaluated at every integrator stage.
:func:`simulate_digital`
    The digital law (:class:`dfl.control.DigitalComputedTorqueLaw`): sampling at
    ``t_k = k Ts``, compensator ``D(z)`` on the (optionally quantized) position
    error, inner loop with the controller's model, saturation, zero-order hold,
    optional computation delay; the plant is integrated between samples with the
    held voltage.

Each checks its arguments, describes the run (:class:`~dfl.simulate.runs.DigitalRun`,
:class:`~dfl.simulate.runs.ContinuousRun`) and hands it to one of two backends, selected
by name (module ``dfl.simulate.backend_<name>``, functions ``run_digital`` and
``run_continuous``):

``backend="compiled"`` (default, :mod:`dfl.simulate.backend_compiled`)
    The whole loop runs in numba (:mod:`dfl.simulate.kernels`): rigid-body
    dynamics from :mod:`dfl.models.compiled`, an adaptive DOP853 integrator,
    restarted at each sample instant (the voltage is discontinuous there).
``backend="reference"`` (:mod:`dfl.simulate.backend_reference`)
    Readable and slow: the pinocchio-based :class:`~dfl.models.plant.Plant`
    (``Plant.state_derivative``), the Python laws of :mod:`dfl.control.laws`, and
    ``scipy.integrate.solve_ivp(method="DOP853")`` between samples. Used by the
    tests to check the compiled path.

Divergence (NaN/inf, ``|q| > q_bound``, ``|qd| > qd_bound``, integrator step
underflow, ``D(q)`` not positive definite) raises :class:`SimulationDiverged`
naming the time and the joint, with the partial result attached.

Helpers build perturbed or idealised plants: :func:`mismatched_plant` (scaled
link masses, payload, motor constants) and :func:`double_integrator_plant`
(``D = I``, ``h = 0``, ``u = V``).
"""

from __future__ import annotations

import math
from numbers import Integral

import numpy as np

from .._validation import as_per_joint, as_vector, check_scalar
from ..control.laws import VELOCITY_ESTIMATES, DigitalComputedTorqueLaw, encoder_resolution
from ..models.plant import Plant
from . import bundles as _bundles
from .results import SimulationDiverged, SimulationResult
from .runs import (
    DEFAULT_ATOL,
    DEFAULT_Q_BOUND,
    DEFAULT_QD_BOUND,
    DEFAULT_RTOL,
    ContinuousRun,
    DigitalRun,
    check_plant,
    diverged,
    post_process,
)
from .trajectories import Trajectory, check_limits

__all__ = [
    "simulate_continuous",
    "simulate_digital",
    "simulate_digital_horizons",
    "mismatched_plant",
    "double_integrator_plant",
    "BACKENDS",
    "OUTPUT_MODES",
    "INTEGRATORS",
    "DEFAULT_RTOL",
    "DEFAULT_ATOL",
    "DEFAULT_Q_BOUND",
    "DEFAULT_QD_BOUND",
    "MOTOR_SCALE_KEYS",
]

BACKENDS = ("compiled", "reference")
OUTPUT_MODES = ("samples", "dense")
#: Integrators of the compiled digital loop.
INTEGRATORS = ("exponential", "dop853")
#: Motor parameters :func:`mismatched_plant` can scale.
MOTOR_SCALE_KEYS = ("Jm", "bm", "kb", "km", "R", "r", "V_max", "coulomb_pos", "coulomb_neg")

# =========================================================================== plants
def double_integrator_plant(n_joints: int = 6, V_max: float = 1e9) -> Plant:
    """A plant of ``n`` pure double integrators, ``qdd = V``.

    Built as a real :class:`~dfl.models.plant.Plant`: a massless arm without
    gravity (``M = 0``, ``c = g = 0``) and unit motors (``Jm = r = km = R = 1``,
    ``bm = kb = 0``), so that ``D = I``, ``h = 0`` and ``u = V``. The digital loop
    on it is exactly the sampled-data loop of ZOH(1/s^2) with ``D(z)``.

    Parameters
    ----------
    n_joints : int
    V_max : float
        Saturation level (rad/s^2 here), default 1e9 (never reached in practice).
    """
    from ..models.arm import Arm, DHJoint, LinkInertia
    from ..models.motors import Motors

    if isinstance(n_joints, bool) or not isinstance(n_joints, Integral) or n_joints < 1:
        raise ValueError(f"n_joints must be an integer >= 1, got {n_joints!r}")
    n = int(n_joints)
    joints = [DHJoint(a=0.0, d=0.0, alpha=0.0) for _ in range(n)]
    links = [LinkInertia(mass=0.0, com=(0.0, 0.0, 0.0), inertia=(0.0, 0.0, 0.0)) for _ in range(n)]
    limits = np.column_stack([np.full(n, -1e4), np.full(n, 1e4)])
    arm = Arm.from_dh(joints, links, gravity=(0.0, 0.0, 0.0), joint_limits=limits, name="double integrators")
    motors = Motors.uniform(n, Jm=1.0, bm=0.0, kb=0.0, km=1.0, R=1.0, r=1.0, V_max=V_max)
    return Plant(arm, motors, name=f"{n} double integrators")


def payload_placement(arm):
    """Where a payload on the last link sits: the last link's frame in its joint's frame
    (a ``pinocchio.SE3``; the identity when the arm names no link frame on the last joint)."""
    import pinocchio as pin

    model = arm.model
    if arm.link_frame_ids:
        frame = model.frames[arm.link_frame_ids[-1]]
        if frame.parentJoint == model.njoints - 1:
            return frame.placement
    return pin.SE3.Identity()


def kernels_cached(*, continuous: bool, inductance: bool) -> bool:
    """Whether numba's on-disk cache holds the compiled loop that a run of this kind calls.

    ``continuous``: the continuous law (else the digital loop); ``inductance``: a plant whose
    motors have ``L > 0`` (:mod:`dfl.simulate.electric`). When False, the run's first call
    compiles the loop (10-60 s of CPU) and caches it for later runs.
    """
    from .._numba_cache import is_cached

    if inductance:
        from . import electric

        return is_cached(electric.continuous_run_electric if continuous else electric.digital_run_electric)
    from . import kernels

    return is_cached(kernels.continuous_run if continuous else kernels.digital_run)


def mismatch_inertias(model, mass_scale, payload_kg: float, payload_com, placement) -> list:
    """The links' inertias (``pinocchio.Inertia``, joints 1..n) of :func:`mismatched_plant`.

    Each link's mass and rotational inertia times ``mass_scale`` (n,), its centre of mass
    unchanged; with ``payload_kg > 0`` a point mass at ``payload_com`` (m, in the last link's
    frame, which sits at ``placement`` in its joint's frame) added to the last link. Validated
    values: see :func:`mismatched_plant`.
    """
    import pinocchio as pin

    out = []
    for j in range(1, model.njoints):
        I = model.inertias[j]
        out.append(pin.Inertia(I.mass * mass_scale[j - 1], np.array(I.lever), np.array(I.inertia) * mass_scale[j - 1]))
    if payload_kg > 0:
        out[-1] = out[-1] + placement.act(pin.Inertia(payload_kg, np.asarray(payload_com, float), np.zeros((3, 3))))
    return out


def mismatched_plant(plant: Plant, *, mass_scale=1.0, payload_kg: float = 0.0, payload_com=(0.0, 0.0, 0.0),
                     motor_scale: dict | None = None, name: str | None = None) -> Plant:
    """A perturbed copy of ``plant`` (for model-mismatch studies).

    Parameters
    ----------
    plant : Plant
    mass_scale : float or array_like, shape (n,)
        Factor on each link's mass and rotational inertia (centre of mass
        unchanged: a uniformly denser link), > 0.
    payload_kg : float
        Point mass added to the last link, kg, >= 0.
    payload_com : array_like, shape (3,)
        Its position in the last link's frame (the DH frame for DH-built arms), m.
    motor_scale : dict, optional
        Factors on motor parameters, e.g. ``{"km": 0.9, "R": 1.2}``; keys from
        :data:`MOTOR_SCALE_KEYS`, values > 0 (scalar or one per joint).
    name : str, optional

    Returns
    -------
    Plant
        A new plant; ``plant`` is not modified. Use it as the simulated plant with the
        original as ``controller_plant`` (the controller does not know the change), or
        the other way round.
    """
    import pinocchio as pin

    from ..models.arm import Arm

    if not isinstance(plant, Plant):
        raise ValueError(f"plant must be a dfl Plant, got {type(plant).__name__}")
    n = plant.n
    s = as_per_joint("mass_scale", mass_scale, n, lower=0.0, strict=True)
    mp = check_scalar("payload_kg", payload_kg, lower=0.0, strict=False, unit="kg")
    com = as_vector("payload_com", payload_com, 3)
    model = pin.Model(plant.arm.model)
    for j, inertia in enumerate(mismatch_inertias(plant.arm.model, s, mp, com, payload_placement(plant.arm)), 1):
        model.inertias[j] = inertia
    arm = Arm(model, name=plant.arm.name, joint_limits=plant.joint_limits, link_frame_ids=plant.arm.link_frame_ids)
    motors = plant.motors
    if motor_scale:
        if not isinstance(motor_scale, dict):
            raise ValueError(f"motor_scale must be a dict like {{'km': 0.9}}, got {motor_scale!r}")
        changes = {}
        for key, factor in motor_scale.items():
            if key not in MOTOR_SCALE_KEYS:
                raise ValueError(f"motor_scale key {key!r} is not a motor parameter; allowed: {list(MOTOR_SCALE_KEYS)}")
            f = as_per_joint(f"motor_scale[{key!r}]", factor, n, lower=0.0, strict=True)
            changes[key] = np.asarray(getattr(motors, key)) * f
        motors = motors.replace(**changes)
    label = name
    if label is None:
        parts = []
        if np.any(s != 1.0):
            parts.append(f"mass x{s.tolist() if np.ptp(s) else float(s[0]):}")
        if mp > 0:
            parts.append(f"payload {mp:g} kg")
        if motor_scale:
            parts.append("motors " + ", ".join(f"{k} x{v}" for k, v in motor_scale.items()))
        label = f"{plant.name} ({'; '.join(parts) or 'copy'})"
    return Plant(arm, motors, name=label, coulomb_velocity_band=plant.coulomb_velocity_band)


# =========================================================================== validation
_check_plant = check_plant


def _check_common(plant, trajectory, duration, x0, rtol, atol, controller_plant, backend, progress,
                  q_bound, qd_bound, check_joint_limits):
    plant = _check_plant("plant", plant)
    n = plant.n
    if not isinstance(trajectory, Trajectory):
        raise ValueError(f"trajectory must be a dfl.simulate.Trajectory (quintic, via_points, sinusoid, "
                         f"from_csv ...), got {type(trajectory).__name__}")
    if trajectory.n_joints != n:
        raise ValueError(f"trajectory has {trajectory.n_joints} joints but the plant has {n}")
    T = check_scalar("duration", duration, lower=0.0, strict=True, unit="s")
    rtol = check_scalar("rtol", rtol, lower=1e-14, strict=False)
    atol = check_scalar("atol", atol, lower=0.0, strict=True)
    qb = check_scalar("q_bound", q_bound, lower=0.0, strict=True, unit="rad")
    qdb = check_scalar("qd_bound", qd_bound, lower=0.0, strict=True, unit="rad/s")
    cp = plant if controller_plant is None else _check_plant("controller_plant", controller_plant, n)
    if backend not in BACKENDS:
        raise ValueError(f"backend must be one of {list(BACKENDS)}, got {backend!r}")
    if progress is not None and not callable(progress):
        raise ValueError(f"progress must be a callable(fraction) or None, got {progress!r}")
    if x0 is None:
        x0 = trajectory.initial_state()
    else:
        x0 = as_vector("x0", x0, 2 * n)
    if check_joint_limits:
        plant.arm.check_within_limits(x0[:n], "x0[:n] (initial q)")
        check_limits(trajectory, plant.joint_limits, until=T)
    return plant, n, T, x0.copy(), rtol, atol, qb, qdb, cp


# =========================================================================== kernel bundles
# the builders of dfl.simulate.bundles and dfl.simulate.runs under the names the tests use
_controller_bundle = _bundles.controller_model
_plant_bundle = _bundles.plant_bundle
_scratch = _bundles.scratch
_post_process = post_process
_diverged = diverged


def _backend(name: str):
    """The backend module called ``name`` (one of :data:`BACKENDS`), imported on first use.

    Each module is named by a literal, so the import graph (``tests/test_layers.py``) sees it.
    """
    import importlib

    if name == "compiled":
        return importlib.import_module(".backend_compiled", __package__)
    if name == "reference":
        return importlib.import_module(".backend_reference", __package__)
    raise ValueError(f"backend must be one of {list(BACKENDS)}, got {name!r}")


# =========================================================================== continuous
def simulate_continuous(plant: Plant, gains, trajectory: Trajectory, duration: float, *, x0=None,
                        rtol: float = DEFAULT_RTOL, atol: float = DEFAULT_ATOL, controller_plant: Plant | None = None,
                        saturate: bool = False, output_dt: float = 1e-3, backend: str = "compiled",
                        progress=None, check_joint_limits: bool = True, q_bound: float = DEFAULT_Q_BOUND,
                        qd_bound: float = DEFAULT_QD_BOUND) -> SimulationResult:
    """Simulate the continuous computed-torque loop.

    ``v = qdd_d + Kd (qd_d - qd) + Kp (q_d - q)``, ``u = D_c(q) v + h_c(q, qd)``,
    ``V = R_c km_c^-1 r_c u`` with the controller's model ``c`` (exact state
    feedback), optionally clipped to the plant's ``+-V_max``.

    Parameters
    ----------
    plant : Plant
        The simulated plant (Coulomb friction, if it has any, acts here only). With an
        armature inductance (``plant.motors.L > 0``, compiled backend only) the currents are
        states (:func:`dfl.simulate.electric.continuous_run_electric`; initial currents the
        steady ones of the law's first voltage; ``metadata["current_A"]``).
    gains : dfl.design.OuterLoopGains
        ``Kp`` (1/s^2), ``Kd`` (1/s), n joints.
    trajectory : Trajectory
        Desired motion, n joints.
    duration : float
        Simulated time, s, > 0.
    x0 : array_like, shape (2n,), optional
        Initial ``(q, qd)``, rad and rad/s; default ``(q_d(0), qd_d(0))``.
    rtol, atol : float
        Integrator tolerances (per component; defaults 1e-10, 1e-12).
    controller_plant : Plant, optional
        The controller's model; default ``plant`` (exact model).
    saturate : bool
        Clip ``V`` to ``+-V_max`` of the plant's motors (default False; ``saturated``
        then flags where the command exceeds the limit).
    output_dt : float
        Output grid spacing, s (the grid also contains ``duration``).
    backend : {"compiled", "reference"}
    progress : callable(fraction), optional
        Called with the completed fraction in (0, 1] during the run.
    check_joint_limits : bool
        Refuse (ValueError) a trajectory or ``x0`` outside the plant's joint limits.
    q_bound, qd_bound : float
        Divergence bounds on ``|q|`` (rad) and ``|qd|`` (rad/s).

    Returns
    -------
    SimulationResult
        ``kind = "continuous"``.

    Raises
    ------
    ValueError
        Bad input, before any work.
    SimulationDiverged
        If the state blows up.
    """
    plant, n, T, x0, rtol, atol, qb, qdb, cp = _check_common(
        plant, trajectory, duration, x0, rtol, atol, controller_plant, backend, progress, q_bound, qd_bound,
        check_joint_limits)
    if plant.motors.has_inductance and backend != "compiled":
        raise ValueError("plant: the motors have an armature inductance (motors.L > 0); the continuous loop "
                         "carries the currents with the compiled backend only (backend='compiled')")
    from ..design.gains import OuterLoopGains

    if not isinstance(gains, OuterLoopGains):
        raise ValueError(f"gains must be a dfl.design.OuterLoopGains, got {type(gains).__name__}")
    if gains.n_joints != n:
        raise ValueError(f"gains has {gains.n_joints} joints but the plant has {n}")
    dt = check_scalar("output_dt", output_dt, lower=0.0, strict=True, unit="s")
    if not isinstance(saturate, (bool, np.bool_)):
        raise ValueError(f"saturate must be True or False, got {saturate!r}")
    n_pts = max(2, int(round(T / dt)) + 1)
    t_out = np.linspace(0.0, T, n_pts)
    Kp = np.array(gains.Kp, dtype=float)
    Kd = np.array(gains.Kd, dtype=float)
    meta = {"plant": plant.name, "controller_model": cp.name, "model_mismatch": cp is not plant,
            "saturate": bool(saturate), "rtol": rtol, "atol": atol, "backend": backend,
            "output_dt_s": dt, "x0": x0.tolist(), "Kp": Kp.tolist(), "Kd": Kd.tolist()}
    run = ContinuousRun(plant=plant, gains=gains, trajectory=trajectory, duration=T, x0=x0, controller_plant=cp,
                        saturate=bool(saturate), rtol=rtol, atol=atol, q_bound=qb, qd_bound=qdb, progress=progress,
                        t_out=t_out, V_max=np.array(plant.motors.V_max, dtype=float), Kp=Kp, Kd=Kd, meta=meta)
    return _backend(backend).run_continuous(run)


# =========================================================================== digital
def simulate_digital(plant: Plant, controller, gains, trajectory: Trajectory, duration: float, *,
                     delay_samples: int = 0, encoder_counts=None, velocity: str = "sampled",
                     controller_plant: Plant | None = None, saturate: bool = True, x0=None,
                     output: str = "samples", points_per_interval: int = 10, rtol: float = DEFAULT_RTOL,
                     atol: float = DEFAULT_ATOL, backend: str = "compiled", progress=None,
                     check_joint_limits: bool = True, q_bound: float = DEFAULT_Q_BOUND,
                     qd_bound: float = DEFAULT_QD_BOUND, integrator: str = "exponential",
                     record_acceleration: bool = True) -> SimulationResult:
    """Simulate the digital computed-torque loop (sampler, ``D(z)``, ZOH, plant).

    At each ``t_k = k Ts`` (``Ts = controller.Ts``, ``k = 0 .. K-1``,
    ``K = ceil(duration / Ts)``):

    1. ``q_k`` = encoder reading of the plant's position (see ``encoder_counts``);
       ``qd_k`` = the sampled velocity or the backward difference ``(q_k - q_{k-1})/Ts``.
    2. ``e_k = q_d(t_k) - q_k``; ``w_k = (D(z) e)_k`` by the difference equation
       (direct form, past values zero before ``k = 0``); ``v_k = qdd_d(t_k) + w_k``.
    3. ``u_k = D_c(q_k) v_k + h_c(q_k, qd_k)`` (controller's model ``c``),
       ``V_k = sat(R_c km_c^-1 r_c u_k, +-V_max)`` (plant amplifier's ``V_max``).
    4. ``V_k`` is applied (zero-order hold) on ``[t_{k+d}, t_{k+d+1})``, ``d = delay_samples``.
       Before the first delayed command arrives the amplifier holds the command of the
       law with zero error at ``x0`` (``u = D_c(q0) qdd_d(0) + h_c(q0, qd0)``: the loop was
       running and holding the initial state).
    5. The plant is integrated from ``t_k`` to ``t_{k+1}`` with that constant voltage
       (integration restarted at every sample instant).

    Parameters
    ----------
    plant : Plant
        Simulated plant (its Coulomb friction, if any, is unknown to the controller).
    controller : dfl.design.DiscreteController
        ``D(z)`` per joint (``num``, ``den``) and ``Ts`` (s).
    gains : dfl.design.OuterLoopGains or None
        The continuous gains the controller was designed from (recorded in the
        metadata; the compensator ``D(z)`` replaces ``Kd e' + Kp e``).
    trajectory : Trajectory
    duration : float
        Simulated time, s, > 0.
    delay_samples : int
        Computation delay ``d >= 0`` in samples.
    encoder_counts : float or array_like, shape (n,), optional
        Counts per *motor* revolution: the controller reads
        ``Delta floor(q / Delta)`` with the joint resolution ``Delta = 2 pi r / counts``
        (plant's gear reduction ``r``). None: exact positions.
    velocity : {"sampled", "backward_difference"}
        Velocity used in ``h(q, qd)``: the true sampled velocity (ideal tachometer)
        or the backward difference of the measured positions (at ``k = 0`` the
        initial velocity ``qd0`` is used).
    controller_plant : Plant, optional
        Controller's model (mismatch studies); default ``plant``.
    saturate : bool
        Clip commands to ``+-V_max`` (default True). False lets an unstable design
        diverge instead of limit-cycling at the voltage limits.
    x0 : array_like, shape (2n,), optional
        Initial ``(q, qd)``; default ``(q_d(0), qd_d(0))``.
    output : {"samples", "dense"}
        ``"samples"``: output points at the sample instants (and ``duration``);
        ``"dense"``: ``points_per_interval`` equally spaced points per interval
        (first one at ``t_k``) and ``duration``.
    points_per_interval : int
        >= 1, used with ``output="dense"``.
    rtol, atol : float
        Integrator tolerances (defaults 1e-10, 1e-12).
    backend : {"compiled", "reference"}
    progress : callable(fraction), optional
    check_joint_limits : bool
        Refuse a trajectory or ``x0`` outside the plant's joint limits.
    q_bound, qd_bound : float
        Divergence bounds, rad and rad/s.
    integrator : {"exponential", "dop853"}
        Compiled backend only (motors without inductance). ``"dop853"``: Dormand-Prince 8(5,3) as in scipy.
        ``"exponential"`` (default): the same embedded pair and step control applied
        after taking the motors' linear velocity damping ``-D(q)^-1 Dm`` out exactly
        (an exponential, Lawson-type Runge-Kutta method; see ``docs/simulation.md``):
        same tolerances and error norm, about one step per 10 ms sample interval on the
        PUMA 560 instead of two, and smaller errors.
    record_acceleration : bool
        Record the plant's acceleration ``qdd`` at every output point (default). False:
        ``qdd`` is NaN at the output points inside the sample intervals (``output="dense"``;
        recorded at the sample instants and ``duration``, where it is free), and so are
        ``tau_l`` there and ``summary().max_abs_load_torque_Nm``; ``metadata
        ["record_acceleration"]`` says which. q, qd, V, the status and the integrator's
        steps are the same to the last bit; the compiled backend then saves one
        right-hand-side evaluation per such point (the PUMA 560 study, 10 s, 10 points
        per interval: 15,176 evaluations instead of 24,176).

    Returns
    -------
    SimulationResult
        ``kind = "digital"``, with the per-sample arrays. With an armature inductance
        (``plant.motors.L > 0``) the currents are states (``metadata["current_A"]``): the
        compiled backend runs :func:`dfl.simulate.electric.digital_run_electric`, the
        reference backend :func:`dfl.simulate.sampled.simulate_sampled` (the same run to round-off).

    Raises
    ------
    ValueError
        Bad input (before any work).
    SimulationDiverged
        If the state blows up; ``.partial_result`` holds the run up to then.
    """
    run = _digital_run(plant, controller, gains, trajectory, duration, delay_samples=delay_samples,
                       encoder_counts=encoder_counts, velocity=velocity, controller_plant=controller_plant,
                       saturate=saturate, x0=x0, output=output, points_per_interval=points_per_interval, rtol=rtol,
                       atol=atol, backend=backend, progress=progress, check_joint_limits=check_joint_limits,
                       q_bound=q_bound, qd_bound=qd_bound, integrator=integrator,
                       record_acceleration=record_acceleration)
    return _backend(backend).run_digital(run)


def simulate_digital_horizons(plant: Plant, controller, gains, trajectory: Trajectory, durations, **options) -> tuple:
    """:func:`simulate_digital` at several durations from one run to the longest.

    Parameters
    ----------
    plant, controller, gains, trajectory
        As for :func:`simulate_digital`.
    durations : sequence of float
        Simulated times, s (> 0, any order).
    **options
        The keyword arguments of :func:`simulate_digital` (``progress`` reports the
        longest run).

    Returns
    -------
    tuple
        Per duration, in the order given: the :class:`SimulationResult` that
        ``simulate_digital(..., duration, **options)`` returns, or the
        :class:`SimulationDiverged` it raises, to the last bit (its wall time apart). A
        duration that ends on a sample instant is read off the longest run (the compiled
        backend without inductance: the first samples of a run are those of the shorter
        run, see :func:`dfl.simulate.kernels.digital_run`); any other is run on its own.

    Raises
    ------
    ValueError
        Bad input (before any work).
    """
    durations = [check_scalar("durations[]", T, lower=0.0, strict=True, unit="s") for T in durations]
    if not durations:
        raise ValueError("durations must not be empty")
    runs = [_digital_run(plant, controller, gains, trajectory, T, **options) for T in durations]
    longest = max(range(len(runs)), key=lambda i: runs[i].duration)
    shared = [i for i, r in enumerate(runs)
              if i == longest or (r.K * r.Ts == r.duration and r.duration <= runs[longest].duration)]
    backend = options.get("backend", "compiled")
    outcomes: list = [None] * len(runs)
    if backend == "compiled" and not plant.motors.has_inductance and len(shared) > 1:
        from .backend_compiled import run_digital_horizons

        order = sorted(shared, key=lambda i: runs[i].duration)
        for i, outcome in zip(order, run_digital_horizons(runs[longest], [runs[i] for i in order])):
            outcomes[i] = outcome
    for i, run in enumerate(runs):
        if outcomes[i] is None:
            try:
                outcomes[i] = _backend(backend).run_digital(run)
            except SimulationDiverged as exc:
                outcomes[i] = exc
    return tuple(outcomes)


def _digital_run(plant: Plant, controller, gains, trajectory: Trajectory, duration: float, *,
                 delay_samples: int = 0, encoder_counts=None, velocity: str = "sampled",
                 controller_plant: Plant | None = None, saturate: bool = True, x0=None,
                 output: str = "samples", points_per_interval: int = 10, rtol: float = DEFAULT_RTOL,
                 atol: float = DEFAULT_ATOL, backend: str = "compiled", progress=None,
                 check_joint_limits: bool = True, q_bound: float = DEFAULT_Q_BOUND,
                 qd_bound: float = DEFAULT_QD_BOUND, integrator: str = "exponential",
                 record_acceleration: bool = True) -> DigitalRun:
    """The checked :class:`DigitalRun` of :func:`simulate_digital`'s arguments (ValueError if bad)."""
    plant, n, T, x0, rtol, atol, qb, qdb, cp = _check_common(
        plant, trajectory, duration, x0, rtol, atol, controller_plant, backend, progress, q_bound, qd_bound,
        check_joint_limits)
    from ..design.discretize import DiscreteController
    from ..design.gains import OuterLoopGains

    if not isinstance(controller, DiscreteController):
        raise ValueError(f"controller must be a dfl.design.DiscreteController (from discretize_pd), "
                         f"got {type(controller).__name__}")
    if controller.n_joints != n:
        raise ValueError(f"controller has {controller.n_joints} joints but the plant has {n}")
    if gains is not None:
        if not isinstance(gains, OuterLoopGains):
            raise ValueError(f"gains must be a dfl.design.OuterLoopGains or None, got {type(gains).__name__}")
        if gains.n_joints != n:
            raise ValueError(f"gains has {gains.n_joints} joints but the plant has {n}")
    Ts = check_scalar("Ts (controller.Ts)", controller.Ts, lower=0.0, strict=True, unit="s")
    if isinstance(delay_samples, bool) or not isinstance(delay_samples, Integral) or delay_samples < 0:
        raise ValueError(f"delay_samples must be an integer >= 0, got {delay_samples!r}")
    d = int(delay_samples)
    if velocity not in VELOCITY_ESTIMATES:
        raise ValueError(f"velocity must be one of {list(VELOCITY_ESTIMATES)}, got {velocity!r}")
    if output not in OUTPUT_MODES:
        raise ValueError(f"output must be one of {list(OUTPUT_MODES)}, got {output!r}")
    if (isinstance(points_per_interval, bool) or not isinstance(points_per_interval, Integral)
            or points_per_interval < 1):
        raise ValueError(f"points_per_interval must be an integer >= 1, got {points_per_interval!r}")
    if not isinstance(saturate, (bool, np.bool_)):
        raise ValueError(f"saturate must be True or False, got {saturate!r}")
    if integrator not in INTEGRATORS:
        raise ValueError(f"integrator must be one of {list(INTEGRATORS)}, got {integrator!r}")
    if not isinstance(record_acceleration, (bool, np.bool_)):
        raise ValueError(f"record_acceleration must be True or False, got {record_acceleration!r}")
    qres = None if encoder_counts is None else encoder_resolution(plant.motors.r, encoder_counts)
    N = int(points_per_interval) if output == "dense" else 1
    K = max(1, int(math.ceil(T / Ts - 1e-9)))
    t_samples = np.arange(K) * Ts
    q_d, qd_d, qdd_d = trajectory.evaluate(t_samples)
    Vmax = np.array(plant.motors.V_max, dtype=float)
    law = DigitalComputedTorqueLaw(controller=controller, model=cp, V_max=Vmax if saturate else None,
                                   V_max_flag=Vmax, delay_samples=d, quantization=qres, velocity=velocity)
    V_hold, sat_hold = law.hold_voltage(x0[:n], x0[n:], qdd_d[0])
    meta = {"plant": plant.name, "controller_model": cp.name, "model_mismatch": cp is not plant,
            "velocity": velocity, "encoder_counts": None if encoder_counts is None else np.broadcast_to(
                np.asarray(encoder_counts, float), (n,)).tolist(),
            "encoder_resolution_rad": None if qres is None else qres.tolist(), "saturate": bool(saturate),
            "rtol": rtol, "atol": atol, "backend": backend, "output": output, "points_per_interval": N,
            "record_acceleration": bool(record_acceleration),
            "integrator": (f"{integrator} (numba)" if backend == "compiled" else "scipy solve_ivp DOP853"),
            "n_samples": K, "x0": x0.tolist(), "V_hold_V": V_hold.tolist(),
            "controller_num": controller.num.tolist(), "controller_den": controller.den.tolist(),
            "Kp": None if gains is None else np.asarray(gains.Kp).tolist(),
            "Kd": None if gains is None else np.asarray(gains.Kd).tolist()}
    run = DigitalRun(plant=plant, controller=controller, controller_plant=cp, gains=gains, trajectory=trajectory,
                     duration=T, x0=x0, delay_samples=d, encoder_counts=encoder_counts, quantization=qres,
                     velocity=velocity, saturate=bool(saturate), output=output, N=N, rtol=rtol, atol=atol,
                     q_bound=qb, qd_bound=qdb, integrator=integrator, progress=progress, K=K, t_samples=t_samples,
                     q_d=q_d, qd_d=qd_d, qdd_d=qdd_d, V_max=Vmax, law=law, V_hold=V_hold, sat_hold=sat_hold,
                     meta=meta, record_acceleration=bool(record_acceleration))
    return run
