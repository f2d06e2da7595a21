"""Hidden modes: pole-zero cancellations in the open loop, whose modes stay in the closed loop.

The paper (Section VI) cancels the controller pole at ``z = -1`` (Tustin) against
the ZOH zero at ``z = -1``; the mode remains, on the unit circle (docs/method.md §6).
:func:`_find_cancellations` finds every common root of an open loop's numerator and
denominator (:func:`_cancel_roots`: of the numerator's roots, those that pass a residual and a
distance test on the denominator, :data:`CANCELLATION_TOL`, :data:`CANCELLATION_DISTANCE`, and
whose factor divides both, :func:`_deflate`), records it as a :class:`HiddenMode` naming the
elements whose pole and zero cancel, and returns the reduced loop.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .zplane import UNIT_CIRCLE_TOL, _clean, _fmt_z, _rel_residual, _root_distance, _trim

__all__ = ["HiddenMode", "CANCELLATION_TOL", "CANCELLATION_DISTANCE"]

#: Relative residual below which a numerator root counts as a root of the
#: denominator (pole-zero cancellation). A simple root computed by
#: ``np.roots`` for these low-order polynomials has a relative residual of
#: ~1e-15..1e-13; a pole and a zero 1e-6 apart leave a residual ~1e-6. 1e-9
#: sits between the two by orders of magnitude.
CANCELLATION_TOL = 1e-9
#: Distance (relative to ``max(1, |z|)``) within which a numerator root must lie
#: from a denominator root, besides the residual test, to count as cancelling it
#: (bounded by Newton steps, see ``_root_distance``). A simple common root computed
#: in floating point sits ~1e-15 from it, a double one ~1e-8 (sqrt of rounding).
CANCELLATION_DISTANCE = 1e-6


@dataclass(frozen=True)
class HiddenMode:
    """A pole-zero cancellation in the open loop; the mode stays in the closed loop.

    Attributes
    ----------
    location : complex
        The cancelled root ``z0``.
    magnitude : float
        ``|z0|``.
    on_or_outside_unit_circle : bool
        True when ``|z0| >= 1 - UNIT_CIRCLE_TOL`` (not asymptotically stable).
    kind : str
        ``"on unit circle"``, ``"outside"`` or ``"inside"``.
    description : str
        Which element's pole cancels which element's zero, and the
        consequence.
    """

    location: complex
    magnitude: float
    on_or_outside_unit_circle: bool
    kind: str
    description: str


def _describe_roots(z0, parts: dict) -> list[str]:
    return [name for name, p in parts.items() if p is not None and len(_trim(p)) > 1
            and _rel_residual(_trim(p), z0) <= CANCELLATION_TOL]


def _find_cancellations(num, den, pole_parts: dict, zero_parts: dict):
    """Common roots of num and den; returns (modes, reduced_num, reduced_den)."""
    num = _trim(np.asarray(num, float))
    if len(num) < 2:
        return [], num, _trim(np.asarray(den, float))
    return _cancel_roots(num, den, np.roots(num), pole_parts, zero_parts)


#: A complex root of num with ``|Im z| <= NEAR_REAL max(1, |z|)`` that den does not hold as a pair
#: is tried as a double real root ``Re z`` of num (``np.roots`` returns such a root either way).
NEAR_REAL = 1e-9


def _as_integer(z0: complex) -> complex:
    """A real root within 4 ulp of an integer, as that integer.

    -1, 0, 1 computed as a root carry an ulp of rounding; deflating by the exact integer keeps
    (z - 1)^2 exact in the reduced loop (discrete_margins evaluates it at omega Ts ~ 1e-6 rad,
    where the ulp would be 1e-4 of it).
    """
    if z0.imag == 0 and abs(z0.real - round(z0.real)) <= 4.0 * np.finfo(float).eps:
        return complex(float(round(z0.real)), 0.0)
    return z0


def _deflate(num, den, z0: complex):
    """``(num, den)`` each divided by the factor of ``z0`` (``z - z0``, real; the pair's quadratic,
    complex) when both hold it; None when one does not; ``"short"`` when a side's degree is below
    the factor's. A side holds ``z0`` when its residual there is within :data:`CANCELLATION_TOL`, den
    has a root within :data:`CANCELLATION_DISTANCE` and, for a pair, the quadratic divides it to a
    remainder within :data:`CANCELLATION_TOL` of its largest coefficient (close to the real axis the
    residual alone does not tell a pair from one root: ``p(x + jb) ~ jb p'(x)``)."""
    is_real = z0.imag == 0
    # (a constant num or den, left by earlier deflations, has relative residual 1 at every z0)
    if _rel_residual(den, z0) > CANCELLATION_TOL or _rel_residual(num, z0) > CANCELLATION_TOL:
        return None
    if _root_distance(den, z0) > CANCELLATION_DISTANCE * max(1.0, abs(z0)):
        return None  # small residual only because den is flat there (a multiple root nearby)
    factor = np.array([1.0, -z0.real]) if is_real else np.array([1.0, -2.0 * z0.real, abs(z0) ** 2])
    if len(den) <= len(factor) - 1 or len(num) <= len(factor) - 1:
        return "short"
    out = []
    for p in (num, den):
        quotient, remainder = np.polydiv(p, factor)
        if not is_real and np.max(np.abs(remainder)) > CANCELLATION_TOL * np.max(np.abs(p)):
            return None
        out.append(_clean(quotient))
    return out[0], out[1]


def _cancel_roots(num, den, zeros, pole_parts: dict, zero_parts: dict):
    """Deflate num and den by each of the roots ``zeros`` of num that den shares.

    ``zeros`` as ``np.roots`` gives them: real roots with an imaginary part of exactly 0,
    complex ones in exact conjugate pairs. A complex root, however close to the real axis,
    is deflated with its conjugate as one quadratic factor when both sides hold the pair: taken
    as real it would remove one root of the pair from each side and leave the other (its
    conjugate is skipped). One within :data:`NEAR_REAL` of the axis that den does not hold as a
    pair is num's double real root to rounding: it is tried as the real root ``Re z``.
    Returns (modes, reduced_num, reduced_den).
    """
    num = _trim(np.asarray(num, float))
    den = _trim(np.asarray(den, float))
    modes: list[HiddenMode] = []
    # process real roots and the upper member of each complex pair (imag > 0)
    for zn in sorted(zeros, key=lambda z: (abs(z.imag), z.real)):
        if zn.imag < 0:
            continue
        z0 = _as_integer(complex(zn))
        deflated = _deflate(num, den, z0)
        if deflated is None and 0 < zn.imag <= NEAR_REAL * max(1.0, abs(zn)):
            # a pair this close to the real axis is also a double real root of num to rounding
            # ((z - x)^2 + b^2 and (z - x)^2 differ by b^2 <= 1e-18 |z|^2): when den does not hold
            # the pair, one root x of it may cancel (one factor z - x off each side)
            z0 = _as_integer(complex(zn.real, 0.0))
            deflated = _deflate(num, den, z0)
        if deflated is None or isinstance(deflated, str):
            continue
        num, den = deflated
        is_real = z0.imag == 0
        mag = abs(z0)
        if abs(mag - 1.0) <= UNIT_CIRCLE_TOL:
            kind = "on unit circle"
        elif mag > 1.0:
            kind = "outside"
        else:
            kind = "inside"
        poles_of = _describe_roots(z0, pole_parts)
        zeros_of = _describe_roots(z0, zero_parts)
        consequence = {
            "on unit circle": "the closed loop keeps this mode on the unit circle: marginally stable"
            + (" (at z = -1 it shows as a control signal alternating sign every sample)" if abs(z0 + 1) < 1e-6 else ""),
            "outside": "the closed loop keeps this unstable mode: internally unstable",
            "inside": "the closed loop keeps this mode, stable (|z| < 1)",
        }[kind]
        text = (f"{' and '.join(poles_of) or 'open-loop'} pole at z = {_fmt_z(z0)} cancels "
                f"{' and '.join(zeros_of) or 'open-loop'} zero at z = {_fmt_z(z0)}; {consequence}")
        locs = [z0] if is_real else [z0, z0.conjugate()]
        for loc in locs:
            modes.append(HiddenMode(location=complex(loc), magnitude=float(mag),
                                    on_or_outside_unit_circle=bool(kind != "inside"), kind=kind,
                                    description=text))
    return modes, num, den

