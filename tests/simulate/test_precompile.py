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


def test_the_plant_side_compiles_the_integrator_pieces_with_the_digital_loops_types():
    # the step loop (dop853_advance._advance) is inlined into digital_run; the pieces of the
    # integrator compiled on their own must be made with exactly the argument types the loop
    # passes (not, say, a bool where the loop passes a constant): after the plant side, a
    # digital run adds no specialization of any of them
    from dfl.simulate import dop853_advance as a
    from dfl.study import builtin_study_path, load_study

    pieces = (a._dop853_step, a._initial_step, a._dense_prepare, a._dense_state)
    study = load_study(builtin_study_path("puma560"))
    plant, model = study.simulation_plants()
    for _ in pc.compile_plant_side(plant, model):
        pass
    made = {piece.__name__: set(piece.signatures) for piece in pieces}
    assert all(len(sigs) >= 1 for sigs in made.values())
    study.simulate_digital(duration=5 * study.simulation_options().Ts_s, output="dense")
    assert {piece.__name__: set(piece.signatures) for piece in pieces} == made
