"""The order of dfl reproduce's runs around a precompiling child (run_paper_scenario): the
continuous runs first while the child compiles the digital loop, the ``while_compiling`` hook
once before the first digital run (only while the child still compiles; its failure only costs
the optimization), ``on_digital_ready`` once after the first digital run; without a child the
digital runs first and no hook. And the kernels the hook compiles for the inductance section
(``inductance.compile_kernels``) are those of that section's runs (same argument types)."""

import pytest
from numba import typeof

import dfl.simulate
from dfl.report import reproduce as rp
from dfl.simulate import _precompile

CONTINUOUS = ["simulate continuous", "simulate continuous_long"]
DIGITAL = ["simulate digital_tustin", "simulate digital_prewarp", "simulate digital_tustin_long",
           "simulate digital_prewarp_long"]


class _Child:
    """A precompiling child as run_paper_scenario sees it (no pipes)."""

    stdin = stdout = None

    def __init__(self, log, compiling):
        self.log, self.compiling = log, compiling

    def poll(self):
        return None if self.compiling else 0

    def wait(self, timeout=None):
        self.log.append("wait")
        return 0


@pytest.fixture
def log(monkeypatch):
    events: list[str] = []

    def run(*args, **kwargs):
        events.append("run")
        return object()

    monkeypatch.setattr(dfl.simulate, "simulate_continuous", run)
    monkeypatch.setattr(dfl.simulate, "simulate_digital", run)
    monkeypatch.setattr(_precompile, "parent_handshake", lambda child, study: events.append("handshake"))
    return events


def _scenario(log, precompile, hook):
    def progress(text, fraction):
        if text.startswith("simulate "):
            log.append(text)

    rp.run_paper_scenario(duration=0.05, long_duration=0.1, precompile=precompile, progress=progress,
                          on_digital_ready=lambda: log.append("ready"), while_compiling=hook)
    return [e for e in log if e != "run"]


@pytest.mark.parametrize("hook_fails", [False, True])
def test_with_a_compiling_child_the_continuous_runs_come_first_and_the_hook_runs_once(log, hook_fails):
    def hook():
        log.append("hook")
        if hook_fails:
            raise RuntimeError("a failing hook only costs the optimization")

    events = _scenario(log, _Child(log, compiling=True), hook)
    assert events == ["handshake", *CONTINUOUS, "hook", "wait", DIGITAL[0], "ready", *DIGITAL[1:]]
    assert log.count("run") == 6


def test_a_child_done_before_the_digital_runs_gets_no_hook(log):
    events = _scenario(log, _Child(log, compiling=False), lambda: log.append("hook"))
    assert events == ["handshake", *CONTINUOUS, "wait", DIGITAL[0], "ready", *DIGITAL[1:]]


def test_without_a_child_the_digital_runs_come_first_and_no_hook(log):
    events = _scenario(log, None, lambda: log.append("hook"))
    assert events == [DIGITAL[0], "ready", *DIGITAL[1:], *CONTINUOUS]


@pytest.mark.parametrize("L", [None, "[2.1e-3, 2.1e-3, 2.1e-3, 4.0e-3, 4.0e-3, 4.0e-3]"], ids=["assumed", "study"])
def test_compile_kernels_makes_the_specializations_of_the_inductance_runs(monkeypatch, L):
    # the held-voltage integrators of the section's runs, without and with the current states:
    # every argument-type tuple of the study's calls was made by compile_kernels (nothing left
    # to compile in the forked process that runs the section)
    from dfl.report.inductance import compile_kernels, inductance_study
    from dfl.simulate import electric, kernels
    from dfl.study import builtin_study_path, parse_study

    path = builtin_study_path("puma560")
    text = path.read_text() if L is None else path.read_text().replace("L = 0.0", f"L = {L}")
    study = parse_study(text, path.parent, "inductance")
    phase = ["compile"]
    seen: dict = {("compile", "rigid"): set(), ("compile", "electric"): set(), ("study", "rigid"): set(),
                  ("study", "electric"): set()}
    for module, name, kind in ((kernels, "integrate_held", "rigid"), (electric, "integrate_held_electric", "electric")):
        real = getattr(module, name)

        def spy(*args, _real=real, _kind=kind):
            seen[phase[0], _kind].add(tuple(typeof(a) for a in args))
            return _real(*args)

        monkeypatch.setattr(module, name, spy)
    compile_kernels(study)
    phase[0] = "study"
    inductance_study(study, duration=0.03, sweep=(1e-3,))
    for kind in ("rigid", "electric"):
        assert len(seen["compile", kind]) == 1
        assert seen["study", kind] == seen["compile", kind]
