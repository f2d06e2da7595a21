"""dfl.sweep.batch.digital_batch, a Python loop over the compiled digital loop with one set of
buffers: a run's numbers do not depend on the runs before it (with a computation delay, encoder
quantization, the backward-difference velocity, Coulomb friction and a run that diverges), and
the loop is called with the argument types of ``Study.simulate_digital`` (one compiled
specialization of ``dfl.simulate.kernels.digital_run`` for both)."""

import numpy as np
from sweep_studies import PUMA, TypeSpy, sweep_study

from dfl.simulate import kernels
from dfl.simulate.engine import DEFAULT_Q_BOUND, DEFAULT_QD_BOUND
from dfl.sweep import batch, plan_sweep
from dfl.sweep.runner import sweep_context
from dfl.sweep.spec import apply_overrides, build_study, study_data

PUMA_TEXT = PUMA.read_text()

#: Every carried part of the loop at work: delay line, quantized position, backward-difference
#: velocity, Coulomb friction (its kinks cut the steps), no saturation (so that the weak-rotor run
#: diverges, at 0.61 s); 0.7 s = 70 samples.
HARD = [("delay_samples = 0", "delay_samples = 1"),
        ('velocity_source = "sampled"', 'velocity_source = "backward_difference"'),
        ("quantize = false", "quantize = true\nencoder_counts = [500, 500, 500, 500, 500, 500]"),
        ("saturate = true\n", "saturate = false\n"),
        ("payload_kg = 0.0\ncoulomb = false", "payload_kg = 0.0\ncoulomb = true")]
SWEEP = ('[sweep]\nseed = 5\nruns = 2\n[sweep.grid]\n"simulation.mismatch.Jm_scale" = [1.0, 0.02]\n'
         '[sweep.random]\n"simulation.mismatch.mass_scale" = { uniform = [0.8, 1.2] }\n'
         '"simulation.mismatch.payload_kg" = { uniform = [0.0, 5.0] }\n')


def _study():
    return sweep_study(SWEEP, duration_s=0.7, replace=HARD)


def _fill(bundle, value_float, value_int, value_bool):
    """Every array of a (nested) bundle overwritten: what a run before would leave at worst."""
    for part in bundle:
        if isinstance(part, tuple):
            _fill(part, value_float, value_int, value_bool)
        elif isinstance(part, np.ndarray) and part.flags.writeable:
            part.fill({"f": value_float, "i": value_int, "b": value_bool}[part.dtype.kind])


def _batch(cfg, arrays, runs, work=None):
    """``digital_batch`` of the runs ``runs`` (indices into ``arrays``) with ``work`` (default: fresh);
    every output per run."""
    a = cfg.arrays
    loop = a["loop"]
    B, K, n = len(runs), cfg.K, cfg.n
    out = batch.BatchOutput(np.zeros((B, K, n)), np.zeros((B, K, n)), np.zeros((B, K, n), dtype=np.bool_),
                            np.zeros((B, K + 1, 2 * n)), np.zeros(B, dtype=np.int64), np.zeros((B, 4), dtype=np.int64),
                            np.zeros((B, 1)), np.zeros((B, 3), dtype=np.int64))
    names = {"mass": "mass", "com": "com", "inertia_com": "Ic", "reflected_inertia": "Jr",
             "reflected_damping": "Dm", "voltage_gain": "gain"}
    plants = batch.BatchPlants(**{field: np.array([arrays[r][key] for r in runs]) for field, key in names.items()})
    for field in ("mass", "com", "inertia_com"):      # as _run_group passes them
        getattr(plants, field).flags.writeable = False
    if work is None:
        work = batch.batch_work(K, n, loop.num.shape[1], loop.delay, 1e-8, 1e-10, DEFAULT_Q_BOUND, DEFAULT_QD_BOUND)
    batch.digital_batch(a["base"], plants, loop, a["start"], work, out)
    return [tuple(field[b].copy() for field in out) for b in range(B)]


def _equal(r1, r2):
    return all(np.array_equal(x, y) for x, y in zip(r1, r2))


def test_a_run_does_not_depend_on_the_runs_before_it():
    study = _study()
    plan = plan_sweep(study)
    ctx = sweep_context(study, plan)
    cfg = batch.prepare_config(ctx, {})
    assert cfg.error is None and cfg.arrays["loop"].delay == 1 and cfg.arrays["loop"].velocity_mode == 1
    assert np.all(cfg.arrays["loop"].q_resolution > 0) and np.any(cfg.arrays["base"].coulomb_pos > 0)
    fast = [{"simulation.mismatch.mass_scale": 1.1, "simulation.mismatch.payload_kg": 2.0,
             "simulation.mismatch.Jm_scale": 1.0},
            {"simulation.mismatch.mass_scale": 0.9, "simulation.mismatch.payload_kg": 4.0,
             "simulation.mismatch.Jm_scale": 0.02},                 # loop gain x ~50: diverges
            {"simulation.mismatch.mass_scale": 0.85, "simulation.mismatch.payload_kg": 0.5,
             "simulation.mismatch.Jm_scale": 1.0}]
    arrays = [batch.fast_plant_arrays(cfg, f) for f in fast]
    alone = [_batch(cfg, arrays, [r])[0] for r in range(3)]
    status = [int(r[4]) for r in alone]
    assert status[0] == 0 and status[2] == 0 and status[1] != 0    # the middle one diverges
    # the same buffers, in either order: each run is the run alone, to the bit
    for order in ([0, 1, 2], [2, 1, 0], [1, 0, 2]):
        together = _batch(cfg, arrays, order)
        for r, got in zip(order, together):
            assert _equal(got, alone[r]), (order, r)
    # buffers left in any state (NaN, True, 7) by whatever ran before: reset, nothing read from them
    loop, K, n = cfg.arrays["loop"], cfg.K, cfg.n
    work = batch.batch_work(K, n, loop.num.shape[1], loop.delay, 1e-8, 1e-10, DEFAULT_Q_BOUND, DEFAULT_QD_BOUND)
    for r in range(3):
        _fill(work, np.nan, 7, True)
        cfg.arrays["base"].work.fill(np.nan)
        loop.model.work.fill(np.nan)
        assert _equal(_batch(cfg, arrays, [r], work)[0], alone[r]), r


def test_the_sweep_calls_the_digital_loop_with_the_types_of_study_simulate_digital(monkeypatch, tmp_path):
    # numba compiles one specialization per tuple of argument types (array dtype, dimensions,
    # layout and read-only flag included): equal types, one compiled loop and one cache entry
    spy = TypeSpy(monkeypatch, kernels, "digital_run")
    types = spy.types
    study = _study()
    plan = plan_sweep(study)
    _, values = plan.values(0)
    assert values["simulation.mismatch.payload_kg"] > 0 and values["simulation.mismatch.mass_scale"] != 1.0
    api = build_study(apply_overrides(study_data(study), values), study.base_dir, "api")
    api.simulate_digital(rtol=plan.rtol, atol=plan.atol)
    api.simulate_digital(rtol=plan.rtol, atol=plan.atol, output="dense")
    spy.caller = "sweep"
    batch.clear_cache()
    table = batch.run_batch(sweep_context(study, plan), 0, plan.total).to_pandas()
    assert set(table["status"]) == {"ok", "diverged"}
    assert len(types["api"]) == 1 and len(types["sweep"]) == 1
    assert types["sweep"] == types["api"]
