"""The files ``dfl reproduce`` makes of its runs: the figures (which, and what builds each) and the CSV files.

:func:`_figure_builders` maps each figure of :data:`dfl.report.scenario.FIGURE_FILES` but the
inductance section's to a function that builds it; :func:`_write_figures` builds and saves them one
at a time; :func:`_write_forked_part` is what the forked process of
:func:`dfl.report.reproduce.reproduce` writes (the CSV files and :data:`_FORKED_FIGURES`) while the
main process draws the other figures. Private to :mod:`dfl.report.reproduce`.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from . import figures as simfig
from .scenario import PAPER_RUN_NAMES

__all__: list[str] = []


def _z_plane_with_drive(design, drive):
    """Fig. 13 plus the poles of the Tustin loop on the electrically driven arm, with a zoom around z = -1."""
    from .design_figures import plot_z_plane

    return plot_z_plane(design, methods=("tustin",), drive=drive)


def _figure_builders(study, design, runs, drive=()) -> dict:
    """The figures of :func:`dfl.report.reproduce.reproduce` but the inductance section's: file name ->
    function of no argument that builds the Figure."""
    from .design_figures import plot_closed_loop_bode

    cont, tustin, prewarp = (runs[n] for n in PAPER_RUN_NAMES)
    V_max = study.plant().motors.V_max
    t_plot = np.linspace(0.0, float(cont.t[-1]), 801)
    figs = {
        "fig03_desired_trajectory.png": lambda: simfig.plot_desired_trajectory(study.trajectory(), t_plot),
        "fig04_tracking_error_continuous.png": lambda: simfig.plot_tracking_error(
            cont, "Tracking error, continuous loop"),
        "fig05_output_continuous.png": lambda: simfig.plot_output(cont, "Output trajectory, continuous loop"),
        "fig06_closed_loop_bode.png": lambda: plot_closed_loop_bode(design),
        "fig07_output_digital.png": lambda: simfig.plot_output(
            tustin, f"Output trajectory, digital loop (Tustin, Ts = {tustin.Ts:g} s)"),
        "fig08_tracking_error_digital.png": lambda: simfig.plot_tracking_error(
            tustin, f"Tracking error, digital loop (Tustin, Ts = {tustin.Ts:g} s)"),
        "fig09_motor_voltages.png": lambda: simfig.plot_motor_voltages(
            tustin, V_max, "Motor voltages, digital loop (Tustin)"),
        "fig10_load_torques.png": lambda: simfig.plot_load_torques(tustin, "Load torques, digital loop (Tustin)"),
        "fig11_tracking_error_prewarp.png": lambda: simfig.plot_tracking_error(
            prewarp, f"Tracking error, digital loop (prewarped Tustin, w = {design.spec.prewarp_rad_s:g} rad/s)"),
        "fig13_z_plane.png": lambda: _z_plane_with_drive(design, drive),
    }
    if "digital_tustin_long" in runs and "digital_prewarp_long" in runs:
        figs["fig14_long_horizon.png"] = lambda: simfig.plot_long_horizon(
            {"Tustin": runs["digital_tustin_long"], "prewarped Tustin": runs["digital_prewarp_long"]}, V_max,
            paper_horizon_s=float(cont.t[-1]))
    return figs


#: The figures that the forked process writing the CSV files draws too (the costliest two,
#: ``benchmarks/bench_figures.py``), while this process draws the others.
_FORKED_FIGURES = ("fig14_long_horizon.png", "fig06_closed_loop_bode.png")


def _write_figures(directory: Path, study, design, runs, drive=(), *, only=None, skip=()) -> list[str]:
    """Build and save the figures of :func:`_figure_builders` in ``directory``, one at a time (those in
    ``only``, default all, but not those in ``skip``); their names."""
    figs = _figure_builders(study, design, runs, drive)
    names = [name for name in figs if (only is None or name in only) and name not in skip]
    for name in names:
        simfig.save_figure(figs[name](), directory / name)
    return names


def _write_time_series(directory: Path, runs) -> list[str]:
    """Each run's ``timeseries_<run>.csv`` in ``directory``; their names."""
    for name, run in runs.items():
        run.to_csv(directory / f"timeseries_{name}.csv")
    return [f"timeseries_{name}.csv" for name in runs]


def _write_forked_part(directory: Path, study, design, runs, drive) -> list[str]:
    """What the forked process of :func:`dfl.report.reproduce.reproduce` writes: the CSV files, then the
    figures of :data:`_FORKED_FIGURES`; their names."""
    return _write_time_series(directory, runs) + _write_figures(directory, study, design, runs, drive,
                                                                only=_FORKED_FIGURES)
