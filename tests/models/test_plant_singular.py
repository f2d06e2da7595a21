"""A plant whose inertia matrix D(q) is singular is refused when it is built, naming the joint."""

import warnings

import numpy as np
import pytest

import dfl
from dfl.models import Arm, DHJoint, LinkInertia, Motors, Plant


def _two_link(m2, I2, Jm2, limits=((-2.0, 2.0), (-2.0, 2.0))):
    joints = [DHJoint(a=1.0, d=0.0, alpha=0.0), DHJoint(a=0.8, d=0.0, alpha=0.0)]
    links = [LinkInertia(2.0, (-0.5, 0, 0), (0.0, 0.17, 0.17)), LinkInertia(m2, (-0.4, 0, 0), I2)]
    arm = Arm.from_dh(joints, links, joint_limits=np.array(limits), name="two-link")
    motors = Motors(Jm=[5e-5, Jm2], bm=[1e-4, 1e-4], km=[0.05, 0.05], kb=[0.05, 0.05], R=[1.2, 1.2],
                    r=[1 / 80.0, 1 / 80.0], V_max=[24.0, 24.0])
    return arm, motors


def test_a_massless_last_link_without_rotor_inertia_names_the_joint():
    arm, motors = _two_link(0.0, (0.0, 0.0, 0.0), 0.0)
    with pytest.raises(ValueError, match=r"singular: joint 2 moves no inertia .*link 2.*motor 2 has no rotor inertia"):
        Plant(arm, motors)


@pytest.mark.parametrize("m2, I2, Jm2", [(0.0, (0.0, 0.0, 0.0), 5e-5), (0.0, (0.0, 0.0, 0.01), 0.0),
                                         (0.1, (0.0, 0.0, 0.0), 0.0)])
def test_any_inertia_on_the_joint_is_enough(m2, I2, Jm2):
    arm, motors = _two_link(m2, I2, Jm2)
    p = Plant(arm, motors)
    assert np.all(np.linalg.eigvalsh(p.D(np.zeros(2))) > 0)


def test_unlimited_joints_build_without_warnings():
    arm, motors = _two_link(1.5, (0.0, 0.08, 0.08), 5e-5, limits=((-np.inf, np.inf), (-2.0, 2.0)))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        Plant(arm, motors)


def test_the_puma560_builds():
    assert dfl.puma560().n == 6


def test_a_singular_inertia_matrix_without_a_zero_diagonal_is_refused():
    # joints 2 and 3 turn about the same axis (a2 = 0) and link 2 is massless without rotors: q2 - q3
    # moves nothing, D(q) has rank 2 while every diagonal entry is > 0
    joints = [DHJoint(a=1.0, d=0.0, alpha=0.0), DHJoint(a=0.0, d=0.0, alpha=0.0), DHJoint(a=0.8, d=0.0, alpha=0.0)]
    links = [LinkInertia(2.0, (-0.5, 0, 0), (0.0, 0.17, 0.17)), LinkInertia(0.0, (0, 0, 0), (0, 0, 0)),
             LinkInertia(1.0, (-0.4, 0, 0), (0.0, 0.05, 0.05))]
    arm = Arm.from_dh(joints, links, name="coaxial")
    motors = Motors(Jm=[5e-5, 0.0, 0.0], bm=1e-4, km=0.05, kb=0.05, R=1.2, r=1 / 80.0, V_max=24.0)
    D = arm.mass_matrix(np.zeros(3))
    assert np.min(np.diag(D)) > 0.1 and abs(np.linalg.det(D)) < 1e-12
    with pytest.raises(ValueError, match=r"coaxial: the inertia matrix .* is singular \(smallest eigenvalue .* the "
                                         r"motion of joint [23] moves no inertia"):
        Plant(arm, motors)
