"""Digital design of the feedback-linearized arm's outer loop (docs/method.md §2-6).

The four steps and the stability analysis, one concept per module:

* :mod:`~dfl.design.gains` -- Step 1, continuous PD gains (LQR, wn/zeta, direct);
* :mod:`~dfl.design.frequency` -- closed-loop frequency response, bandwidth;
* :mod:`~dfl.design.sampling` -- Step 2, sampling period from the bandwidth;
* :mod:`~dfl.design.discretize` -- Step 4, digitizing the PD (Tustin, prewarp, ...);
* :mod:`~dfl.design.stability` -- ZOH plant and the loop's analysis, from
  :mod:`~dfl.design.zplane` (polynomials in z), :mod:`~dfl.design.jury_table` (Jury test),
  :mod:`~dfl.design.hidden_modes` (pole-zero cancellations) and :mod:`~dfl.design.margins`
  (gain, phase and delay margins);
* :mod:`~dfl.design.pipeline` -- everything in one call (:mod:`~dfl.design.spec` its inputs,
  :mod:`~dfl.design.result` its output as data, :mod:`~dfl.design.design_report` as text).

Quick start::

    from dfl.design import run_design, format_design_report
    result = run_design()            # the paper's design
    print(format_design_report(result))
"""

from typing import TYPE_CHECKING

from .._lazy import lazy_attributes

if TYPE_CHECKING:  # the names, for type checkers; at run time they load on first use
    from .discretize import (DEFAULT_DERIVATIVE_FILTER_N, DEFAULT_PREWARP_RAD_S, DISCRETIZATION_METHODS,
                             DiscreteController, discretize_pd)
    from .frequency import (HALF_POWER_DB, ClosedLoopFrequencyResponse, bandwidth, closed_loop_frequency_response,
                            closed_loop_tf)
    from .drive_loop import (DriveLoopAnalysis, analyze_drive_loop, analyze_drive_loops, drive_loop_matrix,
                             format_drive_loop_table)
    from .gains import (PAPER_Q1, PAPER_Q2, PAPER_RHO, OuterLoopGains, double_integrator, gains_direct,
                        gains_from_natural_frequency, lqr_double_integrator_closed_form, lqr_gains)
    from .design_report import format_design_report, format_poly, format_tf
    from .hidden_modes import CANCELLATION_TOL, HiddenMode
    from .jury_table import JURY_SAFETY, JuryResult, jury
    from .margins import LoopMargins, discrete_margins
    from .pipeline import run_design
    from .result import DesignResult
    from .sampling import PAPER_TS, SamplingChoice, check_sampling_period, choose_sampling
    from .spec import DesignSpec
    from .stability import LoopAnalysis, analyze_loop, zoh_double_integrator
    from .zplane import UNIT_CIRCLE_TOL

#: public name -> submodule that defines it (imported on first access, PEP 562)
_LAZY = {
    "DEFAULT_DERIVATIVE_FILTER_N": ".discretize",
    "DEFAULT_PREWARP_RAD_S": ".discretize",
    "DISCRETIZATION_METHODS": ".discretize",
    "DiscreteController": ".discretize",
    "discretize_pd": ".discretize",
    "HALF_POWER_DB": ".frequency",
    "ClosedLoopFrequencyResponse": ".frequency",
    "bandwidth": ".frequency",
    "closed_loop_frequency_response": ".frequency",
    "closed_loop_tf": ".frequency",
    "DriveLoopAnalysis": ".drive_loop",
    "analyze_drive_loop": ".drive_loop",
    "analyze_drive_loops": ".drive_loop",
    "drive_loop_matrix": ".drive_loop",
    "format_drive_loop_table": ".drive_loop",
    "PAPER_Q1": ".gains",
    "PAPER_Q2": ".gains",
    "PAPER_RHO": ".gains",
    "OuterLoopGains": ".gains",
    "double_integrator": ".gains",
    "gains_direct": ".gains",
    "gains_from_natural_frequency": ".gains",
    "lqr_double_integrator_closed_form": ".gains",
    "lqr_gains": ".gains",
    "DesignResult": ".result",
    "DesignSpec": ".spec",
    "format_design_report": ".design_report",
    "format_poly": ".design_report",
    "format_tf": ".design_report",
    "run_design": ".pipeline",
    "PAPER_TS": ".sampling",
    "SamplingChoice": ".sampling",
    "check_sampling_period": ".sampling",
    "choose_sampling": ".sampling",
    "CANCELLATION_TOL": ".hidden_modes",
    "JURY_SAFETY": ".jury_table",
    "UNIT_CIRCLE_TOL": ".zplane",
    "HiddenMode": ".hidden_modes",
    "JuryResult": ".jury_table",
    "LoopAnalysis": ".stability",
    "LoopMargins": ".margins",
    "analyze_loop": ".stability",
    "discrete_margins": ".margins",
    "jury": ".jury_table",
    "zoh_double_integrator": ".stability",
}


__getattr__, __dir__ = lazy_attributes(__name__, globals(), _LAZY)


__all__ = [
    # gains
    "OuterLoopGains", "lqr_gains", "lqr_double_integrator_closed_form", "gains_from_natural_frequency",
    "gains_direct", "double_integrator", "PAPER_Q1", "PAPER_Q2", "PAPER_RHO",
    # frequency
    "ClosedLoopFrequencyResponse", "closed_loop_tf", "closed_loop_frequency_response", "bandwidth",
    "HALF_POWER_DB",
    # sampling
    "SamplingChoice", "choose_sampling", "check_sampling_period", "PAPER_TS",
    # discretize
    "DiscreteController", "discretize_pd", "DISCRETIZATION_METHODS", "DEFAULT_PREWARP_RAD_S",
    "DEFAULT_DERIVATIVE_FILTER_N",
    # stability
    "zoh_double_integrator", "JuryResult", "jury", "HiddenMode", "LoopMargins", "discrete_margins",
    "LoopAnalysis", "analyze_loop", "JURY_SAFETY", "CANCELLATION_TOL", "UNIT_CIRCLE_TOL",
    # the loop on the electrically driven arm
    "DriveLoopAnalysis", "analyze_drive_loop", "analyze_drive_loops", "drive_loop_matrix", "format_drive_loop_table",
    # pipeline
    "DesignSpec", "DesignResult", "run_design", "format_design_report", "format_poly", "format_tf",
]
