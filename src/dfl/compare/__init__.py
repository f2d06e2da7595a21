"""``dfl compare``: PID against feedback linearization as the motion gets faster."""

from typing import TYPE_CHECKING

from .._lazy import lazy_attributes

if TYPE_CHECKING:  # the names, for type checkers; at run time they load on first use
    from .controllers import CONTROLLERS, DEFAULT_CONTROLLERS
    from .engine import (
        CompareJob,
        CompareSpec,
        JobResult,
        check_compare_inputs,
        default_move_times,
        make_jobs,
        required_voltage_at,
        run_compare,
        run_job,
        scaled_trajectory,
        velocity_limits,
    )

__all__ = ["CONTROLLERS", "DEFAULT_CONTROLLERS", "CompareJob", "CompareSpec", "JobResult", "check_compare_inputs",
           "default_move_times", "make_jobs", "required_voltage_at", "run_compare", "run_job", "scaled_trajectory",
           "velocity_limits"]

__getattr__, __dir__ = lazy_attributes(__name__, globals(), {
    "CONTROLLERS": ".controllers", "DEFAULT_CONTROLLERS": ".controllers",
    **{name: ".engine" for name in __all__ if name not in ("CONTROLLERS", "DEFAULT_CONTROLLERS")}})
