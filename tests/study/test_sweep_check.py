"""dfl.study.sweep_check: key paths, distributions and the validation of [sweep] before any run, whole messages.

The sweeps here vary tests/test_study.py's two-joint DH study (fast to rebuild for every value).
"""

from __future__ import annotations

import math

import pytest
from test_study import to_toml

from dfl.study import StudyError, parse_study
from dfl.study.schema import DesignSection, MismatchSection
from dfl.study.sweep_check import apply_overrides, check_sweep, resolve_key, shown, study_data, support
from dfl.study.sweep_schema import Distribution, SweepSection

from ._util import base, changed

STUDY = parse_study(to_toml(base()))
#: the study with Ts_s = "auto" and a prewarp frequency that only the automatic period can check
#: the study with the compared period 1 ms (prewarp frequencies up to pi/1e-3 rad/s pass it)
SHORT = parse_study(to_toml(changed(design={"compare_Ts_s": [0.001]})))
AUTO = parse_study(to_toml(changed(design={"Ts_s": "auto", "prewarp_rad_s": 400.0, "methods": ["tustin"]})))


def _error(fn, *args, **kwargs) -> str:
    with pytest.raises(StudyError) as err:
        fn(*args, **kwargs)
    assert str(err.value).startswith(f"{err.value.path}: ")
    return str(err.value)


def _check(sweep: dict, study=STUDY, **kwargs):
    return check_sweep(study, SweepSection.model_validate(sweep), **kwargs)


@pytest.mark.parametrize("key, kind, fast", [
    ("design.Ts_s", "number", False),                     # float | "auto": the number is drawn
    ("design.q1", "per_joint", False),                    # float | list | None (as --q1)
    ("design.derivative_filter_tau_s", "number", False),
    ("simulation.delay_samples", "integer", False),
    ("motors.km", "per_joint", False),
    ("motors.encoder_counts", "per_joint", False),        # per joint | None
    ("design.Kp", "per_joint", False),
    ("trajectory.durations_s", "per_joint", False),
    ("simulation.method", "other", False),                # str | None
    ("simulation.quantize", "other", False),              # bool
    ("design.methods", "other", False),                   # list of strings
    ("design.factor_range", "other", False),              # list of numbers: not per joint
    ("design.delays_samples", "other", False),
    ("robot.gravity", "other", False),
    ("robot.dh_convention", "other", False),
    ("trajectory.points_rad", "other", False),
    ("robot.locked", "other", False),
    ("simulation.mismatch.payload_kg", "number", True),
    ("simulation.mismatch.mass_scale", "per_joint", True),
    ("simulation.mismatch.payload_com_m", "other", True),
    ("simulation.mismatch.coulomb", "other", False),
])
def test_key_kinds(key, kind, fast):
    sk = resolve_key(key, "x")
    assert (sk.key, sk.parts, sk.kind, sk.fast) == (key, tuple(key.split(".")), kind, fast)


_DESIGN_KEYS = ", ".join(DesignSection.model_fields)


@pytest.mark.parametrize("key, text", [
    ("", "x: must be a dotted key path of the study file such as \"design.Ts_s\", got ''"),
    ("design..Ts_s", "x: must be a dotted key path of the study file such as \"design.Ts_s\", got 'design..Ts_s'"),
    ("design.", "x: must be a dotted key path of the study file such as \"design.Ts_s\", got 'design.'"),
    (3, "x: must be a dotted key path of the study file such as \"design.Ts_s\", got 3"),
    ("sweep.seed", "x: [sweep] cannot be swept (sweep keys name fields of [robot], [motors], [design], [trajectory] "
                   "or [simulation])"),
    ("study.name", "x: [study] cannot be swept (sweep keys name fields of [robot], [motors], [design], [trajectory] "
                   "or [simulation])"),
    ("desing.Ts_s", "x: 'desing.Ts_s': the study file has no key 'desing'; did you mean 'design'? Allowed: robot, "
                    "motors, design, trajectory, simulation"),
    ("zzzz.Ts_s", "x: 'zzzz.Ts_s': the study file has no key 'zzzz'. Allowed: robot, motors, design, trajectory, "
                  "simulation"),
    ("design.Tss", f"x: 'design.Tss': design has no key 'Tss'; did you mean 'design.Ts_s'? Allowed: {_DESIGN_KEYS}"),
    ("simulation.mismatch.payload", "x: 'simulation.mismatch.payload': simulation.mismatch has no key 'payload'; did "
                                    "you mean 'simulation.mismatch.payload_kg'? Allowed: "
                                    + ", ".join(MismatchSection.model_fields)),
    ("design.Ts_s.x", "x: 'design.Ts_s.x': design.Ts_s is a value, not a section"),
    ("robot.dh.a", "x: 'robot.dh.a': robot.dh is a table list, not a section"),
    ("simulation.mismatch", "x: 'simulation.mismatch' is a section or a table list, not a value; sweep one of its keys "
                            "(" + ", ".join(MismatchSection.model_fields) + ")"),
    ("design", f"x: 'design' is a section or a table list, not a value; sweep one of its keys ({_DESIGN_KEYS})"),
])
def test_bad_key_paths(key, text):
    assert _error(resolve_key, key, "x") == text


def test_study_data_and_overrides():
    d = base()
    d["sweep"] = {"grid": {"design.Ts_s": [0.01]}}
    s = parse_study(to_toml({k: v for k, v in d.items() if k != "sweep"}) + '[sweep.grid]\n"design.Ts_s" = [0.01]\n')
    assert study_data(s) == base()                         # the file's keys only, [sweep] removed
    data = {"design": {"Ts_s": 0.01}, "simulation": 3}
    value = [0.9, 1.1]
    out = apply_overrides(data, {"design.Ts_s": 0.02, "simulation.mismatch.mass_scale": value, "motors.R": 2.0})
    assert out == {"design": {"Ts_s": 0.02}, "simulation": {"mismatch": {"mass_scale": [0.9, 1.1]}},
                   "motors": {"R": 2.0}}
    value.append(5.0)
    assert out["simulation"]["mismatch"]["mass_scale"] == [0.9, 1.1]   # a copy of the value
    assert data == {"design": {"Ts_s": 0.01}, "simulation": 3}           # the data is not changed


def test_shown_values():
    assert [shown(v) for v in (0.01, 1e-5, 2.0, 3, "tustin", [1, 2.5], True, None)] == [
        "0.01", "1e-05", "2", "3", "tustin", "[1, 2.5]", "true", "null"]


def _dist(**keys) -> Distribution:
    return Distribution.model_validate(keys)


@pytest.mark.parametrize("keys, result", [
    ({"uniform": [0.5, 2]}, ("uniform", [0.5, 2.0])),
    ({"uniform": [1.0, 1.0]}, ("uniform", [1.0, 1.0])),
    ({"loguniform": [0.5, 0.9]}, ("loguniform", [0.5, 0.9])),
    ({"loguniform": [1e-3, 1e-3]}, ("loguniform", [1e-3, 1e-3])),
    ({"normal": [1.0, 0.25]}, ("normal", [-1.5, 3.5])),       # mean -+ 10 std
    ({"normal": [2.0, 0.0]}, ("normal", [2.0, 2.0])),
    ({"normal": [1.0, 0.1], "clip": [0.8, 1.2]}, ("normal", [0.8, 1.2])),
    ({"normal": [1.0, 0.1], "clip": [1.0, 1.0]}, ("normal", [1.0, 1.0])),
    ({"choice": ["tustin", 1]}, ("choice", ["tustin", 1])),
])
def test_support_of_each_distribution(keys, result):
    assert support(_dist(**keys), "w") == result


@pytest.mark.parametrize("keys, text", [
    ({}, "w: give exactly one distribution of uniform, normal, loguniform, choice"),
    ({"uniform": [0, 1], "normal": [0, 1]}, "w: give exactly one distribution of uniform, normal, loguniform, choice "
                                            "(got uniform, normal)"),
    ({"uniform": [1]}, "w.uniform: uniform needs 2 numbers, got [1]"),
    ({"uniform": [1, 2, 3]}, "w.uniform: uniform needs 2 numbers, got [1, 2, 3]"),
    ({"uniform": [0, math.inf]}, "w.uniform: uniform needs finite numbers, got [0, inf]"),
    ({"uniform": [math.inf, 0]}, "w.uniform: uniform needs finite numbers, got [inf, 0]"),
    ({"uniform": [2, 1]}, "w.uniform: needs low <= high, got [2, 1]"),
    ({"loguniform": [0, 1]}, "w.loguniform: needs 0 < low <= high, got [0, 1]"),
    ({"loguniform": [0.5, 0.25]}, "w.loguniform: needs 0 < low <= high, got [0.5, 0.25]"),
    ({"normal": [1.0, -0.1]}, "w.normal: needs std >= 0, got -0.1"),
    ({"normal": [1.0, 0.1], "clip": [1.2, 0.8]}, "w.clip: needs low <= high, got [1.2, 0.8]"),
    ({"normal": [1.0, 0.1], "clip": [1.2]}, "w.clip: clip needs 2 numbers, got [1.2]"),
    ({"uniform": [0, 1], "clip": [0, 1]}, "w.clip: only used with normal, not with uniform"),
    ({"choice": []}, "w.choice: needs at least one value"),
])
def test_bad_distributions(keys, text):
    assert _error(support, _dist(**keys), "w") == text


def test_the_sweep_section_own_values():
    grid = {"grid": {"simulation.delay_samples": [0]}}
    assert _error(check_sweep, STUDY) == (
        "sweep: the study has no [sweep] section (see `dfl init --sweep` and docs/sweep.md)")
    out = _check({**grid, "seed": 5})
    assert {k: out[k] for k in ("runs", "seed", "spec_rad", "rtol", "atol")} == {
        "runs": 1, "seed": 5, "spec_rad": 0.008, "rtol": 1e-8, "atol": 1e-10}
    assert out["grid"] == [("simulation.delay_samples", [0])] and out["random"] == []
    assert out["keys"] == {"simulation.delay_samples": resolve_key("simulation.delay_samples", "")}
    assert _check(grid)["seed"] == 0 and _check(grid, seed=0)["seed"] == 0
    assert _check({**grid, "seed": 5}, seed=7)["seed"] == 7
    for seed, got in ((-1, "-1"), (True, "True"), (1.5, "1.5")):
        assert _error(_check, grid, seed=seed) == f"sweep.seed: must be an integer >= 0, got {got}"
    for spec in (0.0, -1.0, math.inf, math.nan):
        assert _error(_check, {**grid, "spec_max_abs_error_rad": spec}) == (
            f"sweep.spec_max_abs_error_rad: must be > 0 rad, got {spec:g}")
    assert _check({**grid, "spec_max_abs_error_rad": 0.5})["spec_rad"] == 0.5
    for rtol in (1e-15, 1.0, 1.5, math.inf, math.nan):
        assert _error(_check, {**grid, "rtol": rtol}) == f"sweep.rtol: must be >= 1e-14 and < 1, got {rtol:g}"
    for rtol in (1e-14, 1.5e-14, 0.999):
        assert _check({**grid, "rtol": rtol})["rtol"] == rtol
    for atol in (0.0, -1e-12, math.inf, math.nan):
        assert _error(_check, {**grid, "atol": atol}) == f"sweep.atol: must be > 0, got {atol:g}"
    for atol in (1e-300, 0.5, 2.0):
        assert _check({**grid, "atol": atol})["atol"] == atol


def test_runs_and_what_is_swept():
    rnd = {"random": {"simulation.mismatch.payload_kg": {"uniform": [0.0, 1.0]}}}
    assert _check(rnd)["runs"] == 1 and _check({**rnd, "runs": 3})["runs"] == 3
    assert _check(rnd, runs=4)["runs"] == 4
    for runs, got in ((0, "0"), (-2, "-2")):
        assert _error(_check, {**rnd, "runs": runs}) == f"sweep.runs: must be an integer >= 1, got {got}"
    for runs in (0, True, 1.5):   # the command line's value
        assert _error(_check, rnd, runs=runs) == f"sweep.runs: must be an integer >= 1, got {runs!r}"
    assert _error(_check, {"grid": {"simulation.delay_samples": [0]}, "runs": 2}) == (
        "sweep.runs: is 2, but without [sweep.random] every draw of a grid point is the same run; add "
        "[sweep.random] or set runs = 1")
    assert _error(_check, {}) == "sweep: sweeps nothing: give [sweep.grid] or [sweep.random]"
    assert _error(_check, {"grid": {"design.Ts_s": []}}) == 'sweep.grid."design.Ts_s": needs at least one value'
    assert _error(_check, {"grid": {"design.Ts_s": [0.01]}, "random": {"design.Ts_s": {"uniform": [0.01, 0.02]}}}) == (
        "sweep.random.\"design.Ts_s\": 'design.Ts_s' is also in [sweep.grid]; sweep a key one way only")
    assert _error(_check, {"random": {"simulation.delay_samples": {"uniform": [0, 2]}}}) == (
        "sweep.random.\"simulation.delay_samples\": 'simulation.delay_samples' is an integer: uniform draws real "
        "numbers; use choice = [...]")
    assert _error(_check, {"random": {"simulation.method": {"normal": [0, 1]}}}) == (
        "sweep.random.\"simulation.method\": 'simulation.method' is not a number: normal draws real numbers; use "
        "choice = [...]")
    out = _check({"random": {"simulation.delay_samples": {"choice": [0, 1]},
                             "simulation.mismatch.mass_scale": {"normal": [1.0, 0.01]}}})
    assert [(k, n) for k, _, n in out["random"]] == [("simulation.delay_samples", "choice"),
                                                     ("simulation.mismatch.mass_scale", "normal")]
    assert _error(_check, {"grid": {"desing.Ts_s": [0.01]}}).startswith(
        "sweep.grid.\"desing.Ts_s\": 'desing.Ts_s': the study file has no key 'desing'")


_PREWARP = ("design.prewarp_rad_s: prewarp_rad_s * Ts_s must be < pi (prewarp_rad_s < pi/Ts = {limit} rad/s for "
            "Ts = {Ts} s); got prewarp_rad_s = {w} rad/s, product {p}")


def test_grid_values_alone_then_every_grid_point():
    assert _error(_check, {"grid": {"design.Ts_s": [0.01, -0.005]}}) == (
        'sweep.grid."design.Ts_s"[1]: design.Ts_s = -0.005: design.Ts_s: must be > 0 s, got -0.005')
    # a value that only the built objects refuse (the automatic period with 400 rad/s prewarp), for a key the
    # study checks whole: named as the value, not as a grid point
    assert _error(_check, {"grid": {"simulation.method": ["tustin", "prewarp"]}}, study=AUTO).startswith(
        'sweep.grid."simulation.method"[1]: simulation.method = prewarp: design.prewarp_rad_s: prewarp_rad_s * Ts_s '
        'must be < pi')
    # a key of the simulated plant only: its values alone are checked as sections, the plant at the grid points
    assert _error(_check, {"grid": {"simulation.mismatch.payload_kg": [0.0, 1e30]}}).startswith(
        'sweep.grid."simulation.mismatch.payload_kg"[1]: grid point simulation.mismatch.payload_kg = 1e+30: '
        'simulation: base (payload 1e+30 kg): the inertia matrix')
    assert _error(_check, {"grid": {"design.Ts_s": [0.01, 0.1], "design.prewarp_rad_s": [20.0, 40.0]}}) == (
        'sweep.grid."design.Ts_s"[1]."design.prewarp_rad_s"[1]: grid point design.Ts_s = 0.1, design.prewarp_rad_s = '
        '40: ' + _PREWARP.format(limit="31.4159", Ts="0.1", w="40", p="4"))


@pytest.mark.parametrize("dist, where, what", [
    ({"uniform": [0.01, 0.2]}, "uniform", "design.Ts_s = 0.2 (uniform high)"),
    ({"loguniform": [0.01, 0.2]}, "loguniform", "design.Ts_s = 0.2 (loguniform high)"),
    ({"normal": [0.15, 0.001]}, "normal", "design.Ts_s = 0.16 (normal mean + 10 std)"),
    ({"normal": [0.1, 0.1], "clip": [0.05, 0.2]}, "clip", "design.Ts_s = 0.2 (normal clip high)"),
    ({"choice": [0.01, 0.2]}, "choice[1]", "design.Ts_s = 0.2 (choice choice[1])"),
])
def test_each_distribution_bound_is_checked_as_a_study_value(dist, where, what):
    # prewarp 20 rad/s: Ts_s must stay below pi/20 = 0.157 s
    text = _error(_check, {"random": {"design.Ts_s": dist}})
    head = f'sweep.random."design.Ts_s".{where}: {what}: '
    assert text.startswith(head) and text[len(head):].startswith("design.prewarp_rad_s: prewarp_rad_s * Ts_s must be")


def test_distribution_bounds_low_side_and_at_grid_points():
    assert _error(_check, {"random": {"simulation.mismatch.payload_kg": {"normal": [1.0, 0.5]}}}) == (
        'sweep.random."simulation.mismatch.payload_kg".normal: simulation.mismatch.payload_kg = -4 (normal mean - 10 '
        'std): simulation.mismatch.payload_kg: must be >= 0 kg, got -4')
    assert _error(_check, {"random": {"simulation.mismatch.km_scale": {"normal": [1.0, 0.1], "clip": [0.0, 1.2]}}}) == (
        'sweep.random."simulation.mismatch.km_scale".clip: simulation.mismatch.km_scale = 0 (normal clip low): '
        'simulation.mismatch.km_scale: must be > 0, got 0')
    assert _error(_check, {"random": {"simulation.method": {"choice": ["tustin", "tustn"]}}}).startswith(
        'sweep.random."simulation.method".choice[1]: simulation.method = tustn (choice choice[1]): simulation.method: '
        "unknown method 'tustn'")
    # a key of the simulated plant only: checked at the first grid point, named without it
    grid = {"design.Ts_s": [0.01, 0.02]}
    assert _error(_check, {"grid": grid, "random": {"simulation.mismatch.payload_kg": {"uniform": [-1.0, 1.0]}},
                           "runs": 2}) == (
        'sweep.random."simulation.mismatch.payload_kg".uniform: simulation.mismatch.payload_kg = -1 (uniform low): '
        'simulation.mismatch.payload_kg: must be >= 0 kg, got -1')
    # a key the study checks against others: at every grid point, named with it
    def prewarp(high):
        return {"grid": grid, "random": {"design.prewarp_rad_s": {"uniform": [10.0, high]}}}
    assert _error(_check, prewarp(400.0), study=SHORT) == (
        'sweep.random."design.prewarp_rad_s".uniform: design.prewarp_rad_s = 400 (uniform high) at grid point '
        'design.Ts_s = 0.01: ' + _PREWARP.format(limit="314.159", Ts="0.01", w="400", p="4"))
    assert _error(_check, prewarp(200.0), study=SHORT) == (   # 200 rad/s * 0.01 s = 2 < pi passes
        'sweep.random."design.prewarp_rad_s".uniform: design.prewarp_rad_s = 200 (uniform high) at grid point '
        'design.Ts_s = 0.02: ' + _PREWARP.format(limit="157.08", Ts="0.02", w="200", p="4"))
    # one grid point: no grid point named
    assert _error(_check, {"grid": {"design.Ts_s": [0.02]},
                           "random": {"design.prewarp_rad_s": {"uniform": [10.0, 200.0]}}}, study=SHORT) == (
        'sweep.random."design.prewarp_rad_s".uniform: design.prewarp_rad_s = 200 (uniform high): '
        + _PREWARP.format(limit="157.08", Ts="0.02", w="200", p="4"))


def test_a_drawn_value_of_a_key_checked_whole_is_built():
    # the automatic period with 400 rad/s: only the built simulation options refuse the prewarp method
    assert _error(_check, {"random": {"simulation.method": {"choice": ["tustin", "prewarp"]}}}, study=AUTO).startswith(
        'sweep.random."simulation.method".choice[1]: simulation.method = prewarp (choice choice[1]): '
        'design.prewarp_rad_s: prewarp_rad_s * Ts_s must be < pi')
