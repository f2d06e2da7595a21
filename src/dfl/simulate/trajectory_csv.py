"""A desired trajectory read from a CSV file of samples, through a cubic spline: :func:`from_csv`."""

from __future__ import annotations

import csv
import math
from pathlib import Path

import numpy as np

from .trajectory_types import _NCOEF, SampledTrajectory, _check_n_joints, _frozen

__all__ = ["from_csv"]

_BC_TYPES = ("clamped", "natural", "not-a-knot")


def from_csv(path, n_joints: int, *, bc_type: str = "clamped") -> SampledTrajectory:
    """Read a desired trajectory from a CSV file.

    File format: one header row (column names, not numbers: e.g.
    ``t_s,q1_rad,...,q6_rad``; a first row of numbers is refused, so that a file
    without a header does not silently lose its first sample), then one row per sample with
    exactly ``n_joints + 1`` comma-separated numbers: time ``t`` (s, strictly
    increasing, first value >= 0) and ``q_d`` of each joint (rad). At least two
    sample rows. Blank lines are skipped.

    Velocity and acceleration come from ``scipy.interpolate.CubicSpline`` through
    the samples with boundary condition ``bc_type``: ``"clamped"`` (default: zero
    velocity at the first and last sample, for recorded rest-to-rest motions),
    ``"natural"`` (zero acceleration there) or ``"not-a-knot"``. The spline is C2
    (acceleration continuous, piecewise linear). Before the first sample and after
    the last one the trajectory holds the end positions with zero velocity.

    Parameters
    ----------
    path : str or Path
    n_joints : int
    bc_type : {"clamped", "natural", "not-a-knot"}

    Returns
    -------
    SampledTrajectory

    Raises
    ------
    ValueError
        Missing, unreadable or non-UTF-8 file; a first row of numbers (no header); a row
        with the wrong number of columns, an empty, non-numeric,
        NaN or infinite value (naming the line of the file, the data row and the
        column); time not strictly increasing (naming the line); fewer than two rows.
        Nothing is returned unless the whole file is valid.
    """
    n = _check_n_joints(n_joints)
    if bc_type not in _BC_TYPES:
        raise ValueError(f"bc_type must be one of {list(_BC_TYPES)}, got {bc_type!r}")
    path = Path(path)
    if path.is_dir():
        raise ValueError(f"trajectory CSV {path} is a directory, not a CSV file")
    if not path.is_file():
        raise ValueError(f"trajectory CSV file not found: {path}")
    try:
        with path.open(newline="", encoding="utf-8") as fh:
            rows = [(i + 1, r) for i, r in enumerate(csv.reader(fh)) if any(c.strip() for c in r)]
    except PermissionError:
        raise ValueError(f"trajectory CSV {path} is not readable (permission denied)") from None
    except UnicodeDecodeError:
        raise ValueError(f"trajectory CSV {path} is not UTF-8 text, not a CSV file") from None
    except csv.Error as exc:
        raise ValueError(f"trajectory CSV {path} is not a CSV file: {exc}") from None
    if not rows:
        raise ValueError(f"{path}: the file is empty (expected a header row and >= 2 sample rows)")
    header_line, header = rows[0]
    ncol = n + 1

    def _is_number(cell: str) -> bool:
        try:
            float(cell.strip())
            return True
        except ValueError:
            return False

    if header and all(_is_number(c) for c in header):
        example = ",".join(["t_s"] + [f"q{j + 1}_rad" for j in range(n)])
        raise ValueError(f"{path}: line {header_line} is a row of numbers, but the first row must be the header "
                         f"(column names), e.g. {example}; add that line at the top so that the first sample "
                         f"is not lost")
    if len(header) != ncol:
        raise ValueError(f"{path}: line {header_line} (header) has {len(header)} columns, expected {ncol} "
                         f"(t and q_d of {n} joints)")
    names = [h.strip() or f"column {j + 1}" for j, h in enumerate(header)]
    data = []
    for row_no, (line, r) in enumerate(rows[1:], start=1):
        if len(r) != ncol:
            raise ValueError(f"{path}: line {line} (data row {row_no}) has {len(r)} columns, expected {ncol}")
        vals = []
        for j, cell in enumerate(r):
            s = cell.strip()
            where = f"{path}: line {line} (data row {row_no}), column {j + 1} ({names[j]!r})"
            if s == "":
                raise ValueError(f"{where}: missing value")
            try:
                v = float(s)
            except ValueError:
                raise ValueError(f"{where}: {s!r} is not a number") from None
            if math.isnan(v):
                raise ValueError(f"{where}: value is NaN")
            if not math.isfinite(v):
                raise ValueError(f"{where}: value is infinite")
            vals.append(v)
        data.append(vals)
    if len(data) < 2:
        raise ValueError(f"{path}: need at least 2 sample rows after the header, got {len(data)}")
    arr = np.array(data)
    t, q = arr[:, 0], arr[:, 1:]
    if t[0] < 0:
        raise ValueError(f"{path}: line {rows[1][0]} (data row 1): time must be >= 0 s, got {t[0]}")
    for i in range(1, t.size):
        if not t[i] > t[i - 1]:
            raise ValueError(f"{path}: line {rows[i + 1][0]} (data row {i + 1}): time {t[i]} s is not greater "
                             f"than the previous time {t[i - 1]} s (time must be strictly increasing)")
    from scipy.interpolate import CubicSpline

    bc = "not-a-knot" if (bc_type == "not-a-knot" and t.size < 4) else bc_type
    cs = CubicSpline(t, q, bc_type=bc, axis=0)
    c = np.asarray(cs.c)  # (4, m, n), descending powers
    m = c.shape[1]
    coefs = np.zeros((m, _NCOEF, n))
    for p in range(4):
        coefs[:, p, :] = c[3 - p]
    return SampledTrajectory(breaks=t.copy(), coefs=coefs, t_samples=_frozen(t), q_samples=_frozen(q),
                             bc_type=bc_type, source=str(path))

