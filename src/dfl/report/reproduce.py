"""``dfl reproduce``: the paper's design, runs, figures and claims, end to end.

:func:`reproduce` runs the design of a study (default: the built-in PUMA 560),
the continuous loop and the digital loop with the Tustin and the prewarped
Tustin compensators, at the paper's horizon and again over a long one (default
10 s: runs ``continuous_long``, ``digital_tustin_long``, ``digital_prewarp_long``),
and writes into one directory, atomically (a failed run leaves no half-written
directory, and no file ``dfl`` did not write is ever removed, see :mod:`dfl._io`):

* ``summary.json`` -- design numbers, per-run, per-joint metrics and the claims;
* ``timeseries_<run>.csv`` -- one per run;
* ``fig03_desired_trajectory.png`` ... ``fig13_z_plane.png`` -- the paper's figures,
  ``fig14_long_horizon.png`` -- voltages and errors over the long horizon;
* ``report.md`` -- each claim of the paper with its value, ours and a verdict at the
  paper's horizon and over the long one, then what the paper does not report;
* ``report.html`` -- the same in one self-contained page (:mod:`dfl.report.html`).
"""

from __future__ import annotations

import json
import subprocess
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .._io import atomic_directory, check_output_dir, write_text_atomic
from .._validation import check_horizons
from . import figures as simfig
from .claims import evaluate_claims, format_report
from .captions import inductance_caption
from .html import REPORT_HTML, report_metadata, write_report_html
from .reproduce_figures import _FORKED_FIGURES, _write_figures, _write_forked_part
# defined in scenario (the captions and the page use them too), importable from here as before
from .scenario import FIGURE_FILES, LONG_RUN_NAMES, PAPER_RUN_NAMES, RUN_NAMES, hold_pose

__all__ = ["RUN_NAMES", "PAPER_RUN_NAMES", "LONG_RUN_NAMES", "LONG_DURATION_S", "FIGURE_FILES", "ReproduceResult",
           "reproduce", "run_paper_scenario", "check_horizons", "hold_pose", "write_run",
           "start_digital_precompile"]

#: Default long horizon, s: five times the paper's 2 s.
LONG_DURATION_S = 10.0


@dataclass(frozen=True)
class ReproduceResult:
    """What :func:`reproduce` computed and where it wrote it.

    Attributes
    ----------
    out_dir : Path or None
        The output directory (None when nothing was written).
    design : dfl.design.DesignResult
    runs : dict
        Run name -> :class:`dfl.simulate.results.SimulationResult`.
    claims : tuple of Claim
        The paper's claims, our values and verdicts.
    files : tuple of str
        Files written, relative to ``out_dir``.
    timings_s : dict
        Wall-clock seconds per stage: the design, each run, ``figures_and_report`` (the CSV
        files and figures), ``inductance``, ``sensitivity`` (from the start of the
        perturbation table's runs to their collection: they run in worker processes while
        this one does the stages after the paper's runs) and ``sensitivity_wait`` (how long
        this process waited for them at the end).
    drive : tuple of DriveLoopAnalysis
        The loop on the electrically driven arm at the hold pose, per method and delay.
    sensitivity : SensitivityTable or None
        Every perturbation (delay, quantization, model error, friction) on every design, at
        both horizons (:mod:`dfl.report.sensitivity`); None for the reference backend.
    verdicts : dict
        Run name -> :class:`dfl.simulate.verdict.RunVerdict`.
    """

    out_dir: Path | None
    design: object
    runs: dict
    claims: tuple
    files: tuple = ()
    timings_s: dict = field(default_factory=dict)
    drive: tuple = ()
    sensitivity: object = None
    verdicts: dict = field(default_factory=dict)

    def summary_dict(self) -> dict:
        """The content of ``summary.json``."""
        return _summary_dict(self.design, self.runs, self.claims, self.timings_s, self.drive, self.sensitivity,
                             self.verdicts)


def run_verdict(result, plant, *, controller=None, trajectory=None, velocity: str = "sampled",
                failure=None, controller_plant=None):
    """The :class:`dfl.simulate.verdict.RunVerdict` of a run, with the drive-loop evidence for a digital run.

    For a digital run (given its ``controller`` and ``trajectory``) the spectral radius is
    that of :func:`dfl.design.drive_loop.analyze_drive_loop` on ``plant`` at the hold pose
    (the trajectory's desired position at the run's last time), with the run's delay and
    velocity source, the law cancelling with ``controller_plant``.

    Parameters
    ----------
    result : SimulationResult
    plant : dfl.models.plant.Plant
        The simulated plant.
    controller : DiscreteController, optional
    trajectory : Trajectory, optional
    velocity : {"sampled", "backward_difference"}
    failure : SimulationDiverged, optional
        The exception of a run that diverged (then the verdict is ``diverged``).
    controller_plant : dfl.models.plant.Plant, optional
        The model the run's law used (default ``plant``: the law knows the plant).

    Returns
    -------
    RunVerdict
    """
    from ..simulate.verdict import classify_failure, classify_run

    rho = None
    if controller is not None and trajectory is not None and result is not None and result.kind == "digital":
        from ..design.drive_loop import analyze_drive_loop

        pose = trajectory.evaluate(np.array([float(result.t[-1])]))[0][0]
        try:
            rho = float(analyze_drive_loop(controller, plant, pose, delay_samples=result.delay_samples,
                                           velocity=velocity, controller_plant=controller_plant).max_pole_magnitude)
        except np.linalg.LinAlgError:   # a singular linearization: the time series alone decides
            rho = None
        if rho is not None and not np.isfinite(rho):
            rho = None
    if failure is not None:
        return classify_failure(failure, spectral_radius=rho)
    return classify_run(result, spectral_radius=rho)


def _digital_kernel_cached() -> bool:
    """Whether numba's on-disk cache already holds the digital loop (then no second process is worth it)."""
    from ..simulate.engine import kernels_cached

    return kernels_cached(continuous=False, inductance=False)


def start_digital_precompile(study_source):
    """Compile the digital loop's numba kernels in a second process while this one runs the continuous loop.

    On a cold numba cache each loop compiles for 10-20 s; two cores compile both at
    once. The child runs one sample of the same study (so the same specializations)
    and leaves the compiled code in numba's on-disk cache. Nothing is started when
    the cache is already warm or the study exists only in memory.

    Parameters
    ----------
    study_source : str or Path
        The study file.

    Returns
    -------
    subprocess.Popen or None
        Pass it to :func:`reproduce` (``precompile=``), which waits for it.
    """
    source = Path(study_source)
    if not source.is_file() or _digital_kernel_cached():
        return None
    # the child compiles the plant's right-hand side and the digital integrator first, then the
    # rest of the digital loop, sharing the RNEA/CRBA half with this process through numba's
    # cache (dfl.simulate._precompile; a two-line handshake over its pipes)
    code = ("import sys; from dfl.study import load_study; from dfl.simulate._precompile import digital_child_main; "
            "digital_child_main(load_study(sys.argv[1]))")
    try:
        return subprocess.Popen([sys.executable, "-c", code, str(source)], stdin=subprocess.PIPE,
                                stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True)
    except OSError:
        return None


def _stage(progress, text: str, fraction: float) -> None:
    if progress is not None:
        progress(text, fraction)


def run_paper_scenario(study=None, *, duration: float | None = None, backend: str = "compiled",
                       progress=None, precompile="auto", long_duration: float | None = LONG_DURATION_S,
                       check_joint_limits: bool | None = None, on_digital_ready=None, while_compiling=None):
    """Design and the runs of the paper (at its horizon and over a long one), without writing anything.

    Parameters
    ----------
    study : dfl.study.Study, optional
        Default: the built-in PUMA 560 study.
    duration : float, optional
        Simulated time, s (default: the study's ``simulation.duration_s``).
    backend : {"compiled", "reference"}
        Simulation engine (see :func:`dfl.simulate.simulate_digital`).
    progress : callable(stage: str, fraction: float), optional
    precompile : "auto", subprocess.Popen or None
        A child from :func:`start_digital_precompile` to wait for before the digital
        runs; "auto" starts one here (compiled backend only); None: none.
    long_duration : float or None
        The long horizon, s (> ``duration``; default :data:`LONG_DURATION_S`): the runs of
        :data:`LONG_RUN_NAMES`. None: none.
    check_joint_limits : bool, optional
        Refuse a trajectory outside the joint limits; default: the study's
        ``trajectory.check_limits``.
    on_digital_ready : callable(), optional
        Called once, after the first digital run, when this process holds the digital loop's
        compiled kernels (a process forked then inherits them: :func:`reproduce` starts the
        perturbation table's workers there). Without a precompiling child the digital runs
        come first, so that this happens early; with one the continuous runs come first (they
        do not need the child's kernels). The runs are the same in any order.
    while_compiling : callable(), optional
        Called once, before the first digital run, if the precompiling child is still
        compiling then: what this process can compile meanwhile (:func:`reproduce` compiles
        the inductance section's kernels there).

    Returns
    -------
    design : DesignResult
    runs : dict of SimulationResult
        :data:`PAPER_RUN_NAMES` and (with ``long_duration``) :data:`LONG_RUN_NAMES`. A long
        run that diverges is replaced by its partial result, marked with
        ``metadata["diverged"]`` (the message).
    timings_s : dict
    """
    from ..design import run_design
    from ..simulate import simulate_continuous, simulate_digital
    from ..study import builtin_study_path, load_study

    if study is None:
        study = load_study(builtin_study_path("puma560"))
    opts = study.simulation_options()
    duration, long_duration = check_horizons(duration, long_duration, opts.duration_s)
    if check_joint_limits is None:
        check_joint_limits = study.check_joint_limits
    spec = study.design_spec()
    missing = tuple(m for m in ("tustin", "prewarp") if m not in spec.methods)
    if missing:  # the paper's two digital runs need both, whatever else the study analyses
        import dataclasses
        spec = dataclasses.replace(spec, methods=tuple(spec.methods) + missing)
    timings = {}
    t0 = time.perf_counter()
    _stage(progress, "design", 0.0)
    design = run_design(spec)
    timings["design"] = time.perf_counter() - t0
    plant, model = study.simulation_plants()
    trajectory = study.trajectory()
    gains = design.gains
    runs = {}
    steps = [("continuous", None, duration), ("digital_tustin", "tustin", duration),
             ("digital_prewarp", "prewarp", duration)]
    if long_duration is not None:
        steps += [("continuous_long", None, long_duration), ("digital_tustin_long", "tustin", long_duration),
                  ("digital_prewarp_long", "prewarp", long_duration)]
    total = (len(steps) + 1) / 0.8   # the simulations take the progress from 0 to 0.8
    if isinstance(precompile, str):
        precompile = start_digital_precompile(study.source) if backend == "compiled" else None
    from ..simulate import SimulationDiverged

    if precompile is not None:
        from ..simulate._precompile import parent_handshake

        try:
            parent_handshake(precompile, study)
        except Exception:  # only an optimization: the loops compile what they do not find
            pass
    # nothing to wait for: the digital runs first (see on_digital_ready); else the continuous ones
    steps.sort(key=lambda step: (step[1] is None) == (precompile is None))
    for i, (name, method, T) in enumerate(steps):
        if method is not None and precompile is not None:
            if while_compiling is not None and precompile.poll() is None:
                try:
                    while_compiling()
                except Exception:  # only an optimization: the kernels compile where they are needed
                    pass
            try:
                precompile.wait(timeout=300)
            except subprocess.TimeoutExpired:
                precompile.kill()
                precompile.wait()
            for pipe in (precompile.stdin, precompile.stdout):
                if pipe is not None:
                    try:
                        pipe.close()
                    except OSError:
                        pass
            precompile = None
        t0 = time.perf_counter()

        def sub(fraction, _i=i, _name=name):
            _stage(progress, f"simulate {_name}", (1 + _i + fraction) / total)

        _stage(progress, f"simulate {name}", (1 + i) / total)
        try:
            if method is None:
                runs[name] = simulate_continuous(plant, gains, trajectory, T, controller_plant=model,
                                                 backend=backend, progress=sub, check_joint_limits=check_joint_limits,
                                                 **opts.continuous_kwargs())
            else:
                runs[name] = simulate_digital(plant, design.controllers[method], gains, trajectory, T,
                                              controller_plant=model, output="dense", backend=backend,
                                              progress=sub, check_joint_limits=check_joint_limits,
                                              **opts.digital_kwargs())
        except SimulationDiverged as exc:
            if not name.endswith("_long") or exc.partial_result is None:
                raise
            import dataclasses
            part = exc.partial_result
            runs[name] = dataclasses.replace(part, metadata={**part.metadata, "diverged": str(exc),
                                                             "diverged_at_s": exc.time, "failure": exc})
        timings[name] = time.perf_counter() - t0
        if method is not None and on_digital_ready is not None:
            on_digital_ready()
            on_digital_ready = None
    order = [name for name in RUN_NAMES if name in runs]
    return design, {name: runs[name] for name in order}, {k: timings[k] for k in ["design", *order]}


def _jsonable(x):
    if isinstance(x, dict):
        return {str(k): _jsonable(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_jsonable(v) for v in x]
    if isinstance(x, np.ndarray):
        return _jsonable(x.tolist())
    if isinstance(x, (np.floating, float)):
        return float(x) if np.isfinite(x) else None
    if isinstance(x, (np.integer,)):
        return int(x)
    if isinstance(x, np.bool_):
        return bool(x)
    return x


def _summary_dict(design, runs, claims, timings, drive=(), sensitivity=None, verdicts=None) -> dict:
    verdicts = verdicts or {}
    return _jsonable({
        "sensitivity": sensitivity.to_list() if sensitivity else [],
        "units": {"angles": "rad", "time": "s", "voltage": "V", "torque": "N*m"},
        "design": {**design.to_dict(), "drive_stability": [a.to_dict() for a in drive]},
        "runs": {name: {**r.summary().to_dict(), "kind": r.kind, "Ts_s": r.Ts, "method": r.method,
                        "delay_samples": r.delay_samples, "duration_s": float(r.t[-1]),
                        **({"diverged": r.metadata["diverged"]} if "diverged" in r.metadata else {}),
                        **({"verdict": verdicts[name].verdict, "verdict_evidence": verdicts[name].to_dict()}
                           if name in verdicts else {})}
                 for name, r in runs.items()},
        "claims": [c.to_dict() for c in claims],
        "timings_s": timings,
    })


def reproduce(study=None, out_dir="out", *, duration: float | None = None, backend: str = "compiled",
              progress=None, precompile="auto", force: bool = False, command: str | None = None,
              long_duration: float | None = LONG_DURATION_S, check_joint_limits: bool | None = None,
              workers: int | None = None) -> ReproduceResult:
    """Reproduce the paper for a study and write every result into ``out_dir``.

    Parameters
    ----------
    study : dfl.study.Study, optional
        Default: the built-in PUMA 560 study.
    out_dir : str or Path
        Output directory. Refused before any work when it is a non-empty directory that
        ``dfl`` did not write (unless ``force``); on success the files ``dfl`` wrote there
        before are replaced, every other file is kept; untouched on failure.
    duration : float, optional
        Simulated time, s (default: the study's, 2.0 s for the PUMA 560).
    backend : {"compiled", "reference"}
    progress : callable(stage: str, fraction: float), optional
    precompile : "auto", subprocess.Popen or None
        See :func:`run_paper_scenario`.
    force : bool
        See :func:`dfl._io.check_output_dir`.
    command : str, optional
        The command recorded in the directory's manifest (:data:`dfl._io.MANIFEST`).
    long_duration : float or None
        The long horizon, s (default :data:`LONG_DURATION_S`): the long runs (see
        :func:`run_paper_scenario`) and the long horizon of the perturbation table. None: no
        long runs; the table, whose cells have a long-horizon verdict, then uses
        :data:`LONG_DURATION_S`.
    check_joint_limits : bool, optional
        Default: the study's ``trajectory.check_limits``.
    workers : int or None
        Worker processes of the perturbation table (forked; default one per core): its
        runs go on there while this process makes the other runs, the figures and the
        inductance section; one more forked process writes the CSV files and draws two of
        the figures while this one draws the others. 0: they run in this process, at the
        end. The table and the files are the same.

    Returns
    -------
    ReproduceResult
    """
    out_dir = check_output_dir(out_dir, force=force)
    if workers is not None and (isinstance(workers, bool) or not isinstance(workers, int) or workers < 0):
        raise ValueError(f"workers must be an integer >= 0 (or None for one per core), got {workers!r}")
    from ..study import builtin_study_path, load_study

    if study is None:
        study = load_study(builtin_study_path("puma560"))
    opts = study.simulation_options()
    T, _ = check_horizons(duration, long_duration, opts.duration_s)
    from .._validation import check_run_length

    check_run_length(T, study.sampling_period(), opts.delay_samples,
                     duration_name="--duration" if duration is not None else "simulation.duration_s",
                     Ts_name="design.Ts_s", delay_name="simulation.delay_samples")
    table: list = []    # [(the table's runs under way, when they started), the inductance section's runs]

    def start_table():
        from ..sweep.points import start_call
        from .inductance import inductance_study
        from .sensitivity import start_sensitivity_table

        # the table's 60 runs go on in worker processes (grid points of the sweep engine), and the
        # inductance section's runs in one more, forked once this process holds the digital loop's
        # kernels, while it makes the other runs and the figures; collected at the end
        table.append((start_sensitivity_table(study, duration=T, long_duration=LONG_DURATION_S
                                              if long_duration is None else long_duration, workers=workers),
                      time.perf_counter()))
        table.append(start_call(inductance_study, study, duration=duration, workers=0 if workers == 0 else 1))

    def compile_inductance():
        from .inductance import compile_kernels

        compile_kernels(study)

    try:
        design, runs, timings = run_paper_scenario(study, duration=duration, backend=backend, progress=progress,
                                                   precompile=precompile, long_duration=long_duration,
                                                   check_joint_limits=check_joint_limits,
                                                   on_digital_ready=start_table if backend == "compiled" else None,
                                                   while_compiling=compile_inductance)
        table_runs, t_table = table[0] if table else (None, time.perf_counter())
        result = _analyse_and_write(study, out_dir, design, runs, timings, table_runs, t_table, duration=duration,
                                    progress=progress, force=force, command=command,
                                    inductance_runs=table[1] if table else None, workers=workers)
    finally:
        for job in ([table[0][0], table[1]] if table else []):
            job.cancel()      # only does something when a job was not collected (an error)
    _stage(progress, "done", 1.0)
    return result


def _analyse_and_write(study, out_dir, design, runs, timings, table_runs, t_table, *, duration, progress, force,
                       command, inductance_runs=None, workers: int | None = None) -> ReproduceResult:
    """Everything of :func:`reproduce` after the paper's runs: verdicts, claims, figures, the inductance
    section (its data from ``inductance_runs`` when under way), the perturbation table (``table_runs``
    under way since ``t_table``), the files (the CSV files and :data:`_FORKED_FIGURES` from a forked process
    unless ``workers == 0``)."""
    from ..design import analyze_drive_loops

    drive = analyze_drive_loops(design, study.plant(), hold_pose(study, float(runs["continuous"].t[-1])),
                                velocity=study.simulation_options().velocity)
    plant_true, model = study.simulation_plants()
    velocity = study.simulation_options().velocity
    verdicts = {}
    for name, r in runs.items():
        method = r.method if r.kind == "digital" else None
        verdicts[name] = run_verdict(r, plant_true, controller=design.controllers.get(method) if method else None,
                                     trajectory=study.trajectory(), velocity=velocity,
                                     failure=r.metadata.get("failure"), controller_plant=model)
    claims = tuple(evaluate_claims(study, design, runs, drive, verdicts=verdicts))
    _stage(progress, "figures and report", 0.8)
    t0 = time.perf_counter()
    with atomic_directory(out_dir, force=force, command=command) as tmp:
        import matplotlib.figure  # noqa: F401  (imported once, before the fork: the forked process has it)

        from ..sweep.points import start_call

        # a forked process writes the time series and draws the costliest figures (``workers=0``: this
        # process, after the others) while this one draws the others
        forked = start_call(_write_forked_part, tmp, study, design, runs, drive, workers=0 if workers == 0 else 1)
        try:
            files = _write_figures(tmp, study, design, runs, drive, skip=_FORKED_FIGURES)
            files += forked.result()
        finally:
            forked.cancel()   # only does something when a figure failed here
        timings["figures_and_report"] = time.perf_counter() - t0
        from .inductance import FIGURE_FILE, add_to_report, inductance_section, insert_section
        t0 = time.perf_counter()
        section: dict = {}
        _, new_files = add_to_report(study, tmp, section, "", duration=duration,  # the inductance the paper neglects
                                     data=None if inductance_runs is None else inductance_runs.result())
        timings["inductance"] = time.perf_counter() - t0
        t_wait = time.perf_counter()
        sensitivity = None
        if table_runs is not None:
            sensitivity = table_runs.result(lambda f: _stage(progress, "delay, quantization, model error",
                                                             0.85 + 0.1 * f))
        timings["sensitivity"] = time.perf_counter() - t_table
        timings["sensitivity_wait"] = time.perf_counter() - t_wait
        summary = _summary_dict(design, runs, claims, timings, drive, sensitivity, verdicts)
        summary.update(report_metadata(study, design, runs, drive, figure_files=FIGURE_FILES,  # captions, params
                                       sensitivity=sensitivity, command=command))
        summary["inductance"] = section["inductance"]
        summary["figures"][FIGURE_FILE] = inductance_caption(summary["inductance"])
        report_text = insert_section(format_report(study, design, runs, claims, summary["figures"], drive, sensitivity,
                                                   verdicts), inductance_section(summary["inductance"]))
        summary, files = _jsonable(summary), files + new_files
        write_text_atomic(tmp / "summary.json", json.dumps(summary, indent=2, allow_nan=False))
        write_text_atomic(tmp / "report.md", report_text)
        write_report_html(tmp, json.loads((tmp / "summary.json").read_text()))  # report.html from summary.json
        files += ["summary.json", "report.md", REPORT_HTML]
    return ReproduceResult(out_dir=Path(out_dir), design=design, runs=runs, claims=claims,
                           files=tuple(sorted(files)), timings_s=timings, drive=drive, sensitivity=sensitivity,
                           verdicts=verdicts)


def write_run(result, out_dir, *, V_max=None, title: str = "", extra: dict | None = None, force: bool = False,
              command: str | None = None, verdict=None) -> tuple:
    """Write one simulation run into ``out_dir`` atomically.

    Files: ``summary.json`` (per-joint metrics and metadata), ``timeseries.csv``,
    ``tracking_error.png``, ``output.png``, ``motor_voltages.png``, ``load_torques.png``.

    Parameters
    ----------
    result : SimulationResult
    out_dir : str or Path
    V_max : array_like, shape (n,), optional
        Voltage limits drawn on the voltage plot, V.
    title : str
        Figure title prefix.
    extra : dict, optional
        More plain data stored under ``"options"`` in ``summary.json``.
    force : bool
        Also write into a non-empty directory ``dfl`` did not write (see :func:`dfl._io.check_output_dir`).
    command : str, optional
        The command recorded in the directory's manifest.
    verdict : RunVerdict, optional
        Stored as ``run.verdict`` (string) and ``run.verdict_evidence`` in ``summary.json``
        (default: :func:`dfl.simulate.verdict.classify_run` of the time series alone).

    Returns
    -------
    tuple of str
        The files written, relative to ``out_dir``.
    """
    out_dir = check_output_dir(out_dir, force=force)
    if verdict is None:
        from ..simulate.verdict import classify_run

        verdict = classify_run(result)
    label = title or (f"{result.kind} ({result.method}, Ts = {result.Ts:g} s)" if result.Ts else result.kind)
    with atomic_directory(out_dir, force=force, command=command) as tmp:
        result.to_csv(tmp / "timeseries.csv")
        summary = {"units": {"angles": "rad", "time": "s", "voltage": "V", "torque": "N*m"},
                   "run": {**result.summary().to_dict(), "kind": result.kind, "Ts_s": result.Ts,
                           "method": result.method, "delay_samples": result.delay_samples,
                           "duration_s": float(result.t[-1]), "verdict": verdict.verdict,
                           "verdict_evidence": verdict.to_dict()},
                   "options": extra or {}}
        write_text_atomic(tmp / "summary.json", json.dumps(_jsonable(summary), indent=2, allow_nan=False))
        figs = {"tracking_error.png": simfig.plot_tracking_error(result, f"Tracking error, {label}"),
                "output.png": simfig.plot_output(result, f"Output trajectory, {label}"),
                "motor_voltages.png": simfig.plot_motor_voltages(result, V_max, f"Motor voltages, {label}"),
                "load_torques.png": simfig.plot_load_torques(result, f"Load torques, {label}")}
        for name, fig in figs.items():
            simfig.save_figure(fig, tmp / name)
    return tuple(sorted(["timeseries.csv", "summary.json", *figs]))
