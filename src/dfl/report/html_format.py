"""Numbers, vectors, polynomials and verdicts as the text and CSS classes of the ``report.html`` pages.

Every function takes the plain values of ``summary.json`` (lists, floats, ``None``,
``[re, im]`` pairs) and returns a string.
"""

from __future__ import annotations

import numpy as np

__all__ = ["verdict_class"]


def verdict_class(verdict) -> str:
    """CSS class of a verdict: ``good`` (agrees, holds), ``bad`` (does not hold), ``warn`` (differs, incomplete,
    stops holding ...), ``none`` (no verdict)."""
    if verdict is None or str(verdict).strip() in ("", "-", "n/a", "not applicable"):
        return "none"
    v = str(verdict).strip().lower()
    if v.startswith(("does not hold", "fails", "not ", "unstable", "diverged", "growing", "saturating")):
        return "bad"
    if v in ("agrees", "holds", "converged") or v.startswith(("agrees", "holds", "converged")) and \
            not any(w in v for w in ("until", "stops", "then", "but")):
        return "good"
    return "warn"


def _num(x, fmt: str = ".4g", unit: str = "") -> str:
    if x is None:
        return "-"
    if isinstance(x, str):
        return x
    x = float(x)
    if not np.isfinite(x):
        return "inf" if x > 0 else "-inf"
    return format(x, fmt) + (f" {unit}" if unit else "")


def _vec(values, fmt: str = ".4g", unit: str = "") -> str:
    """A per-joint vector, ``1000 (all joints)`` when all equal."""
    if values is None:
        return "-"
    if not isinstance(values, (list, tuple)):
        return _num(values, fmt, unit)
    if len(values) == 0:
        return "-"
    if all(v == values[0] for v in values):
        return _num(values[0], fmt, unit) + " (all joints)"
    return "[" + ", ".join(_num(v, fmt) for v in values) + "]" + (f" {unit}" if unit else "")


def _worst(values):
    if not values:
        return None, None
    arr = np.array([np.nan if v is None else float(v) for v in values])
    if np.all(np.isnan(arr)):
        return None, None
    j = int(np.nanargmax(arr))
    return float(arr[j]), j + 1


def _poly(p, decimals: int = 4) -> str:
    from ..design import format_poly

    return format_poly(p, decimals=decimals)


def _tf(num, den, decimals: int = 2) -> str:
    from ..design import format_tf

    return format_tf(num, den, decimals=decimals)


def _z(c, digits: int = 4) -> str:
    re_, im = (c[0], c[1]) if isinstance(c, (list, tuple)) else (float(c), 0.0)
    if abs(im) < 1e-12:
        return f"{re_:.{digits}f}"
    return f"{re_:.{digits}f} {'+' if im >= 0 else '-'} {abs(im):.{digits}f}j"


def _run_verdict(run: dict):
    v = run.get("verdict")
    if isinstance(v, dict):
        return v.get("verdict") or v.get("class") or v.get("label")
    return v


def _stability_class(verdict: str) -> str:
    v = (verdict or "").lower()
    if v.startswith("unstable"):
        return "bad"
    if v.startswith("marginally"):
        return "warn"
    return "good" if v.startswith("asymptotically") else "none"


def _provenance_kind(label: str) -> str:
    v = (label or "").lower()
    for kind in ("assumed", "derived", "sourced"):
        if kind in v:
            return kind
    return "sourced" if v else "derived"

