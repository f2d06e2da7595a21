"""The building block of the perturbation table: cases, their runs and rows (:mod:`dfl.report.sensitivity`).

A :class:`SensitivityCase` is any change of :class:`dfl.study.SimulationOptions`;
:func:`sensitivity_runs` runs each case's digital loop and gives its
:class:`SensitivityRow` (per-joint metrics and the run's verdict). Cases that differ in
the duration only are one run. Each run is a grid point of the sweep engine
(:mod:`dfl.sweep.points`): the study keys of the case's options
(:func:`dfl.study.options.option_study_keys`), the run ``dfl simulate`` makes with them,
in this process or on forked workers; :func:`start_sensitivity_runs` returns while they
run. Everything here is importable from :mod:`dfl.report.sensitivity` too.
"""

from __future__ import annotations

import dataclasses
import functools
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from ..simulate.results import alternating_component
from .scenario import hold_pose

if TYPE_CHECKING:
    from ..simulate.verdict import RunVerdict
    from ..sweep.points import Pending

__all__ = ["SensitivityCase", "SensitivityRow", "default_cases", "sensitivity_runs", "start_sensitivity_runs",
           "DEFAULT_ENCODER_COUNTS"]

#: Encoder resolution of the quantization rows, counts per motor revolution.
DEFAULT_ENCODER_COUNTS = 4096.0


@dataclass(frozen=True)
class SensitivityCase:
    """One variation of the study's simulation options.

    Attributes
    ----------
    label : str
        What changes, in words.
    changes : dict
        Fields of :class:`dfl.study.SimulationOptions` to replace (``method``,
        ``delay_samples``, ``encoder_counts``, ``velocity``, ``mass_scale``,
        ``payload_kg``, ``motor_scale``, ``coulomb`` ...).
    """

    label: str
    changes: dict


@dataclass(frozen=True)
class SensitivityRow:
    """Metrics of one case (per-joint arrays, shape (n,), or None if it diverged).

    ``verdict`` is the run's :class:`~dfl.simulate.verdict.RunVerdict` (``diverged`` for a
    run that raised); ``delay_samples`` the delay it ran with.
    """

    label: str
    method: str
    max_abs_error_rad: np.ndarray | None
    rms_error_rad: np.ndarray | None
    max_abs_voltage_V: np.ndarray | None
    saturated_fraction: np.ndarray | None
    alternating_voltage_V: np.ndarray | None
    diverged: str = ""
    verdict: RunVerdict | None = None
    delay_samples: int = 0

    def to_dict(self) -> dict:
        def lst(a):
            return None if a is None else np.asarray(a).tolist()
        return {"label": self.label, "method": self.method, "delay_samples": self.delay_samples,
                "max_abs_error_rad": lst(self.max_abs_error_rad),
                "rms_error_rad": lst(self.rms_error_rad), "max_abs_voltage_V": lst(self.max_abs_voltage_V),
                "saturated_fraction": lst(self.saturated_fraction),
                "alternating_voltage_V": lst(self.alternating_voltage_V), "diverged": self.diverged,
                "verdict": None if self.verdict is None else self.verdict.verdict,
                "verdict_evidence": None if self.verdict is None else self.verdict.to_dict()}


def default_cases(n: int, counts: float = DEFAULT_ENCODER_COUNTS, *, coulomb: bool = True) -> tuple:
    """The paper's Tustin loop with one change each, then the alternatives with all of them.

    ``counts`` is the encoder resolution, counts per motor revolution. ``coulomb=False`` (a
    motor table without Coulomb friction, ``Study.has_coulomb_friction``): no friction case,
    and "all of the above" is all the others, as in
    :func:`dfl.report.sensitivity.default_perturbations`. (The full table of
    :func:`sensitivity_table` runs every perturbation on every design; these cases are a
    short list for quick checks.)
    """
    heavy = {"mass_scale": tuple([1.2] * n), "payload_kg": 1.0}
    enc = {"encoder_counts": tuple([counts] * n), "velocity": "backward_difference"}
    friction = {"coulomb": True} if coulomb else {}
    everything = {"delay_samples": 1, **enc, **heavy, **friction}
    return (
        SensitivityCase("Tustin, as the paper", {"method": "tustin"}),
        SensitivityCase("Tustin, one-sample computation delay", {"method": "tustin", "delay_samples": 1}),
        SensitivityCase(f"Tustin, encoder {counts:g} counts/rev, backward-difference velocity",
                        {"method": "tustin", **enc}),
        SensitivityCase("Tustin, true masses +20 %, 1 kg payload (model error)", {"method": "tustin", **heavy}),
        *([SensitivityCase("Tustin, motor Coulomb friction in the plant", {"method": "tustin", "coulomb": True})]
          if coulomb else []),
        SensitivityCase("Tustin, all of the above", {"method": "tustin", **everything}),
        SensitivityCase("backward difference, all of the above", {"method": "backward", **everything}),
        SensitivityCase("filtered PD (Tustin), all of the above", {"method": "filtered_tustin", **everything}),
    )


def _options(study, base, changes: dict):
    """``base`` with ``changes``; a new method brings its own prewarp and filter fields (the design's)
    unless the changes give them, as the study of that method has (:func:`dfl.study.options.method_fields`)."""
    from ..study.options import method_fields

    if "method" in changes:
        spec = study.design_spec()
        changes = {**method_fields(changes["method"], spec.prewarp_rad_s, spec.derivative_filter_tau_s), **changes}
    return dataclasses.replace(base, **changes)


def _row(label, opts, outcome, rho) -> SensitivityRow:
    """The :class:`SensitivityRow` of one run's outcome (a result, or the exception it raised)."""
    from ..simulate import SimulationDiverged
    from ..simulate.verdict import classify_failure, classify_run

    if isinstance(outcome, SimulationDiverged):
        return SensitivityRow(label, opts.method, None, None, None, None, None, diverged=str(outcome),
                              verdict=classify_failure(outcome, spectral_radius=rho), delay_samples=opts.delay_samples)
    s = outcome.summary()
    return SensitivityRow(label, opts.method, s.max_abs_error_rad, s.rms_error_rad, s.max_abs_voltage_V,
                          s.saturated_fraction, alternating_component(outcome.V_samples),
                          verdict=classify_run(outcome, spectral_radius=rho), delay_samples=opts.delay_samples)


def _reduce_point(study, i, outcomes, *, expected, drive_loop) -> tuple:
    """A point's rows, one per horizon (in the worker: a few numbers instead of the time series).

    ``expected[i]``: the options of the point's cases, per horizon; the point's study must
    give exactly those (the study keys of :func:`dfl.study.options.option_study_keys`), so
    that a cell is the run ``dataclasses.replace(options, **changes)`` describes.
    """
    base = study.simulation_options()
    rows, radii = [], {}
    for opts, outcome in zip(expected[i], outcomes):
        if dataclasses.replace(base, duration_s=opts.duration_s) != opts:
            raise RuntimeError(f"the study of point {i} simulates {base}, not the case's {opts}")
        rho = None
        if drive_loop and not opts.coulomb:   # no linearization of the friction's sign at rest
            pose = hold_pose(study, opts.duration_s)
            key = pose.tobytes()
            if key not in radii:
                radii[key] = _drive_loop_radius(study, pose)
            rho = radii[key]
        rows.append(_row("", opts, outcome, rho))
    return tuple(rows)


def _drive_loop_radius(study, pose) -> float:
    """Spectral radius of the study's drive loop at ``pose`` for its design, delay and velocity source: on its
    simulated plant (with the model error of ``[simulation.mismatch]``), the law cancelling with its model."""
    from ..design.drive_loop import analyze_drive_loop

    opts = study.simulation_options()
    plant, model = study.simulation_plants(opts)
    a = analyze_drive_loop(study.controller(), plant, pose, delay_samples=opts.delay_samples,
                           velocity=opts.velocity, controller_plant=model)
    return float(a.max_pole_magnitude)


def _same_run(a, b) -> bool:
    """Whether two cases' options differ in the duration only (one run gives both)."""
    return dataclasses.replace(a, duration_s=b.duration_s) == b


def _expected_cost(group) -> float:
    """Relative cost of a group's run, to start the slow ones first (friction makes the integrator stiff)."""
    return max(o.duration_s for _, _, o in group) * (20.0 if group[0][2].coulomb else 1.0)


def _case_rows(groups, n: int, point_rows) -> tuple:
    rows: list = [None] * n
    for group, prow in zip(groups, point_rows):
        for (i, label, _), row in zip(group, prow):
            rows[i] = dataclasses.replace(row, label=label)
    return tuple(rows)


def _workers(processes) -> int | None:
    """The engine's ``workers`` of a ``processes`` argument (1: this process; None: every core)."""
    if processes is not None and (isinstance(processes, bool) or not isinstance(processes, int) or processes < 1):
        raise ValueError(f"processes must be an integer >= 1 (or None for every core), got {processes!r}")
    return 0 if processes == 1 else processes


def start_sensitivity_runs(study, cases=None, *, duration: float | None = None, drive_loop: bool = True,
                           workers: int | None = 0) -> Pending:
    """Start :func:`sensitivity_runs` and return at once; ``.result(progress)`` gives its rows.

    ``workers``: forked worker processes (0, the default: the runs are made in this
    process when the rows are asked for; None: one per core); the other arguments are
    :func:`sensitivity_runs`'.

    Each group of cases that differ in the duration only is one grid point of the sweep
    engine (:mod:`dfl.sweep.points`): the study's keys of the cases' options
    (:func:`dfl.study.options.option_study_keys`), one run to the longest duration.
    """
    # what the workers run, imported before they are forked (each would import scipy.signal again)
    from ..design.drive_loop import analyze_drive_loop  # noqa: F401
    from ..simulate.verdict import classify_run  # noqa: F401
    from ..study.options import option_study_keys
    from ..sweep.points import Pending, points_context, start_points

    nominal = study.simulation_options()
    base = nominal if duration is None else dataclasses.replace(nominal, duration_s=float(duration))
    cases = default_cases(study.n, coulomb=study.has_coulomb_friction) if cases is None else tuple(cases)
    groups: list = []
    for i, case in enumerate(cases):
        task = (i, case.label, _options(study, base, case.changes))
        group = next((g for g in groups if _same_run(g[0][2], task[2])), None)
        if group is None:
            groups.append([task])
        else:
            group.append(task)
    fields = [f.name for f in dataclasses.fields(nominal) if f.name != "duration_s"]
    points = [option_study_keys({f: getattr(g[0][2], f) for f in fields
                                 if getattr(g[0][2], f) != getattr(nominal, f)}) for g in groups]
    expected = tuple(tuple(o for _, _, o in g) for g in groups)
    # a row reads q (the error), V and the status (_row), not qdd: the runs skip its evaluation
    # at the dense output's points (the same q, V and status to the last bit)
    ctx = points_context(study, points, [[o.duration_s for o in e] for e in expected], record_acceleration=False)
    reduce = functools.partial(_reduce_point, expected=expected, drive_loop=drive_loop)
    job = start_points(ctx, reduce, workers=workers, cost=lambda k: _expected_cost(groups[k]))
    return Pending(job, functools.partial(_case_rows, groups, len(cases)))


def sensitivity_runs(study, cases=None, *, duration: float | None = None, progress=None, gains=None,
                     drive_loop: bool = True, processes: int | None = 1) -> tuple:
    """Run each case's digital loop and collect its metrics and verdict.

    Parameters
    ----------
    study : dfl.study.Study
    cases : sequence of SensitivityCase, optional
        Default :func:`default_cases`.
    duration : float, optional
        Simulated time, s (default the study's).
    progress : callable(fraction), optional
    gains : OuterLoopGains, optional
        Not used (each case's study computes the study's gains); kept so that calls that
        passed the study's gains keep working.
    drive_loop : bool
        Give the verdict the drive-loop spectral radius of cases without Coulomb friction
        in the plant (default True; see the module docstring).
    processes : int or None
        Worker processes (forked, so the compiled kernels are not compiled again); 1
        (default) runs in this process, None uses every core. The rows are the same
        either way, in the order of ``cases``. Cases that differ in the duration only
        share one run (:meth:`dfl.study.Study.simulate_digital_horizons`). Each run is a
        grid point of the sweep engine (:func:`start_sensitivity_runs`): the run ``dfl
        simulate`` makes with the case's options.

    Returns
    -------
    tuple of SensitivityRow
    """
    del gains
    return start_sensitivity_runs(study, cases, duration=duration, drive_loop=drive_loop,
                                  workers=_workers(processes)).result(progress)
