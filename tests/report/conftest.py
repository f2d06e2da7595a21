"""Fixtures of the report tests: a short ``dfl reproduce`` run shared by the report.html tests (HTML
content and the browser check), a short ``dfl compare``, and the PUMA 560's study, design and drive
loops for the figure tests (a module's own fixture of the same name takes precedence)."""

import pytest

SHORT_DURATION = 0.3  # s: every run, figure, claim and the page are produced
SHORT_LONG_DURATION = 0.6  # s: the long horizon of the perturbation table, kept short


@pytest.fixture(scope="session")
def short_reproduce(tmp_path_factory):
    """Output directory of ``dfl.report.reproduce.reproduce`` over 0.3 s (long horizon 0.6 s), and its result."""
    from dfl.report.reproduce import reproduce

    out = tmp_path_factory.mktemp("html") / "out"
    result = reproduce(out_dir=out, duration=SHORT_DURATION, long_duration=SHORT_LONG_DURATION)
    return out, result


@pytest.fixture(scope="session")
def short_compare(tmp_path_factory):
    """Output directory of a small ``dfl compare`` (two controllers, two move times)."""
    from dfl.cli import main

    out = tmp_path_factory.mktemp("cmp") / "out"
    assert main(["compare", "--controllers", "pid_gravity,fl_backward", "--move-times", "2,0.85",
                 "--out", str(out)]) == 0
    return out


@pytest.fixture(scope="module")
def study():
    """The built-in PUMA 560 study."""
    from dfl.study import builtin_study_path, load_study

    return load_study(builtin_study_path("puma560"))


@pytest.fixture(scope="module")
def design(study):
    """The study's design (:func:`dfl.design.run_design`)."""
    from dfl.design import run_design

    return run_design(study.design_spec())


@pytest.fixture(scope="module")
def drive(study, design):
    """The design's loops on the electrically driven arm at the hold pose."""
    from dfl.design import analyze_drive_loops
    from dfl.report.reproduce import hold_pose

    return analyze_drive_loops(design, study.plant(), hold_pose(study), velocity=study.simulation_options().velocity)
