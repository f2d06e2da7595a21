"""The ``dfl`` command: its parser (one sub-parser per command module) and :func:`main`."""

from __future__ import annotations

import argparse
import sys

from .compare import _add_compare
from .design import _add_design
from .paper import _add_report, _add_reproduce
from .simulate import _add_simulate
from .study_commands import _add_info, _add_init, _add_validate
from .sweep import _add_sweep

__all__ = ["main", "build_parser"]


_COMMANDS = [_add_info, _add_init, _add_validate, _add_design, _add_simulate, _add_reproduce, _add_compare,
             _add_report, _add_sweep]


class _Parser(argparse.ArgumentParser):
    """An ArgumentParser that takes every negative number (``-1e6``, ``-1E-2``, ``-.5``, ``-inf``) as a value.

    argparse's own rule knows only ``-1`` and ``-1.5``: ``--q1 -1e6`` failed with "expected one
    argument" instead of reaching the range check ("q1 must be ... > 0, got -1e6").
    """

    def __init__(self, *args, **kwargs):
        import re

        super().__init__(*args, **kwargs)
        self._negative_number_matcher = re.compile(r"^-(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?$|^-(inf|infinity|nan)$",
                                                   re.IGNORECASE)


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of the ``dfl`` command."""
    from .. import __version__

    parser = _Parser(
        prog="dfl",
        description="Digital feedback linearization for electrically driven robot arms. "
                    "SI units throughout: rad, s, V, N*m.")
    parser.add_argument("--version", action="version", version=f"dfl {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    sub.required = True
    for add in _COMMANDS:
        add(sub)
    return parser


def _install_sigterm():
    """Turn SIGTERM into SystemExit(143), so that temporary outputs are removed as on Ctrl-C.

    Returns the handler it replaced (for :func:`main` to put back), or None when it
    installed nothing (not the main thread).
    """
    import signal

    def handler(signum, frame):
        raise SystemExit(128 + signum)

    try:
        return signal.signal(signal.SIGTERM, handler)
    except ValueError:  # not the main thread (dfl.cli.main called from a thread): leave it
        return None


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``dfl`` console script; returns the exit code.

    SIGTERM raises SystemExit while a command runs (temporary outputs are removed as on
    Ctrl-C); the previous handler is put back on return, so calling ``main`` from Python
    leaves the process's signal handling as it was.
    """
    import signal

    previous = _install_sigterm()
    try:
        parser = build_parser()
        args = parser.parse_args(argv)
        import shlex

        args.command_line = shlex.join(["dfl", *(sys.argv[1:] if argv is None else argv)])
        try:
            return int(args.func(args) or 0)
        except ValueError as exc:  # bad input: StudyError, invalid options
            print(f"dfl {args.command}: error: {exc}", file=sys.stderr)
            return 2
    finally:
        if previous is not None:
            signal.signal(signal.SIGTERM, previous)

