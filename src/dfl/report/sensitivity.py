"""Every perturbation on every design: delay, quantization, model error and friction.

The paper's Tustin loop is unstable on the electrically driven arm, so a
perturbation run on it alone mixes two effects: the perturbation's and the design's
own growing mode. :func:`sensitivity_table` runs each perturbation on every designed
discretization (Tustin, prewarped Tustin, backward difference, filtered PD), with and
without the one-sample computation delay, at the paper's horizon and over a long
one, and gives each cell the run's verdict (:mod:`dfl.simulate.verdict`).
:func:`sensitivity_findings` then says, from the numbers, which effects belong to
the perturbation and which to the design.

Rows (:func:`default_perturbations`):

* nominal,
* one-sample computation delay (delay 1 only),
* encoder quantization with the sampled velocity, and with the backward-difference
  velocity estimate,
* true masses +20 % with a 1 kg payload (model error),
* motor constants off by 10 % (true ``km`` -10 %, ``kb`` +10 %, ``R`` +10 %: every one
  in the direction that weakens the drive),
* Coulomb friction of the motors in the plant (when the motor table has it),
* everything at once (all of the above but the delay; its delay-1 column is
  everything).

A cell's spectral radius, used by the verdict, is the drive-loop analysis
(:func:`dfl.design.drive_loop.analyze_drive_loop`) of the cell's simulated plant at the
hold pose (with its model error: the law cancels with the nominal model), with the
cell's design, delay and velocity source. The rows with Coulomb friction in the plant
get none (the friction's sign function has no linearization at rest) and are judged on
their time series alone.

:func:`sensitivity_runs` is the building block (:mod:`dfl.report.sensitivity_runs`, its
names importable from here too): one row of metrics per :class:`SensitivityCase` (any
change of :class:`dfl.study.SimulationOptions`), each run a grid point of the sweep engine
(:mod:`dfl.sweep.points`). :func:`start_sensitivity_table` returns while the runs go on.
"""

from __future__ import annotations

import dataclasses
import functools
import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

# the building block (cases, runs, rows) lives in sensitivity_runs; its names are this module's too
from .sensitivity_runs import (DEFAULT_ENCODER_COUNTS, SensitivityCase, SensitivityRow, _options,  # noqa: F401
                               _workers, default_cases, sensitivity_runs, start_sensitivity_runs)

if TYPE_CHECKING:
    from ..sweep.points import Pending

__all__ = ["SensitivityCase", "SensitivityRow", "Perturbation", "SensitivityCell", "SensitivityTable",
           "default_cases", "default_perturbations", "sensitivity_runs", "sensitivity_table",
           "start_sensitivity_runs", "start_sensitivity_table",
           "sensitivity_findings", "format_sensitivity_table", "DEFAULT_LONG_DURATION_S",
           "DEFAULT_ENCODER_COUNTS"]

#: Long horizon of the table, s (``dfl reproduce --long-duration``).
DEFAULT_LONG_DURATION_S = 10.0
#: The paper's tracking specification, rad.
TRACKING_SPEC_RAD = 0.008


# ----------------------------------------------------------------------------- the full table
@dataclass(frozen=True)
class Perturbation:
    """One row of the table.

    Attributes
    ----------
    key : str
        Short name (``"nominal"``, ``"delay"``, ``"encoder_sampled"`` ...), used in ``summary.json``.
    label : str
        What changes, in words.
    changes : dict
        Fields of :class:`dfl.study.SimulationOptions` to replace (not the method).
    delays : tuple of int
        Computation delays (samples) of its columns.
    """

    key: str
    label: str
    changes: dict
    delays: tuple = (0, 1)


def default_perturbations(n: int, counts: float = DEFAULT_ENCODER_COUNTS, *, coulomb: bool = True) -> tuple:
    """The rows of the table for an ``n``-joint arm (see the module docstring).

    ``coulomb=False`` (a motor table without Coulomb friction, ``Study.has_coulomb_friction``):
    no friction row, and the everything row is all the others.
    """
    enc = {"encoder_counts": tuple([counts] * n)}
    heavy = {"mass_scale": tuple([1.2] * n), "payload_kg": 1.0}
    motors = {"motor_scale": (("km", tuple([0.9] * n)), ("kb", tuple([1.1] * n)), ("R", tuple([1.1] * n)))}
    everything = {**enc, "velocity": "backward_difference", **heavy, **motors, "coulomb": coulomb}
    rows = (
        Perturbation("nominal", "nominal (no perturbation)", {}),
        Perturbation("delay", "one-sample computation delay", {}, delays=(1,)),
        Perturbation("encoder_sampled", f"encoder {counts:g} counts/rev, sampled velocity",
                     {**enc, "velocity": "sampled"}),
        Perturbation("encoder_backward_difference", f"encoder {counts:g} counts/rev, backward-difference velocity",
                     {**enc, "velocity": "backward_difference"}),
        Perturbation("model_error", "true masses +20 %, 1 kg payload", heavy),
        Perturbation("motor_constants", "motor constants 10 % off (km -10 %, kb +10 %, R +10 %)", motors),
        Perturbation("coulomb", "motor Coulomb friction in the plant", {"coulomb": True}),
        Perturbation("everything", "everything at once (the delay column: with the delay too)", everything),
    )
    return rows if coulomb else tuple(p for p in rows if p.key != "coulomb")


@dataclass(frozen=True)
class SensitivityCell:
    """One perturbation on one design with one delay, at both horizons.

    Metrics are the worst joint's (``max`` over joints); ``None`` where the run diverged.

    Attributes
    ----------
    perturbation : str
        :attr:`Perturbation.key`.
    label : str
        :attr:`Perturbation.label`.
    design : str
        Discretization method.
    delay_samples : int
    max_abs_error_rad, max_abs_error_long_rad : float or None
        ``max |e|`` over the paper's horizon and over the long one, rad.
    saturated_fraction, saturated_fraction_long : float or None
        Fraction of samples whose command saturated (worst joint).
    max_abs_voltage_V : float or None
        Over the paper's horizon, V.
    verdict, verdict_long : str
        Run verdicts (:data:`dfl.simulate.verdict.VERDICTS`).
    reason, reason_long : str
        The verdicts' one-sentence evidence.
    growth_factor_per_sample : float or None
        From the long run's verdict.
    spectral_radius : float or None
        Drive-loop spectral radius given to the verdict (None for rows with model error).
    """

    perturbation: str
    label: str
    design: str
    delay_samples: int
    max_abs_error_rad: float | None
    max_abs_error_long_rad: float | None
    saturated_fraction: float | None
    saturated_fraction_long: float | None
    max_abs_voltage_V: float | None
    verdict: str
    verdict_long: str
    reason: str
    reason_long: str
    growth_factor_per_sample: float | None
    spectral_radius: float | None

    def to_dict(self) -> dict:
        """The ``summary.json`` row (units in the key names)."""
        return {k: (None if isinstance(v, float) and not math.isfinite(v) else v)
                for k, v in dataclasses.asdict(self).items()}


@dataclass(frozen=True)
class SensitivityTable:
    """Perturbations x designs x delays at the paper's horizon and the long one.

    Attributes
    ----------
    cells : tuple of SensitivityCell
        Row-major: perturbation, then design, then delay.
    perturbations : tuple of Perturbation
    designs : tuple of str
    duration_s, long_duration_s : float
        The two horizons, s.
    findings : tuple of str
        :func:`sensitivity_findings`.
    """

    cells: tuple
    perturbations: tuple
    designs: tuple
    duration_s: float
    long_duration_s: float
    findings: tuple = ()

    def cell(self, perturbation: str, design: str, delay_samples: int) -> SensitivityCell:
        """The cell of one perturbation key, design and delay (KeyError if the table has none)."""
        for c in self.cells:
            if (c.perturbation, c.design, c.delay_samples) == (perturbation, design, delay_samples):
                return c
        raise KeyError(f"no cell ({perturbation!r}, {design!r}, delay {delay_samples})")

    def to_list(self) -> list:
        """``summary.json["sensitivity"]``: one dict per cell."""
        return [c.to_dict() for c in self.cells]


def _worst(a) -> float | None:
    return None if a is None else float(np.max(a))


def sensitivity_table(study, *, duration: float | None = None, long_duration: float = DEFAULT_LONG_DURATION_S,
                      perturbations=None, designs=None, progress=None,
                      processes: int | None = None) -> SensitivityTable:
    """Run every perturbation on every design, with and without the delay, at both horizons.

    Parameters
    ----------
    study : dfl.study.Study
    duration : float, optional
        The paper's horizon, s (default the study's ``simulation.duration_s``).
    long_duration : float
        The long horizon, s (default 10 s); must exceed ``duration``.
    perturbations : sequence of Perturbation, optional
        Default :func:`default_perturbations` (without the friction row when the study's motor
        table has no Coulomb friction).
    designs : sequence of str, optional
        Discretization methods (default the study's ``design.methods``).
    progress : callable(fraction), optional
    processes : int or None
        Worker processes (default every core; 1 runs serially here), see :func:`sensitivity_runs`.

    Returns
    -------
    SensitivityTable
    """
    return start_sensitivity_table(study, duration=duration, long_duration=long_duration,
                                   perturbations=perturbations, designs=designs,
                                   workers=_workers(processes)).result(progress)


def _table(keys, perturbations, designs, duration, long_duration, rows) -> SensitivityTable:
    short, long = rows[:len(keys)], rows[len(keys):]
    cells = []
    for (p, m, d), s, lg in zip(keys, short, long):
        gf = lg.verdict.growth_factor_per_sample
        cells.append(SensitivityCell(
            perturbation=p.key, label=p.label, design=m, delay_samples=d,
            max_abs_error_rad=_worst(s.max_abs_error_rad), max_abs_error_long_rad=_worst(lg.max_abs_error_rad),
            saturated_fraction=_worst(s.saturated_fraction), saturated_fraction_long=_worst(lg.saturated_fraction),
            max_abs_voltage_V=_worst(s.max_abs_voltage_V), verdict=s.verdict.verdict,
            verdict_long=lg.verdict.verdict, reason=s.verdict.reason, reason_long=lg.verdict.reason,
            growth_factor_per_sample=None if not math.isfinite(gf) else float(gf),
            spectral_radius=lg.verdict.spectral_radius))
    table = SensitivityTable(tuple(cells), perturbations, designs, duration, long_duration)
    return dataclasses.replace(table, findings=tuple(sensitivity_findings(table)))


def start_sensitivity_table(study, *, duration: float | None = None,
                            long_duration: float = DEFAULT_LONG_DURATION_S, perturbations=None, designs=None,
                            workers: int | None = None) -> Pending:
    """Start :func:`sensitivity_table` and return at once.

    ``workers``: forked worker processes (None, the default: one per core; 0: the runs are
    made in this process when the table is asked for); the other arguments are
    :func:`sensitivity_table`'s.

    The table's runs go on in the worker processes while the caller does other work
    (``dfl reproduce`` draws its figures); ``.result(progress)`` waits for them and gives
    the :class:`SensitivityTable`. Every cell is a grid point of the sweep engine
    (:func:`start_sensitivity_runs`).
    """
    from ..sweep.points import Pending

    base = study.simulation_options()
    duration = base.duration_s if duration is None else float(duration)
    long_duration = float(long_duration)
    if not long_duration > duration:
        raise ValueError(f"long_duration must be > the paper's horizon {duration:g} s, got {long_duration:g} s")
    perturbations = (default_perturbations(study.n, coulomb=study.has_coulomb_friction) if perturbations is None
                     else tuple(perturbations))
    designs = tuple(study.design_spec().methods) if designs is None else tuple(designs)
    keys = [(p, m, d) for p in perturbations for m in designs for d in p.delays]
    cases = [SensitivityCase(f"{p.label}; {m}; delay {d}; {T:g} s",
                             {**p.changes, "method": m, "delay_samples": d, "duration_s": T})
             for T in (duration, long_duration) for p, m, d in keys]
    return Pending(start_sensitivity_runs(study, cases, workers=workers),
                   functools.partial(_table, keys, perturbations, designs, duration, long_duration))


def _mrad(x) -> str:
    return "diverged" if x is None else f"{1e3 * x:.3g} mrad"


#: Nominal-run verdicts that show a design unstable without any perturbation.
_NOT_STABLE = frozenset({"growing", "saturating", "diverged"})


def sensitivity_findings(table: SensitivityTable) -> list[str]:
    """What the numbers say: the designs' own instability apart from the perturbations' effects.

    A design is *stable* here when its nominal cell (delay 0) is ``converged`` at both
    horizons, *unstable* when it is ``growing``, ``saturating`` or ``diverged`` at either, and
    *not settled* otherwise (``bounded``: neither). For each perturbation, the effect on the
    stable designs is the increase of ``max |e|`` over the nominal cell with the same design
    and delay (the delay row is compared with the nominal delay-0 cell); a cell whose verdict
    is not ``converged`` on a stable design is the perturbation's doing, one on an unstable
    design is not evidence about the perturbation. The worst stable-design cell is the worst
    that ran to the end; the diverged ones are named with it.
    """
    out = []
    designs = table.designs
    nominal = {(c.design, c.delay_samples): c for c in table.cells if c.perturbation == "nominal"}
    stable = [m for m in designs if (m, 0) in nominal and nominal[(m, 0)].verdict == "converged"
              and nominal[(m, 0)].verdict_long == "converged"]
    judged = [m for m in designs if m not in stable and (m, 0) in nominal]
    # a nominal run that grows, saturates or diverges shows an unstable design; one that is only
    # bounded (not settled within a horizon) shows nothing either way and is not called unstable
    unstable = [m for m in judged if {nominal[(m, 0)].verdict, nominal[(m, 0)].verdict_long} & _NOT_STABLE]
    for m in judged:
        c = nominal[(m, 0)]
        horizons = (f"its nominal run is {c.verdict} at {table.duration_s:g} s and {c.verdict_long} at "
                    f"{table.long_duration_s:g} s")
        if m in unstable:
            out.append(f"{m} is not stable even without a perturbation: {horizons}; its cells measure that "
                       f"instability as much as the perturbation.")
        else:
            out.append(f"{m} has not settled without a perturbation: {horizons} (not converged at both); its "
                       f"cells are not used to attribute effects to the perturbations.")
    if not stable:
        out.append("No design is converged in the nominal row: no effect below can be attributed to a "
                   "perturbation alone.")
        return out
    out.append("Stable designs (nominal run converged at both horizons): " + ", ".join(stable) + ".")
    for p in table.perturbations:
        if p.key == "nominal":
            continue
        increases, flipped = [], []
        for m in stable:
            for d in p.delays:
                c = table.cell(p.key, m, d)
                ref = nominal.get((m, 0 if p.key == "delay" else d))
                if ref is None:
                    continue
                for e, e0 in ((c.max_abs_error_rad, ref.max_abs_error_rad),
                              (c.max_abs_error_long_rad, ref.max_abs_error_long_rad)):
                    if e is not None and e0 is not None:
                        increases.append(e - e0)
                if c.verdict != "converged" or c.verdict_long != "converged":
                    flipped.append(f"{m} delay {d}: {c.verdict} / {c.verdict_long}")
        if increases:
            text = f"On the stable designs, {p.label} adds at most {_mrad(max(increases))} to max |e|"
        else:
            text = f"On the stable designs, {p.label}: every run diverged"
        text += (" and leaves every run converged." if not flipped else
                 "; not converged (paper horizon / long): " + "; ".join(flipped) + ".")
        out.append(text)
    for m in unstable:
        pairs = []
        for p in table.perturbations:
            if p.key in ("nominal", "delay") or 0 not in p.delays:
                continue
            c = table.cell(p.key, m, 0)
            errors = [table.cell(p.key, s_, 0).max_abs_error_rad for s_ in stable]
            best = [b for b in errors if b is not None]
            if c.max_abs_error_rad is not None and best:
                pairs.append((c.max_abs_error_rad / max(min(best), 1e-300), p.label, c, min(best)))
        if pairs:
            ratio, label, c, b = max(pairs, key=lambda x: x[0])
            cited = (f"'{label}': {_mrad(c.max_abs_error_rad)}, {c.verdict}, against {_mrad(b)} on the stable "
                     f"designs")
            if ratio > 1.0:
                out.append(f"On {m} (delay 0) the same perturbations look {ratio:.3g} times worse at most "
                           f"({cited}): that excess is {m}'s own instability, not the perturbation's.")
            else:
                out.append(f"On {m} (delay 0) the same perturbations look no worse than on the stable designs "
                           f"(at most {ratio:.3g} times, {cited}).")
    worst = [c for c in table.cells if c.design in stable and c.max_abs_error_rad is not None]
    lost = [c for c in table.cells if c.design in stable and c.max_abs_error_rad is None]
    if worst:
        w = max(worst, key=lambda c: c.max_abs_error_rad)
        verdict = "within" if w.max_abs_error_rad <= TRACKING_SPEC_RAD else "beyond"
        head = "The worst stable-design cell"
        if lost:   # a diverged cell has no max |e|: say so rather than let "the worst" pass over it
            head += (" that ran to the end (diverged: "
                     + "; ".join(f"{c.design} delay {c.delay_samples} under '{c.label}'" for c in lost) + ")")
        out.append(f"{head} is {w.design} with delay {w.delay_samples} under '{w.label}': "
                   f"{_mrad(w.max_abs_error_rad)} over {table.duration_s:g} s, {verdict} the paper's "
                   f"{1e3 * TRACKING_SPEC_RAD:g} mrad.")
    return out


def _cell_text(err, sat, verdict) -> str:
    if err is None:
        return "diverged"
    return f"{1e3 * err:.3g} mrad, {100 * sat:.0f} % sat, {verdict}"


def format_sensitivity_table(table) -> str:
    """Markdown: one line per perturbation x design, delay 0 and 1 side by side, then the findings.

    Also accepts a sequence of :class:`SensitivityRow` (the rows of :func:`sensitivity_runs`),
    printed one line per case.
    """
    if not isinstance(table, SensitivityTable):
        lines = ["| case | max abs error (rad) | rms error (rad) | max abs V (V) | saturated samples | "
                 "alternating V (V) | verdict |", "|---|---|---|---|---|---|---|"]
        for r in table:
            verdict = "" if r.verdict is None else r.verdict.verdict
            if r.diverged:
                lines.append(f"| {r.label} | diverged: {r.diverged} | | | | | {verdict} |")
                continue
            lines.append(f"| {r.label} | {np.max(r.max_abs_error_rad):.3g} | {np.max(r.rms_error_rad):.3g} | "
                         f"{np.max(r.max_abs_voltage_V):.3g} | {np.max(r.saturated_fraction):.1%} | "
                         f"{np.max(r.alternating_voltage_V):.3g} | {verdict} |")
        return "\n".join(lines)
    delays = sorted({d for p in table.perturbations for d in p.delays})
    T, TL = f"{table.duration_s:g} s", f"{table.long_duration_s:g} s"
    head = ["perturbation", "design"]
    for d in delays:
        head += [f"delay {d}: {T}", f"delay {d}: {TL}"]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for p in table.perturbations:
        for m in table.designs:
            row = [p.label, m]
            for d in delays:
                if d not in p.delays:
                    row += ["—", "—"]
                    continue
                c = table.cell(p.key, m, d)
                row += [_cell_text(c.max_abs_error_rad, c.saturated_fraction, c.verdict),
                        _cell_text(c.max_abs_error_long_rad, c.saturated_fraction_long, c.verdict_long)]
            lines.append("| " + " | ".join(row) + " |")
    text = "\n".join(lines)
    if table.findings:
        text += "\n\n" + "\n".join(f"- {f}" for f in table.findings)
    return text
