"""The status codes of the compiled simulation loops and their reasons in words.

Every loop of :mod:`dfl.simulate.kernels` (and of :mod:`dfl.simulate.electric` and
:mod:`dfl.sweep.batch`) returns one of these (``0`` ok); the integrator of
:mod:`dfl.simulate.dop853_advance` sets them. numba compiles them in as constants, so
this file is one of :data:`dfl.simulate.kernels.SOURCES`. :data:`STATUS_TEXT` gives the
reason that :class:`~dfl.simulate.results.SimulationDiverged` reports.
"""

from __future__ import annotations

__all__ = [
    "STATUS_OK",
    "STATUS_NONFINITE",
    "STATUS_Q_BOUND",
    "STATUS_QD_BOUND",
    "STATUS_STEP_UNDERFLOW",
    "STATUS_NOT_PD",
    "STATUS_MAX_STEPS",
    "STATUS_TEXT",
]

STATUS_OK = 0
STATUS_NONFINITE = 1
STATUS_Q_BOUND = 2
STATUS_QD_BOUND = 3
STATUS_STEP_UNDERFLOW = 4
STATUS_NOT_PD = 5
STATUS_MAX_STEPS = 6

#: Human-readable reason per status code.
STATUS_TEXT = {
    STATUS_OK: "ok",
    STATUS_NONFINITE: "the state became NaN or infinite",
    STATUS_Q_BOUND: "|q| exceeded the position bound",
    STATUS_QD_BOUND: "|qd| exceeded the velocity bound",
    STATUS_STEP_UNDERFLOW: "the integrator step size underflowed (the solution is blowing up or is too stiff)",
    STATUS_NOT_PD: "the inertia matrix D(q) is not positive definite",
    STATUS_MAX_STEPS: "too many integrator steps in one interval",
}
