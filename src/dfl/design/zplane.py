"""Polynomials in z and their roots: the small shared tools of the stability analysis.

Polynomials are 1-D coefficient arrays, highest power of z first (NumPy's
``polyval``/``roots`` convention). :data:`UNIT_CIRCLE_TOL` says when a root is "on
the unit circle"; the Jury test (:mod:`~dfl.design.jury_table`), the hidden modes
(:mod:`~dfl.design.hidden_modes`), the margins (:mod:`~dfl.design.margins`) and the
loop analysis (:mod:`~dfl.design.stability`) share these helpers.
"""

from __future__ import annotations

import numpy as np

__all__ = ["UNIT_CIRCLE_TOL"]

#: Distance ``| |z| - 1 |`` below which a pole is "on the unit circle".
UNIT_CIRCLE_TOL = 1e-8


def _trim(p) -> np.ndarray:
    """Strip leading (exact) zeros; keep at least one coefficient."""
    p = np.atleast_1d(np.asarray(p))
    nz = np.flatnonzero(p != 0)
    return p[nz[0]:] if nz.size else p[-1:]


def _clean(p, rel: float = 1e-13) -> np.ndarray:
    """Set coefficients below ``rel * max |p|`` to exactly zero (rounding residue of a
    deflation or of a difference of products), then strip leading zeros."""
    p = np.array(p, dtype=float)
    big = np.max(np.abs(p)) if p.size else 0.0
    p[np.abs(p) <= rel * big] = 0.0
    return _trim(p)


def _padd(a, b) -> np.ndarray:
    n = max(len(a), len(b))
    return np.concatenate([np.zeros(n - len(a)), a]) + np.concatenate([np.zeros(n - len(b)), b])


def _rel_residual(p, z) -> float:
    """``|p(z)| / sum |p_i| |z|^i``: relative size of p at z (0 = exact root)."""
    scale = np.polyval(np.abs(p), abs(z))
    return float(abs(np.polyval(p, z)) / scale) if scale > 0 else 0.0


def _root_distance(p, z) -> float:
    """Upper bound on the distance from z to the nearest root of p: ``n |p(z) / p'(z)|``
    (some root lies within n Newton steps, n = deg p). A small residual near a
    multiple root does not make z a root: beside a double root 1e-5 away the
    residual is 1e-10, the bound 2e-5."""
    v = abs(np.polyval(p, z))
    if v == 0:
        return 0.0
    dv = abs(np.polyval(np.polyder(p), z))
    return float((len(p) - 1) * v / dv) if dv > 0 else float("inf")


def _fmt_z(z: complex, digits: int = 4) -> str:
    z = complex(z)
    if abs(z.imag) <= 1e-12 * max(1.0, abs(z)):
        return f"{z.real:.{digits}g}"
    sign = "+" if z.imag >= 0 else "-"
    return f"{z.real:.{digits}g} {sign} {abs(z.imag):.{digits}g}j"



def _roots(p) -> np.ndarray:
    p = _trim(np.asarray(p, float))
    return np.roots(p).astype(complex) if len(p) > 1 else np.empty(0, dtype=complex)

