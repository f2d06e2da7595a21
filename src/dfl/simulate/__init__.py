"""Closed-loop simulation: trajectories, continuous and digital loops, results.

Quick tour::

    import dfl
    from dfl.design.gains import lqr_gains
    from dfl.design.discretize import discretize_pd
    from dfl.simulate import paper_trajectory, simulate_continuous, simulate_digital

    p = dfl.puma560()
    K = lqr_gains(1e6, 1.0, 6)                         # Kp = 1000, Kd = 44.72
    Dz = discretize_pd(K, 0.01, "tustin")
    traj = paper_trajectory(6)                         # 0 -> 0.7 rad in 1 s, hold to 2 s
    res = simulate_digital(p, Dz, K, traj, 2.0, output="dense")
    print(res.summary().to_dict())

See ``docs/simulation.md``.
"""

from typing import TYPE_CHECKING

from .._lazy import lazy_attributes

if TYPE_CHECKING:  # the names, for type checkers; at run time they load on first use
    from .engine import (
        BACKENDS,
        DEFAULT_ATOL,
        DEFAULT_QD_BOUND,
        DEFAULT_Q_BOUND,
        DEFAULT_RTOL,
        INTEGRATORS,
        MOTOR_SCALE_KEYS,
        OUTPUT_MODES,
        double_integrator_plant,
        mismatched_plant,
        simulate_continuous,
        simulate_digital,
        simulate_digital_horizons,
    )
    from .required import RequiredVoltage, required_voltage
    from .results import RunSummary, SimulationDiverged, SimulationResult
    from .sampled import simulate_sampled
    from .verdict import VERDICTS, RunVerdict, classify_failure, classify_run
    from .trajectories import (
        PiecewisePolynomialTrajectory,
        QuinticTrajectory,
        SampledTrajectory,
        SinusoidTrajectory,
        Trajectory,
        ViaPointTrajectory,
        check_limits,
        from_csv,
        paper_trajectory,
        quintic,
        sinusoid,
        via_points,
    )

#: public name -> submodule that defines it (imported on first access, PEP 562)
_LAZY = {
    "BACKENDS": ".engine",
    "DEFAULT_ATOL": ".engine",
    "DEFAULT_QD_BOUND": ".engine",
    "DEFAULT_Q_BOUND": ".engine",
    "DEFAULT_RTOL": ".engine",
    "INTEGRATORS": ".engine",
    "MOTOR_SCALE_KEYS": ".engine",
    "OUTPUT_MODES": ".engine",
    "double_integrator_plant": ".engine",
    "mismatched_plant": ".engine",
    "simulate_continuous": ".engine",
    "simulate_digital": ".engine",
    "simulate_digital_horizons": ".engine",
    "simulate_sampled": ".sampled",
    "RequiredVoltage": ".required",
    "required_voltage": ".required",
    "RunSummary": ".results",
    "SimulationDiverged": ".results",
    "SimulationResult": ".results",
    "VERDICTS": ".verdict",
    "RunVerdict": ".verdict",
    "classify_failure": ".verdict",
    "classify_run": ".verdict",
    "PiecewisePolynomialTrajectory": ".trajectories",
    "QuinticTrajectory": ".trajectories",
    "SampledTrajectory": ".trajectories",
    "SinusoidTrajectory": ".trajectories",
    "Trajectory": ".trajectories",
    "ViaPointTrajectory": ".trajectories",
    "check_limits": ".trajectories",
    "from_csv": ".trajectories",
    "paper_trajectory": ".trajectories",
    "quintic": ".trajectories",
    "sinusoid": ".trajectories",
    "via_points": ".trajectories",
}


__getattr__, __dir__ = lazy_attributes(__name__, globals(), _LAZY)


__all__ = [
    "BACKENDS",
    "DEFAULT_ATOL",
    "DEFAULT_QD_BOUND",
    "DEFAULT_Q_BOUND",
    "DEFAULT_RTOL",
    "INTEGRATORS",
    "MOTOR_SCALE_KEYS",
    "OUTPUT_MODES",
    "double_integrator_plant",
    "mismatched_plant",
    "simulate_continuous",
    "simulate_digital",
    "simulate_digital_horizons",
    "simulate_sampled",
    "RequiredVoltage",
    "required_voltage",
    "RunSummary",
    "SimulationDiverged",
    "SimulationResult",
    "VERDICTS",
    "RunVerdict",
    "classify_failure",
    "classify_run",
    "PiecewisePolynomialTrajectory",
    "QuinticTrajectory",
    "SampledTrajectory",
    "SinusoidTrajectory",
    "Trajectory",
    "ViaPointTrajectory",
    "check_limits",
    "from_csv",
    "paper_trajectory",
    "quintic",
    "sinusoid",
    "via_points",
]
