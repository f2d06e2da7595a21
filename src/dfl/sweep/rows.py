"""The table of a sweep: one row per run, the same columns and column types in every chunk.

A run's row is a plain ``dict`` (:func:`empty_row`, filled in by :mod:`dfl.sweep.batch`); a
batch's rows become one :class:`pyarrow.Table` (:func:`rows_table`) with the sweep's fixed
schema (:func:`table_schema`), which is what ``runs.parquet`` holds and what
:func:`pandas.read_parquet` reads back. The schema is the one :func:`normalize_frame` gives a
:class:`pandas.DataFrame` of the rows (column dtypes that do not depend on which values a
chunk happens to hold), found once per sweep from a template row; the rows of every batch
are then converted column by column without pandas.
"""

from __future__ import annotations

import json
import math

import numpy as np

from .plan import SweepPlan

__all__ = ["METRICS", "empty_row", "normalize_frame", "table_schema", "rows_table"]

#: Per-run metrics: (column, unit) -- each as the maximum over the joints and per joint ``name[j]``.
METRICS = (("max_abs_error_rad", "rad"), ("rms_error_rad", "rad"), ("max_abs_voltage_V", "V"),
           ("saturated_fraction", ""))
#: Text columns that hold Python strings (any other text column holds JSON for non-strings).
_TEXT = ("status", "message", "verdict", "time_series_verdict")


def empty_row(plan: SweepPlan, run: int, g: int, values: dict) -> dict:
    """The row of run ``run`` (grid point ``g``, swept ``values``) before it has run: an error
    without a message and every result missing."""
    n = plan.n_joints
    row = {"run": run, "grid_point": g, **plan.columns(values), "status": "error", "message": "",
           "verdict": "", "time_series_verdict": "", "growth_factor_per_sample": math.nan,
           "saturated_fraction_last_second": math.nan, "spectral_radius": math.nan,
           "agrees_with_drive_loop": None, "diverged_at_s": math.nan, "meets_spec": False}
    for name, _ in METRICS:
        row[name] = math.nan
        for j in range(n):
            row[f"{name}[{j}]"] = math.nan
    return row


# --------------------------------------------------------------------------- pandas
def normalize_frame(frame, plan: SweepPlan):
    """Fixed column dtypes, so that every chunk has the same schema (a :class:`pandas.DataFrame` of rows)."""
    frame["run"] = frame["run"].astype("int64")
    frame["grid_point"] = frame["grid_point"].astype("int64")
    frame["agrees_with_drive_loop"] = frame["agrees_with_drive_loop"].astype("boolean")
    frame["meets_spec"] = frame["meets_spec"].astype(bool)
    for col in _TEXT:
        frame[col] = frame[col].astype(str)
    for name, _ in METRICS:      # all-NaN chunks (every run failed) must still be float64
        for col in [name] + [f"{name}[{j}]" for j in range(plan.n_joints)]:
            if frame[col].dtype != np.float64:
                frame[col] = frame[col].astype("float64")
    for col, values in _swept_columns(plan):
        frame[col] = _typed(frame[col], values)
    for col in frame.columns:
        if frame[col].dtype == object:
            frame[col] = frame[col].map(_json_text).astype(str)
    return frame


def _json_text(v) -> str:
    return v if isinstance(v, str) else json.dumps(v)


def _swept_columns(plan: SweepPlan):
    """(column, the values it can take or None for real draws) of every swept key."""
    for key, values in plan.grid:
        yield key, list(values)
    for key, par, name, per_joint in plan.random:
        vals = list(par["choice"]) if name == "choice" else None
        cols = [f"{key}[{j}]" for j in range(plan.n_joints)] if per_joint else [key]
        for c in cols:
            yield c, vals


def _typed(series, values):
    """A swept column with one dtype whatever values a chunk happens to hold."""
    if values is None:
        return series if series.dtype == np.float64 else series.astype("float64")
    if all(isinstance(v, bool) for v in values):
        return series.astype(bool)
    if all(isinstance(v, int) and not isinstance(v, bool) for v in values):
        return series.astype("int64")
    if all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in values):
        return series.astype("float64")
    return series.map(_json_text).astype(str)


# --------------------------------------------------------------------------- arrow
_SCHEMAS: dict = {}
_SCHEMA_LIMIT = 16


def table_schema(plan: SweepPlan):
    """The :class:`pyarrow.Schema` of the sweep's table (with pandas' metadata), cached per plan.

    It is :func:`normalize_frame`'s: that of a template row (run 0's values, the results
    missing) made a frame, normalized and converted by :meth:`pyarrow.Table.from_pandas`.
    """
    import pandas as pd
    import pyarrow as pa

    key = json.dumps(plan.fingerprint_data(), sort_keys=True, default=str)
    hit = _SCHEMAS.get(key)
    if hit is not None:
        return hit
    if len(_SCHEMAS) >= _SCHEMA_LIMIT:
        _SCHEMAS.pop(next(iter(_SCHEMAS)))
    g, values = plan.values(0)
    frame = normalize_frame(pd.DataFrame([empty_row(plan, 0, g, values)]), plan)
    schema = pa.Schema.from_pandas(frame, preserve_index=False)
    _SCHEMAS[key] = schema
    return schema


def rows_table(rows: list, plan: SweepPlan):
    """The rows (dicts, :func:`empty_row`'s keys) as a :class:`pyarrow.Table` of :func:`table_schema`.

    The cells are converted as :func:`normalize_frame` and :meth:`pyarrow.Table.from_pandas`
    do: text columns other than status, message and verdicts hold JSON for non-strings, NaN
    becomes null in number columns, ``None`` null in ``agrees_with_drive_loop``.
    """
    import pyarrow as pa

    schema = table_schema(plan)
    arrays = []
    for f in schema:
        cells = [row[f.name] for row in rows]
        if pa.types.is_large_string(f.type) or pa.types.is_string(f.type):
            cells = [str(v) for v in cells] if f.name in _TEXT else [_json_text(v) for v in cells]
        elif pa.types.is_boolean(f.type) and f.name != "agrees_with_drive_loop":
            cells = [bool(v) for v in cells]
        arrays.append(pa.array(cells, type=f.type, from_pandas=True))
    return pa.Table.from_arrays(arrays, schema=schema)
