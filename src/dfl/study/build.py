"""The validated study and the library objects built from it: :class:`Study`.

:class:`Study` takes a validated :class:`~dfl.study.schema.StudySchema`, resolves the
robot (a built-in robot's own sections), validates the per-joint lists against the
number of joints, and checks what no single section can: the rules across sections
(``simulation.duration_s`` at least one sampling period, the prewarp rule for the
simulated method, encoder counts for quantization, a Coulomb table for the mismatch),
the files (URDF, trajectory CSV) and the joint limits along the trajectory. Then it
builds the library objects (arm, motors, plant, design spec, gains, trajectory,
simulation options), each once.
"""

from __future__ import annotations

import csv as _csv
import math
import typing
from functools import cached_property
from pathlib import Path
from typing import Any

import numpy as np

from ..models.builtin import arm_from_table
from ..models.motors import COULOMB_VELOCITY_BAND_RAD_S, motors_from_table
from .builtins import _builtin_schema, _validate_schema
from .checks import _all_numbers
from .errors import StudyError
from .options import _MOTOR_SCALES, SimulationOptions, method_fields
from .schema import MotorsSection, RobotSection, StudySchema, TrajectorySection, check_study_prewarp
from .summary import study_summary
from .sweep_check import check_sweep

if typing.TYPE_CHECKING:
    from ..models.arm import Arm

__all__ = ["Study"]


def _joint_array(value, n: int) -> np.ndarray:
    """A per-joint value (one number or n numbers) as a float array of shape (n,)."""
    return np.broadcast_to(np.asarray(value, dtype=float), (n,)).copy()


class Study:
    """A validated study: plain data plus builders for the library objects.

    Use :func:`~dfl.study.load.load_study` or :func:`~dfl.study.load.parse_study`;
    construction validates every section (including the joint limits along the
    trajectory and the contents of a trajectory CSV) and raises :class:`StudyError` on
    the first problem, so nothing runs on an invalid file. The library objects
    (:meth:`design_spec`, :meth:`gains`, :meth:`simulation_options`,
    :meth:`trajectory`, :meth:`arm`) are built once and kept.

    Attributes
    ----------
    schema : StudySchema
        The parsed file (pydantic model, frozen), its per-joint lists checked against ``n``.
    base_dir : Path
        Directory that relative paths (URDF, CSV) are resolved against.
    source : str
        Where the text came from (a path or ``"<string>"``).
    n : int
        Number of joints.
    """

    def __init__(self, schema: StudySchema, base_dir: Path, source: str = "<memory>"):
        self.base_dir = Path(base_dir)
        self.source = source
        self._arm: Arm | None = None
        self._names = (schema.robot.name, schema.study.name)  # the arm's name: the file's, else its robot's
        self._robot = self._resolve_robot(schema)
        self.n = self._count_joints()
        self.schema = _validate_schema(schema.model_dump(exclude_unset=True), n=self.n)
        self._check_across_sections()
        self._trajectory = None
        t = self.trajectory_section
        if t.kind == "csv" or (t.kind == "via_points" and t.continuity == "c2"):
            self.trajectory()  # a spline can overshoot between its samples: built and checked now

    def rebuilt(self, data: dict, *, check: bool = True) -> "Study":
        """A study of the same folder and source from other file data (validated as a file is).

        ``check``: also :meth:`check` it. Used for overrides (the command line, a sweep's values).
        """
        study = Study(_validate_schema(data), self.base_dir, self.source)
        return study.check() if check else study

    def with_changes(self, changes: dict, *, check: bool = False) -> "Study":
        """This study with some keys replaced, validated again as a file: ``{"design": {"Ts_s": 0.02}}``.

        ``changes`` is nested like the file; a section's table is merged into the study's.
        """
        data = self.schema.model_dump(exclude_unset=True)

        def merge(into: dict, new: dict) -> None:
            for key, value in new.items():
                if isinstance(value, dict) and isinstance(into.get(key), dict):
                    merge(into[key], value)
                else:
                    into[key] = value
        merge(data, changes)
        return self.rebuilt(data, check=check)

    # ------------------------------------------------------------------ robot
    def _resolve_robot(self, schema: StudySchema) -> RobotSection:
        robot = schema.robot
        if robot.builtin is not None:
            return _builtin_schema(robot.builtin).robot
        if robot.urdf is not None:
            from ..models.urdf import EXAMPLE_ROBOT_DATA_PREFIX, UrdfError, resolve_urdf_path
            try:
                path = resolve_urdf_path(robot.urdf, self.base_dir)
            except UrdfError as exc:
                raise StudyError("robot.urdf", str(exc)) from None
            if not path.is_file():
                where = ("the example-robot-data package" if robot.urdf.startswith(EXAMPLE_ROBOT_DATA_PREFIX)
                         else f"the study file's folder {self.base_dir}")
                raise StudyError("robot.urdf", f"file not found: {path} (relative paths are resolved "
                                               f"against {where})")
        return robot

    def _count_joints(self) -> int:
        robot = self._robot
        n = len(robot.dh) if robot.dh is not None else self.arm().n
        if robot.joint_limits is not None and len(robot.joint_limits) != n:
            raise StudyError("robot.joint_limits", f"must list {n} [lower, upper] pairs (one per joint), "
                                                   f"got {len(robot.joint_limits)}")
        return n

    @property
    def robot(self) -> RobotSection:
        """The resolved ``[robot]`` section (a built-in robot's own section when ``builtin`` is used)."""
        return self._robot

    def arm(self):
        """Build (once) and return the :class:`~dfl.models.arm.Arm`."""
        if self._arm is None:
            robot = self._robot
            own, study_name = self._names
            table = robot.model_dump(exclude_none=True)
            if robot.dh is not None:
                name = own or robot.name or study_name
                self._arm = arm_from_table(table, self.base_dir, name=name)
            else:
                from ..models.urdf import UrdfError
                try:
                    self._arm = arm_from_table(table, self.base_dir, name=own or robot.name)
                except UrdfError as exc:
                    raise StudyError(f"robot.{exc.field}", str(exc)) from None
                except ValueError as exc:
                    msg = str(exc)
                    key = "robot.joint_limits" if "joint_limits" in msg else "robot.urdf"
                    raise StudyError(key, msg) from None
                except Exception as exc:  # pinocchio's parser raises its own errors on bad URDFs
                    raise StudyError("robot.urdf", f"pinocchio could not read {robot.urdf}: {exc}") from None
        return self._arm

    @property
    def joint_limits(self) -> np.ndarray:
        """``[lower, upper]`` per joint, rad, shape (n, 2)."""
        return self.arm().joint_limits

    # ------------------------------------------------------------------ sections
    @property
    def motors_section(self) -> MotorsSection:
        """``[motors]``, or a built-in robot's own when the file has none."""
        if self.schema.motors is not None:
            return self.schema.motors
        builtin = None if self.schema.robot.builtin is None else _builtin_schema(self.schema.robot.builtin).motors
        if builtin is not None:
            return builtin
        raise StudyError("motors", "required section is missing (only a builtin robot brings its own motors)")

    @property
    def trajectory_section(self) -> TrajectorySection:
        """``[trajectory]``, or a built-in robot's own when the file has none.

        (The PUMA 560's equals the default; the other built-in arms move inside
        their joint limits, which 0 -> 0.7 rad is not for every joint.)
        """
        if "trajectory" not in self.schema.model_fields_set and self.schema.robot.builtin is not None:
            return _builtin_schema(self.schema.robot.builtin).trajectory
        return self.schema.trajectory

    @property
    def simulation_method(self) -> str:
        """``simulation.method``, default the first of ``design.methods``."""
        s = self.schema.simulation
        return self.schema.design.methods[0] if s.method is None else s.method

    def _check_across_sections(self) -> None:
        """The rules between sections (each section's own are the schema's), then the trajectory's limits."""
        m = self.motors_section
        d, s = self.schema.design, self.schema.simulation
        Ts = d.fixed_Ts_s
        if Ts is not None:
            if self.simulation_method == "prewarp":
                check_study_prewarp(d.prewarp_rad_s, Ts)
            if s.duration_s < Ts:
                raise StudyError("simulation.duration_s", f"must be at least one sampling period "
                                                          f"(design.Ts_s = {Ts:g} s), got {s.duration_s:g} s")
        if s.quantize and s.encoder_counts is None and m.encoder_counts is None:
            raise StudyError("simulation.quantize", "needs encoder counts: set simulation.encoder_counts "
                                                    "or motors.encoder_counts (counts per motor revolution)")
        if s.mismatch.coulomb and not self.has_coulomb_friction:
            raise StudyError("simulation.mismatch.coulomb", "the motor table has no Coulomb friction "
                                                            "(motors.coulomb_pos and motors.coulomb_neg are 0)")
        self._check_trajectory_limits()

    # ------------------------------------------------------------------ motors
    @property
    def has_coulomb_friction(self) -> bool:
        """Whether the motor table gives Coulomb friction (``coulomb_pos`` or ``coulomb_neg`` not 0)."""
        m = self.motors_section
        return bool(np.any(_joint_array(m.coulomb_pos, self.n)) or np.any(_joint_array(m.coulomb_neg, self.n)))

    def motors(self, *, coulomb: bool | None = None):
        """Build the :class:`~dfl.models.motors.Motors` (Coulomb friction only if enabled)."""
        return motors_from_table(self.motors_section.model_dump(), self.n, coulomb=coulomb)

    def plant(self, *, coulomb: bool | None = None):
        """Build the electrically driven :class:`~dfl.models.plant.Plant` (the controller's model).

        With Coulomb friction on, its sign function is smoothed over
        :data:`~dfl.models.motors.COULOMB_VELOCITY_BAND_RAD_S` so that the plant stays integrable.
        """
        from ..models.plant import Plant
        motors = self.motors(coulomb=coulomb)
        band = COULOMB_VELOCITY_BAND_RAD_S if motors.has_coulomb else 0.0
        return Plant(self.arm(), motors, name=self.arm().name, coulomb_velocity_band=band)

    @property
    def name(self) -> str:
        """The study's name (``[study] name``)."""
        return self.schema.study.name

    # ------------------------------------------------------------------ design
    def design_spec(self):
        """The :class:`dfl.design.pipeline.DesignSpec` of ``[design]`` (built once).

        Omitted keys take ``DesignSpec``'s defaults (the paper's design), so a study
        without ``[design]`` gives ``DesignSpec(n_joints=n)``.
        """
        return self._design_spec

    @cached_property
    def _design_spec(self):
        from ..design.spec import DesignSpec  # not design.pipeline: validation runs no design
        d = self.schema.design

        def tup(v):
            return None if v is None else tuple(float(x) for x in _joint_array(v, self.n))

        def weight(v):  # an LQR weight: one number stays one (DesignSpec.lqr_weights reports it so)
            return None if v is None else tup(v) if isinstance(v, list) else float(v)

        kw: dict[str, Any] = {
            "q1": weight(d.q1), "rho": weight(d.rho), "q2": weight(d.q2), "Kp": tup(d.Kp), "Kd": tup(d.Kd),
            "wn": tup(d.wn_rad_s), "zeta": tup(d.zeta), "n_joints": self.n,
            "factor_range": tuple(float(f) for f in d.factor_range), "Ts": d.fixed_Ts_s,
            "methods": tuple(d.methods), "prewarp_rad_s": float(d.prewarp_rad_s),
            "derivative_filter_tau_s": (None if d.derivative_filter_tau_s is None
                                        else float(d.derivative_filter_tau_s)),
            "delays": tuple(int(k) for k in d.delays_samples),
            "compare_Ts": tuple(float(t) for t in d.compare_Ts_s)}
        try:
            return DesignSpec(**kw)
        except ValueError as exc:
            raise StudyError("design", str(exc)) from None

    def gains(self):
        """The continuous outer-loop gains (:class:`~dfl.design.gains.OuterLoopGains`) of ``[design]`` (once)."""
        return self._gains

    @cached_property
    def _gains(self):
        return self.design_spec().gains()

    def sampling_period(self) -> float:
        """``design.Ts_s``, or for ``"auto"`` the longest period inside the factor range, s."""
        return self._sampling_period

    @cached_property
    def _sampling_period(self) -> float:
        Ts = self.schema.design.fixed_Ts_s
        if Ts is not None:
            return Ts
        from ..design.frequency import bandwidth
        from ..design.sampling import choose_sampling
        return float(choose_sampling(bandwidth(self.gains()), self.design_spec().factor_range).Ts_s)

    # ------------------------------------------------------------------ trajectory
    def _check_trajectory_limits(self) -> None:
        """A quintic's ends, the via points, a sinusoid's extremes inside the joint limits; a CSV's file."""
        t = self.trajectory_section
        n = self.n
        lim = self.joint_limits if t.check_limits else None
        hint = " (set trajectory.check_limits = false to allow it)"

        def within(key: str, value, values: np.ndarray, what: str = "") -> None:
            if lim is None:
                return
            bad = np.flatnonzero((values < lim[:, 0]) | (values > lim[:, 1]))
            if bad.size:
                j = int(bad[0])
                raise StudyError(f"trajectory.{key}" + (f"[{j}]" if isinstance(value, list) else ""),
                                 f"{what}{values[j]:.6g} rad for joint {j + 1} is outside its joint limits "
                                 f"[{lim[j, 0]:.6g}, {lim[j, 1]:.6g}] rad{hint}")

        # Rest-to-rest quintics (the quintic kind, via points with continuity "rest") are
        # monotonic between their points and a sinusoid stays within offset +- amplitude, so
        # their parameters settle the joint limits here without building the object. A C2
        # via-point spline or a CSV spline can overshoot: those are built (dfl.simulate) and
        # sampled when the study is loaded (Study.__init__).
        if t.kind == "quintic":
            within("q_start_rad", t.q_start_rad, _joint_array(t.q_start_rad, n))
            within("q_end_rad", t.q_end_rad, _joint_array(t.q_end_rad, n))
        elif t.kind == "via_points":
            assert t.points_rad is not None
            for k, p in enumerate(t.points_rad):
                within(f"points_rad[{k}]", p, _joint_array(p, n))
        elif t.kind == "sinusoid":
            amp, off = _joint_array(t.amplitude_rad, n), _joint_array(t.offset_rad, n)
            within("amplitude_rad", t.amplitude_rad, off + amp, "offset_rad + amplitude_rad = ")
            within("amplitude_rad", t.amplitude_rad, off - amp, "offset_rad - amplitude_rad = ")
        else:  # csv
            key = "trajectory.csv"
            path = self.base_dir / str(t.csv)
            if not path.is_file():
                raise StudyError(key, f"file not found: {path} (relative paths are resolved against the "
                                      f"study file's folder {self.base_dir})")
            try:
                with path.open(newline="") as fh:
                    first = next((r for r in _csv.reader(fh) if any(c.strip() for c in r)), None)
            except (OSError, UnicodeDecodeError, _csv.Error) as exc:
                raise StudyError(key, f"cannot read {path}: {exc}") from None
            if first is not None and _all_numbers(first):
                raise StudyError(key, f"{path}: the first row must be a header (column names such as "
                                      f"t_s, q1_rad, ...); it holds numbers: {', '.join(first)}")

    @property
    def check_joint_limits(self) -> bool:
        """``trajectory.check_limits``: whether runs refuse a trajectory (or state) outside the joint limits."""
        return bool(self.trajectory_section.check_limits)

    def trajectory(self):
        """The desired trajectory (a :class:`dfl.simulate.trajectories.Trajectory`).

        Checked against the joint limits over the simulated time (when
        ``check_limits`` is on); a quintic holds its end angle until
        ``simulation.duration_s``. Built once.
        """
        if self._trajectory is None:
            self._trajectory = self._build_trajectory()
        return self._trajectory

    def csv_trajectory(self, path):
        """A desired trajectory read from the CSV file ``path``, with this study's spline end condition.

        The rule for every CSV trajectory of a study, its own ``trajectory.csv`` and the file of
        ``dfl simulate --trajectory``: :func:`dfl.simulate.trajectories.from_csv` with
        ``bc_type = trajectory.csv_bc`` (``"clamped"``, zero velocity at the ends, when the study's
        trajectory is not of kind ``"csv"``). Not checked against the joint limits (see
        :func:`dfl.simulate.trajectories.check_limits`).

        Parameters
        ----------
        path : str or Path
            The CSV file (a relative path is the caller's: :meth:`trajectory` resolves the
            study's own file against the study file's folder).

        Returns
        -------
        SampledTrajectory
            Positions q_d (rad) of the :attr:`n` joints through the samples, velocity and
            acceleration of the cubic spline.

        Raises
        ------
        ValueError
            The file is not a valid trajectory CSV of :attr:`n` joints (see ``from_csv``).
        """
        from ..simulate import trajectories as tr
        return tr.from_csv(path, self.n, bc_type=self.trajectory_section.csv_bc)

    def _build_trajectory(self):
        from ..simulate import trajectories as tr
        t = self.trajectory_section
        n = self.n
        duration_s = float(self.schema.simulation.duration_s)
        key = {"via_points": "trajectory.points_rad", "csv": "trajectory.csv"}.get(t.kind, "trajectory")
        traj: tr.Trajectory
        try:
            if t.kind == "quintic":
                T = float(t.move_time_s)
                traj = tr.quintic(_joint_array(t.q_start_rad, n), _joint_array(t.q_end_rad, n), T,
                                  hold_until=max(T, duration_s))
            elif t.kind == "via_points":
                assert t.points_rad is not None
                pts = np.array([_joint_array(p, n) for p in t.points_rad])
                traj = tr.via_points(pts, _joint_array(t.durations_s, len(pts) - 1), continuity=t.continuity)
            elif t.kind == "sinusoid":
                traj = tr.sinusoid(_joint_array(t.amplitude_rad, n), _joint_array(t.frequency_hz, n),
                                   _joint_array(t.offset_rad, n), _joint_array(t.phase_rad, n), duration=duration_s)
            else:
                traj = self.csv_trajectory(self.base_dir / str(t.csv))
        except ValueError as exc:
            raise StudyError(key, str(exc)) from None
        if t.check_limits:
            span = max(duration_s, float(traj.duration) if math.isfinite(traj.duration) else 0.0)
            try:
                tr.check_limits(traj, self.joint_limits, until=span)
            except ValueError as exc:
                raise StudyError(key, f"{exc} (set trajectory.check_limits = false to allow it)") from None
        return traj

    # ------------------------------------------------------------------ simulation
    def simulation_options(self) -> SimulationOptions:
        """The simulation options of ``[design]`` and ``[simulation]`` (built once)."""
        return self._simulation_options

    @cached_property
    def _simulation_options(self) -> SimulationOptions:
        d, s = self.schema.design, self.schema.simulation
        m = s.mismatch
        n = self.n
        method = self.simulation_method
        Ts = self.sampling_period()
        if method == "prewarp" and d.fixed_Ts_s is None:   # a given Ts_s: checked with the sections
            check_study_prewarp(d.prewarp_rad_s, Ts)
        counts = None
        if s.quantize:
            counts = _joint_array(s.encoder_counts if s.encoder_counts is not None
                                  else self.motors_section.encoder_counts, n)
        scales = {key: _joint_array(getattr(m, key), n) for key, _ in _MOTOR_SCALES}
        motor_scale = tuple((name, tuple(float(x) for x in scales[key])) for key, name in _MOTOR_SCALES
                            if np.any(scales[key] != 1.0))
        return SimulationOptions(
            duration_s=float(s.duration_s), Ts_s=Ts, method=method,
            **method_fields(method, d.prewarp_rad_s, d.derivative_filter_tau_s),
            delay_samples=int(s.delay_samples), velocity=s.velocity_source,
            encoder_counts=None if counts is None else tuple(float(c) for c in counts),
            saturate=s.saturate, mass_scale=tuple(float(x) for x in _joint_array(m.mass_scale, n)),
            payload_kg=float(m.payload_kg), payload_com_m=tuple(float(x) for x in m.payload_com_m),
            motor_scale=motor_scale, coulomb=m.coulomb)

    def controller(self):
        """The :class:`~dfl.design.discretize.DiscreteController` of the study's simulation (built once)."""
        return self._controller

    @cached_property
    def _controller(self):
        try:
            return self.simulation_options().controller(self.gains())
        except ValueError as exc:
            raise StudyError("simulation", str(exc)) from None

    def simulation_plants(self, options: SimulationOptions | None = None):
        """``(plant, controller_plant)``: the simulated (true) plant and the controller's model.

        The true plant is :meth:`plant` with ``[simulation.mismatch]`` applied
        (:func:`dfl.simulate.mismatched_plant`) and, with ``mismatch.coulomb``, the
        motors' Coulomb friction; without mismatch both are the same object.
        ``options`` replaces the study's :meth:`simulation_options`.
        """
        nominal = self.plant()
        opts = self.simulation_options() if options is None else options
        if not opts.has_mismatch:
            return nominal, nominal
        from ..simulate import mismatched_plant
        base = self.plant(coulomb=True) if opts.coulomb else nominal
        kw = opts.mismatch_kwargs()
        true = mismatched_plant(base, **kw)
        return true, nominal

    def _run_setup(self, options, gains, trajectory, overrides: dict, kwargs_of: str):
        """Everything a run needs: the options, gains, plants, trajectory, duration and keyword arguments."""
        opts = self.simulation_options() if options is None else options
        gains = self.gains() if gains is None else gains
        plant, model = self.simulation_plants(opts)
        kw = {"controller_plant": model, "check_joint_limits": self.check_joint_limits, **getattr(opts, kwargs_of)()}
        duration = overrides.pop("duration", opts.duration_s)
        kw.update(overrides)
        traj = self.trajectory() if trajectory is None else trajectory
        return opts, gains, plant, traj, duration, kw

    def simulate_digital(self, *, options: SimulationOptions | None = None, gains=None, trajectory=None,
                         **overrides):
        """Run the digital loop of this study (:func:`dfl.simulate.simulate_digital`).

        ``options``, ``gains``, ``trajectory`` replace the study's
        :meth:`simulation_options`, :meth:`gains` and :meth:`trajectory`;
        ``overrides``: keyword arguments passed on (``duration`` in s, ``output``,
        ``backend``, ``progress``, ...), replacing the study's. Without ``options`` and
        ``gains`` the controller is the study's own :meth:`controller` (built once).
        """
        from ..simulate import simulate_digital
        controller = self.controller() if options is None and gains is None else None
        opts, gains, plant, traj, duration, kw = self._run_setup(options, gains, trajectory, overrides,
                                                                 "digital_kwargs")
        if controller is None:
            controller = opts.controller(gains)
        return simulate_digital(plant, controller, gains, traj, duration, **kw)

    def simulate_digital_horizons(self, durations, *, options: SimulationOptions | None = None, gains=None,
                                  trajectory=None, **overrides) -> tuple:
        """:meth:`simulate_digital` at each of ``durations`` (s) from one run to the longest
        (:func:`dfl.simulate.simulate_digital_horizons`): per duration its result, or the
        :class:`~dfl.simulate.SimulationDiverged` that run raises."""
        from ..simulate import simulate_digital_horizons
        controller = self.controller() if options is None and gains is None else None
        opts, gains, plant, traj, _, kw = self._run_setup(options, gains, trajectory, overrides, "digital_kwargs")
        if controller is None:
            controller = opts.controller(gains)
        return simulate_digital_horizons(plant, controller, gains, traj, durations, **kw)

    def simulate_continuous(self, *, options: SimulationOptions | None = None, gains=None, trajectory=None,
                            **overrides):
        """Run the continuous loop of this study (:func:`dfl.simulate.simulate_continuous`); see
        :meth:`simulate_digital` for the arguments."""
        from ..simulate import simulate_continuous
        _, gains, plant, traj, duration, kw = self._run_setup(options, gains, trajectory, overrides,
                                                              "continuous_kwargs")
        return simulate_continuous(plant, gains, traj, duration, **kw)

    # ------------------------------------------------------------------ whole-file checks
    def check(self) -> "Study":
        """Build every library object once (design spec, trajectory, options, controller) without running anything.

        Catches what only the library constructors can see (for example a via-point
        spline overshooting a joint limit between the points). Returns ``self``.
        """
        self.plant()
        self.design_spec()
        self.trajectory()
        self.simulation_options()
        try:
            self.simulation_plants()
        except StudyError:
            raise
        except ValueError as exc:
            raise StudyError("simulation", str(exc)) from None
        self.controller()
        if self.schema.sweep is not None:
            check_sweep(self)
        return self

    # ------------------------------------------------------------------ plain views (older interface)
    @cached_property
    def motors_spec(self) -> dict:
        """The motor table as arrays of shape (n,): ``Jm``, ``bm``, ``kb``, ``km``, ``R``, ``r``, ``V_max``,
        ``coulomb_table`` (pos, neg), ``coulomb``, ``encoder_counts`` (if given), ``L``, ``I_max``,
        ``provenance``. Prefer :attr:`motors_section` and :meth:`motors`."""
        m = self.motors()
        cp, cn = self.motors(coulomb=True).coulomb_pos, self.motors(coulomb=True).coulomb_neg
        spec: dict[str, Any] = {k: np.array(getattr(m, k)) for k in ("Jm", "bm", "kb", "km", "R", "r", "V_max", "L")}
        spec.update(coulomb_table=(np.array(cp), np.array(cn)), coulomb=self.motors_section.coulomb,
                    I_max=None if m.I_max is None else np.array(m.I_max), provenance=dict(m.labels))
        if m.encoder_counts is not None:
            spec["encoder_counts"] = np.array(m.encoder_counts)
        return spec

    @cached_property
    def design_values(self) -> dict:
        """``[design]`` as plain values (per-joint gains as arrays, LQR weights as given: a number or an
        array, ``Ts_s`` None for "auto", ``gains`` the
        way: ``"lqr"``, ``"pd"`` or ``"wn"``). Prefer :attr:`schema` ``.design`` and :meth:`design_spec`."""
        d = self.schema.design

        def arr(v):
            return None if v is None else _joint_array(v, self.n)

        def weight(v):
            return arr(v) if isinstance(v, list) else v

        return {"gains": d.gain_way, "q1": weight(d.q1), "q2": weight(d.q2), "rho": weight(d.rho),
                "Kp": arr(d.Kp), "Kd": arr(d.Kd),
                "wn_rad_s": arr(d.wn_rad_s), "zeta": arr(d.zeta),
                "factor_range": tuple(float(f) for f in d.factor_range), "Ts_s": d.fixed_Ts_s,
                "methods": tuple(d.methods), "prewarp_rad_s": float(d.prewarp_rad_s),
                "derivative_filter_tau_s": d.derivative_filter_tau_s,
                "delays_samples": tuple(int(k) for k in d.delays_samples),
                "compare_Ts_s": tuple(float(t) for t in d.compare_Ts_s)}

    @cached_property
    def simulation_values(self) -> dict:
        """``[simulation]`` (and its mismatch) as plain values, per-joint ones as arrays of shape (n,).
        Prefer :meth:`simulation_options`."""
        s, m, o = self.schema.simulation, self.schema.simulation.mismatch, self.simulation_options()
        out: dict[str, Any] = {"duration_s": o.duration_s, "method": o.method, "delay_samples": o.delay_samples,
                               "velocity_source": o.velocity, "saturate": o.saturate, "coulomb": o.coulomb,
                               "encoder_counts": None if o.encoder_counts is None else np.array(o.encoder_counts),
                               "payload_kg": o.payload_kg, "payload_com_m": np.array(o.payload_com_m),
                               "quantize": s.quantize}
        for key in ("mass_scale", "Jm_scale", "bm_scale", "km_scale", "kb_scale", "R_scale"):
            out[key] = _joint_array(getattr(m, key), self.n)
        return out

    @cached_property
    def trajectory_values(self) -> dict:
        """``[trajectory]`` as plain values of its kind (per-joint ones as arrays of shape (n,)): ``kind``,
        ``check_limits`` and ``q_start_rad``/``q_end_rad``/``move_time_s`` (quintic), ``points_rad`` (points
        x n)/``durations_s``/``continuity`` (via points), ``amplitude_rad``/``frequency_hz``/``offset_rad``/
        ``phase_rad`` (sinusoid), ``csv_path``/``samples`` (csv). Prefer :attr:`trajectory_section`."""
        t, n = self.trajectory_section, self.n
        out: dict[str, Any] = {"kind": t.kind, "check_limits": t.check_limits}
        if t.kind == "quintic":
            out.update(q_start_rad=_joint_array(t.q_start_rad, n), q_end_rad=_joint_array(t.q_end_rad, n),
                       move_time_s=float(t.move_time_s))
        elif t.kind == "via_points":
            assert t.points_rad is not None
            out.update(points_rad=np.array([_joint_array(p, n) for p in t.points_rad]),
                       durations_s=_joint_array(t.durations_s, len(t.points_rad) - 1), continuity=t.continuity)
        elif t.kind == "sinusoid":
            out.update({k: _joint_array(getattr(t, k), n)
                        for k in ("amplitude_rad", "frequency_hz", "offset_rad", "phase_rad")})
        else:
            out.update(csv_path=self.base_dir / str(t.csv), samples=int(np.size(self.trajectory().t_samples)))
        return out

    def summary(self) -> str:
        """A short human-readable summary (what ``dfl validate`` prints)."""
        return study_summary(self)

    def __repr__(self) -> str:
        return f"Study(name={self.name!r}, n={self.n}, source={self.source!r})"
