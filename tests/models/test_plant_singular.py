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


# ------------------------------------------- the check on a given D(q) (mutation survivors)
class _GivenInertia:
    """Just what Plant's check reads of an arm: D(q) given as a function, limits, names."""

    def __init__(self, D, limits, names=None):
        self._D, self.joint_limits, self.joint_names = D, np.asarray(limits, float), names
        self.n, self.name, self.seen = len(self.joint_limits), "given", []

    def mass_matrix(self, q):
        self.seen.append(np.array(q))
        return np.array(self._D(q), float)


def _motors(n, Jm=0.0):
    return Motors(Jm=[Jm] * n, bm=[1e-4] * n, km=[0.05] * n, kb=[0.05] * n, R=[1.2] * n, r=[1 / 80.0] * n,
                  V_max=[24.0] * n)


def test_the_check_is_made_at_the_middle_of_the_limits():
    arm = _GivenInertia(lambda q: np.eye(3), [(0.0, 1.0), (-np.inf, np.inf), (-2.0, 0.0)])
    Plant(arm, _motors(3))
    np.testing.assert_array_equal(arm.seen[0], [0.5, 0.0, -1.0])


def test_the_null_motion_names_the_joint_that_dominates_it():
    # D = [[4, 2, 0], [2, 1, 0], [0, 0, 1]]: null vector (1, -2, 0)/sqrt(5), every diagonal entry >= 1;
    # joint 2 moves twice as far as joint 1 in it
    D = np.array([[4.0, 2.0, 0.0], [2.0, 1.0, 0.0], [0.0, 0.0, 1.0]])
    limits = [(-1.0, 1.0)] * 3
    with pytest.raises(ValueError, match=r"smallest eigenvalue \S+ kg\*m\^2 of 5\): the motion of joint 2 "
                                         r"\(elbow\) moves no inertia; .* rotor inertia Jm of motor 2$"):
        Plant(_GivenInertia(lambda q: D, limits, ["shoulder", "elbow", "wrist"]), _motors(3))
    # default names ("joint2") are not repeated in parentheses; a missing name neither
    for names in (["joint1", "joint2", "joint3"], ["a", ""], ["a"], None):
        with pytest.raises(ValueError, match=r"the motion of joint 2 moves no inertia"):
            Plant(_GivenInertia(lambda q: D, limits, names), _motors(3))
    # the same null vector with the joints swapped names joint 1
    P = np.array([[0, 1, 0], [1, 0, 0], [0, 0, 1.0]])
    with pytest.raises(ValueError, match=r"the motion of joint 1 \(elbow\) moves no inertia"):
        Plant(_GivenInertia(lambda q: P @ D @ P, limits, ["elbow", "shoulder", "wrist"]), _motors(3))


@pytest.mark.parametrize("scale", [4.0, 0.25])
@pytest.mark.parametrize("d2, verdict", [(0.0, "zero"), (3e-13, "zero"), (1e-12, "zero"), (1.5e-12, "ok"),
                                         (1e-6, "ok")])
def test_a_diagonal_entry_below_1e_12_of_the_largest_counts_as_zero(d2, verdict, scale):
    # D = scale diag(1, d2) with motors without rotors: d2 <= 1e-12 names joint 2 as moving no
    # inertia (relative to the largest entry, above or below 1 kg m^2); above it D is (badly
    # conditioned but) invertible and the plant builds
    arm = _GivenInertia(lambda q: scale * np.diag([1.0, d2]), [(-1.0, 1.0)] * 2)
    if verdict == "ok":
        assert Plant(arm, _motors(2)).n == 2
        return
    with pytest.raises(ValueError, match=r"given: the inertia matrix .* is singular: joint 2 moves no inertia about"):
        Plant(arm, _motors(2))


def test_the_first_joint_without_inertia_is_named():
    arm = _GivenInertia(lambda q: np.diag([1.0, 0.0, 0.0]), [(-1.0, 1.0)] * 3)
    with pytest.raises(ValueError, match=r"joint 2 moves no inertia .*give link 2 a mass"):
        Plant(arm, _motors(3))
    # rotor inertia alone makes the diagonal nonzero: Jm / r^2 = 1e-4 * 6400
    assert Plant(_GivenInertia(lambda q: np.diag([1.0, 0.0]), [(-1.0, 1.0)] * 2), _motors(2, Jm=1e-4)).n == 2
