"""The exponential integrator on steps much longer than the motors' damping time constants.

Its stages scale by ``exp(lam tau)`` and ``exp(-lam tau)`` (``lam`` the damping modes, -29 to
-88 1/s on the PUMA 560): at a sampling period of seconds ``lam tau`` passes
-37, where ``expm1(x) + 1`` is exactly 0, and past -709 ``1 / exp(x)`` overflows.
"""

import math

import numpy as np
import pytest

from dfl.design.discretize import discretize_pd
from dfl.simulate import simulate_digital
from dfl.simulate.dop853_step import _phis


@pytest.mark.parametrize("x", [-0.999, -1.0, -1.5, -5.0, -20.0, -37.0, -40.0, -300.0, -700.0])
def test_phi_functions_keep_their_digits_as_exp_goes_to_zero(x):
    lam = -80.0
    tau = x / lam
    e, psi1, psi2 = _phis(lam, tau)
    exact = math.exp(x)
    assert e == pytest.approx(exact, rel=4.5e-16, abs=0.0)        # 2 ulp
    assert psi1 == pytest.approx(math.expm1(x) / lam, rel=4.5e-16, abs=0.0)
    assert psi2 == pytest.approx((math.expm1(x) - x) / lam**2, rel=4.5e-16, abs=0.0)


@pytest.mark.parametrize("Ts", [0.5, 2.0])
def test_long_sampling_periods_run_and_agree_with_plain_dop853(puma, gains, paper_traj, Ts):
    # at Ts = 2 s the exponential step ended in a ZeroDivisionError (exp(lam tau) == 0);
    # now its steps are capped at |lam| h <= 700 and the run equals plain DOP853's to the
    # runs' own error: both at rtol 1e-10 on |q| up to ~14 rad, atol 1e-12
    D = discretize_pd(gains, Ts, "backward")
    a = simulate_digital(puma, D, gains, paper_traj, 4 * Ts)
    b = simulate_digital(puma, D, gains, paper_traj, 4 * Ts, integrator="dop853")
    scale = max(1.0, float(np.abs(b.q).max()))
    assert np.abs(a.q - b.q).max() <= 100 * 1e-10 * scale
    assert np.all(np.isfinite(a.q)) and a.metadata["n_steps"] > 0
