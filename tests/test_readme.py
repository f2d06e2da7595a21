"""The README's quick start stays true: two commands, and CI runs the test one verbatim."""

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def quick_start_commands():
    text = (ROOT / "README.md").read_text()
    section = text.split("## Quick start", 1)[1].split("\n## ", 1)[0]
    block = re.search(r"```bash\n(.*?)```", section, re.S).group(1)
    return [line for line in block.splitlines() if line.strip() and not line.startswith("#")]


def test_quick_start_is_two_commands_main_job_then_tests():
    commands = quick_start_commands()
    assert len(commands) == 2
    assert "dfl reproduce" in commands[0]
    assert "pytest" in commands[1]


def test_ci_runs_the_readme_test_command_verbatim():
    ci = (ROOT / ".ci" / "run").read_text().splitlines()
    assert quick_start_commands()[1] in ci


def test_python_tour_runs(tmp_path):
    text = (ROOT / "README.md").read_text()
    code = re.search(r"```python\n(.*?)```", text, re.S).group(1)
    assert 'reproduce(study, "out/puma560")' in code
    code = code.replace('reproduce(study, "out/puma560")',
                        f'reproduce(study, r"{tmp_path / "out"}", duration=0.1, long_duration=0.2)')
    code = code.replace("print(format_design_report(design))", "format_design_report(design)")
    namespace = {}
    exec(compile(code, "README.md", "exec"), namespace)
    assert (tmp_path / "out" / "report.md").is_file()
    assert namespace["run"].q.shape[1] == 6


def _tracked_files():
    import subprocess

    out = subprocess.run(["git", "ls-files", "-z"], cwd=ROOT, capture_output=True, check=True).stdout
    return [ROOT / f for f in out.decode().split("\0") if f]


def test_no_tracked_file_points_outside_the_repository():
    import shutil

    if shutil.which("git") is None or not (ROOT / ".git").exists():
        import pytest
        pytest.skip("not a git checkout")
    needles = ("../" + "shared", "shared" + "/docs")   # spelled in two parts: this file is tracked too
    offenders = []
    for path in _tracked_files():
        if path == ROOT / ".ci" / "run" or not path.is_file():
            continue
        text = path.read_bytes().decode("utf-8", errors="replace")
        offenders += [f"{path.relative_to(ROOT)}: {n}" for n in needles if n in text]
    assert offenders == []


def test_the_repository_ships_what_it_cites():
    for rel in ("docs/method.md", "docs/puma560-parameters.md", "tests/data/puma560-parameters.json"):
        assert (ROOT / rel).is_file(), rel
    method = (ROOT / "docs" / "method.md").read_text()
    for section in ("§1", "§2", "§3", "§4", "§5", "§6", "§7"):
        assert f"## {section}" in method
    for paper_section in ("Sect. II", "Sect. III", "Sect. IV", "Sect. V", "Sect. VI"):
        assert paper_section in method
    assert "Provenance" in (ROOT / "docs" / "puma560-parameters.md").read_text()


def test_ci_copies_the_checkout_and_checks_references():
    ci = (ROOT / ".ci" / "run").read_text()
    assert "mktemp -d" in ci and 'cd "$work"' in ci and "git grep" in ci and "shared" + "/docs" in ci


def test_the_parameter_dossier_gives_the_assumed_inductance_the_reports_use():
    """Issue 12: the PUMA 560's inductance is in the parameter dossier with its provenance, and its
    per-joint values are the ones dfl applies (L = R * ASSUMED_TIME_CONSTANT_S with the built-in R)."""
    import re

    import numpy as np

    import dfl
    from dfl.report.inductance import ASSUMED_TIME_CONSTANT_S

    text = (ROOT / "docs" / "puma560-parameters.md").read_text()
    row = re.search(r"^\| L \(mH\), \*\*assumed\*\* \|(.*)\|$", text, re.M)
    assert row is not None, "no row of assumed inductances in docs/puma560-parameters.md"
    L_doc = np.array([float(x) for x in row.group(1).split("|")]) * 1e-3
    R = dfl.puma560().motors.R
    assert np.abs(L_doc - R * ASSUMED_TIME_CONSTANT_S).max() < 1e-12
    assert "puma560-inductance.md" in text and "Source: none" in text
