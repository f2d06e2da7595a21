"""What ``summary.json`` holds besides the numbers, for the reports: study, parameters, captions, provenance.

:func:`report_metadata` collects it (the study and robot, the parameter table with
provenance labels, the figure captions, the command, version and time);
:func:`generated_info` is the "what produced this directory" part alone, which
``dfl compare`` and ``dfl sweep`` write too.
"""

from __future__ import annotations

import platform
import sys
from datetime import datetime, timezone
from pathlib import Path

__all__ = ["report_metadata", "generated_info"]


def report_metadata(study, design, runs, drive=(), *, figure_files=None, command: str | None = None,
                    sensitivity=None) -> dict:
    """The parts of ``summary.json`` the reports need besides the numbers.

    Parameters
    ----------
    study : dfl.study.Study
    design : dfl.design.DesignResult
    runs : dict of SimulationResult
    drive : sequence of DriveLoopAnalysis
    figure_files : dict, optional
        Figure file -> description (default :data:`dfl.report.scenario.FIGURE_FILES`).
    command : str, optional
        The command that produced the directory (default: this process's command line).
    sensitivity : dfl.report.sensitivity.SensitivityTable, optional
        Its findings and horizons go into ``sensitivity_findings`` and ``sensitivity_horizons_s``
        (its cells are ``summary.json["sensitivity"]`` already).

    Returns
    -------
    dict
        ``study`` (name, robot, joints, source), ``parameters``
        (:func:`dfl.report.tables.parameter_dict`: values with units and
        sourced/derived/assumed labels), ``figures`` (file -> caption, from
        :func:`dfl.report.captions.figure_captions`) and ``generated`` (command,
        dfl version, UTC time, Python); with ``sensitivity``, ``sensitivity_findings``
        (list of str) and ``sensitivity_horizons_s`` ([paper's, long], s).
    """
    from .captions import figure_captions
    from .tables import parameter_dict

    plant = study.plant()
    source = getattr(study, "source", None)
    extra = {}
    if sensitivity is not None and hasattr(sensitivity, "findings"):
        extra = {"sensitivity_findings": [str(f) for f in sensitivity.findings],
                 "sensitivity_horizons_s": [float(sensitivity.duration_s), float(sensitivity.long_duration_s)]}
    return {**extra,
        "study": {"name": study.name, "robot": plant.name, "n_joints": plant.n,
                  "source": str(source) if source is not None else None},
        "parameters": parameter_dict(plant),
        "figures": figure_captions(study, design, runs, drive, figure_files),
        "generated": generated_info(command),
    }


def generated_info(command: str | None = None, *, api: str = "dfl.report.reproduce.reproduce") -> dict:
    """What produced an output directory: ``command``, ``dfl_version``, ``created_utc``, ``python``.

    Parameters
    ----------
    command : str, optional
        Default: this process's command line (``dfl ...``).
    api : str
        The Python function named as the command when the process is not ``dfl``.
    """
    from .. import __version__

    return {"command": command or _command_line(api), "dfl_version": __version__,
            "created_utc": datetime.now(timezone.utc).strftime("%Y-%m-%dT%H:%M:%SZ"),
            "python": platform.python_version()}


def _command_line(api: str = "dfl.report.reproduce.reproduce") -> str:
    import shlex

    argv0 = Path(sys.argv[0]).name if sys.argv and sys.argv[0] else ""
    if argv0 == "dfl":
        return shlex.join(["dfl", *sys.argv[1:]])
    return f"{api}(...) from Python" + (f" ({argv0})" if argv0 else "")

