"""A DH arm without its pinocchio model: the inertia bounds that let a plant skip evaluating
``D(q)`` (:meth:`dfl.models.arm.Arm.inertia_bounds`, ``Plant._check_invertible``), and the model
built on first use. Against pinocchio's own ``crba`` and the evaluated check."""

import numpy as np
import pytest

from dfl.models import builtin_arm
from dfl.models.arm import Arm, DHJoint, LinkInertia
from dfl.models.motors import Motors
from dfl.models.plant import Plant


def _random_arm(rng, n, convention, tensors=True):
    joints = [DHJoint(*rng.uniform(-0.6, 0.6, 2), rng.uniform(-np.pi, np.pi), rng.uniform(-1, 1)) for _ in range(n)]
    links = []
    for _ in range(n):
        if tensors:  # a full symmetric positive definite tensor
            A = rng.normal(size=(3, 3)) * 0.1
            inertia = A @ A.T
        else:
            inertia = rng.uniform(0, 0.05, 3)
        links.append(LinkInertia(rng.uniform(0, 5), tuple(rng.uniform(-0.3, 0.3, 3)), inertia))
    return Arm.from_dh(joints, links, convention=convention)


def _arms():
    rng = np.random.default_rng(7)
    yield builtin_arm("puma560")
    for convention in ("standard", "modified"):
        for n in (1, 3, 6):
            yield _random_arm(rng, n, convention)
    yield _random_arm(rng, 4, "standard", tensors=False)


@pytest.mark.parametrize("arm", list(_arms()), ids=lambda a: f"{a.dh[0]}-{a.n}")
def test_the_bounds_enclose_every_eigenvalue_of_the_mass_matrix(arm):
    lo, hi = arm.inertia_bounds()
    rng = np.random.default_rng(1)
    worst_low, worst_high = np.inf, 0.0
    for _ in range(200):
        w = np.linalg.eigvalsh(arm.mass_matrix(rng.uniform(-np.pi, np.pi, arm.n)))
        worst_low, worst_high = min(worst_low, w[0]), max(worst_high, w[-1])
    # physical tensors: lo = 0 and M(q) is positive semidefinite up to its rounding (eps x hi)
    assert lo == 0.0
    assert worst_low >= -1e-14 * hi
    assert worst_high <= hi


def test_the_bound_of_one_link_by_hand():
    # one joint about z, link 0.5 m along x (a), centre of mass 0.25 m back: R = 0.5 + 0.25,
    # S = 0.01 + 0.04 + 0.04; the true M = m 0.25^2 + Izz = 0.165 kg m^2 at every q
    arm = Arm.from_dh([DHJoint(0.5, 0, 0)], [LinkInertia(2.0, (-0.25, 0, 0), (0.01, 0.04, 0.04))])
    lo, hi = arm.inertia_bounds()
    assert lo == 0.0 and hi == pytest.approx(2.0 * 0.75**2 + 0.09, rel=1e-15)
    np.testing.assert_allclose(arm.mass_matrix([0.3]), [[0.165]], rtol=1e-15)
    # two links: link 2 moves with 2 joints, its reach adds link 1's a and d: R_2 = 0.5 + 0.1 + 0.3 + 0.2
    arm = Arm.from_dh([DHJoint(0.5, 0.1, 0), DHJoint(0.3, 0, 0)],
                      [LinkInertia(1.0, (0, 0, 0), (0, 0, 0)), LinkInertia(3.0, (-0.2, 0, 0), (0, 0, 0))])
    assert arm.inertia_bounds() == (0.0, pytest.approx(1.0 * 0.6**2 + 2 * 3.0 * 1.1**2, rel=1e-15))


def test_a_slightly_negative_principal_moment_lowers_the_lower_bound():
    # check_inertia_tensor lets a moment be 1e-12 below zero (rounding); lo counts it once per joint moving the link
    links = [LinkInertia(1.0, (0, 0, 0), (0.1, 0.1, 0.1)), LinkInertia(1.0, (0, 0, 0), (-5e-13, 0.1, 0.1))]
    arm = Arm.from_dh([DHJoint(0.5, 0, 0), DHJoint(0.5, 0, 0)], links)
    lo, _ = arm.inertia_bounds()
    assert lo == pytest.approx(2 * -5e-13, rel=1e-9)


def test_an_arm_from_a_pinocchio_model_has_no_bounds():
    arm = builtin_arm("puma560")
    assert Arm(arm.model, joint_limits=arm.joint_limits).inertia_bounds() is None


def _motors(n, Jm):
    return Motors(Jm=Jm, bm=[1e-4] * n, km=[0.05] * n, kb=[0.05] * n, R=[1.2] * n, r=[1 / 80.0] * n,
                  V_max=[24.0] * n)


def _outcome(arm, motors):
    try:
        Plant(arm, motors)
    except ValueError as exc:
        return str(exc)
    return "ok"


@pytest.mark.parametrize("seed", range(6))
def test_the_plant_check_decides_as_the_evaluated_check_does(seed, monkeypatch):
    # rotor inertias from none to large, some joints without links' mass: the plant built with the
    # bounds and with D(q) evaluated (the bounds switched off) accept and refuse the same arms, same message
    rng = np.random.default_rng(seed)
    cases = []
    for _ in range(12):
        n = int(rng.integers(1, 5))
        arm = _random_arm(rng, n, ("standard", "modified")[int(rng.integers(2))], tensors=bool(rng.integers(2)))
        if rng.integers(2):   # a massless, inertia-free tip: singular without its rotor
            convention, joints, links = arm.dh
            links = links[:-1] + (LinkInertia(0.0, (0, 0, 0), (0, 0, 0)),)
            arm = Arm.from_dh(joints, links, convention=convention)
        Jm = 10.0 ** rng.uniform(-18, -3, n) * rng.integers(0, 2, n)
        cases.append((arm, _motors(n, Jm)))
    with_bounds = [_outcome(arm, motors) for arm, motors in cases]
    monkeypatch.setattr(Arm, "inertia_bounds", lambda self: None)
    evaluated = [_outcome(arm, motors) for arm, motors in cases]
    assert with_bounds == evaluated
    assert "ok" in evaluated and any(o != "ok" for o in evaluated)


def test_near_the_threshold_the_plant_check_decides_as_the_evaluated_check_does(monkeypatch):
    # a massless, inertia-free tip: D = diag(D_11, r^-2 Jm_2), refused below 1e-12 of D_11; the
    # tip's rotor from 1e-15 to 1e-5 of D_11 (the bounds may only accept well above the threshold)
    arm = Arm.from_dh([DHJoint(0.5, 0, 0), DHJoint(0.3, 0, 0)],
                      [LinkInertia(2.0, (-0.25, 0, 0), (0.01, 0.04, 0.04)), LinkInertia(0.0, (0, 0, 0), (0, 0, 0))])
    D11 = 2.0 * 0.25**2 + 0.04 + 1e-4 * 80.0**2
    cases = [_motors(2, [1e-4, ratio * D11 / 80.0**2]) for ratio in 10.0 ** np.arange(-15.0, -4.5, 0.5)]
    with_bounds = [_outcome(arm, motors) for motors in cases]
    monkeypatch.setattr(Arm, "inertia_bounds", lambda self: None)
    assert with_bounds == [_outcome(arm, motors) for motors in cases]
    assert with_bounds.count("ok") == 14   # accepted from 10^-11.5 of D_11 on


def test_a_plant_with_rotors_on_every_joint_does_not_build_the_arm_model():
    arm = builtin_arm("puma560")
    plant = Plant(arm, _motors(6, [2e-4] * 6))
    assert arm._model is None            # accepted from the bounds
    assert plant.D(np.zeros(6)).shape == (6, 6)   # the model is built when the dynamics are asked for
    assert arm._model is not None


def test_a_copy_made_before_the_model_has_the_same_dynamics_and_its_own_workspace():
    arm = builtin_arm("puma560")
    other = arm.copy()
    q, qd = np.linspace(-1, 1, 6), np.linspace(0.5, -0.5, 6)
    np.testing.assert_array_equal(other.bias(q, qd), arm.bias(q, qd))
    assert other.model is arm.model and other.data is not arm.data
    assert other.link_frame_ids == arm.link_frame_ids and len(arm.link_frame_ids) == 6
