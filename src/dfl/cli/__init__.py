"""Command-line interface: parses, calls the library, prints.

Every command is a thin wrapper around a library function, so everything here is
callable from Python too. Errors in the input are reported on stderr with exit
code 2 before any work starts.

One module per job: :mod:`~dfl.cli.main` (the parser and :func:`main`),
:mod:`~dfl.cli.overrides` (the table from each option that sets a study key to its key
path, applied through the study's own validation), :mod:`~dfl.cli.common` (the shared
options and the progress display), and a module per command group:
:mod:`~dfl.cli.study_commands` (``info``, ``init``, ``validate``), :mod:`~dfl.cli.design`,
:mod:`~dfl.cli.simulate`, :mod:`~dfl.cli.paper` (``reproduce``, ``report``),
:mod:`~dfl.cli.compare` and :mod:`~dfl.cli.sweep`. Building the parser imports none of
the heavy libraries (``dfl --help`` stays light).
"""

from .design import design_spec_from_args
from .main import _install_sigterm, build_parser, main
from .simulate import _METHODS, gains_from_args, simulation_options_from_args

__all__ = ["main", "build_parser"]

# not public; kept importable from dfl.cli for the callers that use them (the *_from_args are deprecated)
_INTERNAL = (_install_sigterm, _METHODS, design_spec_from_args, gains_from_args, simulation_options_from_args)
