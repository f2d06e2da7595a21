"""Results of a running sweep on disk: chunk files as they arrive, one final table at the end.

While a sweep runs, every finished batch is written at once to
``<parent>/.<name>.sweep-partial/chunks/runs-<start>-<stop>.parquet`` (a temporary
file, then :func:`os.replace`), next to ``sweep-state.json`` (what sweep it is).
Nothing in that folder claims to be complete: the output directory itself appears
only when every run is done, in one rename (:func:`dfl._io.atomic_directory`). An
interrupted sweep leaves the partial folder; ``--resume`` continues from its
chunks. The final ``runs.parquet`` is written in run order, one row group per
chunk, while the sweep runs: each chunk is appended as soon as every run before it
is there (a chunk that arrives early waits in memory, up to :data:`PENDING_LIMIT`
chunks, then on disk), so at the end only the last chunks remain to be appended and
memory stays flat however many runs there are.
"""

from __future__ import annotations

import json
import os
import re
import shutil
import tempfile
from pathlib import Path
from typing import Any

__all__ = ["ChunkStore", "partial_dir", "STATE_FILE"]

STATE_FILE = "sweep-state.json"
_CHUNK = re.compile(r"^runs-(\d{9})-(\d{9})\.parquet$")
#: The table being written in run order (in the partial folder, a new name for every store).
_STREAM_PREFIX, _STREAM_SUFFIX = "runs-stream-", ".parquet.tmp"
#: Chunks that arrived before a chunk preceding them, kept in memory (later ones are read back).
PENDING_LIMIT = 32


def partial_dir(out) -> Path:
    """The folder that holds the chunks of a sweep into ``out`` while it runs."""
    out = Path(out)
    return out.parent / f".{out.name}.sweep-partial"


class ChunkStore:
    """The chunk files of one sweep (see the module docstring).

    Use :meth:`open`; it refuses to mix two different sweeps.
    """

    def __init__(self, root: Path, state: dict):
        self.root = Path(root)
        self.state = state
        self.chunks = self.root / "chunks"
        # the final table in run order: runs before _pos are in it; _pending: start -> (stop, table or
        # None when it is to be read from its chunk file)
        self._writer: Any = None           # a pyarrow.parquet.ParquetWriter once a chunk is in
        self._stream_path: Path | None = None
        self._schema: Any = None
        self._pos = 0
        self._rows = 0
        self._pending: dict[int, tuple] = {}

    # ------------------------------------------------------------------ opening
    @classmethod
    def open(cls, out, fingerprint: str, total: int, description: dict, *, resume: bool) -> "ChunkStore":
        """Create the partial folder of a sweep into ``out``, or reopen it with ``resume``.

        Raises
        ------
        ValueError
            A partial sweep exists and ``resume`` is false; ``resume`` without one, or for a
            different sweep (study, seed, runs); the folder exists but dfl did not write it.
        """
        root = partial_dir(out)
        state_path = root / STATE_FILE
        if root.exists():
            if not state_path.is_file():
                raise ValueError(f"{root} exists but is not a partial dfl sweep (no {STATE_FILE}); "
                                 "move it away, dfl does not delete folders it did not write")
            state = json.loads(state_path.read_text())
            store = cls(root, state)
            done = store.done_runs()
            if not resume:
                raise ValueError(f"a partial sweep into {out} is in {root} ({done} of {state['total']} runs done); "
                                 "continue it with --resume, or delete that folder to start again")
            if state.get("fingerprint") != fingerprint:
                raise ValueError(f"--resume: the partial sweep in {root} was started from a different study, seed "
                                 f"or number of runs ({state.get('description', {})}); delete that folder to start "
                                 "this sweep")
            for old in root.glob(f"{_STREAM_PREFIX}*{_STREAM_SUFFIX}"):     # an interrupted sweep's table
                old.unlink()
            for a, b in store.ranges():
                store._pending[a] = (b, None)
            return store
        if resume:
            raise ValueError(f"--resume: there is no partial sweep into {out} (looked for {root})")
        root.parent.mkdir(parents=True, exist_ok=True)
        tmp = Path(tempfile.mkdtemp(prefix=f".{root.name}.", suffix=".new", dir=root.parent))
        try:
            (tmp / "chunks").mkdir()
            state = {"fingerprint": fingerprint, "total": int(total), "description": description}
            (tmp / STATE_FILE).write_text(json.dumps(state, indent=2))
            tmp.rename(root)
        except BaseException:
            shutil.rmtree(tmp, ignore_errors=True)
            raise
        return cls(root, state)

    # ------------------------------------------------------------------ chunks
    def ranges(self) -> list[tuple[int, int]]:
        """``(start, stop)`` of every chunk written, sorted."""
        out = []
        for p in self.chunks.iterdir():
            m = _CHUNK.match(p.name)
            if m:
                out.append((int(m.group(1)), int(m.group(2))))
        return sorted(out)

    def done_runs(self) -> int:
        return sum(b - a for a, b in self.ranges())

    def missing(self, total: int) -> list[tuple[int, int]]:
        """Run ranges not yet written, sorted."""
        gaps = []
        pos = 0
        for a, b in self.ranges():
            if a > pos:
                gaps.append((pos, a))
            pos = max(pos, b)
        if pos < total:
            gaps.append((pos, total))
        return gaps

    def write(self, table, start: int, stop: int) -> Path:
        """Write the rows of runs ``start..stop-1`` (a :class:`pyarrow.Table`, or a
        :class:`pandas.DataFrame`) atomically."""
        import pyarrow as pa
        import pyarrow.parquet as pq

        path = self.chunks / f"runs-{start:09d}-{stop:09d}.parquet"
        if not isinstance(table, pa.Table):
            table = pa.Table.from_pandas(table, preserve_index=False)
        fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=self.chunks)
        os.close(fd)
        try:
            pq.write_table(table, tmp)
            os.replace(tmp, path)
        except BaseException:
            Path(tmp).unlink(missing_ok=True)
            raise
        if start >= self._pos:
            held = sum(t is not None for _, t in self._pending.values())
            self._pending[start] = (stop, table if held < PENDING_LIMIT else None)
            self._append_ready()
        return path

    def _append_ready(self) -> None:
        """Append to the final table every chunk that follows the runs already in it."""
        import pyarrow.parquet as pq

        while self._pos in self._pending:
            stop, table = self._pending.pop(self._pos)
            if table is None:
                table = pq.read_table(self.chunks / f"runs-{self._pos:09d}-{stop:09d}.parquet")
            if self._writer is None:
                fd, name = tempfile.mkstemp(prefix=_STREAM_PREFIX, suffix=_STREAM_SUFFIX, dir=self.root)
                os.close(fd)
                self._stream_path = Path(name)
                self._schema = table.schema
                self._writer = pq.ParquetWriter(name, self._schema)
            self._writer.write_table(table if table.schema.equals(self._schema, check_metadata=True)
                                     else table.cast(self._schema))
            self._rows += table.num_rows
            self._pos = stop

    def close(self) -> None:
        """Stop writing the final table and delete it (the chunk files stay); after an interruption."""
        if self._writer is not None:
            self._writer.close()
            self._writer = None
        if self._stream_path is not None:
            self._stream_path.unlink(missing_ok=True)
            self._stream_path = None
        self._pending.clear()

    def finalize(self, path, total: int) -> int:
        """Complete the final table with the chunks not yet in it and move it to ``path``; returns
        the row count.

        Raises
        ------
        ValueError
            If the chunks do not cover ``0 .. total-1`` exactly once.
        """
        ranges = self.ranges()
        pos = 0
        for a, b in ranges:
            if a != pos:
                raise ValueError(f"the chunks in {self.chunks} do not cover runs {pos}..{a - 1}")
            pos = b
        if pos != total:
            raise ValueError(f"the chunks in {self.chunks} cover {pos} of {total} runs")
        for a, b in ranges:
            if a >= self._pos and a not in self._pending:
                self._pending[a] = (b, None)
        self._append_ready()
        if self._writer is None:
            return 0
        self._writer.close()
        self._writer = None
        assert self._stream_path is not None and self._pos == total
        os.replace(self._stream_path, path)
        self._stream_path = None
        return self._rows

    def remove(self) -> None:
        """Delete the partial folder (it holds only what this store wrote)."""
        if (self.root / STATE_FILE).is_file():
            shutil.rmtree(self.root)
