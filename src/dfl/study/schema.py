"""The study file's schema: one frozen pydantic model per section, with its value checks.

Each section checks its own values as it is validated: types and structure (strict;
unknown keys are errors), then signs, NaN, list lengths, which keys go together, the
prewarp rule, through field and model validators. A validator raises
:class:`~dfl.study.errors.StudyError` with the key path *inside* its section
(``"R[1]"``, ``"gear_ratio"``); :func:`dfl.study.errors._translate` prefixes the section's
location, so every message names the full key path (``motors.R[1]: must be > 0 ohm, got -1``).

Per-joint lists are checked against the number of joints when the validation is given
it (``context={"n": n}``, see :func:`~dfl.study.fields.joint_count`); the checks across
sections and those that need files or library objects (joint limits along the
trajectory, a CSV's contents, a URDF) are :class:`dfl.study.build.Study`'s.

The same models validate the study file, the command-line overrides (``dfl design
--Ts``: a changed section validated again) and a Python caller's sections.
"""

from __future__ import annotations

import difflib
from typing import Literal, get_args

import numpy as np
from pydantic import ValidationInfo, field_validator, model_validator

from ..design.discretize import DISCRETIZATION_METHODS, check_prewarp
from ..models.inertia import check_inertia_tensor
from .checks import _check_method, _finite, _per_joint, _scalar
from .errors import StudyError
from .fields import PerJoint, _extra, _f, _Section, joint_count
from .sweep_schema import SweepSection

__all__ = ["StudySchema", "StudyMeta", "RobotSection", "DHRow", "MotorsSection", "DesignSection",
           "TrajectorySection", "SimulationSection", "MismatchSection", "BUILTIN_ROBOTS", "TRAJECTORY_KINDS",
           "VELOCITY_SOURCES", "check_study_prewarp"]

#: Built-in robots: the PUMA 560 (DH table) and the arms of the ``example-robot-data`` package.
_BuiltinRobot = Literal["puma560", "panda", "ur3", "ur5", "ur10", "kinova", "xarm7", "z1", "so100", "so101"]
BUILTIN_ROBOTS: tuple[str, ...] = get_args(_BuiltinRobot)
TRAJECTORY_KINDS = ("quintic", "via_points", "sinusoid", "csv")
VELOCITY_SOURCES = ("sampled", "backward_difference")
_GAIN_WAYS = {"LQR weights (q1, rho, q2)": ("q1", "rho", "q2"), "PD gains (Kp, Kd)": ("Kp", "Kd"),
              "natural frequency and damping (wn_rad_s, zeta)": ("wn_rad_s", "zeta")}
#: The study's words for the prewarp rule (:func:`dfl.design.discretize.check_prewarp`).
_PREWARP_MESSAGE = ("prewarp_rad_s * Ts_s must be < pi (prewarp_rad_s < pi/Ts = {limit:.6g} rad/s for Ts = {Ts:g} "
                    "s); got prewarp_rad_s = {w:g} rad/s, product {product:.4g}")


def check_study_prewarp(w: float, Ts: float, key: str = "design.prewarp_rad_s") -> None:
    """The prewarp rule ``0 < prewarp_rad_s * Ts_s < pi`` as a study check: a :class:`StudyError` at ``key``."""
    try:
        check_prewarp(w, Ts, _PREWARP_MESSAGE)
    except ValueError as exc:
        raise StudyError(key, str(exc)) from None


def _count(value, n: int | None) -> int:
    """The length a per-joint value is checked against: ``n`` when known, else its own."""
    return n if n is not None else len(value) if isinstance(value, list) else 1


def _per_joint_check(*fields: str, lower=None, strict=True, unit="", scalar=False, upper_of_negated=False):
    """A field validator: each entry of a per-joint value (or a scalar) finite and in range.

    ``scalar``: the field is one number. ``upper_of_negated``: the value must be <= 0
    (checked as ``-value >= 0``, as the motor table's ``coulomb_neg``).
    """
    def check(cls, value, info: ValidationInfo):
        if value is None:
            return value
        if scalar:
            _scalar("", value, lower=lower, strict=strict, unit=unit)
        elif upper_of_negated:
            neg = [-float(v) for v in value] if isinstance(value, list) else -float(value)
            _per_joint("", neg, _count(value, joint_count(info)), lower=0.0, strict=False, unit=unit)
        else:
            _per_joint("", value, _count(value, joint_count(info)), lower=lower, strict=strict, unit=unit)
        return value
    return field_validator(*fields)(check)


# --------------------------------------------------------------------- schema
class DHRow(_Section):
    """``[[robot.dh]]``: one joint of a DH table and its link's inertial data."""

    a: float = _f(unit="m", desc="link length (standard DH: along x_i; modified: a_{i-1})")
    d: float = _f(unit="m", desc="link offset along z")
    alpha: float = _f(unit="rad", desc="link twist")
    offset: float = _f(0.0, unit="rad", desc="joint angle offset: the DH angle is q + offset")
    m: float = _f(unit="kg", desc="link mass, >= 0")
    com: list[float] = _f(unit="m", desc="centre of mass in DH frame i", typ="list of 3 numbers")
    I: list[float] | list[list[float]] = _f(
        unit="kg*m^2", typ="list of 3 numbers, or 3 lists of 3 numbers",
        desc="inertia about the COM in frame-i axes: 3 principal moments or a 3x3 symmetric "
             "positive semi-definite tensor")

    @model_validator(mode="after")
    def _values(self):
        for key in ("a", "d", "alpha", "offset"):
            _finite(key, getattr(self, key))
        try:
            check_inertia_tensor("row", self.m, self.com, np.asarray(self.I, dtype=float))
        except ValueError as exc:  # "row.mass must be ...": the key, then the message
            key, msg = str(exc).split(" ", 1)
            raise StudyError(key.removeprefix("row").lstrip(".").replace("mass", "m").replace("inertia", "I"),
                             msg) from None
        return self


class RobotSection(_Section):
    """``[robot]``: exactly one of ``builtin``, ``urdf`` or ``dh``."""

    name: str | None = _f(None, desc="name for reports (default: the URDF's or the study's name)")
    builtin: _BuiltinRobot | None = _f(None, desc="use a built-in robot (its [robot] and, if [motors] "
                                                   "or [trajectory] is absent, its motors or its "
                                                   "trajectory); `dfl info --list` names them")
    urdf: str | None = _f(None, desc="URDF file, relative to the study file, or "
                                     "\"example-robot-data:FOLDER/FILE.urdf\" for a file of that package; "
                                     "meshes, transmissions, gazebo and sensor elements are never read as joints")
    joints: list[str] | None = _f(None, desc="URDF joints to control, base first: revolute or continuous joints "
                                             "on one chain of the tree (a continuous joint has no position "
                                             "limits); every other movable joint is locked (default: all)")
    locked: dict[str, float] | None = _f(None, unit="rad or m", typ="table of numbers",
                                         desc="configuration of unlisted joints, e.g. { finger_joint = 0.02 }; "
                                              "default 0, or the middle of the joint's limits when 0 is outside "
                                              "them (floating and planar joints: their neutral placement)")
    dh_convention: Literal["standard", "modified"] = _f(
        "standard", desc="standard: Rz(q) Tz(d) Tx(a) Rx(alpha) (Paul/Corke); modified: Rx(alpha) Tx(a) Rz(q) "
                         "Tz(d) (Craig)")
    dh: list[DHRow] | None = _f(None, typ="array of tables [[robot.dh]]",
                                desc="the DH table, one [[robot.dh]] table per joint (see below)")
    gravity: list[float] = _f([0.0, 0.0, -9.81], unit="m/s^2", desc="gravity acceleration in the base frame",
                              typ="list of 3 numbers")
    joint_limits: list[list[float]] | None = _f(
        None, unit="rad", typ="list of n [lower, upper] pairs",
        desc="[lower, upper] per joint (default: the URDF's limits, or [-pi, pi] for a DH table)")

    @model_validator(mode="after")
    def _values(self, info: ValidationInfo):
        given = [k for k in ("builtin", "urdf", "dh") if getattr(self, k) is not None]
        if len(given) != 1:
            raise StudyError("", "give exactly one of 'builtin', 'urdf' or 'dh'"
                                 + (f" (got {', '.join(given)})" if given else ""))
        if self.builtin is not None:
            extra = sorted(self.model_fields_set - {"builtin", "name"})
            if extra:
                raise StudyError(extra[0], f"is not used with robot.builtin = {self.builtin!r} (the built-in robot "
                                           "brings its own; copy its study file "
                                           f"{self.builtin}.toml to change it)")
            return self
        for key in ("joints", "locked"):
            if getattr(self, key) is not None and self.urdf is None:
                raise StudyError(key, "only used with robot.urdf (a DH table actuates every row)")
        _finite("gravity", self.gravity)
        if len(self.gravity) != 3:
            raise StudyError("gravity", f"must be 3 numbers (m/s^2), got {len(self.gravity)}")
        if self.dh is not None and not self.dh:
            raise StudyError("dh", "the DH table must have at least one row")
        if self.joint_limits is not None:
            n = joint_count(info)
            if n is not None and len(self.joint_limits) != n:
                raise StudyError("joint_limits", f"must list {n} [lower, upper] pairs (one per joint), "
                                                 f"got {len(self.joint_limits)}")
            for i, pair in enumerate(self.joint_limits):
                if len(pair) != 2:
                    raise StudyError(f"joint_limits[{i}]", f"must be [lower, upper] in rad, got {pair}")
                lo, hi = _finite(f"joint_limits[{i}]", pair)
                if not lo < hi:
                    raise StudyError(f"joint_limits[{i}]", f"lower must be < upper (rad), got {pair}")
        return self

    @property
    def n_joints(self) -> int | None:
        """Rows of the DH table, joints listed for a URDF, or None (all of a URDF's; a built-in's own)."""
        return len(self.dh) if self.dh is not None else None if self.joints is None else len(self.joints)


class MotorsSection(_Section):
    """``[motors]``: one number for all joints or one per joint; motor side unless stated."""

    Jm: PerJoint = _f(unit="kg*m^2", desc="rotor inertia (motor side), >= 0")
    bm: PerJoint = _f(0.0, unit="N*m*s/rad", desc="viscous friction (motor side), >= 0")
    kb: PerJoint = _f(unit="V*s/rad", desc="back-EMF constant, >= 0")
    km: PerJoint = _f(unit="N*m/A", desc="torque constant, > 0")
    R: PerJoint = _f(unit="ohm", desc="armature resistance, > 0")
    gear_ratio: PerJoint | None = _f(None, desc="|G| = motor rad per joint rad, > 0 (give this or r)")
    r: PerJoint | None = _f(None, desc="gear reduction r = 1/|G|, > 0 (give this or gear_ratio)")
    V_max: PerJoint = _f(unit="V", desc="amplifier voltage limit, > 0")
    coulomb_pos: PerJoint = _f(0.0, unit="N*m", desc="Coulomb friction for positive velocity (motor side), >= 0")
    coulomb_neg: PerJoint = _f(0.0, unit="N*m", desc="Coulomb friction for negative velocity (motor side), <= 0")
    coulomb: bool = _f(False, desc="the motors have this Coulomb friction in every run (the nominal plant "
                                   "too); the controller never compensates it (its model torque has no "
                                   "friction term), so the runs are those of simulation.mismatch.coulomb")
    encoder_counts: PerJoint | None = _f(None, unit="counts/rev", desc="encoder counts per motor revolution, > 0")
    L: PerJoint = _f(0.0, unit="H", desc="armature inductance, >= 0 (0: the paper's model; > 0: the current "
                                          "is a state of the simulated plant)")
    I_max: PerJoint | None = _f(None, unit="A", desc="amplifier current limit, > 0 (checked and reported, "
                                                     "not enforced)")
    provenance: dict[str, list[str]] = _f({}, desc="per-parameter list of labels for reports, e.g. "
                                                   "R = [\"assumed\", ...]")

    _check_Jm = _per_joint_check("Jm", lower=0.0, strict=False, unit="kg*m^2")
    _check_bm = _per_joint_check("bm", lower=0.0, strict=False, unit="N*m*s/rad")
    _check_kb = _per_joint_check("kb", lower=0.0, strict=False, unit="V*s/rad")
    _check_km = _per_joint_check("km", lower=0.0, unit="N*m/A")
    _check_R = _per_joint_check("R", lower=0.0, unit="ohm")
    _check_V_max = _per_joint_check("V_max", lower=0.0, unit="V")
    _check_gear = _per_joint_check("gear_ratio", "r", lower=0.0)
    _check_coulomb_pos = _per_joint_check("coulomb_pos", lower=0.0, strict=False, unit="N*m")
    _check_coulomb_neg = _per_joint_check("coulomb_neg", upper_of_negated=True, unit="N*m (as -coulomb_neg)")
    _check_counts = _per_joint_check("encoder_counts", lower=0.0)
    _check_L = _per_joint_check("L", lower=0.0, strict=False, unit="H")
    _check_I_max = _per_joint_check("I_max", lower=0.0, unit="A")

    @model_validator(mode="after")
    def _values(self, info: ValidationInfo):
        if (self.gear_ratio is None) == (self.r is None):
            raise StudyError("", "give exactly one of 'gear_ratio' (|G|) or 'r' (= 1/|G|)")
        n = joint_count(info)
        for key, labels in self.provenance.items():
            if key not in MotorsSection.model_fields:
                guess = difflib.get_close_matches(key, list(MotorsSection.model_fields), n=1)
                hint = f"; did you mean {guess[0]!r}?" if guess else ""
                raise StudyError(f"provenance.{key}", f"unknown motor parameter {key!r}{hint}")
            if n is not None and len(labels) != n:
                raise StudyError(f"provenance.{key}", f"must list {n} labels, got {len(labels)}")
        return self


class StudyMeta(_Section):
    """``[study]``: a name and a free-text description."""

    name: str = _f("study", desc="name for reports")
    description: str = _f("", desc="free text")


class DesignSection(_Section):
    """``[design]``: gains (exactly one way), sampling period, discretization, delays.

    Give the gains one way: LQR weights ``q1`` and ``rho`` (and optionally ``q2``),
    or ``Kp`` and ``Kd``, or ``wn_rad_s`` and ``zeta``; each one number for all
    joints or one per joint. Omit all of them for the paper's LQR weights
    ``q1 = 1e6, rho = 1, q2 = 0`` (K = [1000, 44.72]). The defaults of the other keys
    are those of :class:`dfl.design.pipeline.DesignSpec`.
    """

    q1: PerJoint | None = _f(None, unit="1/rad^2", desc="LQR weight on the position error, > 0 (with rho)")
    q2: PerJoint | None = _f(None, unit="s^2/rad^2", desc="LQR weight on the velocity error, >= 0 (default 0)")
    rho: PerJoint | None = _f(None, unit="s^4/rad^2", desc="LQR weight on the outer-loop input v, > 0 (with q1)")
    Kp: PerJoint | None = _f(None, unit="1/s^2", desc="PD position gain, > 0 (with Kd)")
    Kd: PerJoint | None = _f(None, unit="1/s", desc="PD velocity gain, > 0 (with Kp)")
    wn_rad_s: PerJoint | None = _f(None, unit="rad/s", desc="closed-loop natural frequency, > 0 (with zeta)")
    zeta: PerJoint | None = _f(None, desc="closed-loop damping ratio, > 0 (with wn_rad_s)")
    factor_range: list[float] = _f([10.0, 20.0], typ="list of 2 numbers",
                                   desc="[f_lo, f_hi]: sample at f_lo..f_hi times the "
                                        "closed-loop bandwidth, 2 < f_lo <= f_hi")
    Ts_s: float | Literal["auto"] = _f(0.01, unit="s", desc="sampling period, > 0; \"auto\" takes the longest "
                                                            "period inside the factor range")
    methods: list[str] = _f(["tustin", "prewarp", "backward", "filtered_tustin"],
                            desc="discretizations designed and analysed: tustin, prewarp, backward, "
                                 "filtered_tustin")
    prewarp_rad_s: float = _f(20.0, unit="rad/s", desc="prewarping frequency of method prewarp, "
                                                       "0 < prewarp_rad_s * Ts_s < pi")
    derivative_filter_tau_s: float | None = _f(None, unit="s", desc="derivative filter time constant of method "
                                                                    "filtered_tustin, > 0 (default (Kd/Kp)/10)")
    delays_samples: list[int] = _f([0, 1], unit="samples", desc="computation delays analysed, integers >= 0 "
                                                                "(1 = the honest one-sample delay)")
    compare_Ts_s: list[float] = _f([0.02], unit="s", desc="further sampling periods analysed with every method "
                                                          "and delay, each > 0")

    _check_q1 = _per_joint_check("q1", lower=0.0, unit="1/rad^2")
    _check_rho = _per_joint_check("rho", lower=0.0)
    _check_q2 = _per_joint_check("q2", lower=0.0, strict=False)
    _check_Kp = _per_joint_check("Kp", lower=0.0, unit="1/s^2")
    _check_Kd = _per_joint_check("Kd", lower=0.0, unit="1/s")
    _check_wn = _per_joint_check("wn_rad_s", lower=0.0, unit="rad/s")
    _check_zeta = _per_joint_check("zeta", lower=0.0)
    _check_prewarp = _per_joint_check("prewarp_rad_s", lower=0.0, unit="rad/s", scalar=True)
    _check_tau = _per_joint_check("derivative_filter_tau_s", lower=0.0, unit="s", scalar=True)

    @field_validator("Ts_s")
    @classmethod
    def _check_Ts(cls, value):
        if value != "auto":
            _scalar("", value, lower=0.0, unit="s")
        return value

    @model_validator(mode="after")
    def _values(self):
        used = {name: [k for k in keys if getattr(self, k) is not None] for name, keys in _GAIN_WAYS.items()}
        used = {name: keys for name, keys in used.items() if keys}
        if len(used) > 1:
            keys = ", ".join(f"design.{k}" for ks in used.values() for k in ks)
            raise StudyError("", f"give the gains in exactly one way: {' or '.join(_GAIN_WAYS)}; got {keys}")
        way = next(iter(used), "")
        pairs = ((("q1", "rho"), ("rho", "q1"), ("q2", "q1")) if way.startswith("LQR") else
                 (("Kp", "Kd"), ("Kd", "Kp")) if way.startswith("PD") else
                 (("wn_rad_s", "zeta"), ("zeta", "wn_rad_s")) if way else ())
        for a, b in pairs:
            if getattr(self, a) is not None and getattr(self, b) is None:
                raise StudyError(b, f"required with design.{a}" + (" (LQR Q = diag(q1, q2), R = rho)"
                                                                    if way.startswith("LQR") else ""))
        fr = self.factor_range
        if len(fr) != 2:
            raise StudyError("factor_range", f"must be [f_lo, f_hi], got a list of {len(fr)}")
        lo = _scalar("factor_range[0]", fr[0], lower=2.0)
        hi = _scalar("factor_range[1]", fr[1], lower=2.0)
        if hi < lo:
            raise StudyError("factor_range", f"must satisfy 2 < f_lo <= f_hi, got {list(fr)}")
        if not self.methods:
            raise StudyError("methods", f"must list at least one of {', '.join(DISCRETIZATION_METHODS)}")
        for i, method in enumerate(self.methods):
            _check_method(f"methods[{i}]", method)
        if len(set(self.methods)) != len(self.methods):
            raise StudyError("methods", f"lists a method twice: {self.methods}")
        if not self.delays_samples:
            raise StudyError("delays_samples", "must list at least one delay (samples, e.g. [0, 1])")
        for i, k in enumerate(self.delays_samples):
            if k < 0:
                raise StudyError(f"delays_samples[{i}]", f"must be an integer >= 0 samples, got {k}")
        for i, v in enumerate(self.compare_Ts_s):
            _scalar(f"compare_Ts_s[{i}]", v, lower=0.0, unit="s")
        if "prewarp" in self.methods:
            if self.Ts_s != "auto":
                check_study_prewarp(self.prewarp_rad_s, self.Ts_s, "prewarp_rad_s")
            for i, ts in enumerate(self.compare_Ts_s):
                check_study_prewarp(self.prewarp_rad_s, ts, f"compare_Ts_s[{i}]")
        return self

    @property
    def gain_way(self) -> str:
        """``"lqr"`` (also when no gains are given: the paper's weights), ``"pd"`` or ``"wn"``."""
        return "pd" if self.Kp is not None else "wn" if self.wn_rad_s is not None else "lqr"

    @property
    def fixed_Ts_s(self) -> float | None:
        """``Ts_s``, or None for ``"auto"`` (chosen from the factor range), s."""
        return None if self.Ts_s == "auto" else float(self.Ts_s)


class TrajectorySection(_Section):
    """``[trajectory]``: the desired joint trajectory, the same kind for every joint.

    Per-joint values are one number (all joints) or one per joint. Every kind
    starts at ``t = 0`` and, after its end, holds its final position.
    """

    kind: Literal["quintic", "via_points", "sinusoid", "csv"] = _f("quintic", desc="trajectory family")
    q_start_rad: PerJoint = _f(0.0, unit="rad", desc="start angle", kinds=("quintic",))
    q_end_rad: PerJoint = _f(0.7, unit="rad", desc="end angle", kinds=("quintic",))
    move_time_s: float = _f(1.0, unit="s", desc="duration of the rest-to-rest move, > 0", kinds=("quintic",))
    points_rad: list[PerJoint] | None = _f(None, unit="rad", desc="via points (>= 2, the first is the start); "
                                                                  "each one number or one per joint",
                                           kinds=("via_points",))
    durations_s: PerJoint | None = _f(None, unit="s", desc="time between consecutive points, > 0",
                                      kinds=("via_points",), typ="number or list of (points - 1) numbers")
    continuity: Literal["rest", "c2"] = _f("rest", desc="rest: stop at every point; c2: pass through with "
                                                        "continuous acceleration (may overshoot)",
                                           kinds=("via_points",))
    amplitude_rad: PerJoint | None = _f(None, unit="rad", desc="amplitude, >= 0", kinds=("sinusoid",))
    frequency_hz: PerJoint | None = _f(None, unit="Hz", desc="frequency, >= 0", kinds=("sinusoid",))
    offset_rad: PerJoint = _f(0.0, unit="rad", desc="mean angle", kinds=("sinusoid",))
    phase_rad: PerJoint = _f(0.0, unit="rad", desc="phase at t = 0", kinds=("sinusoid",))
    csv: str | None = _f(None, desc="CSV file relative to the study file: a header row, then rows of time (s, "
                                    ">= 0, strictly increasing) and one angle (rad) per joint; no gaps, no NaN",
                         kinds=("csv",))
    csv_bc: Literal["clamped", "natural", "not-a-knot"] = _f(
        "clamped", desc="end condition of the cubic spline through the CSV samples (clamped: zero velocity)",
        kinds=("csv",))
    check_limits: bool = _f(True, desc="reject a trajectory that leaves the joint limits over the simulated "
                                       "time (checked when the study is loaded)")

    _check_q_start = _per_joint_check("q_start_rad", unit="rad")
    _check_q_end = _per_joint_check("q_end_rad", unit="rad")
    _check_move_time = _per_joint_check("move_time_s", lower=0.0, unit="s", scalar=True)
    _check_amplitude = _per_joint_check("amplitude_rad", lower=0.0, strict=False, unit="rad")
    _check_frequency = _per_joint_check("frequency_hz", lower=0.0, strict=False, unit="Hz")
    _check_offset = _per_joint_check("offset_rad", unit="rad")
    _check_phase = _per_joint_check("phase_rad", unit="rad")

    @field_validator("points_rad")
    @classmethod
    def _check_points(cls, value, info: ValidationInfo):
        for k, p in enumerate(value or ()):
            _per_joint(f"[{k}]", p, _count(p, joint_count(info)), unit="rad")
        return value

    @model_validator(mode="after")
    def _values(self):
        for key in sorted(self.model_fields_set):
            kinds = _extra(TrajectorySection.model_fields[key]).get("kinds")
            if kinds and self.kind not in kinds:
                raise StudyError(key, f"is not used by kind = {self.kind!r} (it belongs to kind "
                                      f"{' / '.join(repr(k) for k in kinds)})")
        required = {"via_points": ("points_rad", "durations_s"), "sinusoid": ("amplitude_rad", "frequency_hz")}
        for req in required.get(self.kind, ()):
            if getattr(self, req) is None:
                raise StudyError(req, f"required for kind = {self.kind!r}")
        if self.kind == "via_points":
            assert self.points_rad is not None and self.durations_s is not None
            if len(self.points_rad) < 2:
                raise StudyError("points_rad", f"needs at least 2 points, got {len(self.points_rad)}")
            _per_joint("durations_s", self.durations_s, len(self.points_rad) - 1, lower=0.0, unit="s",
                       each="move between two points")
        if self.kind == "csv" and self.csv is None:
            raise StudyError("csv", "required for kind = 'csv' (a path relative to the study file)")
        return self


class MismatchSection(_Section):
    """``[simulation.mismatch]``: how the simulated plant differs from the controller's model."""

    mass_scale: PerJoint = _f(1.0, desc="link masses and rotational inertias of the true plant times this "
                                        "(per link), > 0")
    payload_kg: float = _f(0.0, unit="kg", desc="point mass added to the last link, >= 0")
    payload_com_m: list[float] = _f([0.0, 0.0, 0.0], unit="m", typ="list of 3 numbers",
                                    desc="its position in the last link's frame "
                                         "(DH frame n for a DH table)")
    Jm_scale: PerJoint = _f(1.0, desc="true rotor inertia / nominal, > 0")
    bm_scale: PerJoint = _f(1.0, desc="true viscous friction / nominal, > 0")
    km_scale: PerJoint = _f(1.0, desc="true torque constant / nominal, > 0")
    kb_scale: PerJoint = _f(1.0, desc="true back-EMF constant / nominal, > 0")
    R_scale: PerJoint = _f(1.0, desc="true armature resistance / nominal, > 0")
    coulomb: bool = _f(False, desc="add the motors' Coulomb friction to the true plant only (the controller "
                                   "does not know it)")

    _check_scales = _per_joint_check("mass_scale", "Jm_scale", "bm_scale", "km_scale", "kb_scale", "R_scale",
                                     lower=0.0)
    _check_payload = _per_joint_check("payload_kg", lower=0.0, strict=False, unit="kg", scalar=True)

    @model_validator(mode="after")
    def _values(self):
        if len(self.payload_com_m) != 3:
            raise StudyError("payload_com_m", f"must be 3 numbers (m), got {len(self.payload_com_m)}")
        _finite("payload_com_m", self.payload_com_m)
        return self


class SimulationSection(_Section):
    """``[simulation]``: the digital-loop simulation (the continuous loop uses the same plant)."""

    duration_s: float = _f(2.0, unit="s", desc="simulated time, > 0")
    method: str | None = _f(None, desc="discretization simulated (default: the first of design.methods)")
    delay_samples: int = _f(0, unit="samples", desc="computation delay simulated, >= 0")
    velocity_source: Literal["sampled", "backward_difference"] = _f(
        "sampled", desc="velocity used by the controller: sampled (measured) or backward difference of the "
                        "(quantized) angle")
    quantize: bool = _f(False, desc="quantize the measured angles with the encoder resolution")
    encoder_counts: PerJoint | None = _f(None, unit="counts/rev", desc="encoder counts per motor revolution "
                                                                       "(default: motors.encoder_counts)")
    saturate: bool = _f(True, desc="clip the motor voltages at +-motors.V_max")
    mismatch: MismatchSection = _f(MismatchSection(), desc="model mismatch, see [simulation.mismatch]")

    _check_duration = _per_joint_check("duration_s", lower=0.0, unit="s", scalar=True)
    _check_counts = _per_joint_check("encoder_counts", lower=0.0, unit="counts/rev")

    @model_validator(mode="after")
    def _values(self):
        if self.method is not None:
            _check_method("method", self.method)
        if self.delay_samples < 0:
            raise StudyError("delay_samples", f"must be an integer >= 0 samples, got {self.delay_samples}")
        if self.encoder_counts is not None and not self.quantize:
            raise StudyError("encoder_counts", "is only used with simulation.quantize = true")
        return self


class StudySchema(_Section):
    """The whole file."""

    study: StudyMeta = StudyMeta()
    robot: RobotSection
    motors: MotorsSection | None = None
    design: DesignSection = DesignSection()
    trajectory: TrajectorySection = TrajectorySection()
    simulation: SimulationSection = SimulationSection()
    sweep: SweepSection | None = None


