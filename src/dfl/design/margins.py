"""Gain, phase and delay margins of a discrete loop ``L(z)`` on the unit circle.

:func:`discrete_margins` finds the crossovers as the unit-circle roots of
polynomials (near ``z = 1`` in ``w = z - 1``, where the double integrator's poles
are) and returns them as :class:`LoopMargins`; see the function for why
python-control's ``stability_margins`` is not used directly.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .sampling import check_sampling_period
from .zplane import _clean, _padd, _trim

__all__ = ["LoopMargins", "discrete_margins", "POLE_CROSSING_GAIN"]

#: Crossing gain below which a phase crossover beside an open-loop pole on the
#: unit circle is that pole (``|L| -> inf``), not a crossover (see
#: :func:`discrete_margins`). A loop 120 dB above instability is not a design.
POLE_CROSSING_GAIN = 1e-6
#: Below this angle [rad] the crossovers are taken from the roots of the crossover
#: polynomials in ``w = z - 1`` (see :func:`discrete_margins`), above it from those in
#: ``z``; |w| < 0.26 there, so the Taylor coefficients at 1 cost no accuracy. The
#: roots are only starting points: each is polished on ``L`` evaluated by
#: :func:`_value_on_circle`, which chooses its form per angle.
_NEAR_ONE_RAD = 0.25


@dataclass(frozen=True)
class LoopMargins:
    """Classical margins of a discrete loop ``L(z) = num/den`` (negative feedback).

    Attributes
    ----------
    gain_margin : float
        Crossing gain ``k`` (``1 + k L`` gets a root on the unit circle)
        closest to 1 in the log sense: > 1 is how much the gain may grow,
        < 1 means the nominal loop is unstable. ``inf`` if no phase crossover.
    gain_margin_upper : float
        Smallest crossing gain > 1 (``inf`` if none).
    gain_margin_lower : float
        Largest crossing gain < 1 (0 if none).
    phase_crossover_rad_s : float
        Frequency of ``gain_margin`` [rad/s] (nan if none).
    phase_margin_deg : float
        ``180 + angle L`` at the gain crossover with the smallest |margin|
        [deg], in (-180, 180]; ``inf`` if ``|L|`` never equals 1.
    crossover_rad_s : float
        That gain-crossover frequency [rad/s] (nan if none).
    delay_margin_s : float
        ``min`` over gain crossovers of ``PM_i[rad] / omega_i`` [s]: the extra
        pure (continuous-time) delay the loop tolerates at its crossover;
        as a digital loop only multiples of Ts are delays of whole samples.
        Negative when the loop is already unstable; ``inf`` if no crossover.
    """

    gain_margin: float
    gain_margin_upper: float
    gain_margin_lower: float
    phase_crossover_rad_s: float
    phase_margin_deg: float
    crossover_rad_s: float
    delay_margin_s: float


def _shift_to_one(p) -> np.ndarray:
    """Taylor coefficients of ``p`` at ``z = 1``: ``p(1 + w) = sum q_k w^k``, same length,
    highest power first (repeated synthetic division by ``z - 1``; exact for integer
    coefficients such as those of ``(z - 1)^2 z^d``)."""
    q = np.array(p, dtype=float)
    for k in range(q.size, 1, -1):  # one division: q[:k] <- its running sums (quotient, remainder q[k-1])
        q[:k] = np.cumsum(q[:k])
    return q


def _taylor_at_one(p) -> np.ndarray:
    """:func:`_shift_to_one` with each coefficient within its rounding error set to exactly 0.

    ``q_k`` is a sum of ``|p_j|``-weighted terms; its rounding error (the shift's
    additions and the rounding the products that built ``p`` carry) stays below
    ``len(p) eps Q_k``, ``Q = _shift_to_one(|p|)``. A coefficient below that is zero
    within rounding and is made exactly zero: ``(z - 1)^2 (z - c)`` multiplied out in
    floats has ``p(1) ~ eps``, not 0, i.e. poles ``1e-8`` off ``z = 1``, which at
    ``omega Ts = 5e-5`` already move ``|L|`` by 1e-4 and make spurious crossovers.
    """
    q = _shift_to_one(p)
    q[np.abs(q) <= len(q) * np.finfo(float).eps * _shift_to_one(np.abs(np.asarray(p, dtype=float)))] = 0.0
    return q


def _value_on_circle(p, q, z, w):
    """``p(z)`` on the unit circle from the form whose Horner error bound is smaller.

    ``q`` are the Taylor coefficients of ``p`` at 1 (:func:`_taylor_at_one`) and
    ``w = z - 1`` (computed as ``expm1(j theta)``, not as ``z - 1``). Horner's rule
    evaluates a degree-n polynomial ``sum c_k x^k`` to within ``gamma_2n sum |c_k| |x|^k``,
    the same factor for both forms: ``sum |p_k|`` in ``z`` (``|z| = 1``) against
    ``sum |q_k| |w|^k`` in ``w``. The w form wins near ``z = 1``, where ``p`` has lost its
    value to cancellation (``p(1 + w) ~ w^2`` for a double pole), up to an angle that
    depends on ``p`` (1.27 rad for the poles 0.97, 0.92, 0.82, 0.35, 0.35, 0.15), the z form
    everywhere else.
    """
    if np.polyval(np.abs(q), abs(w)) < np.sum(np.abs(p)):
        return np.polyval(q, w)
    return np.polyval(p, z)


def _circle_angles(p, shift: float = 0.0) -> np.ndarray:
    """Angles in [0, pi] of the roots on the unit circle of ``p(z - shift)`` (``p`` in
    the variable ``w = z - shift``). With a shift the small trailing coefficients are
    the information (the roots near ``w = 0``): only the leading rounding residue is
    dropped."""
    if shift:
        p = np.array(p, dtype=float)
        lead = np.flatnonzero(np.abs(p) > 1e-13 * np.max(np.abs(p)))
        p = p[lead[0]:] if lead.size else p  # all zero: no roots
    else:
        p = _clean(p)
    r = np.roots(p) + shift  # empty for a constant or zero p
    th = np.abs(np.angle(r[np.abs(np.abs(r) - 1.0) < 1e-6]))
    return np.unique(th)


def discrete_margins(num, den, Ts: float) -> LoopMargins:
    """Gain, phase and delay margins of ``L(z) = num(z)/den(z)`` on the unit circle.

    Crossovers are found exactly as the unit-circle roots of polynomials
    (``z = e^{j theta}``, ``theta = omega Ts`` in ``[0, pi]``):

    * gain crossovers ``|N| = |D|``: roots of ``N(z) N~(z) - D(z) D~(z)``,
    * phase crossovers ``Im L = 0``: roots of ``N(z) D~(z) - N~(z) D(z)``
      plus ``theta = 0`` and ``theta = pi``,

    with ``P~(z) = z^m P(1/z)`` (reversed coefficients). Each root is
    polished on the circle and kept only if it is what it claims: ``|L| = 1``
    (to 1e-6) for a gain crossover -- which no open-loop pole can pass,
    since ``|L| -> inf`` there -- and ``L`` real and negative for a phase
    crossover. A phase crossover next to an open-loop pole on the unit
    circle with a crossing gain below ``POLE_CROSSING_GAIN`` (1e-6, i.e.
    ``|L| > 1e6``) is the pole itself, smeared by rounding into the roots
    near it, and is discarded. The test is on ``|L|``, not on the distance
    to the pole: the distance of a genuine crossover scales with ``omega Ts``
    (a crossover at 5 rad/s sampled at 1e-4 s lies 5e-4 rad from ``z = 1``).
    This is why python-control's ``stability_margins`` is not
    used directly: for a double-integrator loop it reports that spurious
    near-DC crossing (gm ~ 1e-10) and misses the crossover at the Nyquist
    frequency (``theta = pi``), e.g. the 4.47 of the paper's loop. The tests
    cross-check the values it does find.

    Parameters
    ----------
    num, den : array_like
        Open-loop polynomials, highest power first, ``deg num <= deg den``;
        should be free of cancelling factors.
    Ts : float
        Sampling period [s].

    Returns
    -------
    LoopMargins
    """
    ts = check_sampling_period(Ts)
    try:
        N = _trim(np.array(num, dtype=float, ndmin=1))
        D = _trim(np.array(den, dtype=float, ndmin=1))
    except (TypeError, ValueError):
        raise ValueError("num and den must be 1-D arrays of real coefficients") from None
    if N.ndim != 1 or D.ndim != 1 or not (np.all(np.isfinite(N)) and np.all(np.isfinite(D))):
        raise ValueError("num and den must be 1-D arrays of finite real coefficients")
    if not np.any(D) or not np.any(N):
        raise ValueError("num and den must not be identically zero")
    if len(N) > len(D):
        raise ValueError(f"num must not have a higher degree than den (causal loop), got {len(N) - 1} > {len(D) - 1}")
    m = max(len(N), len(D))
    N = np.concatenate([np.zeros(m - len(N)), N])
    D = np.concatenate([np.zeros(m - len(D)), D])
    circle_poles = np.roots(D)  # D is trimmed: its leading coefficient is not 0
    circle_poles = circle_poles[np.abs(np.abs(circle_poles) - 1.0) < 1e-6]

    # Near z = 1 (the double integrator's poles) the polynomials are evaluated
    # in w = z - 1 = expm1(j theta) from their Taylor coefficients at 1 wherever
    # that form's error bound is the smaller (_value_on_circle): p(z) evaluated
    # directly loses its value (~theta^2 for a double pole) to cancellation once
    # omega Ts is small, and the roots near 1 of the crossover polynomials lose
    # theirs the same way.
    NS, DS = _taylor_at_one(N), _taylor_at_one(D)

    def ND(theta):
        z, w = np.exp(1j * theta), np.expm1(1j * theta)
        return _value_on_circle(N, NS, z, w), _value_on_circle(D, DS, z, w)

    def L(theta):
        n_, d_ = ND(theta)
        return n_ / d_

    def polish(f, th):
        """A few secant steps on f(theta) = 0 from a root angle; keep the best point."""
        best, fbest = th, abs(f(th))
        x0, x1 = th, th * (1.0 + 1e-9)
        f0, f1 = f(x0), f(x1)
        for _ in range(4):
            if f1 == f0:
                break
            x0, x1, f0 = x1, x1 - f1 * (x1 - x0) / (f1 - f0), f1
            if not 0.0 <= x1 <= np.pi:
                break
            f1 = f(x1)
            if abs(f1) < fbest:
                best, fbest = x1, abs(f1)
        return best

    def g_gain(theta):  # |N|^2 - |D|^2 on the circle
        n_, d_ = ND(theta)
        return float(abs(n_) ** 2 - abs(d_) ** 2)

    def g_phase(theta):  # Im(N conj(D)) on the circle
        n_, d_ = ND(theta)
        return float((n_ * np.conj(d_)).imag)

    def angles(p_of):
        """Crossover angles: roots on the circle of p_of(N, Nr, D, Dr) in z, and in w
        near z = 1 (Taylor shift of each factor before the products)."""
        far = _circle_angles(p_of(N, N[::-1], D, D[::-1]))
        near = _circle_angles(p_of(NS, _taylor_at_one(N[::-1]), DS, _taylor_at_one(D[::-1])), shift=1.0)
        # both are accurate around _NEAR_ONE_RAD: take each side with an overlap (a root on
        # the boundary must not fall between them); a root found twice polishes to the same
        # crossover twice, which changes no margin (minima, maxima)
        return np.sort(np.concatenate([far[far >= 0.8 * _NEAR_ONE_RAD], near[near < 1.25 * _NEAR_ONE_RAD]]))

    # phase crossovers -> gain margins
    cand = np.concatenate([angles(lambda n_, nr, d_, dr: _padd(np.polymul(n_, dr), -np.polymul(nr, d_))),
                           [0.0, np.pi]])
    ks, ws = [], []
    for th in np.unique(cand):
        if th < np.pi:  # at th = 0 the secant's two points coincide: no step
            th = polish(g_phase, th)
        if ND(th)[1] == 0:
            continue
        val = L(th)
        if abs(val.imag) > 1e-6 * abs(val) or val.real >= 0:  # not real, or not negative (L = 0 too)
            continue
        if circle_poles.size and -1.0 / val.real < POLE_CROSSING_GAIN:
            continue  # |L| > 1e6 beside a pole on the circle: the pole itself
        ks.append(-1.0 / val.real)
        ws.append(th / ts)
    ks_a = np.array(ks)
    ws_a = np.array(ws)
    if ks_a.size:
        i = int(np.argmin(np.abs(np.log(ks_a))))
        gm, wpc = float(ks_a[i]), float(ws_a[i])
        up = ks_a[ks_a > 1.0]
        lo = ks_a[ks_a < 1.0]
        gm_up = float(up.min()) if up.size else float("inf")
        gm_lo = float(lo.max()) if lo.size else 0.0
    else:
        gm, wpc, gm_up, gm_lo = float("inf"), float("nan"), float("inf"), 0.0

    # gain crossovers -> phase margin, delay margin
    pms, wcs = [], []
    for th in angles(lambda n_, nr, d_, dr: _padd(np.polymul(n_, nr), -np.polymul(d_, dr))):
        if th <= 0:
            continue
        if th < np.pi:
            th = polish(g_gain, th)
        val = L(th)
        if not np.isfinite(val) or abs(abs(val) - 1.0) > 1e-6:
            continue
        pm = np.degrees(np.angle(val)) % 360.0 - 180.0  # 180 + angle L in [-180, 180): one rounding
        if pm == -180.0:
            pm = 180.0
        pms.append(pm)
        wcs.append(th / ts)
    if pms:
        pms_a, wcs_a = np.array(pms), np.array(wcs)
        i = int(np.argmin(np.abs(pms_a)))
        pm, wc = float(pms_a[i]), float(wcs_a[i])
        dm = float(np.min(np.radians(pms_a) / wcs_a))
    else:
        pm, wc, dm = float("inf"), float("nan"), float("inf")
    return LoopMargins(gain_margin=gm, gain_margin_upper=gm_up, gain_margin_lower=gm_lo,
                       phase_crossover_rad_s=wpc, phase_margin_deg=pm, crossover_rad_s=wc,
                       delay_margin_s=dm)

