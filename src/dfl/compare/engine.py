"""The speed sweep of ``dfl compare``: every controller on the study's motion at every move time.

Each (controller x move time) is an independent :class:`CompareJob`: plain, picklable data
(the study as its validated schema, the controller's name, the move time, the options),
run by :func:`run_job` into a :class:`JobResult` (plain data too). :func:`run_compare`
maps :func:`run_job` over the grid with any ``map``-like callable (the built-in ``map`` by
default), so the grid can move onto a parallel sweep engine (each job is one grid point)
without change; it does not run on ``dfl.sweep`` (see ``docs/compare.md``).

Controllers (:data:`CONTROLLERS`)
---------------------------------
``pid``, ``pid_gravity``, ``pid_ff``
    Independent-joint PID on the voltage (:mod:`dfl.control.pid`), gains from the model at
    the nominal pose (the middle of the motion), with no / gravity / gravity + velocity +
    acceleration feed-forward.
``fl_continuous``
    The continuous feedback-linearizing (computed-torque) law (motors with ``L = 0`` only).
``fl_<method>`` (``tustin``, ``prewarp``, ``backward``, ``filtered_tustin``)
    The digital feedback-linearizing law: digital computed torque with the study's model as
    the controller's model, ``D(z)`` by that method (the paper's loop).

Every run uses the study's ``[simulation]`` options: model mismatch (the true plant vs the
controller's model), computation delay, encoder quantization, velocity source (the feedback-
linearizing laws' ``h(q, qd)``; the PID differentiates the error and reads no velocity), saturation;
and ``trajectory.check_limits`` (false: a motion outside the joint limits is not refused).
With ``motors.L > 0`` every digital run integrates the armature currents
(:func:`dfl.simulate.sampled.simulate_sampled`).
"""

from __future__ import annotations

import functools
import json
import math
import time as _time
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:  # annotations only: the simulation layer is imported where it is used
    from ..simulate.trajectories import PiecewisePolynomialTrajectory

__all__ = ["CONTROLLERS", "DEFAULT_CONTROLLERS", "CompareJob", "JobResult", "CompareSpec", "make_jobs",
           "run_job", "run_compare", "velocity_limits", "default_move_times", "scaled_trajectory",
           "check_compare_inputs", "required_voltage_at", "SETTLE_S"]

from .controllers import CONTROLLERS, DEFAULT_CONTROLLERS
#: Minimum hold time after the move, s (the verdict looks at the last second).
SETTLE_S = 1.0
#: Number of default move times.
N_DEFAULT_MOVE_TIMES = 5


# --------------------------------------------------------------------------- limits and trajectories
def velocity_limits(motors) -> np.ndarray:
    """Joint velocity limits, rad/s, shape (n,): each motor's no-load speed ``V_max r / kb``.

    At that speed the back-EMF equals the amplifier's voltage limit: no torque is left, so no
    controller can move the joint faster (``inf`` for ``kb = 0``).
    """
    return motors.no_load_speed


def _base_motion(study) -> tuple[PiecewisePolynomialTrajectory, float]:
    """The study's trajectory and the length of its motion (s) that the move time scales."""
    tv = study.trajectory_values
    kind = tv["kind"]
    traj = study.trajectory()
    if kind == "quintic":
        return traj, float(tv["move_time_s"])
    if kind == "sinusoid":
        raise ValueError("trajectory.kind: dfl compare needs a motion with a move time (kind quintic, via_points "
                         "or csv); a sinusoid has none")
    return traj, float(traj.breaks[-1])


def scaled_trajectory(study, move_time: float):
    """The study's motion played in ``move_time`` (s): a quintic of that move time, or the
    via-point / CSV trajectory time-scaled (``q(t) = q_study(t T_study / move_time)``)."""
    from ..simulate import trajectories as tr

    traj, T0 = _base_motion(study)
    tv = study.trajectory_values
    if tv["kind"] == "quintic":
        return tr.quintic(tv["q_start_rad"], tv["q_end_rad"], move_time)
    s = move_time / T0
    powers = s ** np.arange(traj.coefs.shape[1])
    return tr.PiecewisePolynomialTrajectory(breaks=np.asarray(traj.breaks) * s,
                                            coefs=np.asarray(traj.coefs) / powers[None, :, None])


def _peak_speeds(traj, move_time: float) -> np.ndarray:
    t = np.linspace(0.0, move_time, 4001)
    _, qd, _ = traj.evaluate(t)
    return np.abs(qd).max(axis=0)


def default_move_times(study) -> list[float]:
    """:data:`N_DEFAULT_MOVE_TIMES` move times, geometric from twice the study's move time down
    to 5 % above the shortest one the velocity limits allow, s (longest first)."""
    _, T0 = _base_motion(study)
    lim = velocity_limits(study.plant().motors)
    ratio = float(np.max(_peak_speeds(scaled_trajectory(study, T0), T0) / lim))
    T_min = 1.05 * T0 * ratio
    T_max = max(2.0 * T0, 1.5 * T_min)
    return [float(f"{x:.4g}") for x in np.geomspace(T_max, T_min, N_DEFAULT_MOVE_TIMES)]


# --------------------------------------------------------------------------- jobs
@dataclass(frozen=True)
class CompareJob:
    """One grid point: a controller at a move time (plain, picklable data).

    Attributes
    ----------
    study_schema : str
        The validated study as JSON (``Study.schema.model_dump_json(exclude_unset=True)``).
    base_dir : str
        The study's folder (relative paths in it resolve against it).
    controller : str
        A key of :data:`CONTROLLERS`.
    move_time_s : float
        s, > 0.
    compensate_inductance : bool
        First-order inductance compensation (``L > 0`` only).
    """

    study_schema: str
    base_dir: str
    controller: str
    move_time_s: float
    compensate_inductance: bool = False


@dataclass
class JobResult:
    """What one run gives (plain data; arrays of shape (n,) unless noted).

    Attributes
    ----------
    controller, move_time_s
        The grid point.
    duration_s : float
        Simulated time (move + hold), s.
    peak_speed_rad_s : ndarray
        Peak desired joint speed ``max |qd_d|``, rad/s.
    max_error_rad, rms_error_rad : ndarray
        rad.
    peak_voltage_V : ndarray
        ``max |V|``, V.
    saturated_fraction : ndarray
        Fraction of the controller samples that saturated (continuous: of the output points).
    peak_current_A : ndarray or None
        ``max |i|``, A (digital runs).
    verdict, verdict_reason : str
        :func:`dfl.simulate.verdict.classify_run` (or ``classify_failure``).
    spectral_radius : float or None
        Spectral radius of the loop on the electrically driven arm linearized at the hold
        pose (digital FL: :func:`~dfl.design.drive_loop.spectral_radius_inductance`, the law
        cancelling with the study's model, not the mismatched plant; PID:
        :func:`~dfl.design.drive_loop.pid_loop_matrix`); None for the continuous law and for a
        run with ``compensate_inductance`` on motors with ``L > 0`` (neither analysis models the
        compensation's term).
    gains : dict
        The controller's gains (the PID's with their design).
    required_voltage : dict or None
        The armature voltage that makes the simulated (true) plant follow the motion of this move
        time exactly (:func:`required_voltage_at`): ``peak_V``, ``peak_time_s``, ``V_max_V``,
        ``peak_fraction`` (per joint), ``exceeds_V_max``, ``inductive``, ``points``; the same for
        every controller at one move time. None: not computed (a result built by hand).
    t_s : ndarray, shape (k,)
    error_rad, voltage_V : ndarray, shape (k, n)
        Time series at the output points.
    wall_time_s : float
    """

    controller: str
    move_time_s: float
    duration_s: float
    peak_speed_rad_s: np.ndarray
    max_error_rad: np.ndarray
    rms_error_rad: np.ndarray
    peak_voltage_V: np.ndarray
    saturated_fraction: np.ndarray
    peak_current_A: np.ndarray | None
    verdict: str
    verdict_reason: str
    spectral_radius: float | None
    gains: dict = field(default_factory=dict)
    required_voltage: dict | None = None
    t_s: np.ndarray | None = None
    error_rad: np.ndarray | None = None
    voltage_V: np.ndarray | None = None
    wall_time_s: float = 0.0

    def to_dict(self, series: bool = False) -> dict:
        """JSON-ready dict (the time series only with ``series``)."""
        def lst(a):
            return None if a is None else np.asarray(a).tolist()
        out = {"controller": self.controller, "move_time_s": self.move_time_s, "duration_s": self.duration_s,
               "peak_speed_rad_s": lst(self.peak_speed_rad_s), "max_error_rad": lst(self.max_error_rad),
               "rms_error_rad": lst(self.rms_error_rad), "peak_voltage_V": lst(self.peak_voltage_V),
               "saturated_fraction": lst(self.saturated_fraction), "peak_current_A": lst(self.peak_current_A),
               "verdict": self.verdict, "verdict_reason": self.verdict_reason,
               "spectral_radius": self.spectral_radius, "gains": self.gains,
               "required_voltage": self.required_voltage, "wall_time_s": self.wall_time_s}
        if series:
            out.update(t_s=lst(self.t_s), error_rad=lst(self.error_rad), voltage_V=lst(self.voltage_V))
        return out


@functools.lru_cache(maxsize=4)
def _study_from(schema_json: str, base_dir: str):
    from ..study import Study, _validate_schema

    return Study(_validate_schema(json.loads(schema_json)), __import__("pathlib").Path(base_dir), "<compare job>")


def _run_length(study, move_time: float) -> float:
    """Simulated time of a run at ``move_time``: the move and a hold of at least :data:`SETTLE_S`, s."""
    _, T0 = _base_motion(study)
    return move_time + max(SETTLE_S, study.simulation_options().duration_s - T0)


@functools.lru_cache(maxsize=16)
def _required_voltage_cached(schema_json: str, base_dir: str, move_time: float):
    """:func:`required_voltage_at` once per study and move time in a process (the same for every controller)."""
    return required_voltage_at(_study_from(schema_json, base_dir), move_time)


def required_voltage_at(study, move_time: float):
    """The voltage that makes the study's simulated plant follow its motion at ``move_time`` exactly.

    :func:`dfl.simulate.required.required_voltage` of the true plant
    (:meth:`Study.simulation_plants`: with the study's mismatch, payload and Coulomb friction),
    the :func:`scaled_trajectory` and the run's simulated time (move and hold).

    Parameters
    ----------
    study : dfl.study.Study
    move_time : float
        s, > 0.

    Returns
    -------
    dfl.simulate.required.RequiredVoltage
    """
    from ..simulate.required import required_voltage

    plant, _ = study.simulation_plants()
    return required_voltage(plant, scaled_trajectory(study, move_time), _run_length(study, move_time))


def _pid_law(name, model, gains, q_nom, Ts, opts, qres):
    from ..control.pid import DigitalPIDLaw, pid_gains_from_model

    g = pid_gains_from_model(model, gains, q_nom)
    ff = {"pid": (False, False, False), "pid_gravity": (True, False, False), "pid_ff": (True, True, True)}[name]
    V_max = np.asarray(model.motors.V_max)
    # the anti-windup clamps while the amplifier saturates: with simulation.saturate = false it never does
    law = DigitalPIDLaw(gains=g, Ts=Ts, model=model, V_max=V_max if opts.saturate else None, V_max_flag=V_max,
                        gravity_ff=ff[0], velocity_ff=ff[1], acceleration_ff=ff[2], nominal_pose=q_nom,
                        quantization=qres, velocity=opts.velocity)
    return law, g


def run_job(job: CompareJob) -> JobResult:
    """Run one grid point (see the module docstring); never raises on a diverging run.

    A run that diverges gets the verdict ``diverged`` and the metrics of its partial result.
    """
    from ..control.laws import DigitalComputedTorqueLaw, encoder_resolution
    from ..design.discretize import discretize_pd
    from ..design.drive_loop import pid_loop_matrix, spectral_radius_inductance
    from ..simulate import simulate_continuous, simulate_digital
    from ..simulate.results import SimulationDiverged
    from ..simulate.sampled import simulate_sampled
    from ..simulate.verdict import classify_failure, classify_run

    wall0 = _time.perf_counter()
    study = _study_from(job.study_schema, job.base_dir)
    opts = study.simulation_options()
    gains = study.gains()
    plant, model = study.simulation_plants(opts)
    traj = scaled_trajectory(study, job.move_time_s)
    duration = _run_length(study, job.move_time_s)
    q_start = traj.evaluate(np.array([0.0]))[0][0]
    q_end = traj.evaluate(np.array([traj.duration]))[0][0]
    q_nom = 0.5 * (q_start + q_end)
    qres = None if opts.encoder_counts is None else encoder_resolution(plant.motors.r, np.array(opts.encoder_counts))
    electric = plant.motors.has_inductance
    limits = study.check_joint_limits          # trajectory.check_limits = false: no refusal outside the limits
    name = job.controller
    rho = None
    gains_out: dict = {"Kp_FL_per_s2": np.asarray(gains.Kp).tolist(), "Kd_FL_per_s": np.asarray(gains.Kd).tolist()}
    try:
        if name == "fl_continuous":
            run = simulate_continuous(plant, gains, traj, duration, controller_plant=model,
                                      check_joint_limits=limits, **opts.continuous_kwargs())
        elif name.startswith("fl_"):
            kw = dict(opts.discretize_kwargs())
            kw["method"] = name[3:]
            if kw["method"] != "prewarp":
                kw.pop("prewarp", None)
            kw.pop("derivative_filter_tau", None)
            if kw["method"] == "filtered_tustin" and study.design_values.get("derivative_filter_tau_s") is not None:
                kw["derivative_filter_tau"] = study.design_values["derivative_filter_tau_s"]
            if kw["method"] == "prewarp" and "prewarp" not in kw:
                kw["prewarp"] = study.design_values["prewarp_rad_s"]
            ctrl = discretize_pd(gains, **kw)
            rho = spectral_radius_inductance(ctrl, plant, q_end, delay_samples=opts.delay_samples,
                                             velocity=opts.velocity, controller_plant=model)
            if electric:
                law = DigitalComputedTorqueLaw(controller=ctrl, model=model, quantization=qres, velocity=opts.velocity)
                run = simulate_sampled(plant, law, traj, duration, saturate=opts.saturate,
                                       delay_samples=opts.delay_samples, check_joint_limits=limits,
                                       compensate_inductance=job.compensate_inductance, controller_name=name)
            else:
                run = simulate_digital(plant, ctrl, gains, traj, duration, controller_plant=model,
                                       check_joint_limits=limits, **opts.digital_kwargs())
        else:
            law, pg = _pid_law(name, model, gains, q_nom, opts.Ts_s, opts, qres)
            gains_out = pg.to_dict()
            rho = float(np.max(np.abs(np.linalg.eigvals(
                pid_loop_matrix(pg, opts.Ts_s, plant, q_end, delay_samples=opts.delay_samples)))))
            run = simulate_sampled(plant, law, traj, duration, saturate=opts.saturate,
                                   delay_samples=opts.delay_samples, compensate_inductance=job.compensate_inductance,
                                   check_joint_limits=limits, controller_name=name)
        if job.compensate_inductance and electric:
            rho = None   # the drive-loop analyses do not model the compensation: no radius to cross-check
        verdict = classify_run(run, spectral_radius=rho)
    except SimulationDiverged as exc:
        if exc.partial_result is None:   # nothing to measure: report the divergence itself
            raise
        run = exc.partial_result
        verdict = classify_failure(exc, spectral_radius=rho)
    summ = run.summary()
    cur = run.metadata.get("current_A")
    if cur is None and run.kind == "digital":
        cur = plant.motors.current(run.V, run.qd)
    peak_cur = None if cur is None or not len(cur) else np.abs(np.asarray(cur)).max(axis=0)
    return JobResult(controller=name, move_time_s=float(job.move_time_s), duration_s=float(duration),
                     peak_speed_rad_s=_peak_speeds(traj, job.move_time_s), max_error_rad=summ.max_abs_error_rad,
                     rms_error_rad=summ.rms_error_rad, peak_voltage_V=summ.max_abs_voltage_V,
                     saturated_fraction=summ.saturated_fraction, peak_current_A=peak_cur, verdict=verdict.verdict,
                     verdict_reason=verdict.reason, spectral_radius=rho, gains=gains_out,
                     required_voltage=_required_voltage_cached(job.study_schema, job.base_dir,
                                                               float(job.move_time_s)).to_dict(),
                     t_s=np.array(run.t),
                     error_rad=np.array(run.error), voltage_V=np.array(run.V),
                     wall_time_s=_time.perf_counter() - wall0)


# --------------------------------------------------------------------------- the sweep
@dataclass(frozen=True)
class CompareSpec:
    """The validated inputs of a comparison.

    Attributes
    ----------
    controllers : tuple of str
    move_times_s : tuple of float
        Longest first, s.
    compensate_inductance : bool
    velocity_limits_rad_s : tuple of float
        Per joint (:func:`velocity_limits`).
    """

    controllers: tuple
    move_times_s: tuple
    compensate_inductance: bool
    velocity_limits_rad_s: tuple


def check_compare_inputs(study, controllers=None, move_times=None, *, compensate_inductance: bool = False,
                         controllers_name: str = "--controllers", move_times_name: str = "--move-times") -> CompareSpec:
    """Check every input before any work; raise :class:`ValueError` naming the option.

    Parameters
    ----------
    study : dfl.study.Study
    controllers : sequence of str, optional
        Keys of :data:`CONTROLLERS` (default :data:`DEFAULT_CONTROLLERS`).
    move_times : sequence of float, optional
        s, each > 0 and slow enough for the velocity limits (default :func:`default_move_times`).
    compensate_inductance : bool
    controllers_name, move_times_name : str
        How the options are called in error messages.
    """
    _base_motion(study)                         # refuses a sinusoid
    ctrls = tuple(DEFAULT_CONTROLLERS if controllers is None else controllers)
    if not ctrls:
        raise ValueError(f"{controllers_name}: give at least one controller; allowed: {', '.join(CONTROLLERS)}")
    for c in ctrls:
        if c not in CONTROLLERS:
            import difflib
            guess = difflib.get_close_matches(c, list(CONTROLLERS), n=1)
            hint = f" (did you mean {guess[0]!r}?)" if guess else ""
            raise ValueError(f"{controllers_name}: unknown controller {c!r}{hint}; allowed: {', '.join(CONTROLLERS)}")
    if len(set(ctrls)) != len(ctrls):
        raise ValueError(f"{controllers_name}: a controller is listed twice: {', '.join(ctrls)}")
    plant = study.plant()
    if not isinstance(compensate_inductance, (bool, np.bool_)):
        raise ValueError(f"compensate_inductance must be True or False, got {compensate_inductance!r}")
    if compensate_inductance and not plant.motors.has_inductance:
        raise ValueError("--compensate-inductance needs motors.L > 0 in the study (with L = 0 there is nothing "
                         "to compensate)")
    if compensate_inductance and all(c == "fl_continuous" for c in ctrls):
        raise ValueError("--compensate-inductance: the correction acts on the digital controllers' held commands; "
                         f"{controllers_name} lists only fl_continuous, which it would leave unchanged")
    lim = velocity_limits(plant.motors)
    times = default_move_times(study) if move_times is None else list(move_times)
    if not times:
        raise ValueError(f"{move_times_name}: give at least one move time (s)")
    _, T0 = _base_motion(study)
    peak0 = _peak_speeds(scaled_trajectory(study, T0), T0)
    T_min = T0 * float(np.max(peak0 / lim))
    for T in times:
        if not (isinstance(T, (int, float, np.floating)) and math.isfinite(T) and T > 0):
            raise ValueError(f"{move_times_name}: every move time must be a number > 0 s, got {T!r}")
        peak = peak0 * T0 / T
        over = np.flatnonzero(peak > lim)
        if over.size:
            j = int(over[np.argmax(peak[over] / lim[over])])
            raise ValueError(f"{move_times_name}: a move time of {T:g} s makes joint {j + 1} reach "
                             f"{peak[j]:.4g} rad/s, beyond its velocity limit {lim[j]:.4g} rad/s (the motor's "
                             f"no-load speed V_max r / kb); the shortest move time allowed is {T_min:.4g} s")
    if len(set(times)) != len(times):
        raise ValueError(f"{move_times_name}: a move time is listed twice")
    return CompareSpec(controllers=ctrls, move_times_s=tuple(sorted((float(t) for t in times), reverse=True)),
                       compensate_inductance=bool(compensate_inductance),
                       velocity_limits_rad_s=tuple(float(x) for x in lim))


def make_jobs(study, spec: CompareSpec) -> list[CompareJob]:
    """One :class:`CompareJob` per controller and move time (controllers outer, longest move first)."""
    schema = study.schema.model_dump_json(exclude_unset=True)
    base = str(study.base_dir)
    return [CompareJob(schema, base, c, T, spec.compensate_inductance)
            for c in spec.controllers for T in spec.move_times_s]


def run_compare(study, spec: CompareSpec, *, mapper=None, progress=None, workers: int | None = 0) -> list[JobResult]:
    """Run every job of ``spec``; the results in job order (controller, then move time).

    By default on the sweep engine's workers (:func:`dfl.sweep.points.start_map`: ``workers``
    forked processes, 0 in this process, None one per core); with ``mapper``, by
    ``mapper(run_job, jobs)`` instead (for example a ``dask.distributed`` client's ``map``
    and ``gather``). The results do not depend on where the jobs ran. ``progress(fraction)``
    is called as jobs finish when given.
    """
    jobs = make_jobs(study, spec)
    if mapper is None:
        from ..sweep.points import start_map

        return start_map(run_job, jobs, workers=workers).result(progress)
    out = []
    for k, res in enumerate(mapper(run_job, jobs)):
        out.append(res)
        if progress is not None:
            progress((k + 1) / len(jobs))
    return out
