"""The readers of the built-in robots' tables (dfl.models.builtin) on small hand-written tables."""

import numpy as np
import pytest

from dfl.models.arm import Arm, DHJoint, LinkInertia
from dfl.models.builtin import arm_from_table, builtin_plant, puma560
from dfl.models.motors import COULOMB_VELOCITY_BAND_RAD_S

ROWS = [dict(a=0.5, d=0.1, alpha=np.pi / 2, m=2.0, com=[-0.2, 0, 0], I=[0.01, 0.02, 0.02]),
        dict(a=0.3, d=0.0, alpha=0.0, offset=0.3, m=1.0, com=[-0.1, 0, 0], I=[0.0, 0.01, 0.01])]


def _by_hand(offset2=0.3, gravity=(0.0, 0.0, -9.81)):
    joints = [DHJoint(0.5, 0.1, np.pi / 2), DHJoint(0.3, 0.0, 0.0, offset2)]
    links = [LinkInertia(2.0, (-0.2, 0, 0), np.array([0.01, 0.02, 0.02])),
             LinkInertia(1.0, (-0.1, 0, 0), np.array([0.0, 0.01, 0.01]))]
    return Arm.from_dh(joints, links, gravity=gravity)


def test_a_dh_table_with_defaults_is_the_arm_built_by_hand():
    # no gravity, no name, the first row without an offset: the study defaults (-9.81 along z, offset 0)
    arm = arm_from_table({"dh": ROWS})
    ref = _by_hand()
    assert arm.name == ref.name == "arm"  # no name anywhere: Arm.from_dh's default
    np.testing.assert_array_equal(arm.gravity_vector, [0.0, 0.0, -9.81])
    q = np.array([0.4, -0.7])
    np.testing.assert_allclose(arm.mass_matrix(q), ref.mass_matrix(q), rtol=1e-14)
    np.testing.assert_allclose(arm.forward_kinematics(q), ref.forward_kinematics(q), rtol=1e-14, atol=1e-15)
    # the offset of row 2 is used: without it the tool frame is elsewhere
    assert not np.allclose(arm.forward_kinematics(q), _by_hand(offset2=0.0).forward_kinematics(q))
    # an explicit None offset is 0 too
    rows = [dict(ROWS[0], offset=None), ROWS[1]]
    np.testing.assert_allclose(arm_from_table({"dh": rows}).forward_kinematics(q), ref.forward_kinematics(q),
                               rtol=1e-14, atol=1e-15)


def test_name_and_gravity_of_a_table():
    assert arm_from_table({"dh": ROWS, "name": "table"}).name == "table"
    assert arm_from_table({"dh": ROWS, "name": "table"}, name="given").name == "given"
    arm = arm_from_table({"dh": ROWS, "gravity": [0.0, -3.0, 0.0]})
    np.testing.assert_array_equal(arm.gravity_vector, [0.0, -3.0, 0.0])


@pytest.mark.parametrize("coulomb", [False, True])
def test_the_coulomb_band_follows_the_friction(coulomb):
    p = builtin_plant("puma560", coulomb=coulomb)
    assert p.motors.has_coulomb is coulomb
    assert p.coulomb_velocity_band == (COULOMB_VELOCITY_BAND_RAD_S if coulomb else 0.0)


def test_the_paper_puma_has_no_coulomb_friction_by_default():
    p = puma560()
    assert not p.motors.has_coulomb and p.coulomb_velocity_band == 0.0
    assert puma560(coulomb=True).motors.has_coulomb
