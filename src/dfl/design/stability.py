"""Stability of the digital loop: ZOH plant, Jury test, hidden modes, margins.

Loop of one joint (docs/method.md §5): the digital controller ``D(z)`` acts on the
sampled error, a zero-order hold drives the linearized joint ``q'' = v`` whose
ZOH equivalent is

    G(z) = Ts^2 (z + 1) / (2 (z - 1)^2),

and an optional computation delay of ``d`` samples adds ``z^-d``. The open loop
is ``L(z) = D(z) G(z) z^-d`` and the characteristic polynomial is

    den_D den_G z^d + num_D num_G.

The paper (Section VI) cancels the controller pole at ``z = -1`` (Tustin)
against the ZOH zero at ``z = -1`` before solving, which hides a closed-loop
mode on the unit circle (docs/method.md §6). :func:`analyze_loop` therefore works on
the *unreduced* polynomial, lists every pole-zero cancellation as a
:class:`HiddenMode`, and gives the paper's reduced polynomial alongside.

The parts, one module each: the polynomial helpers (:mod:`~dfl.design.zplane`),
the Jury test (:mod:`~dfl.design.jury_table`, the table's construction and its
rounding-error screen), the pole-zero cancellations (:mod:`~dfl.design.hidden_modes`)
and the margins (:mod:`~dfl.design.margins`); this module puts them together for one
joint's loop. Every name of those modules that the analysis exposes is importable
from here too.
"""

from __future__ import annotations

from dataclasses import dataclass
from numbers import Integral

import numpy as np

from .discretize import DiscreteController
from .gains import _check_joint
from .hidden_modes import CANCELLATION_DISTANCE, CANCELLATION_TOL, HiddenMode, _find_cancellations
from .jury_table import JURY_SAFETY, JuryResult, jury
from .margins import POLE_CROSSING_GAIN, LoopMargins, discrete_margins
from .sampling import check_sampling_period
from .zplane import UNIT_CIRCLE_TOL, _fmt_z, _padd, _roots, _trim

# The private helpers that lived here before the split, still importable from this module.
from .hidden_modes import _describe_roots  # noqa: F401
from .jury_table import _jury_exact_margins, _level_name  # noqa: F401
from .margins import _NEAR_ONE_RAD, _circle_angles, _shift_to_one  # noqa: F401
from .zplane import _clean, _rel_residual, _root_distance  # noqa: F401

__all__ = [
    "zoh_double_integrator",
    "JuryResult",
    "jury",
    "HiddenMode",
    "LoopMargins",
    "discrete_margins",
    "LoopAnalysis",
    "analyze_loop",
    "JURY_SAFETY",
    "CANCELLATION_TOL",
    "CANCELLATION_DISTANCE",
    "UNIT_CIRCLE_TOL",
    "POLE_CROSSING_GAIN",
]


# ------------------------------------------------------------------ the plant
def zoh_double_integrator(Ts: float) -> tuple[np.ndarray, np.ndarray]:
    """ZOH equivalent of ``1/s^2``: ``G(z) = Ts^2 (z + 1) / (2 (z - 1)^2)``.

    Parameters
    ----------
    Ts : float
        Sampling period [s], finite, > 0.

    Returns
    -------
    num : ndarray, shape (2,)
        ``[Ts^2/2, Ts^2/2]`` (highest power of z first).
    den : ndarray, shape (3,)
        ``[1, -2, 1]``.
    """
    ts = check_sampling_period(Ts)
    h = 0.5 * ts * ts
    return np.array([h, h]), np.array([1.0, -2.0, 1.0])


# -------------------------------------------------------------- loop analysis
@dataclass(frozen=True, eq=False)
class LoopAnalysis:
    """Stability analysis of one joint's digital loop ``D(z) G(z) z^-d``.

    Polynomials are 1-D arrays, highest power of z first.

    Attributes
    ----------
    method : str
        Discretization method of the controller.
    Ts : float
        Sampling period [s].
    joint : int
        Joint index analysed.
    delay_samples : int
        Computation delay d [samples].
    controller_num, controller_den : ndarray
        ``D(z)``.
    plant_num, plant_den : ndarray
        ``G(z)`` (ZOH double integrator).
    open_loop_num, open_loop_den : ndarray
        Unreduced ``num_D num_G`` and ``den_D den_G z^d``.
    char_poly : ndarray, shape (k+1,)
        Unreduced characteristic polynomial, monic.
    poles : ndarray, complex, shape (k,)
        Its roots (all closed-loop modes, hidden ones included).
    zeros : ndarray, complex
        Roots of ``open_loop_num`` (closed-loop zeros from the reference).
    jury : JuryResult
        Jury test of ``char_poly``.
    jury_stable : bool
        ``jury.stable``.
    max_pole_magnitude : float
        ``max |poles|``.
    hidden_modes : tuple of HiddenMode
        Pole-zero cancellations between D, G and the delay.
    reduced_open_loop_num, reduced_open_loop_den : ndarray
        The open loop with the cancelled factors removed.
    reduced_char_poly : ndarray
        Monic characteristic polynomial after the cancellation (what the paper
        solves: ``z^2 - 1.5028 z + 0.6028`` for Tustin, Ts = 0.01 s, d = 0).
    reduced_poles : ndarray, complex
        Its roots.
    reduced_jury : JuryResult
        Jury test of ``reduced_char_poly`` (the paper's check).
    reduced_jury_stable : bool
        ``reduced_jury.stable``.
    margins : LoopMargins
        Margins of the reduced loop (the unreduced one has 0/0 at the
        cancelled root, which spoils numerical frequency responses).
    asymptotically_stable : bool
        All modes strictly inside the unit circle.
    marginally_stable : bool
        No mode outside, simple modes on the circle.
    verdict : str
        ``"asymptotically stable"``, ``"marginally stable (...)"`` or
        ``"unstable (...)"``.
    """

    method: str
    Ts: float
    joint: int
    delay_samples: int
    controller_num: np.ndarray
    controller_den: np.ndarray
    plant_num: np.ndarray
    plant_den: np.ndarray
    open_loop_num: np.ndarray
    open_loop_den: np.ndarray
    char_poly: np.ndarray
    poles: np.ndarray
    zeros: np.ndarray
    jury: JuryResult
    jury_stable: bool
    max_pole_magnitude: float
    hidden_modes: tuple
    reduced_open_loop_num: np.ndarray
    reduced_open_loop_den: np.ndarray
    reduced_char_poly: np.ndarray
    reduced_poles: np.ndarray
    reduced_jury: JuryResult
    reduced_jury_stable: bool
    margins: LoopMargins
    asymptotically_stable: bool
    marginally_stable: bool
    verdict: str

    # convenience accessors for the margins
    @property
    def gain_margin(self) -> float:
        """See :class:`LoopMargins` (absolute, inf if none)."""
        return self.margins.gain_margin

    @property
    def gain_margin_db(self) -> float:
        """``20 log10(gain_margin)`` [dB]."""
        gm = self.margins.gain_margin
        return float("inf") if np.isinf(gm) else float(20.0 * np.log10(gm))

    @property
    def phase_margin_deg(self) -> float:
        return self.margins.phase_margin_deg

    @property
    def crossover_rad_s(self) -> float:
        return self.margins.crossover_rad_s

    @property
    def delay_margin_s(self) -> float:
        return self.margins.delay_margin_s

    @property
    def delay_margin_samples(self) -> float:
        """``delay_margin_s / Ts`` [samples]."""
        return self.margins.delay_margin_s / self.Ts

    @property
    def reduced_max_pole_magnitude(self) -> float:
        return float(np.max(np.abs(self.reduced_poles))) if self.reduced_poles.size else 0.0

    def open_loop_tf(self, reduced: bool = True):
        """``L(z)`` as ``control.TransferFunction`` (dt = Ts)."""
        import control

        if reduced:
            return control.tf(self.reduced_open_loop_num, self.reduced_open_loop_den, self.Ts)
        return control.tf(self.open_loop_num, self.open_loop_den, self.Ts)


def _check_delay(delay_samples) -> int:
    if isinstance(delay_samples, bool) or not isinstance(delay_samples, Integral) or delay_samples < 0:
        raise ValueError(f"delay_samples must be an integer >= 0 (samples), got {delay_samples!r}")
    return int(delay_samples)



def _verdict(poles, jury_ok: bool, hidden: tuple) -> tuple[bool, bool, str]:
    mags = np.abs(poles)  # analyze_loop's loops have >= 2 poles (den_D (z - 1)^2 z^d)
    if jury_ok and mags.max() < 1.0:  # the Jury verdict, and every computed pole inside too
        return True, False, "asymptotically stable"
    outside = poles[mags > 1.0 + UNIT_CIRCLE_TOL]
    if outside.size:
        worst = outside[np.argmax(np.abs(outside))]
        return False, False, f"unstable (pole at z = {_fmt_z(worst)}, |z| = {abs(worst):.4g})"
    on = poles[np.abs(mags - 1.0) <= UNIT_CIRCLE_TOL]
    if on.size == 0:  # Jury failed within its tolerance but no pole is on the circle by UNIT_CIRCLE_TOL
        worst = poles[np.argmax(mags)]
        return False, True, f"marginally stable (pole within rounding of the unit circle at z = {_fmt_z(worst)})"
    for i in range(on.size):
        if np.any(np.abs(np.delete(on, i) - on[i]) < 1e-6):
            return False, False, f"unstable (repeated pole on the unit circle at z = {_fmt_z(on[i])})"
    hidden_locs = [h.location for h in hidden if h.kind == "on unit circle"]
    parts = []
    # np.roots returns real poles with imag exactly 0 and complex ones in exact conjugate pairs;
    # two poles on the circle are >= 1e-6 apart here, so a pair's imaginary parts are >= 5e-7
    for zc in sorted(on, key=lambda z: (z.real, z.imag)):
        if zc.imag < 0:  # the lower member of a pair: named with the upper one
            continue
        label = "hidden mode" if any(abs(zc - h) < 1e-6 for h in hidden_locs) else "pole"
        parts.append(f"{label} on the unit circle at z = {_fmt_z(zc)}")
    return False, True, "marginally stable (" + "; ".join(parts) + ")"


def analyze_loop(controller: DiscreteController, joint: int = 0, delay_samples: int = 0) -> LoopAnalysis:
    """Analyse the digital loop of one joint: poles, Jury, hidden modes, margins.

    Parameters
    ----------
    controller : DiscreteController
        From :func:`dfl.design.discretize_pd`; its ``Ts`` is used for the ZOH
        plant.
    joint : int
        Joint index in ``[0, n)``.
    delay_samples : int
        Computation delay d >= 0 [samples]; the open loop gets ``z^-d``.

    Returns
    -------
    LoopAnalysis
    """
    if not isinstance(controller, DiscreteController):
        raise ValueError(f"controller must be a DiscreteController, got {type(controller).__name__}")
    j = _check_joint(joint, controller.n_joints)
    d = _check_delay(delay_samples)
    ts = controller.Ts
    num_d = _trim(controller.num[j])
    den_d = _trim(controller.den[j])
    num_g, den_g = zoh_double_integrator(ts)
    delay = np.concatenate([[1.0], np.zeros(d)])
    ol_num = np.polymul(num_d, num_g)
    ol_den = np.polymul(np.polymul(den_d, den_g), delay)
    char = _padd(ol_den, ol_num)
    char = _trim(char)
    char = char / char[0]
    poles = _roots(char)
    zeros = _roots(ol_num)
    jr = jury(char)
    pole_parts = {"controller": den_d, "plant (ZOH)": den_g, "delay": delay if d > 0 else None}
    zero_parts = {"controller": num_d, "plant (ZOH)": num_g}
    modes, r_num, r_den = _find_cancellations(ol_num, ol_den, pole_parts, zero_parts)
    r_char = _trim(_padd(r_den, r_num))
    r_char = r_char / r_char[0]
    r_poles = _roots(r_char)
    rj = jury(r_char)  # degree >= 1: a causal controller keeps L strictly proper, cancellations too
    margins = discrete_margins(r_num, r_den, ts)
    asym, marg, verdict = _verdict(poles, jr.stable, tuple(modes))
    arrays = (num_d, den_d, num_g, den_g, ol_num, ol_den, char, poles, zeros, r_num, r_den, r_char, r_poles)
    for a in arrays:
        a.setflags(write=False)
    return LoopAnalysis(
        method=controller.method, Ts=ts, joint=j, delay_samples=d,
        controller_num=num_d, controller_den=den_d, plant_num=num_g, plant_den=den_g,
        open_loop_num=ol_num, open_loop_den=ol_den, char_poly=char, poles=poles, zeros=zeros,
        jury=jr, jury_stable=jr.stable,
        max_pole_magnitude=float(np.max(np.abs(poles))),
        hidden_modes=tuple(modes), reduced_open_loop_num=r_num, reduced_open_loop_den=r_den,
        reduced_char_poly=r_char, reduced_poles=r_poles, reduced_jury=rj, reduced_jury_stable=rj.stable,
        margins=margins, asymptotically_stable=asym, marginally_stable=marg, verdict=verdict,
    )
