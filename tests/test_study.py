"""Study files: round trip with the built-in PUMA 560, defaults = the paper's scenario,
the template, `dfl init` / `dfl validate`, and bad files failing with the key path."""

from __future__ import annotations

import copy
import dataclasses
import math
import os
import re
import tomllib
from pathlib import Path

import numpy as np
import pytest

import dfl
from dfl.cli import build_parser, main
from dfl.study import (StudyError, SimulationOptions, builtin_study_path, load_study, parse_study,
                       reference_markdown, template_text, write_template)

ROOT = Path(__file__).resolve().parents[1]
RNG = np.random.default_rng(11)


# ----------------------------------------------------------------------------- a tiny TOML writer
def _value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        if math.isnan(v):
            return "nan"
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        return repr(v)
    if isinstance(v, int):
        return str(v)
    if isinstance(v, str):
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(v, list):
        return "[" + ", ".join(_value(x) for x in v) + "]"
    raise TypeError(v)


def to_toml(data: dict) -> str:
    lines: list[str] = []

    def emit(prefix: str, table: dict):
        scalars = {k: v for k, v in table.items()
                   if not isinstance(v, dict) and not (isinstance(v, list) and v and isinstance(v[0], dict))}
        if prefix:
            lines.append(f"[{prefix}]")
        lines.extend(f"{k} = {_value(v)}" for k, v in scalars.items())
        lines.append("")
        for k, v in table.items():
            name = f"{prefix}.{k}" if prefix else k
            if isinstance(v, dict):
                emit(name, v)
            elif isinstance(v, list) and v and isinstance(v[0], dict):
                for row in v:
                    lines.append(f"[[{name}]]")
                    lines.extend(f"{rk} = {_value(rv)}" for rk, rv in row.items())
                    lines.append("")

    emit("", data)
    return "\n".join(lines)


#: A valid two-joint DH study (fast to load): the base every bad file mutates.
BASE = {
    "study": {"name": "base"},
    "robot": {
        "gravity": [0.0, -9.81, 0.0],
        "joint_limits": [[-2.8, 2.8], [-2.6, 2.6]],
        "dh": [
            {"a": 1.0, "d": 0.0, "alpha": 0.0, "m": 2.0, "com": [-0.5, 0.0, 0.0], "I": [0.0, 0.1667, 0.1667]},
            {"a": 0.8, "d": 0.0, "alpha": 0.0, "m": 1.5, "com": [-0.4, 0.0, 0.0], "I": [0.0, 0.08, 0.08]},
        ],
    },
    "motors": {"Jm": 5e-5, "bm": 1e-4, "km": 0.05, "kb": 0.05, "R": 1.2, "gear_ratio": 80.0, "V_max": 24.0},
    "design": {"Ts_s": 0.01},
    "trajectory": {"kind": "quintic", "q_start_rad": 0.0, "q_end_rad": [0.5, 0.7], "move_time_s": 1.0},
    "simulation": {"duration_s": 2.0},
}


def base():
    return copy.deepcopy(BASE)


def write_study(tmp_path, data, name="study.toml") -> Path:
    p = tmp_path / name
    p.write_text(to_toml(data) if isinstance(data, dict) else data)
    return p


def test_the_base_study_is_valid(tmp_path):
    s = load_study(write_study(tmp_path, base())).check()
    assert s.n == 2


# ----------------------------------------------------------------------------- round trip
def test_shipped_puma560_study_gives_the_builtin_objects():
    study = load_study(builtin_study_path("puma560"))
    plant, ref = study.plant(), dfl.puma560()
    assert plant.n == ref.n == 6
    for name in ("Jm", "bm", "kb", "km", "R", "r", "V_max"):
        np.testing.assert_array_equal(getattr(plant.motors, name), getattr(ref.motors, name))
    for _ in range(10):
        q, qd = RNG.uniform(-2, 2, 6), RNG.uniform(-3, 3, 6)
        np.testing.assert_array_equal(plant.D(q), ref.D(q))
        np.testing.assert_array_equal(plant.h(q, qd), ref.h(q, qd))


def test_shipped_puma560_design_is_the_default_design_spec():
    from dfl.design import DesignSpec

    spec = load_study(builtin_study_path("puma560")).design_spec()
    default = DesignSpec()
    # The file spells the paper's LQR weights out; DesignSpec() leaves them to its defaults.
    assert spec.lqr_weights() == default.lqr_weights() == {"q1": 1e6, "q2": 0.0, "rho": 1.0}
    assert dataclasses.replace(spec, q1=None, q2=None, rho=None) == default
    np.testing.assert_array_equal(spec.gains().Kp, default.gains().Kp)
    np.testing.assert_array_equal(spec.gains().Kd, default.gains().Kd)


def test_omitted_sections_default_to_the_paper_scenario(tmp_path):
    from dfl.design import DesignSpec
    from dfl.simulate import paper_trajectory

    minimal = parse_study('[robot]\nbuiltin = "puma560"\n')
    shipped = load_study(builtin_study_path("puma560"))
    assert minimal.design_spec() == DesignSpec(n_joints=6)
    assert minimal.simulation_options() == shipped.simulation_options() == SimulationOptions(
        duration_s=2.0, Ts_s=0.01, method="tustin", delay_samples=0, velocity="sampled", saturate=True,
        mass_scale=(1.0,) * 6)
    t = np.linspace(0.0, 2.5, 251)
    for s in (minimal, shipped):
        for a, b in zip(s.trajectory().evaluate(t), paper_trajectory(6).evaluate(t)):
            np.testing.assert_array_equal(a, b)
    # And for a DH robot of another size the design default is the same, for its n.
    d = base()
    del d["design"], d["trajectory"], d["simulation"]
    assert load_study(write_study(tmp_path, d)).design_spec() == DesignSpec(n_joints=2)


def test_builtin_robot_keeps_its_motors_unless_given():
    s = parse_study('[robot]\nbuiltin = "puma560"\n[motors]\nJm = 1e-4\nkb = 0.1\nkm = 0.1\nR = 1.0\n'
                    'gear_ratio = 50\nV_max = 24\n')
    assert np.all(s.plant().motors.r == 1 / 50)
    with pytest.raises(StudyError) as err:
        parse_study('[robot]\nbuiltin = "puma560"\ngravity = [0.0, 0.0, -9.8]\n')
    assert err.value.path == "robot.gravity"


# ----------------------------------------------------------------------------- design / simulation objects
@pytest.mark.parametrize("gains, Kp, Kd", [
    ({"q1": 1e4, "rho": 1.0}, 100.0, math.sqrt(200.0)),  # Kd = sqrt(2 sqrt(q1/rho))
    ({"Kp": [400.0, 900.0], "Kd": [40.0, 60.0]}, [400.0, 900.0], [40.0, 60.0]),
    ({"wn_rad_s": 10.0, "zeta": 1.0}, 100.0, 20.0),
])
def test_each_gain_way_gives_its_gains(tmp_path, gains, Kp, Kd):
    d = base()
    d["design"].update(gains)
    spec = load_study(write_study(tmp_path, d)).design_spec()
    np.testing.assert_allclose(spec.gains().Kp, np.broadcast_to(Kp, (2,)), rtol=1e-12)
    np.testing.assert_allclose(spec.gains().Kd, np.broadcast_to(Kd, (2,)), rtol=1e-12)


def test_simulation_options_carry_every_key(tmp_path):
    d = base()
    d["motors"]["encoder_counts"] = 1024
    d["motors"]["coulomb_pos"] = 0.01
    d["motors"]["coulomb_neg"] = -0.01
    d["design"].update({"methods": ["prewarp", "tustin"], "prewarp_rad_s": 15.0})
    d["simulation"].update({"duration_s": 1.5, "delay_samples": 1, "velocity_source": "backward_difference",
                            "quantize": True, "saturate": False,
                            "mismatch": {"mass_scale": 1.1, "payload_kg": 0.5, "km_scale": [0.9, 1.0],
                                         "R_scale": 1.2, "coulomb": True}})
    s = load_study(write_study(tmp_path, d))
    o = s.simulation_options()
    assert (o.duration_s, o.Ts_s, o.method, o.prewarp_rad_s, o.delay_samples, o.velocity, o.saturate) == (
        1.5, 0.01, "prewarp", 15.0, 1, "backward_difference", False)
    assert o.encoder_counts == (1024.0, 1024.0)
    assert o.mass_scale == (1.1, 1.1) and o.payload_kg == 0.5 and o.coulomb
    assert dict(o.motor_scale) == {"km": (0.9, 1.0), "R": (1.2, 1.2)}
    assert o.has_mismatch
    assert o.digital_kwargs() | {"encoder_counts": None} == {
        "delay_samples": 1, "encoder_counts": None, "velocity": "backward_difference", "saturate": False}
    assert o.discretize_kwargs() == {"Ts": 0.01, "method": "prewarp", "prewarp": 15.0}
    true, model = s.simulation_plants()
    assert model.motors.coulomb_pos is not None and not model.motors.has_coulomb
    assert true.motors.has_coulomb
    np.testing.assert_allclose(true.motors.km, model.motors.km * [0.9, 1.0])
    np.testing.assert_allclose(true.arm.link_masses(), model.arm.link_masses() * 1.1 + [0.0, 0.5])
    hash(o)  # plain, hashable data


def test_auto_sampling_period_uses_the_factor_range(tmp_path):
    d = base()
    d["design"]["Ts_s"] = "auto"
    s = load_study(write_study(tmp_path, d))
    assert s.design_spec().Ts is None
    # Paper gains: bandwidth 65.0 rad/s -> longest period 2 pi / (10 * 65.0) = 0.00966 s.
    assert s.simulation_options().Ts_s == pytest.approx(0.00966, abs=2e-5)


def test_via_points_sinusoid_and_csv_trajectories(tmp_path):
    d = base()
    d["trajectory"] = {"kind": "via_points", "points_rad": [0.0, [0.4, -0.2], 0.1], "durations_s": [0.5, 0.7],
                       "continuity": "c2"}
    s = load_study(write_study(tmp_path, d))
    q, qd, _ = s.trajectory().evaluate(np.array([0.0, 0.5, 1.2]))
    np.testing.assert_allclose(q, [[0.0, 0.0], [0.4, -0.2], [0.1, 0.1]], atol=1e-12)

    d["trajectory"] = {"kind": "sinusoid", "amplitude_rad": 0.3, "frequency_hz": [0.5, 1.0], "offset_rad": 0.1}
    s = load_study(write_study(tmp_path, d))
    q, _, _ = s.trajectory().evaluate(np.array([0.5]))
    np.testing.assert_allclose(q, [[0.1 + 0.3 * math.sin(math.pi / 2), 0.1 + 0.3 * math.sin(math.pi)]], atol=1e-12)

    (tmp_path / "traj.csv").write_text("t_s,q1_rad,q2_rad\n0,0,0\n0.5,0.2,0.1\n1.0,0.4,0.2\n")
    d["trajectory"] = {"kind": "csv", "csv": "traj.csv"}
    s = load_study(write_study(tmp_path, d)).check()
    q, _, _ = s.trajectory().evaluate(np.array([1.0]))
    np.testing.assert_allclose(q, [[0.4, 0.2]], atol=1e-12)
    assert "traj.csv, 3 samples" in s.summary()


def test_check_limits_false_allows_an_outside_trajectory(tmp_path):
    d = base()
    d["trajectory"].update({"q_end_rad": [0.5, 3.0], "check_limits": False})
    d["simulation"]["duration_s"] = 1.0
    load_study(write_study(tmp_path, d))  # no error


# ----------------------------------------------------------------------------- bad files
def _set(path, value):
    def mutate(d):
        keys = path.split(".")
        t = d
        for k in keys[:-1]:
            t = t.setdefault(k, {}) if not k.isdigit() else t[int(k)]
        t[keys[-1]] = value
    return mutate


def _delete(path):
    def mutate(d):
        keys = path.split(".")
        t = d
        for k in keys[:-1]:
            t = t[k]
        del t[keys[-1]]
    return mutate


def _both(*fns):
    def mutate(d):
        for f in fns:
            f(d)
    return mutate


PRISMATIC = """<?xml version="1.0"?>
<robot name="slider">
  <link name="base"/>
  <joint name="rail" type="prismatic"><parent link="base"/><child link="carriage"/>
    <axis xyz="1 0 0"/><limit lower="0" upper="1" effort="10" velocity="1"/></joint>
  <link name="carriage"><inertial><mass value="1"/>
    <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial></link>
</robot>
"""


def _urdf(name, text):
    def mutate(d, tmp_path=None):
        d["robot"] = {"urdf": name}
        d["__files__"] = {name: text} if text is not None else {}
    return mutate


def _csv(text, **extra):
    def mutate(d):
        d["trajectory"] = {"kind": "csv", "csv": "traj.csv", **extra}
        d["__files__"] = {"traj.csv": text}
    return mutate


# (case id, mutation of BASE, expected key path, text the message must contain)
BAD = [
    ("missing-robot-section", _delete("robot"), "robot", "required"),
    ("missing-motors-section", _delete("motors"), "motors", "required section is missing"),
    ("wrong-type-string", _set("motors.R", "one ohm"), "motors.R", "a number or a list"),
    ("wrong-type-bool", _set("design.Ts_s", True), "design.Ts_s", "got true"),
    ("negative-R", _set("motors.R", [1.2, -1.0]), "motors.R[1]", "> 0 ohm"),
    ("zero-km", _set("motors.km", 0.0), "motors.km", "> 0"),
    ("zero-gear-ratio", _set("motors.gear_ratio", [80.0, 0.0]), "motors.gear_ratio[1]", "> 0"),
    ("negative-Jm", _set("motors.Jm", -1e-5), "motors.Jm", ">= 0"),
    ("nan-Jm", _set("motors.Jm", [float("nan"), 5e-5]), "motors.Jm[0]", "finite"),
    ("inf-V_max", _set("motors.V_max", float("inf")), "motors.V_max", "finite"),
    ("negative-link-mass", _set("robot.dh.1.m", -1.5), "robot.dh[1].m", ">= 0"),
    ("inertia-not-psd", _set("robot.dh.0.I", [[1.0, 2.0, 0.0], [2.0, 1.0, 0.0], [0.0, 0.0, 1.0]]),
     "robot.dh[0].I", "positive semi-definite"),
    ("unknown-key-motors", _set("motors.V_maxx", 24.0), "motors.V_maxx", "did you mean 'V_max'"),
    ("unknown-section", _set("desing", {"Ts_s": 0.01}), "desing", "did you mean 'design'"),
    ("unknown-key-design", _set("design.Ts", 0.01), "design.Ts", "did you mean 'Ts_s'"),
    ("unknown-key-trajectory", _set("trajectory.move_time", 1.0), "trajectory.move_time",
     "did you mean 'move_time_s'"),
    ("unknown-key-mismatch", _set("simulation.mismatch", {"payload": 1.0}), "simulation.mismatch.payload",
     "did you mean 'payload_kg'"),
    ("unknown-key-dh-row", _set("robot.dh.0.mass", 2.0), "robot.dh[0].mass", "unknown key"),
    ("wrong-array-length-motors", _set("motors.Jm", [5e-5, 5e-5, 5e-5]), "motors.Jm", "list of 2"),
    ("wrong-array-length-trajectory", _set("trajectory.q_end_rad", [0.1, 0.2, 0.3]), "trajectory.q_end_rad",
     "list of 2"),
    ("joint-limits-count", _set("robot.joint_limits", [[-1.0, 1.0]]), "robot.joint_limits", "2 [lower, upper]"),
    ("joint-limits-order", _set("robot.joint_limits", [[1.0, -1.0], [-1.0, 1.0]]), "robot.joint_limits[0]",
     "lower must be < upper"),
    ("two-robot-ways", _set("robot.builtin", "puma560"), "robot", "exactly one of"),
    ("gear-ratio-and-r", _set("motors.r", 0.0125), "motors", "exactly one of 'gear_ratio'"),
    ("urdf-missing", _urdf("nowhere.urdf", None), "robot.urdf", "file not found"),
    ("urdf-prismatic", _urdf("slider.urdf", PRISMATIC), "robot.urdf", "'rail'"),
    ("urdf-not-xml", _urdf("broken.urdf", "<robot name='x'><link"), "robot.urdf", "not valid XML"),
    ("trajectory-outside-limits", _set("trajectory.q_end_rad", [0.5, 3.0]), "trajectory.q_end_rad[1]",
     "outside its joint limits"),
    ("trajectory-start-outside", _set("trajectory.q_start_rad", -2.9), "trajectory.q_start_rad",
     "outside its joint limits"),
    ("sinusoid-outside-limits", _set("trajectory", {"kind": "sinusoid", "amplitude_rad": [0.5, 2.0],
                                                    "offset_rad": 1.0, "frequency_hz": 1.0}),
     "trajectory.amplitude_rad[1]", "outside its joint limits"),
    ("via-c2-overshoot", _set("trajectory", {"kind": "via_points", "points_rad": [0.0, 2.0, 2.0, 0.0],
                                             "durations_s": [0.05, 1.0, 0.05], "continuity": "c2"}),
     "trajectory.points_rad", "leaves the joint limits"),
    ("via-bad-durations", _set("trajectory", {"kind": "via_points", "points_rad": [0.0, 0.5, 0.2],
                                              "durations_s": [0.5, -0.1]}),
     "trajectory.durations_s[1]", "> 0"),
    ("key-of-another-kind", _set("trajectory.amplitude_rad", 0.1), "trajectory.amplitude_rad",
     "not used by kind = 'quintic'"),
    ("unknown-kind", _set("trajectory.kind", "spline"), "trajectory.kind", "quintic"),
    ("csv-missing-file", _set("trajectory", {"kind": "csv", "csv": "nope.csv"}), "trajectory.csv",
     "file not found"),
    ("csv-gap", _csv("t_s,q1,q2\n0,0,0\n0.5,,0.1\n1.0,0.4,0.2\n"), "trajectory.csv", "missing value"),
    ("csv-short-row", _csv("t_s,q1,q2\n0,0,0\n0.5,0.1\n1.0,0.4,0.2\n"), "trajectory.csv", "columns"),
    ("csv-nan", _csv("t_s,q1,q2\n0,0,0\n0.5,nan,0.1\n1.0,0.4,0.2\n"), "trajectory.csv", "NaN"),
    ("csv-non-monotonic-time", _csv("t_s,q1,q2\n0,0,0\n0.5,0.2,0.1\n0.4,0.4,0.2\n"), "trajectory.csv",
     "strictly increasing"),
    ("csv-wrong-joint-count", _csv("t_s,q1,q2,q3\n0,0,0,0\n1,0.1,0.1,0.1\n"), "trajectory.csv", "columns"),
    ("csv-no-header", _csv("0,0,0\n0.5,0.2,0.1\n1.0,0.4,0.2\n"), "trajectory.csv", "header"),
    ("csv-outside-limits", _csv("t_s,q1,q2\n0,0,0\n0.5,0.2,2.7\n1.0,0.4,0.2\n"), "trajectory.csv",
     "joint limits"),
    ("design-two-gain-ways", _both(_set("design.q1", 1e6), _set("design.rho", 1.0), _set("design.Kp", 100.0),
                                   _set("design.Kd", 20.0)), "design", "exactly one way"),
    ("design-Kp-without-Kd", _set("design.Kp", 100.0), "design.Kd", "required with design.Kp"),
    ("design-q1-without-rho", _set("design.q1", 1e6), "design.rho", "required with design.q1"),
    ("design-negative-zeta", _both(_set("design.wn_rad_s", 10.0), _set("design.zeta", -0.5)), "design.zeta",
     "> 0"),
    ("prewarp-times-Ts-ge-pi", _both(_set("design.Ts_s", 0.2), _set("design.prewarp_rad_s", 20.0)),
     "design.prewarp_rad_s", "< pi"),
    ("Ts-zero", _set("design.Ts_s", 0.0), "design.Ts_s", "> 0 s"),
    ("Ts-negative", _set("design.Ts_s", -0.01), "design.Ts_s", "> 0 s"),
    ("Ts-bad-string", _set("design.Ts_s", "fast"), "design.Ts_s", "a number or one of 'auto', got 'fast'"),
    ("delay-negative", _set("design.delays_samples", [0, -1]), "design.delays_samples[1]", ">= 0"),
    ("delay-not-integer", _set("design.delays_samples", [0, 1.5]), "design.delays_samples[1]", "integer"),
    ("simulation-delay-negative", _set("simulation.delay_samples", -1), "simulation.delay_samples", ">= 0"),
    ("unknown-method", _set("design.methods", ["tustn"]), "design.methods[0]", "did you mean 'tustin'"),
    ("factor-range-low", _set("design.factor_range", [1.5, 20.0]), "design.factor_range[0]", "> 2"),
    ("duration-zero", _set("simulation.duration_s", 0.0), "simulation.duration_s", "> 0 s"),
    ("velocity-source", _set("simulation.velocity_source", "estimated"), "simulation.velocity_source",
     "sampled"),
    ("quantize-without-counts", _set("simulation.quantize", True), "simulation.quantize", "encoder counts"),
    ("mass-scale-zero", _set("simulation.mismatch", {"mass_scale": 0.0}), "simulation.mismatch.mass_scale",
     "> 0"),
    ("payload-negative", _set("simulation.mismatch", {"payload_kg": -1.0}), "simulation.mismatch.payload_kg",
     ">= 0"),
    ("coulomb-without-table", _set("simulation.mismatch", {"coulomb": True}), "simulation.mismatch.coulomb",
     "no Coulomb friction"),
    ("toml-syntax", lambda d: d.__setitem__("__text__", "[robot\nbuiltin = 'puma560'\n"), "",
     "not valid TOML"),
]


def _materialise(tmp_path, mutate) -> Path:
    d = base()
    mutate(d)
    for name, text in d.pop("__files__", {}).items():
        (tmp_path / name).write_text(text)
    text = d.pop("__text__", None)
    return write_study(tmp_path, text if text is not None else d)


def test_there_are_at_least_twenty_bad_files():
    assert len(BAD) >= 20
    assert len({case[0] for case in BAD}) == len(BAD)


def _output_options(parser):
    """(command, option) pairs of the commands that take --config and write an output folder."""
    sub = next(a for a in parser._actions if a.__class__.__name__ == "_SubParsersAction")
    found = []
    for name, p in sub.choices.items():
        opts = {o for a in p._actions for o in a.option_strings}
        out = next((o for o in ("--out", "--output", "--outdir", "--output-dir") if o in opts), None)
        if "--config" in opts and out:
            found.append((name, out))
    return found


@pytest.mark.parametrize("case, mutate, key, text", BAD, ids=[b[0] for b in BAD])
def test_bad_study_fails_with_the_key_path_and_writes_nothing(tmp_path, capsys, case, mutate, key, text):
    path = _materialise(tmp_path, mutate)
    before = sorted(p.name for p in tmp_path.iterdir())
    with pytest.raises(StudyError) as err:
        load_study(path).check()
    assert err.value.path == key, str(err.value)
    assert text in str(err.value)
    if key:
        assert str(err.value).startswith(f"{key}: ")

    assert main(["validate", str(path)]) == 2
    stderr = capsys.readouterr().err
    assert key in stderr and text in stderr
    # Commands that would write (design/simulate/reproduce --config ... --out DIR) refuse too.
    for command, option in _output_options(build_parser()):
        out = tmp_path / f"out-{command}"
        assert main([command, "--config", str(path), option, str(out)]) == 2
        assert not out.exists()
    capsys.readouterr()
    assert sorted(p.name for p in tmp_path.iterdir()) == before


def test_unknown_key_lists_the_allowed_keys(tmp_path):
    with pytest.raises(StudyError) as err:
        load_study(_materialise(tmp_path, _set("simulation.durration_s", 1.0)))
    msg = str(err.value)
    assert "did you mean 'duration_s'" in msg and "velocity_source" in msg


def test_errors_show_the_value(tmp_path):
    with pytest.raises(StudyError, match=r"motors\.R\[1\]: must be > 0 ohm, got -1"):
        load_study(_materialise(tmp_path, _set("motors.R", [1.2, -1.0])))
    with pytest.raises(StudyError, match=r"'one ohm'"):
        load_study(_materialise(tmp_path, _set("motors.R", "one ohm")))


# ----------------------------------------------------------------------------- template, init, validate
def test_template_is_a_valid_study_equal_to_the_paper_defaults(tmp_path):
    p = write_study(tmp_path, template_text())
    s = load_study(p).check()
    shipped = load_study(builtin_study_path("puma560"))
    assert s.simulation_options() == shipped.simulation_options()
    assert dataclasses.replace(shipped.design_spec(), q1=None, q2=None, rho=None) == s.design_spec()


def _template_keys():
    """(section, key) of every `key = value` line of the template, commented or not."""
    section = ""
    out = []
    for line in template_text().splitlines():
        body = line.lstrip("# ").rstrip()
        m = re.match(r"^\[\[?([\w.]+)\]\]?", body)
        if m and (line.startswith("[") or line.startswith("# [")):
            section = m.group(1)
            continue
        m = re.match(r"^([A-Za-z_]\w*)\s*=\s*\S", body)
        if m and (line.startswith(m.group(1)) or re.match(r"^#\s?" + m.group(1) + r"\s*=", line)):
            out.append((section, m.group(1)))
    return out


def test_every_key_shown_in_the_template_exists():
    from dfl.study import _SECTIONS

    models = dict(_SECTIONS)
    keys = _template_keys()
    assert len(keys) > 50
    for section, key in keys:
        if section == "motors.provenance":
            continue
        assert key in models[section].model_fields, f"template shows unknown key {section}.{key}"
    shown = {f"{s}.{k}" for s, k in keys}
    for section, model in models.items():
        for key in model.model_fields:
            if f"{section}.{key}" in models or f"{section}.{key}" == "motors.provenance":
                assert f"[{section}.{key}]" in template_text(), f"template does not show [{section}.{key}]"
                continue
            assert f"{section}.{key}" in shown, f"template does not show {section}.{key}"


def test_init_writes_the_template_and_never_overwrites(tmp_path, capsys):
    target = tmp_path / "mine.toml"
    assert main(["init", str(target)]) == 0
    assert target.read_text() == template_text()
    umask = os.umask(0)
    os.umask(umask)
    assert target.stat().st_mode & 0o777 == 0o666 & ~umask  # not mkstemp's 0600
    target.write_text("# my edits\n")
    assert main(["init", str(target)]) == 2
    assert "--force" in capsys.readouterr().err
    assert target.read_text() == "# my edits\n"
    assert main(["init", str(target), "--force"]) == 0
    assert target.read_text() == template_text()
    assert main(["init", str(tmp_path)]) == 0  # a folder gets study.toml
    assert (tmp_path / "study.toml").read_text() == template_text()
    assert main(["init", str(tmp_path / "no" / "such" / "dir.toml")]) == 2
    assert sorted(p.name for p in tmp_path.iterdir()) == ["mine.toml", "study.toml"]  # no temp files left


def test_init_refuses_a_new_name_without_toml_and_writes_into_an_existing_folder(tmp_path, capsys):
    """`dfl init newfolder` wrote a FILE named newfolder (the help says PATH is a file or a folder)."""
    work = tmp_path / "work"
    work.mkdir()
    target = work / "newfolder"
    for extra in ([], ["--sweep"], ["--urdf", str(work / "missing.urdf")]):   # refused before anything else
        assert main(["init", str(target), *extra]) == 2
        err = capsys.readouterr().err
        assert f"give {target}.toml" in err and f"mkdir {target}" in err and "urdf" not in err.lower()
    assert list(work.iterdir()) == []
    with pytest.raises(ValueError, match="ends in .toml"):
        write_template(target)
    assert list(work.iterdir()) == []
    target.mkdir()                                       # the folder the user meant: study.toml inside it
    assert main(["init", str(target)]) == 0
    assert (target / "study.toml").read_text() == template_text()
    assert capsys.readouterr().out.startswith(f"wrote {target / 'study.toml'};")
    (target / "study.toml").write_text("# my edits\n")
    assert main(["init", str(target)]) == 2              # never the user's file
    assert "already exists" in capsys.readouterr().err
    assert (target / "study.toml").read_text() == "# my edits\n"
    assert main(["init", str(work / "Mine.TOML")]) == 0 and (work / "Mine.TOML").read_text() == template_text()
    assert sorted(p.name for p in work.rglob("*")) == ["Mine.TOML", "newfolder", "study.toml"]


def test_write_template_refuses_an_existing_file(tmp_path):
    p = tmp_path / "s.toml"
    write_template(p)
    with pytest.raises(FileExistsError):
        write_template(p)


def test_validate_prints_a_summary(tmp_path, capsys):
    assert main(["validate", str(builtin_study_path("puma560"))]) == 0
    out = capsys.readouterr().out
    for text in ("valid", "PUMA 560", "6 joints", "LQR", "Kp = 1000", "quintic", "tustin"):
        assert text in out
    assert main(["validate", str(tmp_path / "missing.toml")]) == 2
    assert "study file not found" in capsys.readouterr().err


# ----------------------------------------------------------------------------- reference
def test_study_reference_is_up_to_date():
    path = ROOT / "docs" / "study-reference.md"
    assert path.read_text() == reference_markdown(), (
        "docs/study-reference.md is stale: run `python tools/gen_study_reference.py`")


def test_reference_names_every_key_with_its_unit():
    from dfl.study import _SECTIONS

    text = reference_markdown()
    for section, model in _SECTIONS:
        assert f"`[{section}]`" in text or f"`[[{section}]]`" in text
        for key in model.model_fields:
            assert f"| `{key}` |" in text
    assert "| `Ts_s` | number or `\"auto\"` | `0.01` | s |" in text


def test_shipped_study_files_parse_as_plain_toml():
    for path in [builtin_study_path("puma560"), *sorted((ROOT / "examples").glob("*/*.toml"))]:
        tomllib.loads(Path(path).read_text())


def test_walkthrough_snippets_make_a_valid_study(tmp_path):
    """docs/study.md's TOML blocks, put together with a six-joint URDF, are a valid study."""
    import shutil

    text = (ROOT / "docs" / "study.md").read_text()
    blocks = re.findall(r"```toml\n(.*?)```", text, re.S)
    assert len(blocks) >= 3
    shutil.copy(ROOT / "examples" / "ur5" / "ur5.urdf", tmp_path / "my_arm.urdf")
    s = parse_study("\n".join(blocks), tmp_path).check()
    assert s.n == 6 and s.design_values["gains"] == "pd"
    for command in ("dfl init", "dfl validate", "dfl design", "dfl simulate", "dfl reproduce", "--config"):
        assert command in text


@pytest.mark.parametrize("where", ["design.Ts_s", "design.compare_Ts_s", "simulation.method"])
def test_prewarp_times_Ts_exactly_pi_is_rejected(tmp_path, where):
    # 0.5 s * 2 pi rad/s == pi exactly in floating point (a power-of-two scaling): tan(w Ts/2) = tan(pi/2)
    # is infinite, so the boundary itself must be refused, not only products beyond it
    assert 0.5 * (2 * math.pi) == math.pi
    d = base()
    d["design"].update({"methods": ["prewarp", "tustin"], "prewarp_rad_s": 2 * math.pi})
    if where == "design.Ts_s":
        d["design"]["Ts_s"] = 0.5
        key = "design.prewarp_rad_s"
    elif where == "design.compare_Ts_s":
        d["design"]["compare_Ts_s"] = [0.5]
        key = "design.compare_Ts_s[0]"
    else:  # the design does not use prewarp, the simulation does
        d["design"].update({"methods": ["tustin"], "Ts_s": 0.5})
        d["simulation"].update({"method": "prewarp", "duration_s": 1.0})
        key = "design.prewarp_rad_s"
    with pytest.raises(StudyError) as err:
        load_study(write_study(tmp_path, d)).check()
    assert "prewarp_rad_s * Ts_s must be < pi" in str(err.value) and "product 3.142" in str(err.value)
    assert err.value.path == key
    # one ulp below pi is accepted (the check is the strict inequality of method.md, nothing wider)
    d["design"]["prewarp_rad_s"] = math.nextafter(2 * math.pi, 0.0)
    load_study(write_study(tmp_path, d)).check()
