"""dfl.study.schema: each section's value checks at their bounds, with the whole message, and the defaults.

The expected bounds, units and defaults below are written from the study reference
(docs/study-reference.md: "> 0", ">= 0", the paper's scenario), not read from the schema.
"""

from __future__ import annotations

import math

import pytest
from pydantic import ValidationError

from dfl.study.schema import (DesignSection, DHRow, MismatchSection, MotorsSection, RobotSection, SimulationSection,
                              StudyMeta, TrajectorySection)

from ._util import base, changed, message, schema_error
from dfl.study.builtins import _validate_schema

_METHODS = "tustin, prewarp, backward, filtered_tustin"


def _ok(data, n=None):
    return _validate_schema(data, n=n)


def _defaults(model) -> dict:
    return {k: f.default for k, f in model.model_fields.items() if not f.is_required()}


def test_defaults_are_the_papers_scenario():
    assert _defaults(DHRow) == {"offset": 0.0}
    assert _defaults(RobotSection) == {"name": None, "builtin": None, "urdf": None, "joints": None, "locked": None,
                                       "dh_convention": "standard", "dh": None, "gravity": [0.0, 0.0, -9.81],
                                       "joint_limits": None}
    assert _defaults(MotorsSection) == {"bm": 0.0, "gear_ratio": None, "r": None, "coulomb_pos": 0.0,
                                        "coulomb_neg": 0.0, "coulomb": False, "encoder_counts": None, "L": 0.0,
                                        "I_max": None, "provenance": {}}
    assert _defaults(StudyMeta) == {"name": "study", "description": ""}
    assert _defaults(DesignSection) == {
        "q1": None, "q2": None, "rho": None, "Kp": None, "Kd": None, "wn_rad_s": None, "zeta": None,
        "factor_range": [10.0, 20.0], "Ts_s": 0.01, "methods": ["tustin", "prewarp", "backward", "filtered_tustin"],
        "prewarp_rad_s": 20.0, "derivative_filter_tau_s": None, "delays_samples": [0, 1], "compare_Ts_s": [0.02]}
    assert _defaults(TrajectorySection) == {
        "kind": "quintic", "q_start_rad": 0.0, "q_end_rad": 0.7, "move_time_s": 1.0, "points_rad": None,
        "durations_s": None, "continuity": "rest", "amplitude_rad": None, "frequency_hz": None, "offset_rad": 0.0,
        "phase_rad": 0.0, "csv": None, "csv_bc": "clamped", "check_limits": True}
    assert _defaults(MismatchSection) == {"mass_scale": 1.0, "payload_kg": 0.0, "payload_com_m": [0.0, 0.0, 0.0],
                                          "Jm_scale": 1.0, "bm_scale": 1.0, "km_scale": 1.0, "kb_scale": 1.0,
                                          "R_scale": 1.0, "coulomb": False}
    sim = _defaults(SimulationSection)
    assert sim.pop("mismatch") == MismatchSection()
    assert sim == {"duration_s": 2.0, "method": None, "delay_samples": 0, "velocity_source": "sampled",
                   "quantize": False, "encoder_counts": None, "saturate": True}


def test_sections_are_frozen_strict_and_keep_nan_for_the_value_checks():
    m = _ok(base()).motors
    with pytest.raises(ValidationError):
        m.R = 2.0  # type: ignore[misc]
    # strict: a number written as a string is not a number
    assert message(changed(motors={"R": "1.2"})) == "motors.R: must be a number or a list, got '1.2'"
    # NaN and inf reach the study's own check, which names the unit
    assert message(changed(motors={"R": math.nan})) == "motors.R: must be a finite number ohm, got nan"
    assert message(changed(design={"Ts_s": math.inf})) == "design.Ts_s: must be a finite number s, got inf"


# (section, key, extra keys of that section or a whole section, bound ">" or ">=", unit, per joint)
_GAINS = {"q1": {"rho": 1.0}, "rho": {"q1": 1.0}, "q2": {"q1": 1.0, "rho": 1.0}, "Kp": {"Kd": 1.0},
          "Kd": {"Kp": 1.0}, "wn_rad_s": {"zeta": 1.0}, "zeta": {"wn_rad_s": 1.0}}
_SINE = {"kind": "sinusoid", "amplitude_rad": 0.1, "frequency_hz": 1.0}
BOUNDS = [
    ("motors", "Jm", {}, ">=", "kg*m^2", True),
    ("motors", "bm", {}, ">=", "N*m*s/rad", True),
    ("motors", "kb", {}, ">=", "V*s/rad", True),
    ("motors", "km", {}, ">", "N*m/A", True),
    ("motors", "R", {}, ">", "ohm", True),
    ("motors", "V_max", {}, ">", "V", True),
    ("motors", "gear_ratio", {}, ">", "", True),
    ("motors", "r", {"gear_ratio": None}, ">", "", True),
    ("motors", "coulomb_pos", {}, ">=", "N*m", True),
    ("motors", "encoder_counts", {}, ">", "", True),
    ("motors", "L", {}, ">=", "H", True),
    ("motors", "I_max", {}, ">", "A", True),
    # one number or one per joint, as the CLI's --q1/--q2/--rho
    ("design", "q1", _GAINS["q1"], ">", "1/rad^2", True),
    ("design", "rho", _GAINS["rho"], ">", "", True),
    ("design", "q2", _GAINS["q2"], ">=", "", True),
    ("design", "Kp", _GAINS["Kp"], ">", "1/s^2", True),
    ("design", "Kd", _GAINS["Kd"], ">", "1/s", True),
    ("design", "wn_rad_s", _GAINS["wn_rad_s"], ">", "rad/s", True),
    ("design", "zeta", _GAINS["zeta"], ">", "", True),
    ("design", "prewarp_rad_s", {}, ">", "rad/s", False),
    ("design", "derivative_filter_tau_s", {}, ">", "s", False),
    ("design", "Ts_s", {"methods": ["tustin"]}, ">", "s", False),
    ("trajectory", "move_time_s", {}, ">", "s", False),
    ("trajectory", "amplitude_rad", _SINE, ">=", "rad", True),
    ("trajectory", "frequency_hz", _SINE, ">=", "Hz", True),
    ("simulation", "duration_s", {}, ">", "s", False),
    ("simulation", "encoder_counts", {"quantize": True}, ">", "counts/rev", True),
    ("simulation.mismatch", "payload_kg", {}, ">=", "kg", False),
    *[("simulation.mismatch", k, {}, ">", "", True)
      for k in ("mass_scale", "Jm_scale", "bm_scale", "km_scale", "kb_scale", "R_scale")],
]


def _with(section: str, extra: dict, key: str, value) -> dict:
    d = base()
    if section == "trajectory" and extra.get("kind") == "sinusoid":
        d["trajectory"] = {}
    if section == "simulation.mismatch":
        table = d.setdefault("simulation", {}).setdefault("mismatch", {})
    else:
        table = d.setdefault(section, {})
    for k, v in {**extra, key: value}.items():
        if v is None:
            table.pop(k, None)
        else:
            table[k] = v
    return d


@pytest.mark.parametrize("section, key, extra, bound, unit, per_joint", BOUNDS,
                         ids=[f"{b[0]}.{b[1]}" for b in BOUNDS])
def test_each_value_check_at_its_bound(section, key, extra, bound, unit, per_joint):
    where = f"{section}.{key}"
    u = f" {unit}" if unit else ""
    if bound == ">":
        assert message(_with(section, extra, key, 0.0)) == f"{where}: must be > 0{u}, got 0"
    else:
        _ok(_with(section, extra, key, 0.0))
        assert message(_with(section, extra, key, -1e-3)) == f"{where}: must be >= 0{u}, got -0.001"
    _ok(_with(section, extra, key, 1e-3))     # just above the bound (between 0 and 1)
    _ok(_with(section, extra, key, 7))        # an integer is a number
    assert message(_with(section, extra, key, math.nan)) == f"{where}: must be a finite number{u}, got nan"
    if per_joint:
        bad = 0.0 if bound == ">" else -1.0
        text = message(_with(section, extra, key, [1.0, bad]))
        assert text == f"{where}[1]: must be {bound} 0{u}, got {bad:g}"
        _ok(_with(section, extra, key, [1.0, 2.0, 3.0]))   # without the joint count any length passes
        assert message(_with(section, extra, key, [1.0, 2.0, 3.0]), n=2) == (
            f"{where}: must be one number or a list of 2 numbers (one per joint), got a list of 3")
        _ok(_with(section, extra, key, [1.0, 2.0]), n=2)
    else:
        assert schema_error(_with(section, extra, key, [1.0])).path == where  # one number, not a list


@pytest.mark.parametrize("key", ["q_start_rad", "q_end_rad"])
def test_angles_only_need_to_be_finite(key):
    _ok(changed(trajectory={key: -1e6}))
    assert message(changed(trajectory={key: math.inf})) == f"trajectory.{key}: must be a finite number rad, got inf"
    assert message(changed(trajectory={key: [0.0, -math.inf]})) == (
        f"trajectory.{key}[1]: must be a finite number rad, got -inf")


@pytest.mark.parametrize("key", ["offset_rad", "phase_rad"])
def test_sinusoid_offset_and_phase_only_need_to_be_finite(key):
    d = base()
    d["trajectory"] = {**_SINE, key: -7.0}
    _ok(d)
    d["trajectory"][key] = [0.0, math.nan]
    assert message(d) == f"trajectory.{key}[1]: must be a finite number rad, got nan"


def test_coulomb_neg_is_at_most_zero():
    _ok(changed(motors={"coulomb_neg": 0.0}))
    _ok(changed(motors={"coulomb_neg": -0.5}))
    _ok(changed(motors={"coulomb_neg": [-0.5, -1e-3]}))
    assert message(changed(motors={"coulomb_neg": 0.5})) == (
        "motors.coulomb_neg: must be >= 0 N*m (as -coulomb_neg), got -0.5")
    assert message(changed(motors={"coulomb_neg": [-0.1, 0.2]})) == (
        "motors.coulomb_neg[1]: must be >= 0 N*m (as -coulomb_neg), got -0.2")
    assert message(changed(motors={"coulomb_neg": [-0.1, -0.1, -0.1]}), n=2) == (
        "motors.coulomb_neg: must be one number or a list of 2 numbers (one per joint), got a list of 3")


def test_motors_gear_ratio_or_r_and_provenance():
    one = "motors: give exactly one of 'gear_ratio' (|G|) or 'r' (= 1/|G|)"
    assert message(changed(motors={"r": 0.0125})) == one
    assert message(changed(motors={"gear_ratio": None})) == one
    assert _ok(changed(motors={"gear_ratio": None, "r": 0.0125})).motors.r == 0.0125
    assert _ok(changed(motors={"provenance": {"R": ["assumed", "measured"]}}), n=2).motors.provenance == {
        "R": ["assumed", "measured"]}
    assert message(changed(motors={"provenance": {"kmm": ["a", "b"]}})) == (
        "motors.provenance.kmm: unknown motor parameter 'kmm'; did you mean 'km'?")
    assert message(changed(motors={"provenance": {"zzzz": ["a", "b"]}})) == (
        "motors.provenance.zzzz: unknown motor parameter 'zzzz'")
    _ok(changed(motors={"provenance": {"R": ["assumed"]}}))   # the count needs n
    assert message(changed(motors={"provenance": {"R": ["assumed"]}}), n=2) == (
        "motors.provenance.R: must list 2 labels, got 1")
    assert MotorsSection.model_validate(base()["motors"]).coulomb is False


def _robot(**keys) -> dict:
    d = base()
    d["robot"] = {k: v for k, v in {**d["robot"], **keys}.items() if v is not None}
    return d


def test_robot_is_exactly_one_of_builtin_urdf_dh():
    assert message(_robot(builtin="puma560")) == (
        "robot: give exactly one of 'builtin', 'urdf' or 'dh' (got builtin, dh)")
    assert message(_robot(dh=None)) == "robot: give exactly one of 'builtin', 'urdf' or 'dh'"
    builtin = _ok({"robot": {"builtin": "puma560", "name": "mine"}}).robot
    assert (builtin.builtin, builtin.name, builtin.n_joints) == ("puma560", "mine", None)
    assert message({"robot": {"builtin": "puma560", "name": "x", "joints": ["a"], "gravity": [0.0, 0.0, -9.8]}}) == (
        "robot.gravity: is not used with robot.builtin = 'puma560' (the built-in robot brings its own; copy its "
        "study file puma560.toml to change it)")
    urdf = _ok({"robot": {"urdf": "arm.urdf", "joints": ["j1", "j2", "j3"], "locked": {"finger": 0.02}}}).robot
    assert urdf.n_joints == 3 and urdf.locked == {"finger": 0.02}
    assert _ok({"robot": {"urdf": "arm.urdf"}}).robot.n_joints is None
    assert _ok(base()).robot.n_joints == 2
    for key, value in (("joints", ["j1"]), ("locked", {"finger": 0.0})):
        assert message(_robot(**{key: value})) == (
            f"robot.{key}: only used with robot.urdf (a DH table actuates every row)")


def test_robot_gravity_dh_rows_and_joint_limits():
    assert message(_robot(gravity=[0.0, -9.81])) == "robot.gravity: must be 3 numbers (m/s^2), got 2"
    assert message(_robot(gravity=[0.0, math.nan, 0.0])) == "robot.gravity[1]: must be finite, got nan"
    assert message(_robot(dh=[])) == "robot.dh: the DH table must have at least one row"
    assert message(_robot(joint_limits=[[-1.0, 0.0, 1.0], [-1.0, 1.0]])) == (
        "robot.joint_limits[0]: must be [lower, upper] in rad, got [-1.0, 0.0, 1.0]")
    assert message(_robot(joint_limits=[[-1.0, 1.0], [0.5, 0.5]])) == (
        "robot.joint_limits[1]: lower must be < upper (rad), got [0.5, 0.5]")
    assert message(_robot(joint_limits=[[-1.0, 1.0], [-math.inf, 1.0]])) == (
        "robot.joint_limits[1][0]: must be finite, got -inf")
    _ok(_robot(joint_limits=[[-1.0, 1.0]]))        # the count needs n
    assert message(_robot(joint_limits=[[-1.0, 1.0]]), n=2) == (
        "robot.joint_limits: must list 2 [lower, upper] pairs (one per joint), got 1")
    _ok(_robot(joint_limits=[[-1.0, 1.0], [-1.0, 1.0]]), n=2)


def test_dh_row_values():
    def row(**keys):
        d = base()
        d["robot"]["dh"][0].update(keys)
        return d
    assert message(row(a=math.nan)) == "robot.dh[0].a: must be finite, got nan"
    assert message(row(d=math.inf)) == "robot.dh[0].d: must be finite, got inf"
    assert message(row(alpha=-math.inf)) == "robot.dh[0].alpha: must be finite, got -inf"
    assert message(row(offset=math.nan)) == "robot.dh[0].offset: must be finite, got nan"
    assert message(row(m=-1.0)) == "robot.dh[0].m: must be a finite number >= 0 kg, got -1.0"
    assert message(row(com=[0.0, 0.0])) == "robot.dh[0].com: must be 3 finite numbers (m), got [0.0, 0.0]"
    assert message(row(I=[-1.0, 2.0, 3.0])) == (
        "robot.dh[0].I: must be positive semi-definite (a physical inertia tensor); its smallest principal moment "
        "is -1 kg*m^2")
    _ok(row(m=0.0, I=[0.0, 0.0, 0.0]))


def _design(**keys) -> dict:
    return changed(design=keys)


def test_design_gains_one_way_with_its_partner():
    assert message(_design(q1=1.0, rho=1.0, Kp=100.0)) == (
        "design: give the gains in exactly one way: LQR weights (q1, rho, q2) or PD gains (Kp, Kd) or natural "
        "frequency and damping (wn_rad_s, zeta); got design.q1, design.rho, design.Kp")
    assert message(_design(Kd=1.0, zeta=1.0)) == (
        "design: give the gains in exactly one way: LQR weights (q1, rho, q2) or PD gains (Kp, Kd) or natural "
        "frequency and damping (wn_rad_s, zeta); got design.Kd, design.zeta")
    lqr = " (LQR Q = diag(q1, q2), R = rho)"
    for keys, text in [({"q1": 1.0}, f"design.rho: required with design.q1{lqr}"),
                       ({"rho": 1.0}, f"design.q1: required with design.rho{lqr}"),
                       ({"q2": 1.0, "rho": 1.0}, f"design.q1: required with design.rho{lqr}"),
                       ({"q2": 1.0}, f"design.q1: required with design.q2{lqr}"),
                       ({"Kp": 1.0}, "design.Kd: required with design.Kp"),
                       ({"Kd": 1.0}, "design.Kp: required with design.Kd"),
                       ({"wn_rad_s": 1.0}, "design.zeta: required with design.wn_rad_s"),
                       ({"zeta": 1.0}, "design.wn_rad_s: required with design.zeta")]:
        assert message(_design(**keys)) == text
    ways = {"lqr": {}, "pd": {"Kp": 1.0, "Kd": 1.0}, "wn": {"wn_rad_s": 1.0, "zeta": 1.0}}
    for way, keys in ways.items():
        assert _ok(_design(**keys)).design.gain_way == way
    assert _ok(_design(q1=1.0, rho=1.0)).design.gain_way == "lqr"


def test_design_factor_range_methods_delays():
    assert message(_design(factor_range=[10.0, 15.0, 20.0])) == (
        "design.factor_range: must be [f_lo, f_hi], got a list of 3")
    assert message(_design(factor_range=[2.0, 20.0])) == "design.factor_range[0]: must be > 2, got 2"
    assert message(_design(factor_range=[10.0, 2.0])) == "design.factor_range[1]: must be > 2, got 2"
    assert message(_design(factor_range=[20.0, 10.0])) == (
        "design.factor_range: must satisfy 2 < f_lo <= f_hi, got [20.0, 10.0]")
    assert _ok(_design(factor_range=[3.0, 3.0])).design.factor_range == [3.0, 3.0]   # f_lo == f_hi, just above 2
    assert message(_design(methods=["tustin", "backward", "tustin"])) == (
        "design.methods: lists a method twice: ['tustin', 'backward', 'tustin']")
    assert message(_design(methods=["tustin", "pre_warp"])) == (
        f"design.methods[1]: unknown method 'pre_warp'; did you mean 'prewarp'? Allowed: {_METHODS}")
    assert message(_design(methods=[])) == f"design.methods: must list at least one of {_METHODS}"
    assert message(_design(delays_samples=[])) == (
        "design.delays_samples: must list at least one delay (samples, e.g. [0, 1])")
    assert message(_design(delays_samples=[1, -1])) == (
        "design.delays_samples[1]: must be an integer >= 0 samples, got -1")
    assert _ok(_design(delays_samples=[0])).design.delays_samples == [0]
    assert message(_design(compare_Ts_s=[0.02, 0.0])) == "design.compare_Ts_s[1]: must be > 0 s, got 0"
    assert _ok(_design(compare_Ts_s=[1e-3])).design.compare_Ts_s == [1e-3]
    auto = _ok(_design(Ts_s="auto")).design
    assert auto.Ts_s == "auto" and auto.fixed_Ts_s is None
    assert _ok(_design(Ts_s=0.005)).design.fixed_Ts_s == 0.005


def test_design_prewarp_rule_of_each_period():
    # 400 rad/s * 0.01 s = 4 > pi; the default methods include prewarp
    assert message(_design(prewarp_rad_s=400.0)) == (
        "design.prewarp_rad_s: prewarp_rad_s * Ts_s must be < pi (prewarp_rad_s < pi/Ts = 314.159 rad/s for Ts = "
        "0.01 s); got prewarp_rad_s = 400 rad/s, product 4")
    assert message(_design(compare_Ts_s=[0.02, 0.5])) == (
        "design.compare_Ts_s[1]: prewarp_rad_s * Ts_s must be < pi (prewarp_rad_s < pi/Ts = 6.28319 rad/s for Ts = "
        "0.5 s); got prewarp_rad_s = 20 rad/s, product 10")
    # not designed with prewarp: the design does not check it (the simulated method is the study's check)
    _ok(_design(prewarp_rad_s=400.0, methods=["tustin"]))
    # Ts "auto": the compared periods are still checked, the automatic one later
    _ok(_design(prewarp_rad_s=400.0, Ts_s="auto", compare_Ts_s=[0.001]))
    assert schema_error(_design(prewarp_rad_s=400.0, Ts_s="auto")).path == "design.compare_Ts_s[0]"


def _trajectory(**keys) -> dict:
    d = base()
    d["trajectory"] = keys
    return d


def test_trajectory_keys_of_the_kind():
    assert message(_trajectory(kind="sinusoid", amplitude_rad=0.1)) == (
        "trajectory.frequency_hz: required for kind = 'sinusoid'")
    assert message(_trajectory(kind="sinusoid", frequency_hz=0.1)) == (
        "trajectory.amplitude_rad: required for kind = 'sinusoid'")
    assert message(_trajectory(kind="via_points", durations_s=1.0)) == (
        "trajectory.points_rad: required for kind = 'via_points'")
    assert message(_trajectory(kind="via_points", points_rad=[0.0, 1.0])) == (
        "trajectory.durations_s: required for kind = 'via_points'")
    assert message(_trajectory(kind="csv")) == (
        "trajectory.csv: required for kind = 'csv' (a path relative to the study file)")
    assert message(_trajectory(kind="csv", csv="t.csv", move_time_s=1.0)) == (
        "trajectory.move_time_s: is not used by kind = 'csv' (it belongs to kind 'quintic')")
    assert message(_trajectory(kind="quintic", csv_bc="natural")) == (
        "trajectory.csv_bc: is not used by kind = 'quintic' (it belongs to kind 'csv')")
    assert _ok(_trajectory(kind="csv", csv="t.csv", check_limits=False)).trajectory.csv == "t.csv"


def test_trajectory_via_points():
    assert message(_trajectory(kind="via_points", points_rad=[0.0], durations_s=1.0)) == (
        "trajectory.points_rad: needs at least 2 points, got 1")
    two = _ok(_trajectory(kind="via_points", points_rad=[0.0, [0.1, 0.2]], durations_s=0.5)).trajectory
    assert two.points_rad == [0.0, [0.1, 0.2]]
    assert message(_trajectory(kind="via_points", points_rad=[0.0, [0.1, math.inf]], durations_s=1.0)) == (
        "trajectory.points_rad[1][1]: must be a finite number rad, got inf")
    assert message(_trajectory(kind="via_points", points_rad=[0.0, [0.1, 0.2, 0.3]], durations_s=1.0), n=2) == (
        "trajectory.points_rad[1]: must be one number or a list of 2 numbers (one per joint), got a list of 3")
    # one duration per move between two consecutive points
    assert message(_trajectory(kind="via_points", points_rad=[0.0, 1.0, 2.0], durations_s=[1.0])) == (
        "trajectory.durations_s: must be one number or a list of 2 numbers (one per move between two points), "
        "got a list of 1")
    _ok(_trajectory(kind="via_points", points_rad=[0.0, 1.0, 2.0], durations_s=[1.0, 1e-3]))
    assert message(_trajectory(kind="via_points", points_rad=[0.0, 1.0, 2.0], durations_s=[1.0, 0.0])) == (
        "trajectory.durations_s[1]: must be > 0 s, got 0")
    assert message(_trajectory(kind="via_points", points_rad=[0.0, 1.0], durations_s=0.0)) == (
        "trajectory.durations_s: must be > 0 s, got 0")


def test_mismatch_payload_position_and_simulation_keys():
    def sim(**keys):
        return changed(simulation=keys)
    assert message(sim(mismatch={"payload_com_m": [0.0, 0.1]})) == (
        "simulation.mismatch.payload_com_m: must be 3 numbers (m), got 2")
    assert message(sim(mismatch={"payload_com_m": [math.nan, 0.0, 0.1]})) == (
        "simulation.mismatch.payload_com_m[0]: must be finite, got nan")
    assert message(sim(method="tustn")) == (
        f"simulation.method: unknown method 'tustn'; did you mean 'tustin'? Allowed: {_METHODS}")
    assert _ok(sim(method="backward")).simulation.method == "backward"
    assert message(sim(delay_samples=-1)) == "simulation.delay_samples: must be an integer >= 0 samples, got -1"
    assert _ok(sim(delay_samples=0)).simulation.delay_samples == 0
    assert message(sim(encoder_counts=1024)) == (
        "simulation.encoder_counts: is only used with simulation.quantize = true")
    assert _ok(sim(encoder_counts=[1024, 2048], quantize=True)).simulation.encoder_counts == [1024, 2048]
