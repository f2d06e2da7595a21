"""The handshake of the two compile processes of a cold ``dfl reproduce`` (dfl.simulate._precompile):
each wait ends on the expected line, on EOF (the other process is gone) or on the timeout."""

import os

from dfl.simulate import _precompile as pc


def _pipe(text: str | None):
    r, w = os.pipe()
    if text is not None:
        os.write(w, text.encode())
        os.close(w)
        w = None
    return os.fdopen(r, "r"), w


def test_wait_line_sees_the_expected_line_after_others():
    stream, _ = _pipe("noise\n" + pc.PLANT_READY + "\n")
    assert pc._wait_line(stream, pc.PLANT_READY, 5.0)


def test_wait_line_returns_on_eof_and_on_timeout():
    stream, _ = _pipe("")
    assert not pc._wait_line(stream, pc.PLANT_READY, 5.0)
    stream, w = _pipe(None)       # nobody writes, the pipe stays open
    assert not pc._wait_line(stream, pc.PLANT_READY, 0.05)
    os.close(w)


def test_the_plant_side_compiles_the_integrator_specialization_the_digital_loop_calls():
    # digital_run calls _advance with the constant restart=True, which numba types as
    # Literal[bool](True): the precompile must make that specialization, not one typed bool (a
    # call from Python) that no loop uses; after it, a digital run adds no _advance specialization
    from numba import types

    from dfl.simulate import kernels as k
    from dfl.study import builtin_study_path, load_study

    study = load_study(builtin_study_path("puma560"))
    plant, model = study.simulation_plants()
    for _ in pc.compile_plant_side(plant, model):
        pass
    made = set(k._advance.signatures)
    assert any(sig[2] == types.literal(True) for sig in made)
    assert not any(sig[2] == types.boolean for sig in made)
    study.simulate_digital(duration=5 * study.simulation_options().Ts_s, output="dense")
    assert set(k._advance.signatures) == made
