"""The ``[sweep]`` section's schema: :class:`SweepSection` and its :class:`Distribution` entries.

Part of the study file's schema (:class:`dfl.study.schema.StudySchema` has a ``sweep``
field); validated against the study by :func:`dfl.study.sweep_check.check_sweep`.
"""

from __future__ import annotations

from typing import Any

from .fields import Number, _f, _Section

__all__ = ["SweepSection", "Distribution", "DISTRIBUTIONS", "FAST_KEYS", "NORMAL_TRUNCATION_SIGMAS",
           "DEFAULT_SPEC_RAD", "DEFAULT_SWEEP_RTOL", "DEFAULT_SWEEP_ATOL"]

#: The distributions of ``[sweep.random]``.
DISTRIBUTIONS = ("uniform", "normal", "loguniform", "choice")
#: A normal without ``clip`` is truncated at ``mean +- NORMAL_TRUNCATION_SIGMAS * std`` (probability
#: 1.5e-23 per draw of reaching it); that range is what is validated.
NORMAL_TRUNCATION_SIGMAS = 10.0
#: Default tracking specification of a sweep: the paper's 8 mrad maximum error.
DEFAULT_SPEC_RAD = 0.008
#: Default integrator tolerances of a sweep's runs (per state component, as in scipy). Single runs
#: (``dfl simulate``) use 1e-10 / 1e-12; on the paper's 2 s scenario with a plant mismatch, 1e-8 /
#: 1e-10 takes one integrator step per sample instead of 1.26 (20 % less time) and changes the maximum
#: errors by about 1e-10 rad and no verdict (measured on 64 runs, see docs/sweep.md).
DEFAULT_SWEEP_RTOL = 1e-8
DEFAULT_SWEEP_ATOL = 1e-10
#: Keys that change only the simulated (true) plant: the sweep's batch (dfl.sweep.batch) applies them per run
#: without rebuilding the study, the gains, the controller or the drive-loop analysis.
FAST_KEYS = ("simulation.mismatch.mass_scale", "simulation.mismatch.payload_kg",
             "simulation.mismatch.payload_com_m", "simulation.mismatch.Jm_scale",
             "simulation.mismatch.bm_scale", "simulation.mismatch.km_scale",
             "simulation.mismatch.kb_scale", "simulation.mismatch.R_scale")


class Distribution(_Section):
    """``[sweep.random]``: each entry is ``"dotted.key" = { <distribution> = [...], ... }``.

    Give exactly one of ``uniform``, ``normal``, ``loguniform`` or ``choice``. A
    per-joint field (``number or list of n numbers``) gets an independent draw for
    every joint unless ``per_joint = false``. ``uniform``, ``normal`` and
    ``loguniform`` need a numeric field; ``choice`` takes any values the field
    accepts. The support (``uniform``/``loguniform`` bounds, ``clip``, every
    ``choice``; for a normal without ``clip``: mean +- 10 std, where its draws are
    truncated) is validated as study values before any run starts.
    """

    uniform: list[Number] | None = _f(None, typ="[low, high]", desc="uniform on [low, high], low <= high")
    normal: list[Number] | None = _f(None, typ="[mean, std]", desc="normal with mean and standard deviation "
                                                                   "std >= 0")
    loguniform: list[Number] | None = _f(None, typ="[low, high]", desc="log-uniform on [low, high], "
                                                                       "0 < low <= high")
    choice: list[Any] | None = _f(None, typ="list of values", desc="one of the values, equally likely")
    clip: list[Number] | None = _f(None, typ="[low, high]", desc="normal only: clip the draws to [low, high]")
    per_joint: bool = _f(True, desc="per-joint field: an independent draw per joint (false: one draw for "
                                    "all joints)")


class SweepSection(_Section):
    """``[sweep]``: many runs of this study (``dfl sweep``), see docs/sweep.md.

    The keys of ``[sweep.grid]`` and ``[sweep.random]`` are dotted key paths of this
    file (``"design.Ts_s"``, ``"simulation.mismatch.payload_kg"``), quoted. The
    grid is the full factorial of its lists; every grid point runs ``runs``
    random draws. Run ``i`` is grid point ``i // runs`` with draw ``i % runs``; draw
    ``k`` comes from ``numpy.random.SeedSequence(seed).spawn`` child ``k``, so every
    grid point sees the same draws (common random numbers: differences between grid
    points are the designs', not the sample's).
    """

    seed: int = _f(0, desc="seed of the random draws, >= 0")
    runs: int | None = _f(None, desc="random draws per grid point, >= 1 (default 1; more than 1 needs "
                                     "[sweep.random])")
    spec_max_abs_error_rad: float = _f(DEFAULT_SPEC_RAD, unit="rad",
                                       desc="tracking specification: a run meets it when it is ok, its maximum "
                                            "error is at most this, and its verdict is converged or bounded")
    rtol: float = _f(DEFAULT_SWEEP_RTOL, desc="relative integrator tolerance of the runs, 1e-14 <= rtol < 1 "
                                              "(single runs use 1e-10)")
    atol: float = _f(DEFAULT_SWEEP_ATOL, desc="absolute integrator tolerance of the runs (rad, rad/s), > 0 "
                                              "(single runs use 1e-12)")
    grid: dict[str, list[Any]] = _f({}, typ="table of lists", desc="\"dotted.key\" = [values ...]: full "
                                                                   "factorial")
    random: dict[str, Distribution] = _f({}, typ="table of distributions",
                                         desc="\"dotted.key\" = { uniform = [a, b] } etc., see below")
