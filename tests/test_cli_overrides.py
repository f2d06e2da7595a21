"""The command-line overrides (dfl.cli.overrides): one table from option to study key, applied through the study.

Each option is checked against an independent source: the key against the study schema
(the sweep's key resolution), the option against the command's parser, the value against
the library object built from the study, the gains against the LQR closed form.
"""

import math
import sys
import tomllib

import numpy as np
import pytest

from dfl.cli import build_parser, main
from dfl.cli.overrides import OVERRIDES
from dfl.study import builtin_study_path, load_study, parse_study
from dfl.study.sweep_check import resolve_key

PUMA = builtin_study_path("puma560")

#: Options of design/simulate that are not study keys: the file, the outputs, a trajectory file, the limits switch.
NOT_STUDY_KEYS = {"design": {"-h", "--help", "--config", "--json"},
                  "simulate": {"-h", "--help", "--config", "--json", "--out", "--force", "--trajectory",
                               "--allow-outside-limits"}}


def _actions(command):
    sub = next(a for a in build_parser()._actions if a.__class__.__name__ == "_SubParsersAction")
    return {o: a for a in sub.choices[command]._actions for o in a.option_strings}


def _study(argv):
    args = build_parser().parse_args(argv)
    from dfl.cli.design import _design_study
    from dfl.cli.simulate import _simulate_study
    base = load_study(PUMA)
    return base, (_design_study if argv[0] == "design" else _simulate_study)(base, args)


def _run(capsys, *argv):
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def test_every_key_is_a_study_key_and_every_option_is_its_commands():
    for o in OVERRIDES:
        for key in (o.key, *(k for k, _ in o.also), *o.clears):
            resolve_key(key, "table")   # raises StudyError for a key the schema does not have
        for command in o.commands:
            action = _actions(command).get(o.option)
            assert action is not None and action.dest == o.dest, (o.option, command)
    # and every option of the two commands is either in the table or not about the study
    for command in ("design", "simulate"):
        table = {o.option for o in OVERRIDES if command in o.commands}
        assert set(_actions(command)) - table == NOT_STUDY_KEYS[command], command


@pytest.mark.parametrize("argv, check", [
    (["simulate", "--Ts", "0.02"], lambda s: s.simulation_options().Ts_s == 0.02),
    (["design", "--Ts", "0.005"], lambda s: s.design_spec().Ts == 0.005),
    (["design", "--prewarp", "50"], lambda s: s.design_spec().prewarp_rad_s == 50.0),
    (["design", "--delay", "2"], lambda s: s.design_spec().delays == (0, 2)),
    (["design", "--factor-range", "8", "16"], lambda s: s.design_spec().factor_range == (8.0, 16.0)),
    (["simulate", "--delay", "2"], lambda s: s.simulation_options().delay_samples == 2),
    (["simulate", "--duration", "0.3"], lambda s: s.simulation_options().duration_s == 0.3),
    (["simulate", "--method", "backward"], lambda s: s.simulation_options().method == "backward"),
    (["simulate", "--velocity", "backward_difference"],
     lambda s: s.simulation_options().velocity == "backward_difference"),
    (["simulate", "--encoder-counts", "4096"], lambda s: s.simulation_options().encoder_counts == (4096.0,) * 6),
    (["simulate", "--encoder-counts", "1", "2", "3", "4", "5", "6"],
     lambda s: s.simulation_options().encoder_counts == (1.0, 2.0, 3.0, 4.0, 5.0, 6.0)),
    (["simulate", "--mass-scale", "1.1"], lambda s: s.simulation_options().mass_scale == (1.1,) * 6),
    (["simulate", "--payload", "0.5"], lambda s: s.simulation_options().payload_kg == 0.5),
    (["simulate", "--coulomb"], lambda s: s.simulation_options().coulomb is True),
    (["simulate", "--no-saturation"], lambda s: s.simulation_options().saturate is False),
    (["simulate", "--method", "prewarp", "--prewarp", "30"],
     lambda s: s.controller().method == "prewarp" and s.simulation_options().prewarp_rad_s == 30.0),
])
def test_each_option_sets_its_key(argv, check):
    base, study = _study(argv)
    assert study is not base and check(study)


def test_no_option_given_keeps_the_study_and_continuous_is_the_commands_own():
    for argv in (["design"], ["simulate"], ["simulate", "--method", "continuous"]):
        base, study = _study(argv)
        assert study is base


def test_a_simulation_designs_only_the_method_it_runs():
    # --Ts 0.2 breaks the prewarp rule (20 rad/s x 0.2 s > pi) of the study's design, which
    # a Tustin run does not use; the prewarp run does
    _, study = _study(["simulate", "--Ts", "0.2", "--method", "backward"])
    assert study.schema.design.methods == ["backward"] and study.schema.design.compare_Ts_s == []
    with pytest.raises(ValueError) as err:
        _study(["simulate", "--Ts", "0.2", "--method", "prewarp"])
    assert str(err.value).startswith("design.prewarp_rad_s: prewarp_rad_s * Ts_s must be < pi")
    assert str(err.value).endswith("(with --Ts 0.2, --method prewarp)")
    with pytest.raises(ValueError):
        _study(["design", "--Ts", "0.2"])   # the design analyses every method


def test_one_way_of_giving_the_gains_replaces_the_others():
    _, pd = _study(["simulate", "--kp", "100", "--kd", "20"])
    d = pd.schema.design
    assert (d.q1, d.q2, d.rho, d.Kp, d.Kd) == (None, None, None, 100.0, 20.0)
    # --q1 alone keeps the study's rho (1) and q2 (0): Kp = sqrt(q1/rho), Kd = sqrt(2 Kp + q2/rho)
    _, lqr = _study(["design", "--q1", "1e4"])
    np.testing.assert_allclose(lqr.gains().Kp, [100.0] * 6, rtol=1e-12)
    np.testing.assert_allclose(lqr.gains().Kd, [math.sqrt(200.0)] * 6, rtol=1e-12)


def test_per_joint_lqr_weights_on_the_command_line_and_in_a_study_file(capsys):
    q1 = [1e4, 1e6, 4e4, 1e6, 9e4, 1e6]
    code, out, _ = _run(capsys, "design", "--json", "--q1", *map(str, q1), "--rho", "1", "4", "1", "1", "1", "1")
    assert code == 0
    rho = np.array([1, 4, 1, 1, 1, 1.0])
    kp = np.sqrt(np.array(q1) / rho)
    import json
    gains = json.loads(out)["gains"]
    np.testing.assert_allclose(gains["Kp"], kp, rtol=1e-12)
    np.testing.assert_allclose(gains["Kd"], np.sqrt(2 * kp), rtol=1e-12)   # q2 = 0
    text = PUMA.read_text().replace("q1 = 1e6 ", f"q1 = {q1} ").replace("rho = 1.0 ", f"rho = {rho.tolist()} ")
    assert tomllib.loads(text)["design"]["q1"] == q1
    study = parse_study(text, PUMA.parent)
    np.testing.assert_allclose(study.gains().Kp, kp, rtol=1e-12)
    assert "LQR q1 = 10000..1e+06, q2 = 0, rho = 1..4" in study.summary()
    bad = text.replace(f"q1 = {q1} ", "q1 = [1e4, 1e6] ")
    with pytest.raises(ValueError, match=r"design.q1: must be one number or a list of 6 numbers"):
        parse_study(bad, PUMA.parent)


@pytest.mark.parametrize("argv, message", [
    (["design", "--Ts", "-0.01"], "--Ts: design.Ts_s must be > 0 s, got -0.01"),
    (["simulate", "--Ts", "-0.01"], "--Ts: design.Ts_s must be > 0 s, got -0.01"),
    (["simulate", "--mass-scale", "1", "2"],
     "--mass-scale: simulation.mismatch.mass_scale must be one number or a list of 6 numbers (one per joint), "
     "got a list of 2"),
    (["simulate", "--encoder-counts", "0"], "--encoder-counts: simulation.encoder_counts must be > 0 counts/rev, "
                                            "got 0"),
    (["design", "--delay", "-1"], "--delay: design.delays_samples[0] must be an integer >= 0 samples, got -1"),
    (["simulate", "--delay", "-1"], "--delay: simulation.delay_samples must be an integer >= 0 samples, got -1"),
    (["simulate", "--duration", "0.001"], "--duration: simulation.duration_s must be at least one sampling period "
                                          "(design.Ts_s = 0.01 s), got 0.001 s"),
    (["design", "--q1", "1e6", "--rho", "1", "0.5"], "--rho: design.rho must be one number or a list of 6 numbers"),
])
def test_an_error_names_the_option_and_the_key(capsys, argv, message):
    code, out, err = _run(capsys, *argv)
    assert (code, out) == (2, "")
    assert err.startswith(f"dfl {argv[0]}: error: {message}") and err.count("\n") == 1, err


def test_an_error_at_a_key_no_option_set_lists_the_options_given(capsys):
    code, _, err = _run(capsys, "design", "--Ts", "0.2", "--kp", "100", "--kd", "20")
    assert code == 2
    assert err.startswith("dfl design: error: design.prewarp_rad_s: prewarp_rad_s * Ts_s must be < pi")
    assert err.endswith(" (with --Ts 0.2, --kp 100, --kd 20)\n")


def test_simulate_builds_its_controller_once(capsys, monkeypatch):
    import dfl.study.options as options

    calls = []
    real = options.discretize_pd

    def counted(*args, **kwargs):
        calls.append(kwargs.get("method"))
        return real(*args, **kwargs)

    monkeypatch.setattr(options, "discretize_pd", counted)
    code, _, _ = _run(capsys, "simulate", "--duration", "0.05", "--method", "backward", "--Ts", "0.005")
    assert code == 0 and calls == ["backward"]


def test_the_deprecated_helpers_warn_and_agree():
    from dfl.cli import design_spec_from_args, gains_from_args, simulation_options_from_args

    study = load_study(PUMA)
    args = build_parser().parse_args(["simulate", "--Ts", "0.02", "--kp", "100", "--kd", "20"])
    with pytest.warns(DeprecationWarning):
        opts = simulation_options_from_args(study, args)
    with pytest.warns(DeprecationWarning):
        gains = gains_from_args(study, args)
    assert opts.Ts_s == 0.02 and float(gains.Kp[0]) == 100.0
    dargs = build_parser().parse_args(["design", "--delay", "3"])
    with pytest.warns(DeprecationWarning):
        assert design_spec_from_args(study, dargs).delays == (0, 3)


def test_the_console_script_points_at_main():
    import importlib
    from pathlib import Path

    pyproject = tomllib.loads((Path(__file__).resolve().parents[1] / "pyproject.toml").read_text())
    module, _, name = pyproject["project"]["scripts"]["dfl"].partition(":")
    assert getattr(importlib.import_module(module), name) is main
    import subprocess
    p = subprocess.run([sys.executable, "-m", "dfl.cli", "--version"], capture_output=True, text=True, timeout=120)
    assert p.returncode == 0 and p.stdout.startswith("dfl ")


@pytest.mark.parametrize("option", [["--Ts", "0.005"], ["--prewarp", "30"], ["--delay", "1"],
                                    ["--encoder-counts", "100"], ["--velocity", "backward_difference"]])
def test_an_option_the_continuous_loop_does_not_read_is_refused(tmp_path, capsys, option):
    """The continuous loop has no sampler, prewarping, delay, encoder or velocity estimate: each of
    these options changed nothing of its run (the same metrics to the last bit) and is refused."""
    out = tmp_path / "run"
    code, stdout, err = _run(capsys, "simulate", "--method", "continuous", "--duration", "0.05", *option,
                             "--out", str(out))
    assert code == 2 and stdout == "" and not out.exists()
    assert err.startswith(f"dfl simulate: error: {option[0]}: the continuous loop (--method continuous)")
    assert "tustin, prewarp, backward, filtered_tustin" in err
    # the same option with a digital method is taken
    assert main(["simulate", "--method", "prewarp", "--duration", "0.05", *option, "--json"]) == 0


def test_prewarp_with_another_method_is_refused(capsys):
    for argv, source in ((["--method", "backward"], "(--method)"), ([], "(the study's simulation.method)")):
        code, stdout, err = _run(capsys, "simulate", *argv, "--prewarp", "30", "--duration", "0.05")
        method = "backward" if argv else "tustin"
        assert code == 2 and stdout == ""
        assert err.strip() == (f"dfl simulate: error: --prewarp: only --method prewarp reads the prewarping "
                               f"frequency; the simulated method is {method} {source}")
    # a study that simulates the prewarped Tustin takes it without --method
    study = PUMA.read_text().replace('method = "tustin"', 'method = "prewarp"')
    args = build_parser().parse_args(["simulate", "--prewarp", "30"])
    from dfl.cli.simulate import _simulate_study
    assert _simulate_study(parse_study(study), args).simulation_options().prewarp_rad_s == 30.0


def test_the_digital_only_fields_are_what_the_continuous_loop_does_not_read():
    """dfl.study.options.DIGITAL_ONLY_FIELDS, the one table read by the continuous-loop refusal and the
    summary writer: each field changes a digital run (with the method that reads it) and leaves a
    continuous run bit-identical; the fields of the true plant change the continuous run."""
    import dataclasses

    from dfl.study.options import DIGITAL_ONLY_FIELDS, digital_only_keys

    study = load_study(PUMA)
    base = dataclasses.replace(study.simulation_options(), duration_s=0.05)
    changes = {"Ts_s": 0.005, "prewarp_rad_s": 30.0, "derivative_filter_tau_s": 1e-3, "delay_samples": 1,
               "encoder_counts": (100.0,) * 6, "velocity": "backward_difference"}
    reads = {"prewarp_rad_s": "prewarp", "derivative_filter_tau_s": "filtered_tustin"}
    assert set(DIGITAL_ONLY_FIELDS) == set(changes)

    def runs(opts, kind):
        r = getattr(study, f"simulate_{kind}")(options=opts)
        return np.concatenate([r.q.ravel(), r.V.ravel()])

    ref = runs(base, "continuous")
    for name, value in changes.items():
        opts = dataclasses.replace(base, method=reads.get(name, "tustin"))
        assert np.array_equal(runs(dataclasses.replace(opts, **{name: value}), "continuous"), ref), name
        digital = runs(opts, "digital")
        assert not np.array_equal(runs(dataclasses.replace(opts, **{name: value}), "digital"), digital), name
    for name, value in {"mass_scale": (1.2,) * 6, "payload_kg": 1.0, "coulomb": True,
                        "motor_scale": (("km", (0.9,) * 6),)}.items():
        assert not np.array_equal(runs(dataclasses.replace(base, **{name: value}), "continuous"), ref), name
    # a continuous run records them as None, a digital one as the options hold them
    assert base.recorded(("Ts_s", "velocity", "payload_kg"), continuous=True) == {
        "Ts_s": None, "velocity": None, "payload_kg": 0.0}
    assert base.recorded(("Ts_s", "velocity")) == {"Ts_s": 0.01, "velocity": "sampled"}
    # the refusal reads the same table: every simulate option that sets one of these keys
    refused = {o.option for o in OVERRIDES if "simulate" in o.commands and o.key in digital_only_keys()}
    assert refused == {"--Ts", "--prewarp", "--delay", "--encoder-counts", "--velocity"}
