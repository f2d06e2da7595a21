"""What several commands share: the ``--config`` and ``--force`` options, the study, the progress display."""

from __future__ import annotations

import sys
import time

__all__: list[str] = []


def _add_force(p) -> None:
    p.add_argument("--force", action="store_true",
                   help="also write into an existing non-empty directory that dfl did not write (its files of "
                        "the names dfl writes are replaced, every other file is kept)")


def _add_config(p) -> None:
    p.add_argument("--config", metavar="STUDY.toml",
                   help="study file (default: the built-in PUMA 560 study)")


def _load_study(args):
    from ..study import builtin_study_path, load_study

    path = args.config if getattr(args, "config", None) else builtin_study_path("puma560")
    return load_study(path, allow_outside_limits=bool(getattr(args, "allow_outside_limits", False)))


class _Progress:
    """Stage and percentage on stderr: one updating line on a terminal, else a line per stage."""

    def __init__(self, stream=None, enabled: bool = True):
        self.stream = stream or sys.stderr
        self.enabled = enabled
        self.tty = getattr(self.stream, "isatty", lambda: False)()
        self.stage: str | None = None
        self.start = time.perf_counter()

    def __call__(self, stage: str, fraction: float) -> None:
        if not self.enabled:
            return
        elapsed = time.perf_counter() - self.start
        if self.tty:
            self.stream.write(f"\r[{fraction:4.0%}] {stage:<32s} {elapsed:6.1f} s")
            if stage == "done":
                self.stream.write("\n")
            self.stream.flush()
        elif stage != self.stage:
            self.stream.write(f"[{fraction:4.0%}] {stage} ({elapsed:.1f} s)\n")
            self.stream.flush()
        self.stage = stage
