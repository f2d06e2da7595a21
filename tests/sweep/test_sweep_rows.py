"""A batch's rows as an arrow table (what the chunks and runs.parquet hold) are those of the
pandas route (DataFrame of the rows, normalize_frame, Table.from_pandas) cell for cell, with
the same schema and pandas metadata, for every kind of column a sweep can have."""

import math

import pandas as pd
import pyarrow as pa
from sweep_studies import sweep_study

from dfl.sweep import plan_sweep
from dfl.sweep.rows import METRICS, empty_row, normalize_frame, rows_table, table_schema

MIXED = '''
[sweep]
seed = 5
runs = 3
[sweep.grid]
"simulation.method" = ["tustin", "backward"]
"simulation.delay_samples" = [0, 1]
"simulation.saturate" = [true, false]
"simulation.mismatch.Jm_scale" = [1, 1.5]
[sweep.random]
"simulation.mismatch.payload_kg" = { uniform = [0.0, 5.0] }
"simulation.mismatch.km_scale" = { choice = [0.9, 1.0, 1.1] }
"simulation.mismatch.payload_com_m" = { choice = [[0.0, 0.0, 0.1], [0.0, 0.05, 0.0]] }
'''


def _rows(plan):
    """Rows as a batch leaves them: errors without results, diverged runs, ok runs with every
    agreement value, a message with non-ASCII text."""
    rows = []
    for run in range(plan.total):
        g, values = plan.values(run)
        row = empty_row(plan, run, g, values)
        kind = run % 4
        if kind == 1:
            row.update(status="diverged", message="diverged at t = 0.3 s: velocity bound ±", verdict="diverged",
                       time_series_verdict="diverged", diverged_at_s=0.3, spectral_radius=1.2,
                       agrees_with_drive_loop=True)
        elif kind >= 2:
            row.update(status="ok", verdict="growing", time_series_verdict="bounded", spectral_radius=1.01,
                       growth_factor_per_sample=math.nan if kind == 2 else 1.003,
                       saturated_fraction_last_second=0.0, agrees_with_drive_loop=kind == 3, meets_spec=kind == 3)
            for i, (name, _) in enumerate(METRICS):
                row[name] = 0.1 * (i + 1) + run
                for j in range(plan.n_joints):
                    row[f"{name}[{j}]"] = 0.01 * j + run
        rows.append(row)
    return rows


def test_rows_table_is_the_pandas_route():
    plan = plan_sweep(sweep_study(MIXED))
    rows = _rows(plan)
    for part in (rows, rows[:1], rows[1:2], [r for r in rows if r["status"] == "error"]):
        expected = pa.Table.from_pandas(normalize_frame(pd.DataFrame(part), plan), preserve_index=False)
        table = rows_table(part, plan)
        assert table.schema.equals(expected.schema, check_metadata=True)
        assert table.equals(expected)
        pd.testing.assert_frame_equal(table.to_pandas(), expected.to_pandas(), check_exact=True)
    schema = table_schema(plan)
    assert schema.field("simulation.method").type in (pa.string(), pa.large_string())
    assert schema.field("simulation.mismatch.payload_com_m").type in (pa.string(), pa.large_string())
    assert schema.field("simulation.delay_samples").type == pa.int64()
    assert schema.field("simulation.saturate").type == pa.bool_()
    assert schema.field("simulation.mismatch.Jm_scale").type == pa.float64()
    assert schema.field("simulation.mismatch.km_scale[0]").type == pa.float64()
    frame = rows_table(rows, plan).to_pandas()
    assert frame["agrees_with_drive_loop"].isna().sum() == sum(r["agrees_with_drive_loop"] is None for r in rows)
    assert frame.loc[0, "simulation.mismatch.payload_com_m"].startswith("[")
