"""The chunk store writes the final table in run order while chunks arrive in any order: the
file equals the chunks concatenated in run order (one row group per chunk) whether a chunk
waited in memory, was read back from disk, or came from an interrupted sweep's folder."""

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest

import dfl.sweep.store as store_module
from dfl.sweep.store import ChunkStore, partial_dir

RANGES = [(0, 3), (3, 4), (4, 9), (9, 10), (10, 16), (16, 17)]


def _chunk(a, b):
    runs = np.arange(a, b)
    return pa.table({"run": pa.array(runs, pa.int64()), "x": pa.array(np.sqrt(runs + 0.5)),
                     "status": pa.array([f"r{r}" for r in runs], pa.large_string())})


def _expected():
    return pa.concat_tables([_chunk(a, b) for a, b in RANGES])


@pytest.mark.parametrize("limit", [0, 2, 32])
def test_out_of_order_chunks_give_the_table_in_run_order(tmp_path, monkeypatch, limit):
    monkeypatch.setattr(store_module, "PENDING_LIMIT", limit)
    out = tmp_path / "out"
    store = ChunkStore.open(out, "f", 17, {}, resume=False)
    for i in (4, 2, 5, 0, 3, 1):
        a, b = RANGES[i]
        store.write(_chunk(a, b), a, b)
    tmp_path.joinpath("final").mkdir()
    final = tmp_path / "final" / "runs.parquet"
    assert store.finalize(final, 17) == 17
    assert pq.read_table(final).equals(_expected())
    assert pq.ParquetFile(final).metadata.num_row_groups == len(RANGES)
    assert sorted(p.name for p in partial_dir(out).iterdir()) == ["chunks", "sweep-state.json"]
    store.remove()
    assert not partial_dir(out).exists()


def test_interrupted_store_resumes_into_the_same_table(tmp_path):
    out = tmp_path / "out"
    first = ChunkStore.open(out, "f", 17, {}, resume=False)
    for i in (0, 2, 3):
        first.write(_chunk(*RANGES[i]), *RANGES[i])
    assert len(list(partial_dir(out).glob("runs-stream-*"))) == 1     # the table begun in run order
    first.close()                                                      # what an interrupted sweep does
    assert not list(partial_dir(out).glob("runs-stream-*"))
    with pytest.raises(ValueError, match="continue it with --resume"):
        ChunkStore.open(out, "f", 17, {}, resume=False)
    store = ChunkStore.open(out, "f", 17, {}, resume=True)
    assert store.missing(17) == [(3, 4), (10, 17)]
    for i in (5, 1, 4):
        store.write(_chunk(*RANGES[i]), *RANGES[i])
    final = tmp_path / "runs.parquet"
    with pytest.raises(ValueError, match="cover 17 of 18 runs"):
        store.finalize(final, 18)
    assert store.finalize(final, 17) == 17
    assert pq.read_table(final).equals(_expected())


def test_a_gap_in_the_chunks_is_refused(tmp_path):
    store = ChunkStore.open(tmp_path / "out", "f", 17, {}, resume=False)
    for i in (0, 2):
        store.write(_chunk(*RANGES[i]), *RANGES[i])
    with pytest.raises(ValueError, match="do not cover runs 3..3"):
        store.finalize(tmp_path / "runs.parquet", 17)
    assert not (tmp_path / "runs.parquet").exists()
