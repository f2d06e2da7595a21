"""Batches of sweep runs: one compiled call per run, one table row per run.

What does not change between runs is computed once per *configuration* (a
distinct set of values of the keys that need a new study: everything but the
true plant's mismatch) and kept in the process: the study, gains, controller,
the controller's model, trajectory samples and the hold voltage. The runs of a configuration differ
only in the simulated plant (``simulation.mismatch``'s link masses, payload and
motor constants, :data:`dfl.sweep.spec.FAST_KEYS`); their parameter arrays are
built in numpy and :func:`digital_batch` calls the compiled digital loop of
:mod:`dfl.simulate.kernels` for each run (the loop of ``dfl simulate``, the same
specialization), with every carried buffer reset, so a run's numbers do not depend
on the batch it is in. Motors with an armature inductance (``motors.L > 0``) run
:func:`digital_batch_electric`, the loop of :mod:`dfl.simulate.electric` that
``dfl simulate`` runs for them (state ``(q, qd, i)``, each run's motor constants, the
study's ``L``, the currents started as there); both loops: :mod:`dfl.sweep.loops`.

Each run's verdict is :func:`dfl.simulate.verdict.classify_run` (with the spectral
radius of :func:`dfl.design.drive_loop.analyze_drive_loop` for the run's own simulated
plant at the hold pose, the law cancelling with the controller's model) or
:func:`~dfl.simulate.verdict.classify_failure`;
its metrics are those of :meth:`dfl.simulate.SimulationResult.summary` (over the
output points at the sample instants and the end time).
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
import threading
import traceback
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from ..models.compiled import _frozen
from ..simulate import kernels as _k
from ..simulate.bundles import DigitalLoop
from .loops import (  # noqa: F401 (the batch loops: importable from here)
    BatchOutput,
    BatchPlants,
    BatchStart,
    BatchWork,
    ElectricBatchWork,
    batch_work,
    digital_batch,
    digital_batch_electric,
    electric_batch_work,
)
from .plan import SweepPlan
from .rows import METRICS, empty_row, normalize_frame, rows_table  # noqa: F401 (normalize_frame: importable from here)

__all__ = ["SweepContext", "run_batch", "digital_batch", "BatchPlants", "BatchStart", "BatchOutput", "BatchWork",
           "batch_work", "METRICS", "fast_plant_arrays", "prepare_config", "clear_cache", "run_spectral_radius",
           "digital_batch_electric", "ElectricBatchWork", "electric_batch_work", "run_electric_side"]

_MISMATCH = "simulation.mismatch."
_MOTOR_KEYS = (("Jm_scale", "Jm"), ("bm_scale", "bm"), ("km_scale", "km"), ("kb_scale", "kb"), ("R_scale", "R"))


@dataclass(frozen=True)
class SweepContext:
    """What a worker needs to run any run of a sweep (plain picklable data).

    Attributes
    ----------
    data : dict
        The study file's content without ``[sweep]``.
    base_dir : str
        Folder that the study's relative paths resolve against.
    source : str
        Where the study came from (for messages).
    plan : SweepPlan
    fingerprint : str
        Identifies the sweep (keys the per-process configuration cache).
    """

    data: dict
    base_dir: str
    source: str
    plan: SweepPlan
    fingerprint: str


# --------------------------------------------------------------------------- configurations
_CACHE: dict = {}
_CACHE_LIMIT = 64
_CACHE_LOCK = threading.Lock()


def clear_cache() -> None:
    """Forget the prepared configurations of this process."""
    with _CACHE_LOCK:
        _CACHE.clear()


@dataclass
class _Config:
    """Everything the runs of one configuration share."""

    study: object
    error: str | None
    n: int
    K: int
    Ts: float
    T: float
    spectral_radius: float
    arrays: dict
    base: dict


def _per_joint(value, n: int) -> np.ndarray:
    arr = np.asarray(value, dtype=float)
    return np.full(n, float(arr)) if arr.ndim == 0 else arr.copy()


def prepare_config(ctx: SweepContext, config: dict) -> _Config:
    """The shared part of every run whose non-plant keys have the values ``config`` (cached per process
    and thread: the compiled loop's carried buffers in it are written by each run, so the threads of a
    multi-threaded Dask worker each get their own)."""
    key = (threading.get_ident(), ctx.fingerprint, json.dumps(config, sort_keys=True))
    with _CACHE_LOCK:
        hit = _CACHE.get(key)
    if hit is not None:
        return hit
    try:
        cfg = _build_config(ctx, config)
    except Exception as exc:  # a bad combination or a failing build: every run of it becomes an error row
        cfg = _Config(None, f"{type(exc).__name__}: {exc}", ctx.plan.n_joints, 0, 0.0, 0.0, math.nan, {}, {})
    with _CACHE_LOCK:
        while len(_CACHE) >= _CACHE_LIMIT:
            _CACHE.pop(next(iter(_CACHE)))
        _CACHE[key] = cfg
    return cfg


def _build_config(ctx: SweepContext, config: dict) -> _Config:
    from ..control.laws import DigitalComputedTorqueLaw, encoder_resolution
    from ..design.drive_loop import DriveLoopLaw
    from ..models.compiled import _rotation_from_z
    from ..report.reproduce import hold_pose
    from ..simulate.bundles import controller_model, plant_bundle
    from ..simulate.engine import payload_placement
    from .spec import apply_overrides, build_study

    # validated (Study.check) by plan_sweep before the sweep started: here it is only built
    study = build_study(apply_overrides(ctx.data, config), ctx.base_dir, ctx.source, check=False)
    opts = study.simulation_options()
    gains = study.gains()
    controller = opts.controller(gains)
    model = study.plant()                                  # the controller's model
    base = study.plant(coulomb=True) if opts.coulomb else model   # the true plant before the mismatch
    traj = study.trajectory()
    n = study.n
    T = float(opts.duration_s)
    Ts = float(controller.Ts)
    K = max(1, int(math.ceil(T / Ts - 1e-9)))
    t_samples = np.arange(K) * Ts
    q_s, qd_s, qdd_s = traj.evaluate(t_samples)
    x0 = traj.initial_state()
    m = base.motors
    counts = opts.encoder_counts
    qres = None if counts is None else encoder_resolution(m.r, np.array(counts))
    Vmax = np.array(m.V_max, dtype=float)
    law = DigitalComputedTorqueLaw(controller=controller, model=model, V_max=Vmax if opts.saturate else None,
                                   V_max_flag=Vmax, delay_samples=opts.delay_samples, quantization=qres,
                                   velocity=opts.velocity)
    electric = m.has_inductance
    # this law has V_max (or V_max_flag): its hold voltage is clipped and flagged by the rule of
    # dfl.simulate.sampled.electric_hold_voltage, which dfl simulate's loop with currents applies
    V_hold, sat_hold = law.hold_voltage(x0[:n], x0[n:], qdd_s[0])
    params = base.arm.chain_parameters()
    z = params.z_aligned()
    # where a payload sits (as mismatched_plant), then z-aligned
    placement = payload_placement(base.arm)
    Q_last = _rotation_from_z(params.axis[-1])
    pose = hold_pose(study)
    drive_loop = _DriveLoopCase(DriveLoopLaw.of(controller, model, pose, delay_samples=opts.delay_samples,
                                                velocity=opts.velocity), base, _Workspace(base.arm.model), placement)
    q_d_out, _, _ = traj.evaluate(np.append(t_samples, T))
    loop = DigitalLoop(
        n_samples=K, Ts=Ts, t_end=T, model=controller_model(model),
        num=np.ascontiguousarray(controller.num, dtype=float), den=np.ascontiguousarray(controller.den, dtype=float),
        q_desired=np.ascontiguousarray(q_s), qd_desired=np.ascontiguousarray(qd_s),
        qdd_desired=np.ascontiguousarray(qdd_s), delay=int(opts.delay_samples),
        q_resolution=np.zeros(n) if qres is None else np.array(qres, dtype=float),
        velocity_mode=0 if opts.velocity == "sampled" else 1, V_max=Vmax, saturate=bool(opts.saturate),
        points_per_interval=1, reuse_plant_factor=False)
    start = BatchStart(np.array(x0, dtype=float), np.array(law.measure(x0[:n]), dtype=float),
                       np.array(V_hold, dtype=float), np.array(sat_hold, dtype=np.bool_))
    # the simulated plant before the mismatch: its chain and Coulomb friction (the rest is per run)
    arrays = {"base": plant_bundle(base), "loop": loop, "start": start, "t_samples": t_samples, "q_d_out": q_d_out,
              "drive_loop": drive_loop, "electric": electric}
    sv = study.simulation_values
    basevals = {
        "mass": np.array(z.mass), "com": np.array(z.com), "Ic": np.array(z.inertia_com),
        "placement_R": np.array(placement.rotation), "placement_t": np.array(placement.translation),
        "Q_last": Q_last, "motors": {name: np.array(getattr(m, name), dtype=float) for _, name in _MOTOR_KEYS},
        "r": np.array(m.r, dtype=float),
        "values": {"mass_scale": np.array(sv["mass_scale"]), "payload_kg": float(sv["payload_kg"]),
                   "payload_com_m": np.array(sv["payload_com_m"], dtype=float),
                   **{k: np.array(sv[k]) for k, _ in _MOTOR_KEYS}},
    }
    cfg = _Config(study, None, n, K, Ts, T, math.nan, arrays, basevals)
    return dataclasses.replace(cfg, spectral_radius=run_spectral_radius(cfg, {}))


class _Workspace:
    """Pinocchio copies of a model (and their data) that take a run's link inertias: one per thread.

    A configuration is cached per process and a Dask worker may run several tasks of it in
    threads at once (``Client()``'s default cluster, an existing one's multi-threaded
    workers): a shared copy would give one run's radius another run's inertias. The copies
    are never handed out; the model copied is not changed.
    """

    def __init__(self, model) -> None:
        self._model = model
        self._local = threading.local()

    def get(self) -> tuple:
        """This thread's ``(pinocchio.Model, pinocchio.Data)`` copy."""
        pair = getattr(self._local, "pair", None)
        if pair is None:
            import pinocchio as pin

            model = pin.Model(self._model)
            pair = self._local.pair = (model, model.createData())
        return pair


class _DriveLoopCase(NamedTuple):
    """What the drive-loop analysis of a configuration's runs shares: the law's side, the
    simulated plant before a run's mismatch, the pinocchio copies that take each run's
    link inertias (:class:`_Workspace`), and where a payload sits on the last link."""

    law: object
    base: object
    workspace: _Workspace
    placement: object


def _mismatch_values(cfg: _Config, fast: dict) -> dict:
    """The ``simulation.mismatch`` values of a run: the study's, with the run's ``fast`` ones."""
    n = cfg.n
    vals = dict(cfg.base["values"])
    for key, v in fast.items():
        name = key[len(_MISMATCH):]
        vals[name] = float(v) if name == "payload_kg" else (
            np.array(v, dtype=float) if name == "payload_com_m" else _per_joint(v, n))
    return vals


def _run_model(cfg: _Config, fast: dict) -> tuple:
    """Set the run's link inertias in this thread's pinocchio copy of the configuration; its motor constants.

    The plant :func:`dfl.simulate.mismatched_plant` builds for the mismatch values ``fast``, by
    its rules (:func:`dfl.simulate.engine.mismatch_inertias`, motor constants times their
    factors), without building a Plant: the same numbers, a third of the cost. Returns the
    copy's ``(pinocchio.Model, pinocchio.Data)`` and ``{"Jm", "bm", "km", "kb", "R": (n,)}``,
    the run's scaled motor constants.
    """
    from ..simulate.engine import mismatch_inertias

    case = cfg.arrays["drive_loop"]
    vals = _mismatch_values(cfg, fast)
    n = cfg.n
    model, data = case.workspace.get()
    for j, inertia in enumerate(mismatch_inertias(case.base.arm.model, _per_joint(vals["mass_scale"], n),
                                                  float(vals["payload_kg"]), vals["payload_com_m"], case.placement), 1):
        model.inertias[j] = inertia
    return model, data, _scaled_motors(cfg, vals)


def _scaled_motors(cfg: _Config, vals: dict) -> dict:
    """``{"Jm", "bm", "km", "kb", "R": (n,)}``: the study's motor constants times the run's factors ``vals``."""
    return {name: cfg.base["motors"][name] * _per_joint(vals[key], cfg.n) for key, name in _MOTOR_KEYS}


def run_electric_side(cfg: _Config, fast: dict) -> tuple:
    """The electric side of the run with the mismatch values ``fast`` (a configuration with ``L > 0``).

    Returns its :class:`~dfl.simulate.bundles.ElectricBundle`
    (:func:`dfl.simulate.electric.electric_bundle` of the run's motors: ``km, kb, R, Jm, bm``
    times their factors, the study's ``L``; the current's error weight at the run's
    ``D(q0)``) and its initial currents (n,), A (``Motors.current`` of the hold voltage at
    ``qd0``): what ``dfl simulate`` builds for the run's plant.
    """
    from ..models.arm import symmetric_mass_matrix
    from ..simulate.electric import electric_bundle

    case = cfg.arrays["drive_loop"]
    start = cfg.arrays["start"]
    n = cfg.n
    model, data, scaled = _run_model(cfg, fast)
    motors = case.base.motors.replace(**scaled)
    D = symmetric_mass_matrix(model, data, start.x0[:n]) + np.diag(motors.reflected_inertia)
    return electric_bundle(motors, np.diag(D)), motors.current(start.V_hold, start.x0[n:])


def run_spectral_radius(cfg: _Config, fast: dict) -> float:
    """Spectral radius of the drive loop of the run with the mismatch values ``fast``.

    :func:`dfl.design.drive_loop.analyze_drive_loop` at the configuration's hold pose on the
    run's simulated plant (:func:`dfl.simulate.mismatched_plant` of the study's plant with the
    run's mismatch), the law cancelling with the controller's model (the configuration's
    :class:`~dfl.design.drive_loop.DriveLoopLaw`); nan when the linearization is singular or
    not finite (then the time series alone decides the verdict).
    """
    import pinocchio as pin

    from ..design.drive_loop import RestLinearization, central_gravity_stiffness
    from ..models.arm import symmetric_mass_matrix

    case = cfg.arrays["drive_loop"]
    n = cfg.n
    q = case.law.pose
    model, data, scaled = _run_model(cfg, fast)
    m = case.base.motors
    try:
        D = symmetric_mass_matrix(model, data, q) + np.diag(scaled["Jm"] / m.r**2)
        G = (central_gravity_stiffness(lambda x: pin.computeGeneralizedGravity(model, data, x).copy(), q)
             if case.law.include_gravity else np.zeros((n, n)))
        rest = RestLinearization(D, G, scaled["km"], scaled["kb"], scaled["bm"], m.r, np.asarray(scaled["R"], float),
                                 np.asarray(m.L, float))
        rho = case.law.spectral_radius(rest)
    except np.linalg.LinAlgError:
        return math.nan
    return rho if math.isfinite(rho) else math.nan


def fast_plant_arrays(cfg: _Config, fast: dict) -> dict:
    """The simulated plant's per-run arrays for the mismatch values ``fast`` (the rest: the study's).

    Returns ``mass`` (n,), ``com`` (n, 3), ``Ic`` (n, 3, 3) in the z-aligned joint frames,
    ``Jr``, ``Dm``, ``gain`` (n,): what :func:`dfl.simulate.mismatched_plant` gives, without
    building a pinocchio model (a point payload added to the last link's inertia by the
    parallel-axis rule).
    """
    b = cfg.base
    n = cfg.n
    vals = _mismatch_values(cfg, fast)
    s = _per_joint(vals["mass_scale"], n)
    mass = b["mass"] * s
    com = b["com"].copy()
    Ic = b["Ic"] * s[:, None, None]
    mp = float(vals["payload_kg"])
    if mp > 0:
        p = b["Q_last"].T @ (b["placement_R"] @ np.asarray(vals["payload_com_m"], float) + b["placement_t"])
        m1, c1 = mass[-1], com[-1]
        mt = m1 + mp
        c = (m1 * c1 + mp * p) / mt
        d1, d2 = c1 - c, p - c
        eye = np.eye(3)
        Ic[-1] = (Ic[-1] + m1 * (d1 @ d1 * eye - np.outer(d1, d1)) + mp * (d2 @ d2 * eye - np.outer(d2, d2)))
        mass[-1] = mt
        com[-1] = c
    mot = _scaled_motors(cfg, vals)
    r = b["r"]
    return {"mass": mass, "com": com, "Ic": Ic, "Jr": mot["Jm"] / r**2,
            "Dm": (mot["bm"] + mot["kb"] * mot["km"] / mot["R"]) / r**2, "gain": mot["km"] / (mot["R"] * r)}


# --------------------------------------------------------------------------- one batch
class _Series:
    """The parts of a digital run that :func:`dfl.simulate.verdict.classify_run` reads."""

    kind = "digital"

    def __init__(self, t_samples, t, Vas, Sats, Es, error, q):
        self.t_samples = t_samples
        self.V_applied_samples = Vas
        self.saturated_samples = Sats
        self.error_samples = Es
        self.t = t
        self.V = Vas
        self.saturated = Sats
        self.error = error
        self.q = q


def _run_group(ctx: SweepContext, cfg: _Config, items: list, rows: dict) -> None:
    """Run the runs ``items`` = [(run, g, values, fast)] of one configuration; fill ``rows``."""
    from ..simulate import SimulationDiverged
    from ..simulate.engine import DEFAULT_QD_BOUND, DEFAULT_Q_BOUND
    from ..simulate.verdict import classify_failure, classify_run

    plan = ctx.plan
    n, K = cfg.n, cfg.K
    good = []
    P: dict[str, list[np.ndarray]] = {k: [] for k in ("mass", "com", "Ic", "Jr", "Dm", "gain")}
    for run, g, values, fast in items:
        try:
            arr = fast_plant_arrays(cfg, fast)
        except Exception as exc:
            rows[run]["message"] = f"{type(exc).__name__}: {exc}"
            continue
        for k in P:
            P[k].append(arr[k])
        good.append((run, g, values, fast))
    B = len(good)
    if B == 0:
        return
    a = cfg.arrays
    Es = np.zeros((B, K, n))
    Vas = np.zeros((B, K, n))
    Sats = np.zeros((B, K, n), dtype=np.bool_)
    Xout = np.zeros((B, K + 1, 2 * n))
    status = np.zeros(B, dtype=np.int64)
    info = np.zeros((B, 4), dtype=np.int64)
    finfo = np.zeros((B, 1))
    stats = np.zeros((B, 3), dtype=np.int64)
    loop = a["loop"]
    # the inertial parameters read-only by the rule that makes plant_bundle's (dfl.models.compiled),
    # so that the call has its types: one specialization of digital_run
    plants = BatchPlants(_frozen(np.array(P["mass"])), _frozen(np.array(P["com"])),
                         _frozen(np.array(P["Ic"])), np.array(P["Jr"]), np.array(P["Dm"]), np.array(P["gain"]))
    sizes = (K, n, loop.num.shape[1], loop.delay, plan.rtol, plan.atol, DEFAULT_Q_BOUND, DEFAULT_QD_BOUND)
    outputs = BatchOutput(Es, Vas, Sats, Xout, status, info, finfo, stats)
    if a["electric"]:
        sides = [run_electric_side(cfg, fast) for _, _, _, fast in good]
        digital_batch_electric(a["base"], plants, [e for e, _ in sides], np.array([i0 for _, i0 in sides]), loop,
                               a["start"], electric_batch_work(*sizes), outputs, np.zeros((B, K + 1, n)))
    else:
        digital_batch(a["base"], plants, loop, a["start"], batch_work(*sizes), outputs)
    t_out = np.append(a["t_samples"], cfg.T)
    # the metrics of every run at once (the reductions run along the time axis as per run: the
    # same bits); a diverged run's are computed but not used
    q_all = Xout[:, :, :n]
    with np.errstate(over="ignore", invalid="ignore"):
        err_all = a["q_d_out"] - q_all
        metrics = {"max_abs_error_rad": np.abs(err_all).max(axis=1),
                   "rms_error_rad": np.sqrt(np.mean(err_all**2, axis=1)),
                   "max_abs_voltage_V": np.abs(Vas).max(axis=1), "saturated_fraction": np.mean(Sats, axis=1)}
        peaks = {name: vals.max(axis=1) for name, vals in metrics.items()}
    columns = {name: [f"{name}[{j}]" for j in range(n)] for name in metrics}
    for i, (run, g, values, fast) in enumerate(good):
        row = rows[run]
        rho_run = run_spectral_radius(cfg, fast) if fast else cfg.spectral_radius
        rho = None if math.isnan(rho_run) else rho_run
        row["spectral_radius"] = rho_run
        if status[i] != 0:
            st = int(status[i])
            joint = int(info[i, 1])
            reason = _k.STATUS_TEXT.get(st, f"status {st}")
            t_fail = float(finfo[i, 0])
            failure = SimulationDiverged(f"diverged at t = {t_fail:.6g} s: {reason}", time=t_fail,
                                         joint=None if joint < 0 else joint + 1, reason=reason)
            v = classify_failure(failure, spectral_radius=rho)
            row.update(status="diverged", message=v.reason, diverged_at_s=t_fail)
        else:
            v = classify_run(_Series(a["t_samples"], t_out, Vas[i], Sats[i], Es[i], err_all[i], q_all[i]),
                             spectral_radius=rho)
            for name, vals in metrics.items():
                row[name] = float(peaks[name][i])
                row.update(zip(columns[name], vals[i].tolist()))
            row["status"] = "ok"
            row["meets_spec"] = bool(row["max_abs_error_rad"] <= plan.spec_rad
                                     and v.verdict in ("converged", "bounded"))
        row.update(verdict=v.verdict, time_series_verdict=v.time_series_verdict or "",
                   growth_factor_per_sample=v.growth_factor_per_sample,
                   saturated_fraction_last_second=v.saturated_fraction_last_second,
                   agrees_with_drive_loop=v.agrees_with_drive_loop)


def run_batch(ctx: SweepContext, start: int, stop: int):
    """Runs ``start <= run < stop`` of the sweep as a :class:`pyarrow.Table` (one row per run, run order;
    the columns of :func:`dfl.sweep.rows.table_schema`, ``table.to_pandas()`` for a frame).

    Never raises for a run: a run that diverges has ``status = "diverged"``; one that cannot
    be set up or raises has ``status = "error"`` and the exception in ``message``.
    """
    plan = ctx.plan
    rows: dict[int, dict] = {}
    groups: dict[str, tuple] = {}
    for run in range(start, stop):
        g, values = plan.values(run)
        rows[run] = empty_row(plan, run, g, values)
        config, fast = SweepPlan.split(values)
        ck = json.dumps(config, sort_keys=True)
        groups.setdefault(ck, (config, []))[1].append((run, g, values, fast))
    for config, items in groups.values():
        cfg = prepare_config(ctx, config)
        if cfg.error is not None:
            for run, *_ in items:
                rows[run]["message"] = cfg.error
            continue
        try:
            _run_group(ctx, cfg, items, rows)
        except Exception as exc:   # an unexpected failure of the batch: its runs are error rows, the sweep goes on
            text = "".join(traceback.format_exception_only(type(exc), exc)).strip()
            for run, *_ in items:
                if rows[run]["status"] == "error" and not rows[run]["message"]:
                    rows[run]["message"] = text
    return rows_table([rows[r] for r in range(start, stop)], plan)


def warm(ctx: SweepContext) -> int:
    """Load (or compile) the digital loop in this process and prepare the first run's configuration.

    Returns the process id. Called on every worker before a sweep's runs start.
    """
    run_batch(ctx, 0, 1)
    return os.getpid()
