"""The value checks of study files, as small functions raising :class:`~dfl.study.errors.StudyError`.

Each names the key path of the value it checks: a scalar ``path``, an entry
``path[i]`` of a list. The schema's validators (:mod:`dfl.study.schema`) and the
whole-study checks (:mod:`dfl.study.build`) use them, so each message is written once.
"""

from __future__ import annotations

import difflib
import math

import numpy as np

from ..design.discretize import DISCRETIZATION_METHODS
from .errors import StudyError

__all__: list[str] = []


def _per_joint(path: str, value, n: int, *, lower=None, strict=True, upper=None, unit="", each="joint") -> np.ndarray:
    if isinstance(value, list):
        if len(value) != n:
            raise StudyError(path, f"must be one number or a list of {n} numbers (one per {each}), "
                                   f"got a list of {len(value)}")
        items = list(value)
    else:
        items = [value] * n
    out = np.empty(n)
    suffix = f" {unit}" if unit else ""
    for i, v in enumerate(items):
        where = f"{path}[{i}]" if isinstance(value, list) else path
        v = float(v)
        if not math.isfinite(v):
            raise StudyError(where, f"must be a finite number{suffix}, got {v}")
        if lower is not None and (v <= lower if strict else v < lower):
            raise StudyError(where, f"must be {'>' if strict else '>='} {lower:g}{suffix}, got {v:g}")
        if upper is not None and v > upper:
            raise StudyError(where, f"must be <= {upper:g}{suffix}, got {v:g}")
        out[i] = v
    return out


def _scalar(path: str, value, *, lower=None, strict=True, unit="") -> float:
    return float(_per_joint(path, value, 1, lower=lower, strict=strict, unit=unit)[0])


def _check_method(path: str, method: str) -> str:
    if method not in DISCRETIZATION_METHODS:
        guess = difflib.get_close_matches(method, list(DISCRETIZATION_METHODS), n=1)
        hint = f"; did you mean {guess[0]!r}?" if guess else "."
        raise StudyError(path, f"unknown method {method!r}{hint} Allowed: {', '.join(DISCRETIZATION_METHODS)}")
    return method


def _all_numbers(cells) -> bool:
    try:
        [float(c) for c in cells]
    except ValueError:
        return False
    return True


def _finite(path: str, values) -> np.ndarray:
    arr = np.asarray(values, dtype=float)
    flat = arr.reshape(-1)
    for i, v in enumerate(flat):
        if not math.isfinite(v):
            idx = np.unravel_index(i, arr.shape) if arr.ndim else ()
            where = path + "".join(f"[{k}]" for k in idx)
            raise StudyError(where, f"must be finite, got {v}")
    return arr


