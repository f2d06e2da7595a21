"""dfl.study.errors: pydantic's errors as one StudyError naming the key path, compared as whole messages."""

from __future__ import annotations

import pytest

from dfl.study import StudyError
from dfl.study.errors import _fields_at, _is_tag, _join, _loc_to_path, _model_in, _shown
from dfl.study.schema import DHRow, MotorsSection, StudySchema
from dfl.study.sweep_schema import Distribution

from ._util import base, changed, message

_MOTOR_KEYS = ("Jm, bm, kb, km, R, gear_ratio, r, V_max, coulomb_pos, coulomb_neg, coulomb, encoder_counts, L, "
               "I_max, provenance")


def test_study_error_text_is_path_colon_message_or_the_message_alone():
    e = StudyError("motors.R[3]", "must be > 0 ohm, got -1")
    assert (e.path, e.message, str(e)) == (
        ("motors.R[3]", "must be > 0 ohm, got -1", "motors.R[3]: must be > 0 ohm, got -1"))
    assert str(StudyError("", "not valid TOML")) == "not valid TOML"
    assert isinstance(e, ValueError)


@pytest.mark.parametrize("path, inner, joined", [
    ("motors", "", "motors"),            # the error is the field's own
    ("", "R", "R"),                      # no prefix
    ("", "[2]", "[2]"),
    ("motors.R", "[1]", "motors.R[1]"),  # an entry: no dot
    ("motors", "R[1]", "motors.R[1]"),   # a key: a dot
])
def test_join_puts_a_dot_before_keys_only(path, inner, joined):
    assert _join(path, inner) == joined


@pytest.mark.parametrize("part, tag", [
    (3, False), ("R", False), ("Ts_s", False), ("design", False),
    ("float", True), ("int", True), ("str", True), ("bool", True), ("list", True),
    ("list[float]", True), ("literal['auto']", True), ("function-after[check(), float]", True),
    ("function-plain", True), ("union[float,int]", True),
])
def test_union_branch_tags_are_recognised(part, tag):
    assert _is_tag(part) is tag


@pytest.mark.parametrize("loc, keep_last, path", [
    (("motors", "R", 1), False, "motors.R[1]"),
    (("robot", "dh", 0, "m"), False, "robot.dh[0].m"),
    (("design", "Ts_s", "float"), False, "design.Ts_s"),                # the branch tag is dropped
    (("motors", "R", "list[union[float,int]]", 1), False, "motors.R[1]"),
    (("motors", "float"), True, "motors.float"),                       # an unknown key named like a tag: kept
    (("motors", "float"), False, "motors"),
    (("a", "list[float]", "float"), True, "a.float"),                  # only the last part is kept
    (("a", "float", "b"), True, "a.b"),
    ((), False, ""),
])
def test_location_to_key_path(loc, keep_last, path):
    assert _loc_to_path(loc, keep_last) == path


def test_model_in_finds_the_section_model_inside_an_annotation():
    assert _model_in(MotorsSection | None) is MotorsSection
    assert _model_in(list[DHRow] | None) is DHRow
    assert _model_in(dict[str, Distribution]) is Distribution
    assert _model_in(float | list[float]) is None
    assert _model_in(float) is None


@pytest.mark.parametrize("loc, model", [
    (("qqq",), StudySchema),
    (("motors", "V_maxx"), MotorsSection),
    (("robot", "dh", 0, "mass"), DHRow),
    (("sweep", "random", "design.Ts_s", "unifrm"), Distribution),   # through the table's own key
    (("nosuch", "x"), None),                                        # no such section
    (("design", "Ts_s", "x"), None),                                # a value, not a section
])
def test_fields_at_lists_the_keys_of_the_table_holding_the_unknown_key(loc, model):
    assert _fields_at(StudySchema, loc) == ([] if model is None else list(model.model_fields))


def test_shown_value_is_short():
    assert _shown({"a": 1}) == "a table"
    assert _shown(True) == "true" and _shown(False) == "false"
    assert _shown(3) == "3" and _shown("x") == "'x'"
    # 60 characters are shown in full; longer texts are cut to 57 + "..." (60 in all)
    assert _shown("x" * 58) == "'" + "x" * 58 + "'"
    assert _shown("x" * 59) == "'" + "x" * 56 + "..."
    assert len(_shown(list(range(100)))) == 60


@pytest.mark.parametrize("sections, text", [
    # types, with the words of the allowed types (an integer is a number: said once)
    ({"motors": {"R": "one ohm"}}, "motors.R: must be a number or a list, got 'one ohm'"),
    ({"motors": {"R": True}}, "motors.R: must be a number or a list, got true"),
    ({"motors": {"R": {"a": 1}}}, "motors.R: must be a number or a list, got a table"),
    ({"motors": {"R": [1.0, "x"]}}, "motors.R[1]: must be a number, got 'x'"),   # the most specific location
    ({"design": {"Ts_s": "fast"}}, "design.Ts_s: must be a number or one of 'auto', got 'fast'"),
    ({"design": {"Ts_s": False}}, "design.Ts_s: must be a number or one of 'auto', got false"),
    ({"design": {"delays_samples": [0, 1.5]}}, "design.delays_samples[1]: must be an integer, got 1.5"),
    ({"design": {"delays_samples": "x"}}, "design.delays_samples: must be a list, got 'x'"),
    ({"study": {"name": 3}}, "study.name: must be a string, got 3"),
    ({"robot": {"locked": {"wrist": "x"}, "dh": None, "urdf": "a.urdf"}},
     "robot.locked.wrist: must be a number, got 'x'"),
    # a literal: pydantic's sentence with the value
    ({"trajectory": {"kind": "spline"}},
     "trajectory.kind: Input should be 'quintic', 'via_points', 'sinusoid' or 'csv' (got 'spline')"),
    # a missing key
    ({"motors": {"Jm": None}}, "motors.Jm: required key is missing"),
    # unknown keys: a close match, else a match ignoring case, else none; then the allowed keys
    ({"motors": {"V_maxx": 24.0}}, f"motors.V_maxx: unknown key 'V_maxx'; did you mean 'V_max'? Allowed keys: "
                                   f"{_MOTOR_KEYS}"),
    ({"motors": {"v_MAX": 24.0}}, f"motors.v_MAX: unknown key 'v_MAX'; did you mean 'V_max'? Allowed keys: "
                                  f"{_MOTOR_KEYS}"),
    ({"motors": {"zzzzzz": 1.0}}, f"motors.zzzzzz: unknown key 'zzzzzz'. Allowed keys: {_MOTOR_KEYS}"),
    ({"motors": {"float": 1.0}}, f"motors.float: unknown key 'float'. Allowed keys: {_MOTOR_KEYS}"),
    ({"qqqqq": {}}, "qqqqq: unknown key 'qqqqq'. Allowed keys: study, robot, motors, design, trajectory, "
                    "simulation, sweep"),
    ({"sweep": {"random": {"design.Ts_s": {"unifrm": [0.01, 0.02]}}}},
     "sweep.random.design.Ts_s.unifrm: unknown key 'unifrm'; did you mean 'uniform'? Allowed keys: uniform, "
     "normal, loguniform, choice, clip, per_joint"),
])
def test_structure_and_type_errors_read_as_one_sentence(sections, text):
    assert message(changed(**sections)) == text


def test_unknown_key_in_a_dh_row_lists_the_row_keys():
    d = base()
    d["robot"]["dh"][0]["M"] = 2.0
    assert message(d) == "robot.dh[0].M: unknown key 'M'; did you mean 'm'? Allowed keys: a, d, alpha, offset, m, " \
                         "com, I"
    del d["robot"]["dh"][0]["M"]
    d["robot"]["dh"][0]["I"] = "x"   # two list branches (3 moments, 3x3 tensor): the word once
    assert message(d) == "robot.dh[0].I: must be a list, got 'x'"
    d["robot"]["dh"][0]["I"] = [1.0, 1.0, 1.0]
    del d["robot"]["dh"][1]["a"]
    assert message(d) == "robot.dh[1].a: required key is missing"


def test_structure_is_reported_before_value_checks_and_the_first_value_check_wins():
    # Jm < 0 is a value check of the first motor key; R a type error further on: the type error is reported
    assert message(changed(motors={"Jm": -1.0, "R": "x"})) == "motors.R: must be a number or a list, got 'x'"
    # two value checks: the first in the order of the keys (Jm before R)
    assert message(changed(motors={"R": -1.0, "Jm": -1.0})) == "motors.Jm: must be >= 0 kg*m^2, got -1"
    # an unknown key beats a type error at a longer key path elsewhere
    d = changed(motors={"V_maxx": 1.0})
    d["robot"]["dh"][1]["m"] = "heavy"
    assert message(d).startswith("motors.V_maxx: unknown key 'V_maxx'")
    # a section's own check (empty inner path) is named by the section
    assert message(changed(motors={"r": 0.0125})) == "motors: give exactly one of 'gear_ratio' (|G|) or 'r' (= 1/|G|)"
    # an entry of a per-joint list, as the value check names it relative to the field
    assert message(changed(motors={"R": [1.2, -1.0]})) == "motors.R[1]: must be > 0 ohm, got -1"


def test_study_urdf_and_divergence_errors_survive_pickling():
    """Forked workers (the perturbation table, dfl compare) send their exceptions back pickled:
    StudyError(path, message), UrdfError(field, message) and SimulationDiverged(message, time=...)
    did not unpickle ('missing 1 required positional argument'), which killed the pool's result
    thread and hung the caller."""
    import pickle

    from dfl.models.urdf import UrdfError
    from dfl.simulate.results import SimulationDiverged

    e = pickle.loads(pickle.dumps(StudyError("motors.R[3]", "must be > 0 ohm, got -1")))
    assert (type(e), e.path, e.message, str(e)) == (
        StudyError, "motors.R[3]", "must be > 0 ohm, got -1", "motors.R[3]: must be > 0 ohm, got -1")
    u = pickle.loads(pickle.dumps(UrdfError("joints", "no joint named 'elbow'")))
    assert (type(u), u.field, str(u)) == (UrdfError, "joints", "no joint named 'elbow'")
    d = pickle.loads(pickle.dumps(SimulationDiverged("state blew up", time=1.25, joint=2, reason="nan")))
    assert (type(d), str(d), d.time, d.joint, d.reason, d.partial_result) == (
        SimulationDiverged, "state blew up", 1.25, 2, "nan", None)
