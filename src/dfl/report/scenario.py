"""What the report modules share about ``dfl reproduce``'s scenario: its runs, figures and the hold pose.

:data:`FIGURE_FILES` names the figures :func:`dfl.report.reproduce.reproduce` writes (the
captions, the page and ``report.md`` list them in this order); :func:`hold_pose` is where
the arm holds at the end of a study's run, the pose of the drive-loop analysis
(:mod:`dfl.report.reproduce`, :mod:`dfl.report.inductance`, ``dfl sweep``); :data:`RUN_NAMES`
the runs. All are importable from :mod:`dfl.report.reproduce` too, where they were defined before.
"""

from __future__ import annotations

import numpy as np

__all__ = ["FIGURE_FILES", "hold_pose", "PAPER_RUN_NAMES", "LONG_RUN_NAMES", "RUN_NAMES"]

#: Names of the runs at the paper's horizon, as used in ``summary.json`` and the CSV file names.
PAPER_RUN_NAMES = ("continuous", "digital_tustin", "digital_prewarp")
#: The same runs over the long horizon (``--long-duration``).
LONG_RUN_NAMES = ("continuous_long", "digital_tustin_long", "digital_prewarp_long")
#: Every run :func:`dfl.report.reproduce.reproduce` writes.
RUN_NAMES = PAPER_RUN_NAMES + LONG_RUN_NAMES

#: Figure files written by :func:`dfl.report.reproduce.reproduce`, with what each shows.
FIGURE_FILES = {
    "fig03_desired_trajectory.png": "desired trajectory (position, velocity, acceleration)",
    "fig04_tracking_error_continuous.png": "tracking error, continuous loop",
    "fig05_output_continuous.png": "joint angles vs desired, continuous loop",
    "fig06_closed_loop_bode.png": "closed-loop Bode diagram with the bandwidth",
    "fig07_output_digital.png": "joint angles vs desired, digital loop (Tustin)",
    "fig08_tracking_error_digital.png": "tracking error, digital loop (Tustin)",
    "fig09_motor_voltages.png": "motor voltages, digital loop (Tustin)",
    "fig10_load_torques.png": "load torques, digital loop (Tustin)",
    "fig11_tracking_error_prewarp.png": "tracking error, digital loop (prewarped Tustin)",
    "fig13_z_plane.png": "z-plane: closed-loop poles, zeros and hidden modes; poles on the electrically driven arm",
    "fig14_long_horizon.png": "motor voltages and tracking errors of both digital runs over the long horizon",
    "fig15_inductance.png": "armature inductance: drive-loop spectral radius and error against L/R",  # issue 12
}


def hold_pose(study, duration: float | None = None) -> np.ndarray:
    """The desired pose at the end of the study's run (where the arm holds), rad, shape (n,).

    Parameters
    ----------
    study : dfl.study.Study
    duration : float, optional
        The run's length, s (default: the study's ``simulation.duration_s``).
    """
    if duration is None:
        duration = study.simulation_options().duration_s
    q_d, _, _ = study.trajectory().evaluate(np.array([float(duration)]))
    return q_d[0]
