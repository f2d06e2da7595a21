"""Arm details found by mutation testing: frozen link data, joints refused on a hand-built
pinocchio model, the model's limits, the cached kernel description, the URDF inertia check."""

import dataclasses

import numpy as np
import pinocchio as pin
import pytest

from dfl.models.arm import Arm, DHJoint, LinkInertia
from dfl.models.compiled import ChainParameters

LINK = LinkInertia(1.0, (-0.2, 0, 0), (0.0, 0.02, 0.02))


def test_link_inertia_is_frozen():
    with pytest.raises(dataclasses.FrozenInstanceError):
        LINK.mass = 2.0  # type: ignore[misc]


def test_a_prismatic_joint_in_a_given_model_is_refused():
    model = pin.Model()
    inertia = pin.Inertia(1.0, np.zeros(3), np.eye(3) * 0.01)
    j1 = model.addJoint(0, pin.JointModelRZ(), pin.SE3.Identity(), "shoulder")
    model.appendBodyToJoint(j1, inertia, pin.SE3.Identity())
    j2 = model.addJoint(j1, pin.JointModelPZ(), pin.SE3.Identity(), "slider")
    model.appendBodyToJoint(j2, inertia, pin.SE3.Identity())
    with pytest.raises(ValueError, match=r"joint 'slider' is of type JointModelPZ: only 1-DoF revolute"):
        Arm(model)


def test_the_model_carries_the_given_limits():
    limits = [[-1.0, 1.0], [-2.0, 0.5]]
    arm = Arm.from_dh([DHJoint(0.5, 0, 0), DHJoint(0.3, 0, 0)], [LINK, LINK], joint_limits=limits)
    np.testing.assert_array_equal(arm.joint_limits, limits)
    np.testing.assert_array_equal(arm.model.lowerPositionLimit, [-1.0, -2.0])
    np.testing.assert_array_equal(arm.model.upperPositionLimit, [1.0, 0.5])


def test_chain_parameters_are_built_once():
    arm = Arm.from_dh([DHJoint(0.5, 0, 0), DHJoint(0.3, 0, 0)], [LINK, LINK])
    p = arm.chain_parameters()
    assert isinstance(p, ChainParameters) and p.parent.shape == (2,)
    assert arm.chain_parameters() is p


def _urdf(tmp_path, attrs):
    path = tmp_path / "one.urdf"
    path.write_text(f"""<robot name="one">
  <link name="base"/>
  <link name="arm"><inertial><mass value="1"/><inertia {attrs}/></inertial></link>
  <joint name="j1" type="revolute"><parent link="base"/><child link="arm"/>
    <axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
</robot>""")
    return path


def test_urdf_inertia_entries_go_where_their_names_say(tmp_path):
    # a valid full tensor (eigenvalues > 0): each entry in its place
    ok = 'ixx="2" iyy="3" izz="4" ixy="0.5" ixz="0.4" iyz="0.3"'
    assert Arm.from_urdf(_urdf(tmp_path, ok)).n == 1
    # missing entries are 0: diag(0.5, 0.5, 0.5) alone is physical
    assert Arm.from_urdf(_urdf(tmp_path, 'ixx="0.5" iyy="0.5" izz="0.5"')).n == 1
    # one off-diagonal entry of 2 against unit moments: eigenvalue 1 - 2 < 0, refused for each key
    for key in ("ixy", "ixz", "iyz"):
        attrs = 'ixx="1" iyy="1" izz="1" ' + f'{key}="2"'
        with pytest.raises(ValueError, match=r"URDF link 'arm'.*positive semi-definite"):
            Arm.from_urdf(_urdf(tmp_path, attrs))
