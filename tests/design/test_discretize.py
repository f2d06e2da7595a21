"""Step 4: digitizing the PD (docs/method.md §4)."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import control

from dfl.design import DISCRETIZATION_METHODS, DiscreteController, discretize_pd, gains_direct, lqr_gains

KP, KD = 1000.0, np.sqrt(2000.0)
gain_st = dict(kp=st.floats(1.0, 1e5), kd=st.floats(0.1, 1e3), Ts=st.floats(1e-4, 0.1))


@pytest.fixture(scope="module")
def g():
    return lqr_gains()


def test_registry_and_unknown_method(g):
    assert set(DISCRETIZATION_METHODS) == {"tustin", "prewarp", "backward", "filtered_tustin"}
    allowed = r"\['backward', 'filtered_tustin', 'prewarp', 'tustin'\]"
    with pytest.raises(ValueError, match=r"method must be one of " + allowed):
        discretize_pd(g, 0.01, "zoh")


def test_paper_tustin(g):
    c = discretize_pd(g, 0.01, "tustin")
    assert c.num.shape == (6, 2) and c.den.shape == (6, 2)
    # printed digits, eq. (26) / docs/method.md §4: (9944.27 z - 7944.27)/(z + 1)
    np.testing.assert_array_equal(np.round(c.num, 2), [[9944.27, -7944.27]] * 6)
    np.testing.assert_array_equal(c.den, [[1.0, 1.0]] * 6)
    # gains come from control.lqr (exact to ~1e-15 relative), hence 1e-12
    np.testing.assert_allclose(c.num[0], [KP + 200 * KD, KP - 200 * KD], rtol=1e-12)
    assert c.difference_equation() == "u[k] = -1 u[k-1] + 9944.27 e[k] - 7944.27 e[k-1]"
    t = c.tf(3)
    assert t.dt == 0.01
    np.testing.assert_allclose(t.num[0][0], c.num[3])


def test_paper_prewarp(g):
    c = discretize_pd(g, 0.01, "prewarp")  # default w = 20 rad/s (paper Fig. 11)
    k = 20.0 / np.tan(0.1)  # 199.3355 1/s
    np.testing.assert_allclose(c.num[0], [KP + k * KD, KP - k * KD], rtol=1e-12)
    np.testing.assert_array_equal(np.round(c.num[0], 2), [9914.44, -7914.44])
    assert c.params["prewarp_rad_s"] == 20.0


@settings(max_examples=100, deadline=None)
@given(**gain_st, frac=st.floats(0.01, 0.95))
def test_prewarp_matches_analog_exactly_at_w(kp, kd, Ts, frac):
    w = frac * np.pi / Ts
    c = discretize_pd(gains_direct(kp, kd, 1), Ts, "prewarp", prewarp=w)
    Dw = c.evaluate([w])[0, 0]
    # D(e^{j w Ts}) = Kp + j w Kd is an identity; only rounding (a few ulps of the
    # larger of Kp and w Kd, amplified by tan near pi/2 for frac -> 0.95) remains.
    np.testing.assert_allclose(Dw, kp + 1j * w * kd, rtol=1e-12)


@settings(max_examples=100, deadline=None)
@given(**gain_st, frac=st.floats(0.01, 0.95))
def test_plain_tustin_warps_the_frequency(kp, kd, Ts, frac):
    w = frac * np.pi / Ts
    c = discretize_pd(gains_direct(kp, kd, 1), Ts, "tustin")
    # s = (2/Ts) j tan(w Ts / 2) on the unit circle
    np.testing.assert_allclose(c.evaluate([w])[0, 0], kp + 1j * (2 / Ts) * np.tan(w * Ts / 2) * kd, rtol=1e-12)


@pytest.mark.parametrize("method", sorted(DISCRETIZATION_METHODS))
def test_dc_gain_is_Kp(g, method):
    # s = 0 maps to z = 1 under every method, so D(1) = C(0) = Kp
    c = discretize_pd(g, 0.01, method)
    np.testing.assert_allclose(np.polyval(c.num[0], 1.0) / np.polyval(c.den[0], 1.0), KP, rtol=1e-12)
    np.testing.assert_array_equal(c.den[:, 0], 1.0)


def test_backward(g):
    c = discretize_pd(g, 0.01, "backward")
    np.testing.assert_allclose(c.num[0], [KP + KD / 0.01, -KD / 0.01], rtol=1e-12)
    np.testing.assert_array_equal(c.den[0], [1.0, 0.0])


@settings(max_examples=100, deadline=None)
@given(**gain_st, tau_ratio=st.floats(0.01, 100.0))
def test_filtered_tustin_equals_control_sample_system(kp, kd, Ts, tau_ratio):
    tau = tau_ratio * Ts
    c = discretize_pd(gains_direct(kp, kd, 1), Ts, "filtered_tustin", derivative_filter_tau=tau)
    ref = control.sample_system(control.tf([kp * tau + kd, kp], [tau, 1.0]), Ts, method="tustin")
    num, den = np.asarray(ref.num[0][0], float), np.asarray(ref.den[0][0], float)
    num, den = num / den[0], den / den[0]
    # both are the same bilinear substitution; rounding of O(1e-15) relative to the largest coefficient
    scale = np.max(np.abs(num))
    np.testing.assert_allclose(c.num[0], num, rtol=0, atol=1e-12 * scale)
    np.testing.assert_allclose(c.den[0], den, rtol=0, atol=1e-12)


@settings(max_examples=200, deadline=None)
@given(Ts=st.floats(1e-4, 0.1), tau=st.floats(1e-5, 10.0))
def test_tustin_maps_lhp_pole_inside_unit_circle(Ts, tau):
    # the derivative filter pole s = -1/tau (LHP) must land strictly inside |z| < 1
    c = discretize_pd(gains_direct(1000.0, 44.7, 1), Ts, "filtered_tustin", derivative_filter_tau=tau)
    zp = -c.den[0, 1]
    np.testing.assert_allclose(zp, (1 - Ts / (2 * tau)) / (1 + Ts / (2 * tau)), rtol=1e-12, atol=1e-15)
    assert abs(zp) < 1


def test_filtered_tustin_default_tau_and_backward_identity(g):
    c = discretize_pd(g, 0.01, "filtered_tustin")
    tau = c.params["derivative_filter_tau_s"]
    np.testing.assert_allclose(tau, KD / KP / 10, rtol=1e-12)  # 4.472 ms
    np.testing.assert_allclose(-c.den[0, 1], (2 * tau[0] / 0.01 - 1) / (2 * tau[0] / 0.01 + 1), rtol=1e-12)
    # identity: tau = Ts/2 puts the filter pole at z = 0 and gives the backward-difference PD
    half = discretize_pd(g, 0.01, "filtered_tustin", derivative_filter_tau=0.005)
    back = discretize_pd(g, 0.01, "backward")
    np.testing.assert_allclose(half.num, back.num, rtol=1e-13)
    np.testing.assert_allclose(half.den, back.den, atol=1e-15)


def test_difference_equation_matches_control_simulation(g):
    c = discretize_pd(g, 0.01, "filtered_tustin")
    rng = np.random.default_rng(3)
    e = rng.standard_normal(200)
    b, a = c.num[0], c.den[0]
    u = np.zeros_like(e)
    for k in range(e.size):  # u[k] = -a1 u[k-1] + b0 e[k] + b1 e[k-1]
        u[k] = b[0] * e[k] + (b[1] * e[k - 1] - a[1] * u[k - 1] if k else 0.0)
    sim = control.forced_response(c.tf(0), T=np.arange(e.size) * 0.01, U=e)
    np.testing.assert_allclose(np.ravel(sim.outputs), u, rtol=1e-10, atol=1e-9)
    assert c.difference_equation(0).startswith("u[k] = -0.0557281 u[k-1] + 5721.36 e[k] - 4665.63 e[k-1]")


@pytest.mark.parametrize(
    "kwargs, match",
    [
        (dict(Ts=0.0), "Ts must be a finite number > 0 s, got 0.0"),
        (dict(Ts=-0.01), "Ts must be a finite number > 0 s, got -0.01"),
        (dict(Ts=float("nan")), "Ts must be a finite number > 0 s"),
        (dict(method="prewarp", prewarp=400.0),
         r"prewarp must be .*0 < prewarp \* Ts < pi.*314.159 rad/s for Ts = 0.01 s"),
        (dict(method="prewarp", prewarp=np.pi / 0.01), r"prewarp .*pi/Ts"),
        (dict(method="prewarp", prewarp=0.0), "prewarp must be"),
        (dict(method="prewarp", prewarp=-5.0), "prewarp must be"),
        (dict(method="tustin", prewarp=20.0), "prewarp is only used by method='prewarp'"),
        (dict(method="filtered_tustin", derivative_filter_tau=0.0),
         "derivative_filter_tau must be a finite number > 0"),
        (dict(method="backward", derivative_filter_tau=0.001), "derivative_filter_tau is only used"),
    ],
)
def test_bad_input(g, kwargs, match):
    kw = dict(Ts=0.01)
    kw.update(kwargs)
    with pytest.raises(ValueError, match=match):
        discretize_pd(g, **kw)


def test_controller_validation():
    with pytest.raises(ValueError, match="den must be monic"):
        DiscreteController(num=[[1.0, 2.0]], den=[[2.0, 1.0]], Ts=0.01, method="tustin")
    with pytest.raises(ValueError, match="causal"):
        DiscreteController(num=[[1.0, 2.0, 3.0]], den=[[1.0, 1.0]], Ts=0.01, method="tustin")
    with pytest.raises(ValueError, match="gains must be an OuterLoopGains"):
        discretize_pd([1000.0, 44.7], 0.01)


def test_controller_pads_a_lower_degree_numerator():
    # D(z) = 2 / (z^2 - 0.5 z): num is given with two fewer coefficients and is left-padded with zeros
    c = DiscreteController(num=[[2.0], [3.0]], den=[[1.0, -0.5, 0.0], [1.0, 0.2, 0.0]], Ts=0.01, method="backward")
    np.testing.assert_array_equal(c.num, [[0.0, 0.0, 2.0], [0.0, 0.0, 3.0]])
    assert c.num.shape == c.den.shape and not c.num.flags.writeable
    z = np.exp(1j * 7.0 * 0.01)
    np.testing.assert_allclose(c.evaluate([7.0])[:, 0], [2 / (z * z - 0.5 * z), 3 / (z * z + 0.2 * z)], rtol=1e-15)
    assert c.difference_equation(0) == "u[k] = 0.5 u[k-1] + 2 e[k-2]"
    assert c.n_joints == 2 and c.Ts == 0.01


def test_controller_is_frozen_and_difference_equation_signs():
    import dataclasses

    c = DiscreteController(num=[[0.25, -0.75]], den=[[1.0, 0.5]], Ts=0.01, method="tustin")
    with pytest.raises(dataclasses.FrozenInstanceError):
        c.Ts = 0.02
    # a positive coefficient below 1 after the first term keeps its "+": u[k] = -0.5 u[k-1] + 0.25 e[k] - ...
    assert c.difference_equation() == "u[k] = -0.5 u[k-1] + 0.25 e[k] - 0.75 e[k-1]"
    assert DiscreteController(num=[[0.0, 0.0]], den=[[1.0, 0.0]], Ts=0.01,
                              method="tustin").difference_equation() == "u[k] = 0"


def test_controller_rejects_mismatched_joints_and_an_almost_monic_den():
    same_n = r"num and den must be \(n, m\) arrays with the same n, got \(2, 2\) and \(1, 2\)"
    with pytest.raises(ValueError, match=same_n):
        DiscreteController(num=[[1.0, 2.0], [3.0, 4.0]], den=[[1.0, 0.0]], Ts=0.01, method="tustin")
    with pytest.raises(ValueError, match=r"num and den must be \(n, m\) arrays"):
        DiscreteController(num=np.ones((1, 1, 2)), den=[[1.0, 0.0]], Ts=0.01, method="tustin")
    # den[:, 0] may be off 1 by rounding (1e-14, ~45 ulp) but not by more: 1.5e-14 is refused
    ok = DiscreteController(num=[[1.0, 0.0]], den=[[1.0 + 9e-15, 0.0]], Ts=0.01, method="tustin")
    assert ok.den[0, 0] == 1.0 + 9e-15
    with pytest.raises(ValueError, match="den must be monic"):
        DiscreteController(num=[[1.0, 0.0]], den=[[1.0 + 1.5e-14, 0.0]], Ts=0.01, method="tustin")


def test_controller_tf_default_is_the_first_joint():
    c = DiscreteController(num=[[2.0, 1.0], [5.0, 3.0]], den=[[1.0, 0.5], [1.0, -0.5]], Ts=0.01, method="tustin")
    tf = c.tf()
    assert tf.dt == 0.01
    np.testing.assert_array_equal(np.ravel(tf.num[0][0]), [2.0, 1.0])
    np.testing.assert_array_equal(np.ravel(tf.den[0][0]), [1.0, 0.5])
