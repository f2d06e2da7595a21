"""Motor parameter validation and derived quantities."""

import numpy as np
import pytest

import dfl
from dfl.models.motors import Motors

GOOD = dict(Jm=[2e-4, 3.3e-5], bm=[1e-3, 7e-5], kb=[0.2, 0.07], km=[0.2, 0.07], R=[2.0, 4.0],
            r=[0.01, 0.02], V_max=[40.0, 24.0])


def test_derived_quantities():
    m = Motors(**GOOD)
    r = np.array(GOOD["r"])
    assert np.allclose(m.gear_ratio, 1 / r)
    assert np.allclose(m.reflected_inertia, np.array(GOOD["Jm"]) / r**2)
    expected = (np.array(GOOD["bm"]) + np.array(GOOD["kb"]) * np.array(GOOD["km"]) / np.array(GOOD["R"])) / r**2
    assert np.allclose(m.reflected_damping, expected)
    assert np.allclose(m.voltage_gain, np.array(GOOD["km"]) / (np.array(GOOD["R"]) * r))
    assert not m.has_coulomb


def test_scalars_broadcast_and_arrays_are_read_only():
    m = Motors(**{**GOOD, "V_max": 12.0})
    assert np.array_equal(m.V_max, [12.0, 12.0])
    with pytest.raises(ValueError):
        m.R[0] = 1.0
    u = Motors.uniform(3, Jm=1e-4, bm=0, kb=0.1, km=0.1, R=1, r=0.01, V_max=10)
    assert u.n == 3 and np.array_equal(u.R, [1, 1, 1])


@pytest.mark.parametrize("key, value, message", [
    ("R", [0.0, 4.0], r"R\[0\] must be > 0 ohm, got 0"),
    ("R", [2.0, -1.0], r"R\[1\] must be > 0 ohm, got -1"),
    ("km", [0.2, 0.0], r"km\[1\] must be > 0 N\*m/A"),
    ("r", [-0.01, 0.02], r"r\[0\] must be > 0"),
    ("V_max", [40.0, 0.0], r"V_max\[1\] must be > 0 V"),
    ("Jm", [-1e-4, 3e-5], r"Jm\[0\] must be >= 0 kg\*m\^2"),
    ("bm", [np.nan, 0.0], r"bm\[0\] must be finite"),
    ("kb", [np.inf, 0.0], r"kb\[0\] must be finite"),
    ("R", [1.0, 2.0, 3.0], r"R must be one number or 2 numbers"),
    ("coulomb_pos", [-0.1, 0.0], r"coulomb_pos\[0\] must be >= 0"),
])
def test_bad_motor_parameters_name_the_field(key, value, message):
    with pytest.raises(ValueError, match=message):
        Motors(**{**GOOD, key: value})


def test_coulomb_friction_sign_and_reflection():
    m = Motors(**GOOD, coulomb_pos=[0.4, 0.01], coulomb_neg=[-0.3, -0.02])
    assert m.has_coulomb
    # Motor-side Coulomb torque Tc reflects to Tc / r on the joint side.
    assert np.allclose(m.coulomb_torque([1.0, -1.0]), [0.4 / 0.01, -0.02 / 0.02])
    assert np.allclose(m.coulomb_torque([0.0, 0.0]), 0.0)
    smooth = m.coulomb_torque([1e-3, -1e-3], velocity_band=1e-3)
    assert np.allclose(smooth, [np.tanh(1) * 40.0, -np.tanh(1) * 1.0])


def test_replace_revalidates():
    m = Motors(**GOOD)
    assert np.array_equal(m.replace(R=[3.0, 3.0]).R, [3.0, 3.0])
    with pytest.raises(ValueError, match=r"R\[0\] must be > 0"):
        m.replace(R=[0.0, 3.0])


def test_puma560_defaults_from_the_dossier():
    """The built-in motors are the dossier's values (tests/data/puma560-parameters.json)."""
    from .dh_reference import puma560_reference

    _, data = puma560_reference()
    mech = data["drive_mechanical"]["joints"]
    elec = data["dfl_defaults_electrical"]["joints"]
    m = dfl.puma560().motors
    for j in range(6):
        key = f"joint{j + 1}"
        assert m.Jm[j] == mech[key]["Jm"] and m.bm[j] == mech[key]["bm"]
        assert m.r[j] == pytest.approx(mech[key]["r"], rel=1e-14)
        assert m.gear_ratio[j] == pytest.approx(abs(mech[key]["G"]), rel=1e-14)
        for name in ("km", "kb", "R", "V_max"):
            assert getattr(m, name)[j] == elec[key][name]
    assert m.labels["R"] == ["assumed"] * 6 and m.labels["km"][1] == "sourced"
    with_friction = dfl.puma560(coulomb=True).motors
    assert with_friction.coulomb_pos[0] == mech["joint1"]["Tc_pos"]
    assert with_friction.coulomb_neg[5] == mech["joint6"]["Tc_neg"]


# ------------------------------------------------ joint count, broadcasting, one-way friction
def test_joint_count_from_mixed_scalar_and_array_values():
    # the count comes from whichever parameter is an array, not only from Jm
    m = Motors(Jm=1e-4, bm=[1e-3, 2e-3, 3e-3], kb=0.1, km=0.1, R=1.0, r=0.01, V_max=10.0)
    assert m.n == 3
    for name in ("Jm", "bm", "kb", "km", "R", "r", "V_max", "coulomb_pos", "coulomb_neg"):
        assert getattr(m, name).shape == (3,), name
    np.testing.assert_array_equal(m.Jm, [1e-4] * 3)
    np.testing.assert_array_equal(m.bm, [1e-3, 2e-3, 3e-3])
    m = Motors(Jm=[1e-4, 2e-4], bm=0.0, kb=0.1, km=0.1, R=1.0, r=0.01, V_max=[10.0, 12.0])
    assert m.n == 2 and np.array_equal(m.V_max, [10.0, 12.0]) and np.array_equal(m.R, [1.0, 1.0])
    m = Motors(Jm=1e-4, bm=0.0, kb=0.1, km=0.1, R=1.0, r=0.01, V_max=[10.0, 12.0, 14.0, 16.0])
    assert m.n == 4 and np.array_equal(m.Jm, [1e-4] * 4)
    with pytest.raises(ValueError, match=r"R must be one number or 2 numbers"):
        Motors(Jm=[1e-4, 2e-4], bm=0.0, kb=0.1, km=0.1, R=[1.0, 2.0, 3.0], r=0.01, V_max=10.0)
    with pytest.raises(ValueError, match="needs at least one per-joint array"):
        Motors(Jm=1e-4, bm=0.0, kb=0.1, km=0.1, R=1.0, r=0.01, V_max=10.0)


def test_coulomb_scalars_broadcast_and_signs_are_checked():
    m = Motors(**GOOD, coulomb_pos=0.1, coulomb_neg=-0.2, encoder_counts=1000)
    np.testing.assert_array_equal(m.coulomb_pos, [0.1, 0.1])
    np.testing.assert_array_equal(m.coulomb_neg, [-0.2, -0.2])
    np.testing.assert_array_equal(m.encoder_counts, [1000.0, 1000.0])
    assert not m.coulomb_neg.flags.writeable and not m.coulomb_pos.flags.writeable
    with pytest.raises(ValueError, match="coulomb_neg"):
        Motors(**GOOD, coulomb_neg=[0.1, 0.0])  # must be <= 0
    with pytest.raises(ValueError, match="encoder_counts"):
        Motors(**GOOD, encoder_counts=0)
    u = Motors.uniform(2, Jm=1e-4, bm=0, kb=0.1, km=0.1, R=1, r=0.01, V_max=10, coulomb_pos=0.3)
    np.testing.assert_array_equal(u.coulomb_pos, [0.3, 0.3]) and np.testing.assert_array_equal(u.coulomb_neg, 0.0)
    assert u.has_coulomb


@pytest.mark.parametrize("pos, neg", [([0.4, 0.0], [0.0, 0.0]), ([0.0, 0.0], [0.0, -0.2])])
def test_friction_in_one_direction_only(pos, neg):
    m = Motors(**GOOD, coulomb_pos=pos, coulomb_neg=neg)
    assert m.has_coulomb
    r = np.array(GOOD["r"])
    # motor side Tc acts only for its own sign of the velocity and reflects to Tc / r
    np.testing.assert_allclose(m.coulomb_torque([2.0, 2.0]), np.array(pos) / r, rtol=1e-15)
    np.testing.assert_allclose(m.coulomb_torque([-2.0, -2.0]), np.array(neg) / r, rtol=1e-15)
    np.testing.assert_array_equal(m.coulomb_torque([0.0, 0.0]), [0.0, 0.0])
    # smoothed: tanh(qd / band) times the level of the velocity's own sign
    np.testing.assert_allclose(m.coulomb_torque([5e-3, -5e-3], velocity_band=1e-2),
                               [np.tanh(0.5) * pos[0] / r[0], -np.tanh(0.5) * -neg[1] / r[1]], rtol=1e-15)


def test_as_dict_round_trips():
    m = Motors(**GOOD, coulomb_pos=[0.4, 0.01], coulomb_neg=[-0.3, -0.02], labels={"R": "assumed"})
    d = m.as_dict()
    assert "labels" not in d and d["encoder_counts"] is None and d["R"] == [2.0, 4.0]
    back = Motors(**d)
    for k, v in d.items():
        if v is not None:
            np.testing.assert_array_equal(getattr(back, k), v)
    assert m.labels == {"R": "assumed"} and back.labels == {}


def test_range_ends_of_each_parameter():
    # >= 0 parameters accept 0; > 0 ones accept any positive value, also below 1 (a 0.5 ohm winding,
    # a 0.5 V amplifier limit, a 0.5 N*m/A constant) and reject 0; an encoder may have 1 count per turn
    ok = Motors(Jm=[0.0, 0.0], bm=[0.0, 0.0], kb=[0.0, 0.0], km=[0.5, 0.5], R=[0.5, 0.5], r=[0.5, 2.0],
                V_max=[0.5, 0.5], encoder_counts=1)
    assert ok.n == 2 and np.array_equal(ok.encoder_counts, [1.0, 1.0]) and not ok.has_coulomb
    assert np.array_equal(ok.reflected_damping, [0.0, 0.0]) and np.array_equal(ok.gear_ratio, [2.0, 0.5])
    for key in ("km", "R", "r", "V_max"):
        with pytest.raises(ValueError, match=rf"{key}\[0\] must be > 0"):
            Motors(**{**GOOD, key: [0.0, 1.0]})


def test_motors_are_frozen_and_uniform_keeps_labels():
    import dataclasses

    m = Motors(**GOOD)
    with pytest.raises(dataclasses.FrozenInstanceError):
        m.R = np.ones(2)
    u = Motors.uniform(2, Jm=1e-4, bm=0, kb=0.1, km=0.1, R=1, r=0.01, V_max=10, labels={"R": "assumed"})
    assert u.labels == {"R": "assumed"} and u.n == 2


# ------------------------------------------------ armature inductance and current (by hand)
def test_inductance_default_flag_and_time_constant():
    m = Motors(**GOOD)
    np.testing.assert_array_equal(m.L, [0.0, 0.0])   # the paper's model by default
    assert not m.has_inductance
    np.testing.assert_array_equal(m.electrical_time_constant, [0.0, 0.0])
    # 0.5 H on joint 2 only (below 1 H: any L > 0 counts); tau = L / R = 0.5 / 4 = 0.125 s
    w = Motors(**GOOD, L=[0.0, 0.5])
    assert w.has_inductance
    np.testing.assert_allclose(w.electrical_time_constant, [0.0, 0.125], rtol=1e-15)
    assert Motors(**GOOD, L=3e-3).electrical_time_constant == pytest.approx([1.5e-3, 0.75e-3], rel=1e-15)


def test_current_without_inductance_by_hand():
    m = Motors(**GOOD)
    # i = (V - kb qd / r) / R: joint 1: (10 - 0.2 * 0.5 / 0.01) / 2 = 0; joint 2: (-6 - 0.07 * (-2) / 0.02) / 4 = 0.25
    np.testing.assert_allclose(m.current([10.0, -6.0], [0.5, -2.0]), [0.0, 0.25], atol=1e-15)
    np.testing.assert_allclose(m.current([4.0, 8.0], [0.0, 0.0]), [2.0, 2.0], rtol=1e-15)  # stall: V / R
    # rows of a (k, n) history
    np.testing.assert_allclose(m.current([[4.0, 8.0], [10.0, -6.0]], [[0.0, 0.0], [0.5, -2.0]]),
                               [[2.0, 2.0], [0.0, 0.25]], atol=1e-15)


def test_labels_are_not_part_of_the_value():
    one = dict(Jm=[2e-4], bm=[1e-3], kb=[0.2], km=[0.2], R=[2.0], r=[0.01], V_max=[40.0])
    assert Motors(**one, labels={"R": "assumed"}) == Motors(**one)
    assert Motors(**one) != Motors(**{**one, "R": [3.0]})
