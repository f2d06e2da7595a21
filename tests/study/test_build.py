"""dfl.study.build: the checks of :class:`Study` across sections, files and joint limits, with the whole message."""

from __future__ import annotations

import math
import shutil
from pathlib import Path

import numpy as np
import pytest
from test_study import write_study

from dfl.study import StudyError, load_study, parse_study
from dfl.study.builtins import _builtin_schema

from ._util import base, changed

ROOT = Path(__file__).resolve().parents[2]
HINT = " (set trajectory.check_limits = false to allow it)"


def _load(tmp_path, data, files=None, check=True):
    for name, content in (files or {}).items():
        p = tmp_path / name
        p.write_bytes(content) if isinstance(content, bytes) else p.write_text(content)
    study = load_study(write_study(tmp_path, data))
    return study.check() if check else study


def _error(tmp_path, data, files=None, check=True) -> StudyError:
    with pytest.raises(StudyError) as err:
        _load(tmp_path, data, files, check)
    assert str(err.value) == f"{err.value.path}: {err.value.message}"
    return err.value


def test_duration_of_at_least_one_sampling_period(tmp_path):
    e = _error(tmp_path, changed(simulation={"duration_s": 0.0099}))
    assert str(e) == "simulation.duration_s: must be at least one sampling period (design.Ts_s = 0.01 s), got 0.0099 s"
    assert _load(tmp_path, changed(simulation={"duration_s": 0.01})).simulation_options().duration_s == 0.01
    # Ts_s = "auto": the period is chosen later (the paper's gains give 0.00966 s)
    _load(tmp_path, changed(design={"Ts_s": "auto"}, simulation={"duration_s": 0.05}))


def test_simulated_prewarp_method_checks_the_rule_the_design_does_not(tmp_path):
    # not designed with prewarp and not simulated with it: 400 rad/s * 0.01 s = 4 > pi is no error
    d = changed(design={"methods": ["tustin", "backward"], "prewarp_rad_s": 400.0})
    s = _load(tmp_path, d)
    assert s.simulation_method == "tustin"
    d["simulation"]["method"] = "backward"
    assert _load(tmp_path, d).simulation_method == "backward"
    d["design"]["methods"] = ["backward", "tustin"]
    del d["simulation"]["method"]
    assert _load(tmp_path, d).simulation_method == "backward"   # the first designed method
    d["simulation"]["method"] = "prewarp"
    assert str(_error(tmp_path, d)) == (
        "design.prewarp_rad_s: prewarp_rad_s * Ts_s must be < pi (prewarp_rad_s < pi/Ts = 314.159 rad/s for Ts = "
        "0.01 s); got prewarp_rad_s = 400 rad/s, product 4")


def test_quantization_takes_the_counts_of_either_section(tmp_path):
    assert str(_error(tmp_path, changed(simulation={"quantize": True}))) == (
        "simulation.quantize: needs encoder counts: set simulation.encoder_counts or motors.encoder_counts "
        "(counts per motor revolution)")
    s = _load(tmp_path, changed(simulation={"quantize": True}, motors={"encoder_counts": 1000}))
    assert s.simulation_options().encoder_counts == (1000.0, 1000.0)
    s = _load(tmp_path, changed(simulation={"quantize": True, "encoder_counts": [500, 800]}))
    assert s.simulation_options().encoder_counts == (500.0, 800.0)


def test_mismatch_coulomb_needs_a_coulomb_table(tmp_path):
    assert str(_error(tmp_path, changed(simulation={"mismatch": {"coulomb": True}}))) == (
        "simulation.mismatch.coulomb: the motor table has no Coulomb friction (motors.coulomb_pos and "
        "motors.coulomb_neg are 0)")
    # either side of the table is enough, on any joint
    _load(tmp_path, changed(simulation={"mismatch": {"coulomb": True}}, motors={"coulomb_pos": [0.0, 0.01]}))
    _load(tmp_path, changed(simulation={"mismatch": {"coulomb": True}}, motors={"coulomb_neg": [-0.01, 0.0]}))


def test_quintic_ends_at_and_beyond_the_joint_limits(tmp_path):
    # the limits of BASE are [-2.8, 2.8] and [-2.6, 2.6] rad; a limit itself is inside
    # (the parameters' check; the sampled quintic of check() ends a rounding error past an end at the limit)
    _load(tmp_path, changed(trajectory={"q_start_rad": [-2.8, -2.6], "q_end_rad": [2.8, 2.6]}), check=False)
    e = _error(tmp_path, changed(trajectory={"q_end_rad": [2.9, 2.7]}))
    assert str(e) == ("trajectory.q_end_rad[0]: 2.9 rad for joint 1 is outside its joint limits [-2.8, 2.8] rad"
                      + HINT)   # the first joint outside
    e = _error(tmp_path, changed(trajectory={"q_start_rad": -2.7}))
    assert str(e) == "trajectory.q_start_rad: -2.7 rad for joint 2 is outside its joint limits [-2.6, 2.6] rad" + HINT
    _load(tmp_path, changed(trajectory={"q_start_rad": -2.7, "check_limits": False}))


def test_sinusoid_extremes_against_the_joint_limits(tmp_path):
    def sine(**keys):
        d = base()
        d["trajectory"] = {"kind": "sinusoid", "frequency_hz": 1.0, **keys}
        return d
    e = _error(tmp_path, sine(offset_rad=1.0, amplitude_rad=[0.5, 2.0]))
    assert str(e) == ("trajectory.amplitude_rad[1]: offset_rad + amplitude_rad = 3 rad for joint 2 is outside its "
                      "joint limits [-2.6, 2.6] rad" + HINT)
    e = _error(tmp_path, sine(offset_rad=-1.0, amplitude_rad=2.0))
    assert str(e) == ("trajectory.amplitude_rad: offset_rad - amplitude_rad = -3 rad for joint 1 is outside its "
                      "joint limits [-2.8, 2.8] rad" + HINT)
    _load(tmp_path, sine(offset_rad=[0.8, -0.6], amplitude_rad=2.0))   # reaching 2.8 and -2.6 exactly


def test_via_points_rest_is_checked_at_the_points_and_c2_along_the_spline(tmp_path):
    def via(points, durations, continuity="rest", duration_s=2.0):
        d = changed(simulation={"duration_s": duration_s})
        d["trajectory"] = {"kind": "via_points", "points_rad": points, "durations_s": durations,
                           "continuity": continuity}
        return d
    e = _error(tmp_path, via([0.0, [0.5, 2.7], 0.0], 0.5), check=False)
    assert str(e) == ("trajectory.points_rad[1][1]: 2.7 rad for joint 2 is outside its joint limits [-2.6, 2.6] rad"
                      + HINT)
    e = _error(tmp_path, via([0.0, 2.9, 0.0], [0.5, 0.5]), check=False)
    assert e.path == "trajectory.points_rad[1]"
    rest = _load(tmp_path, via([0.0, 2.0, 2.0, 0.0], [0.05, 1.0, 0.05]), check=False)
    assert rest._trajectory is None          # settled by its points: nothing built at load
    # the C2 spline through the same points overshoots past 2.6 rad: found when the study is loaded,
    # also after the simulated time (the spline's own duration is what is checked)
    for duration_s in (2.0, 0.01):
        e = _error(tmp_path, via([0.0, 2.0, 2.0, 0.0], [0.05, 1.0, 0.05], "c2", duration_s), check=False)
        assert e.path == "trajectory.points_rad" and str(e).endswith(HINT) and "leaves the joint limits" in str(e)
    # the durations of a C2 spline are one per move (a list of 3 for 4 points)
    s = _load(tmp_path, via([0.0, 1.0, 1.0, 0.0], [0.5, 1.0, 0.5], "c2"), check=False)
    np.testing.assert_allclose(s.trajectory().evaluate(np.array([0.5, 1.5, 2.0]))[0],
                               [[1.0, 1.0], [1.0, 1.0], [0.0, 0.0]], atol=1e-12)


def test_csv_file_checks(tmp_path):
    def csv(name):
        d = base()
        d["trajectory"] = {"kind": "csv", "csv": name}
        return d
    e = _error(tmp_path, csv("nope.csv"), check=False)
    assert str(e) == (f"trajectory.csv: file not found: {tmp_path / 'nope.csv'} (relative paths are resolved "
                      f"against the study file's folder {tmp_path})")
    e = _error(tmp_path, csv("u.csv"), {"u.csv": b"t_s,q\xff\n0,0,0\n"}, check=False)
    assert str(e).startswith(f"trajectory.csv: cannot read {tmp_path / 'u.csv'}: 'utf-8' codec can't decode byte 0xff")
    e = _error(tmp_path, csv("n.csv"), {"n.csv": "\n\n0,0,0\n1,0.1,0.1\n"}, check=False)
    assert str(e) == (f"trajectory.csv: {tmp_path / 'n.csv'}: the first row must be a header (column names such as "
                      "t_s, q1_rad, ...); it holds numbers: 0, 0, 0")
    e = _error(tmp_path, csv("e.csv"), {"e.csv": ""}, check=False)   # no first row: the reader's own message
    assert e.path == "trajectory.csv" and "the file is empty" in str(e)
    s = _load(tmp_path, csv("ok.csv"), {"ok.csv": "t_s,q1_rad,q2_rad\n0,0,0\n1,0.4,-0.2\n"}, check=False)
    assert s._trajectory is not None        # a spline: built and checked at load
    np.testing.assert_allclose(s.trajectory().evaluate(np.array([1.0]))[0], [[0.4, -0.2]], atol=1e-12)


def test_joint_count_and_urdf_errors(tmp_path):
    d = changed(robot={"joint_limits": [[-1.0, 1.0]] * 3})
    assert str(_error(tmp_path, d, check=False)) == (
        "robot.joint_limits: must list 2 [lower, upper] pairs (one per joint), got 3")
    shutil.copy(ROOT / "examples" / "ur5" / "ur5.urdf", tmp_path / "ur5.urdf")
    d = base()
    d["robot"] = {"urdf": "nowhere.urdf"}
    assert str(_error(tmp_path, d, check=False)) == (
        f"robot.urdf: file not found: {tmp_path / 'nowhere.urdf'} (relative paths are resolved against the "
        f"study file's folder {tmp_path})")
    d["robot"] = {"urdf": "example-robot-data:nosuch/x.urdf"}
    e = _error(tmp_path, d, check=False)
    assert e.path == "robot.urdf" and str(e).endswith(
        "nosuch/x.urdf (relative paths are resolved against the example-robot-data package)")
    d["robot"] = {"urdf": "ur5.urdf", "joint_limits": [[-1.0, 1.0]]}
    assert str(_error(tmp_path, d, check=False)) == (
        "robot.joint_limits: joint_limits must have shape (6, 2), got (1, 2)")
    d["robot"] = {"urdf": "ur5.urdf", "joints": ["nosuch"]}
    e = _error(tmp_path, d, check=False)
    assert e.path == "robot.joints" and "joint 'nosuch' is not a joint of" in str(e)
    d["robot"] = {"urdf": "bin.urdf"}
    e = _error(tmp_path, d, {"bin.urdf": b"\xff\xfe<robot/>"}, check=False)
    assert str(e) == "robot.urdf: 'utf-8' codec can't decode byte 0xff in position 0: invalid start byte"


def test_arm_names(tmp_path):
    shutil.copy(ROOT / "examples" / "ur5" / "ur5.urdf", tmp_path / "ur5.urdf")
    assert _load(tmp_path, base(), check=False).arm().name == "base"          # the study's name
    assert _load(tmp_path, changed(robot={"name": "arm1"}), check=False).arm().name == "arm1"
    d = base()
    d["robot"] = {"urdf": "ur5.urdf"}
    del d["trajectory"]
    s = _load(tmp_path, d, check=False)
    assert s.arm().name == "ur5" and s.arm() is s.arm() and s.n == 6      # the URDF's name, built once
    d["robot"]["name"] = "mine"
    assert _load(tmp_path, d, check=False).arm().name == "mine"


def test_builtin_robot_brings_motors_and_trajectory_unless_given():
    s = parse_study('[robot]\nbuiltin = "so101"\n')
    own = _builtin_schema("so101")
    assert s.motors_section == own.motors and s.trajectory_section == own.trajectory
    assert s.trajectory_section.q_end_rad == [0.5] * 5   # not the default 0.7
    s = parse_study('[robot]\nbuiltin = "so101"\n[trajectory]\nq_end_rad = 0.2\n')
    assert s.trajectory_section.q_end_rad == 0.2 and s.trajectory_section.move_time_s == 1.0
    with pytest.raises(StudyError) as err:
        parse_study('[robot]\nbuiltin = "so101"\n[motors]\nJm = 1e-5\n')
    # a [motors] of the file replaces the robot's whole table: its required keys are missing
    assert err.value.path.startswith("motors.") and str(err.value).endswith(": required key is missing")


def test_check_reports_the_plant_errors_under_simulation(tmp_path):
    e = _error(tmp_path, changed(simulation={"mismatch": {"payload_kg": 1e30}}))
    assert e.path == "simulation" and str(e).startswith("simulation: base (payload 1e+30 kg): the inertia matrix")
    assert math.isfinite(_load(tmp_path, changed(simulation={"mismatch": {"payload_kg": 1.0}})).n)


def test_example_robot_data_path_without_the_package(tmp_path, monkeypatch):
    from importlib import metadata

    real = metadata.distribution

    def distribution(name):
        if name == "example-robot-data":
            raise metadata.PackageNotFoundError(name)
        return real(name)
    monkeypatch.setattr(metadata, "distribution", distribution)
    d = base()
    d["robot"] = {"urdf": "example-robot-data:ur_description/urdf/ur5_robot.urdf"}
    assert str(_error(tmp_path, d, check=False)) == (
        "robot.urdf: the built-in arms need the package example-robot-data (pip install example-robot-data)")
