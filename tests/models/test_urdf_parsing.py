"""parse_urdf and default_lock_value (dfl.models.urdf) on small hand-written texts."""

import pytest

from dfl.models.urdf import UrdfError, UrdfJoint, build_reduced_model, default_lock_value, parse_urdf


def _robot(body, name=' name="r"'):
    return f"<robot{name}><link name='base'/><link name='l1'/>{body}</robot>"


J1 = ("<joint name='j1' type='revolute'><parent link='base'/><child link='l1'/>"
      "<limit lower='-1' upper='1' effort='1' velocity='1'/></joint>")


@pytest.mark.parametrize("lo, hi, value", [(-1.0, 1.0, 0.0), (0.0, 2.0, 0.0), (0.5, 2.5, 1.5), (-3.0, -1.0, -2.0),
                                           (None, 1.0, 0.0), (0.5, None, 0.0)])
def test_default_lock_value_is_zero_or_the_middle_of_the_limits(lo, hi, value):
    j = UrdfJoint(name="j", type="revolute", parent="a", child="b", lower=lo, upper=hi)
    assert default_lock_value(j) == value


def test_the_robot_name_and_a_missing_one():
    assert parse_urdf(_robot(J1)).name == "r"
    assert parse_urdf(_robot(J1, name="")).name == ""


def test_a_non_numeric_reduction_is_refused():
    tr = "<transmission name='t'><joint name='j1'/><mechanicalReduction>fast</mechanicalReduction></transmission>"
    with pytest.raises(UrdfError, match=r"<transmission 't'> <mechanicalReduction> must be a number, got 'fast'"):
        parse_urdf(_robot(J1 + tr))


def test_reductions_need_a_value_and_a_joint_name():
    blank = "<transmission name='t'><joint name='j1'/><mechanicalReduction> </mechanicalReduction></transmission>"
    assert parse_urdf(_robot(J1 + blank)).joints["j1"].reduction is None
    nameless = "<transmission name='t'><joint/><mechanicalReduction>50</mechanicalReduction></transmission>"
    assert parse_urdf(_robot(J1 + nameless)).joints["j1"].reduction is None
    named = "<transmission name='t'><joint name='j1'/><mechanicalReduction>50</mechanicalReduction></transmission>"
    assert parse_urdf(_robot(J1 + named)).joints["j1"].reduction == 50.0


def test_a_joint_without_its_links_is_refused():
    bad = "<joint name='j1' type='revolute'><parent link='base'/></joint>"
    with pytest.raises(UrdfError, match=r"URDF joint 'j1' in <string> needs <parent link> and <child link>"):
        parse_urdf(_robot(bad))


def test_an_empty_joint_list_is_refused():
    with pytest.raises(UrdfError, match=r"no joint to control: list at least one revolute joint of the URDF"):
        build_reduced_model(parse_urdf(_robot(J1)), joints=[])
