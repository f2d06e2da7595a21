"""Compile the numba kernels in two processes that share numba's on-disk cache, without doing work twice.

A cold ``dfl reproduce`` needs both loops compiled. Both depend on the same plant
dynamics (the Articulated-Body Algorithm, RNEA, CRBA: about a third of each loop's
compile), so two processes that each compile "their" loop from scratch do that third
twice. Here each process first compiles one half of the shared dynamics, tells the
other, and loads the other half from the on-disk cache when it gets there:

* the second process (the digital loop): the plant's right-hand side (ABA), then the
  pieces of the digital integrator that are compiled on their own (the DOP853 step, the
  first step's guess, the dense output; nothing of the first process's is needed for
  them), then ``digital_run`` itself, into which the integrator's step loop is inlined;
* the first process (it runs the continuous loop): the controller's model torque
  (RNEA + CRBA, which both loops need), then the continuous control law (while the
  child is still on the ABA), then the continuous loop.

Measured (the two-process compile of ``benchmarks/bench_startup.py``, CPU time, medians of
4 on a loaded machine): the child ≈ 28 s, this process ≈ 20 s (including its imports), so
on two idle cores both loops are compiled in about the time of the child's half.
``benchmarks/compile_profile.py`` shows where each process's compile goes.

The handshake is two lines over the child's pipes (``"plant\\n"`` from the child when
the ABA is in the cache, ``"dynamics\\n"`` to it when the RNEA/CRBA pieces are), each
wait bounded: whatever goes wrong, a process just compiles what it does not find, as
it would without any of this. Every call here runs a kernel on zero-length or
harmless data with exactly the argument types the loops pass (the bundles come from
:mod:`dfl.simulate.engine`), so the specializations compiled are the loops' own.
"""

from __future__ import annotations

import select
import subprocess
import sys
import time

import numpy as np

__all__ = ["compile_plant_side", "compile_dynamics_side", "compile_continuous_law", "digital_child_main",
           "parent_handshake", "PLANT_READY", "DYNAMICS_READY"]

PLANT_READY = "plant"
DYNAMICS_READY = "dynamics"

#: Longest wait for the other process, s (then compile it here, as without a handshake).
WAIT_S = 60.0


def _bundles(plant, model):
    from . import engine as e

    n = plant.n
    return n, e._plant_bundle(plant), e._controller_bundle(model), e._scratch(n)


def compile_plant_side(plant, model):
    """The digital loop's plant right-hand side (ABA), then its integrator, with the digital loop's types.

    A generator: it pauses once, when the right-hand side is compiled (the handshake's signal).
    """
    from numba import typeof

    from . import bundles as b
    from . import dop853_advance as a
    from . import engine as e
    from . import kernels as k

    n, P, _, S = _bundles(plant, model)
    dyn = b.Dynamics(P, np.zeros(n), S)
    # tolerances and bounds are float64 in the loop too
    it = b.integrator(np.zeros(2 * n), e.DEFAULT_RTOL, e.DEFAULT_ATOL, e.DEFAULT_Q_BOUND, e.DEFAULT_QD_BOUND)
    k._rhs(0.0, it.x, dyn, None, it.f)
    yield
    # the pieces of the digital integrator that are compiled on their own (its step loop,
    # dop853_advance._advance, is inlined into digital_run): compiled with digital_run's
    # argument types, not called
    IF = b.exponential_integrator(n)
    F, tab = S.dense_polynomial, S.dense_phi
    for kernel, args in ((a._dop853_step, (0.0, 0.0, dyn, None, IF, it)),
                         (a._initial_step, (0.0, 0.0, dyn, None, it)),
                         (a._dense_prepare, (0.0, 0.0, dyn, None, IF, it, F, tab)),
                         (a._dense_state, (0.0, 0.0, dyn, IF, it, F, tab, it.x))):
        kernel.compile(tuple(typeof(arg) for arg in args))


def compile_dynamics_side(plant, model) -> None:
    """The controller's model torque: RNEA + CRBA (``_bias_and_inertia``), shared by both loops."""
    from . import kernels as k

    n, _, C, S = _bundles(plant, model)
    q = np.zeros(n)
    k._model_torque(C, q, q, q, S.model_inertia, S.model_bias, S.u)


def compile_continuous_law(plant, model, trajectory) -> None:
    """The continuous loop's control law and trajectory evaluation (no ABA needed: fills the wait)."""
    from . import bundles as b
    from . import kernels as k

    n, _, C, S = _bundles(plant, model)
    q = np.zeros(n)
    Vmax = np.array(plant.motors.V_max, dtype=float)
    law = b.ContinuousLaw(C, trajectory.kernel_spec(), q.copy(), q.copy(), Vmax, True)
    k._continuous_law(0.0, q, q, law, S, np.zeros(n), np.zeros(n))


def _wait_line(stream, expected: str, timeout: float) -> bool:
    """Read lines from ``stream`` until ``expected`` (True) or EOF/timeout (False)."""
    end = time.monotonic() + timeout
    while True:
        left = end - time.monotonic()
        if left <= 0:
            return False
        try:
            ready, _, _ = select.select([stream], [], [], left)
        except (OSError, ValueError):
            return False
        if not ready:
            return False
        line = stream.readline()
        if not line:
            return False
        if line.strip() == expected:
            return True


def digital_child_main(study) -> None:
    """The second process of a cold ``dfl reproduce`` (see the module docstring).

    ``study``: the loaded :class:`dfl.study.Study` (the caller reads the file: this layer is below the study's).
    """
    plant, model = study.simulation_plants()
    stages = compile_plant_side(plant, model)
    next(stages)
    _say(PLANT_READY)
    for _ in stages:
        pass
    _wait_line(sys.stdin, DYNAMICS_READY, WAIT_S)
    study.simulate_digital(duration=study.simulation_options().Ts_s, output="dense")


def _say(line: str) -> None:
    try:
        sys.stdout.write(line + "\n")
        sys.stdout.flush()
    except (OSError, ValueError):
        pass


def parent_handshake(child: subprocess.Popen, study) -> None:
    """The first process's side: compile the dynamics half, tell the child, wait for its plant half."""
    try:
        plant, model = study.simulation_plants()
        compile_dynamics_side(plant, model)
    finally:
        try:
            if child.stdin is not None:
                child.stdin.write(DYNAMICS_READY + "\n")
                child.stdin.close()
        except (OSError, ValueError):
            pass
    compile_continuous_law(plant, model, study.trajectory())
    if child.stdout is not None:
        _wait_line(child.stdout, PLANT_READY, WAIT_S)
