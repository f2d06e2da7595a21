#!/usr/bin/env python
"""Mutation testing of one module at a time (a developer tool, not part of CI).

A *mutant* is one small behaviour-changing edit of the source: a flipped or
loosened comparison, ``and``/``or`` swapped, an arithmetic operator swapped or a
term dropped, a numeric constant changed, ``True``/``False`` swapped, a negated
``if``/``while`` condition, a ``raise`` turned into ``pass``. Each mutant is
written into a scratch copy of the repository and the tests of that module are
run on it (``pytest -x``); a failing (or timed-out) run *kills* the mutant, a
passing run lets it *survive*. The score is killed / run.

Two things make a mutant cheap without changing its verdict. (1) One coverage run of the
unmutated tests records which test executed each line (and in which phase); a mutant then
runs only the tests that execute its statement (all tests of a file where the statement runs
in a fixture's set-up, which that file's tests may share; every test where it runs at import),
and a statement no test executes survives without a run (``--no-select``: every test, every
time). (2) Each pytest runs in a fork of this process, which has imported numpy, scipy, numba,
pytest and hypothesis once (never ``dfl``: each child imports the mutated tree afresh;
``--no-fork``: a new interpreter per run). Times printed are CPU seconds of the test runs.

    python tools/mutation.py src/dfl/design/stability.py          # one module
    python tools/mutation.py src/dfl/design/stability.py --list   # the mutants, no run
    python tools/mutation.py --all --sample 40                     # every target, score table
    python tools/mutation.py --all --only design/ models/ --sample 60 --show-survivors

Options: ``--tests`` overrides the test files (default: ``TESTS`` below, else
``tests/**/test_<stem>.py``), ``--sample N`` runs a deterministic sample of N
mutants spread over the file (``--seed``), ``--functions REGEX`` restricts the
mutants to functions whose qualified name matches, ``--show-survivors`` prints
each surviving edit. Run it with the project's Python and ``PYTHONPATH`` unset
or pointing at this tree's ``src``; the scratch copy is put first on the path.
Exit status 1 if the unmutated tests of a module fail (that module is skipped).
"""

from __future__ import annotations

import argparse
import ast
import os
import random
import resource
import re
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent

# test_jury_verdict_equals_root_test is left out: hypothesis (seed 0 among others) finds a
# polynomial with a six-fold root at 0.75 that jury() calls singular (its first-order
# rounding bound is 1e7 times the actual error there), so the unmutated run fails
_STABILITY_TESTS = ["tests/design/test_stability.py",
                    "--deselect", "tests/design/test_stability.py::test_jury_verdict_equals_root_test"]

# the pages and their parts on a hand-built summary.json (test_html.py runs a `dfl reproduce`: a minute a mutant)
_HTML_TESTS = ["tests/report/test_html_parts.py", "tests/report/test_html_built.py"]

#: Tests that exercise each target module (those that import it, directly or through
#: its package). Paths relative to the repository root.
TESTS = {
    "src/dfl/design/gains.py": ["tests/design/test_gains.py", "tests/design/test_frequency.py"],
    "src/dfl/design/frequency.py": ["tests/design/test_frequency.py"],
    "src/dfl/design/sampling.py": ["tests/design/test_sampling.py"],
    "src/dfl/design/discretize.py": ["tests/design/test_discretize.py"],
    # the inductance and PID loop matrices are checked against the simulated loops there
    "src/dfl/design/drive_loop.py": ["tests/design/test_drive_loop.py", "tests/simulate/test_inductance.py",
                                     "tests/control/test_pid.py"],
    "src/dfl/design/stability.py": _STABILITY_TESTS + ["tests/design/test_loop_analysis.py",
                                                       "tests/design/test_zplane.py"],
    "src/dfl/design/zplane.py": _STABILITY_TESTS + ["tests/design/test_zplane.py", "tests/design/test_margins.py"],
    "src/dfl/design/jury_table.py": _STABILITY_TESTS + ["tests/design/test_jury_table.py"],
    "src/dfl/design/hidden_modes.py": _STABILITY_TESTS + ["tests/design/test_hidden_modes.py"],
    "src/dfl/design/margins.py": _STABILITY_TESTS + ["tests/design/test_margins.py"],
    "src/dfl/design/pipeline.py": ["tests/design/test_pipeline.py"],
    "src/dfl/design/spec.py": ["tests/design/test_pipeline.py"],
    "src/dfl/design/result.py": ["tests/design/test_pipeline.py"],
    "src/dfl/design/design_report.py": ["tests/design/test_pipeline.py"],
    "src/dfl/report/html.py": _HTML_TESTS,
    "src/dfl/report/html_metadata.py": _HTML_TESTS,
    "src/dfl/report/html_format.py": _HTML_TESTS,
    "src/dfl/report/html_figures.py": _HTML_TESTS,
    "src/dfl/report/html_sections.py": _HTML_TESTS,
    "src/dfl/simulate/trajectories.py": ["tests/simulate/test_sim_trajectories.py"],
    "src/dfl/simulate/trajectory_types.py": ["tests/simulate/test_sim_trajectories.py"],
    "src/dfl/simulate/trajectory_csv.py": ["tests/simulate/test_sim_trajectories.py"],
    "src/dfl/simulate/trajectory_limits.py": ["tests/simulate/test_sim_trajectories.py"],
    "src/dfl/models/rigid_body/workspace.py": ["tests/models/test_compiled.py"],
    "src/dfl/models/rigid_body/rnea.py": ["tests/models/test_compiled.py"],
    "src/dfl/models/rigid_body/crba.py": ["tests/models/test_compiled.py"],
    "src/dfl/models/rigid_body/aba.py": ["tests/models/test_compiled.py"],
    "src/dfl/models/rigid_body/dynamics.py": ["tests/models/test_compiled.py"],
    "src/dfl/models/motors.py": ["tests/models/test_motors.py", "tests/models/test_plant.py",
                                 "tests/models/test_plant_singular.py"],
    "src/dfl/models/plant.py": ["tests/models/test_plant.py", "tests/models/test_plant_singular.py"],
    "src/dfl/models/arm.py": ["tests/models/test_arm.py", "tests/models/test_planar2.py", "tests/models/test_urdf.py",
                             "tests/models/test_arm_details.py"],
    "src/dfl/models/urdf.py": ["tests/models/test_urdf_parsing.py", "tests/models/test_urdf.py",
                               "tests/models/test_urdf_real_arms.py"],
    "src/dfl/models/builtin.py": ["tests/models/test_builtin.py", "tests/models/test_urdf_real_arms.py",
                                 "tests/models/test_arm.py"],
    "src/dfl/models/inertia.py": ["tests/models/test_inertia.py", "tests/models/test_arm.py"],
    "src/dfl/report/tables.py": ["tests/report/test_tables.py"],
    "src/dfl/report/claims.py": ["tests/report/test_claims.py"],
    "src/dfl/report/captions.py": ["tests/report/test_captions.py"],
    # the pure-Python parts (findings, markdown, cells) on hand-built tables: no simulation
    "src/dfl/report/sensitivity.py": ["tests/report/test_sensitivity.py", "-k", "built"],
    # the text (section, insertion) on hand-built data; inductance_study itself needs the slow tests
    "src/dfl/report/inductance.py": ["tests/report/test_inductance_report.py", "-k", "built"],
    # synthetic runs (tests/report/synthetic_runs.py), checked through the Figure objects' data
    "src/dfl/report/figures.py": ["tests/report/test_figures_built.py"],
    # a small design (run_design); the readability tests that need a `dfl reproduce` are left out
    "src/dfl/report/design_figures.py": ["tests/report/test_design_figures.py",
                                         "tests/report/test_design_figure_legibility.py",
                                         "tests/report/test_figure_readability.py",
                                         "-k", "not captions_say and not long_horizon_caption"],
    # the helpers (summary.json's assembly, write_run) on synthetic runs; reproduce() itself
    # and run_paper_scenario need the slow tests of test_reproduce.py
    "src/dfl/report/reproduce.py": ["tests/report/test_reproduce_built.py"],
    # the figure set (which figures, their titles, the forked process's share) on synthetic runs
    "src/dfl/report/reproduce_figures.py": ["tests/report/test_reproduce_built.py"],
    # a hand-written page, not a reproduce run (needs Chromium: without one the check is skipped)
    "src/dfl/report/browser.py": ["tests/report/test_browser.py"],
    # the sweep's table cells and sentences on hand-built summaries (tests/sweep runs a sweep)
    "src/dfl/report/sweep_text.py": ["tests/report/test_sweep_text.py"],
    # hold_pose on the paper's study (the figure list has no mutant)
    "src/dfl/report/scenario.py": ["tests/report/test_reproduce_built.py"],
    # the study validation: its mirrored tests (tests/study, the fastest to fail), the value checks, the whole
    # files, the command line's bad inputs and the [sweep] validation
    **{f"src/dfl/study/{m}.py": ["tests/study", "tests/test_study_validation.py", "tests/test_bad_inputs.py",
                                 "tests/test_study.py", "tests/sweep/test_sweep_spec.py"]
       for m in ("schema", "fields", "checks", "errors", "build", "sweep_schema", "sweep_check")},
}

#: ``--all``: (label, module, function regex or None).
TARGETS = [
    ("design/gains", "src/dfl/design/gains.py", None),
    ("design/frequency", "src/dfl/design/frequency.py", None),
    ("design/sampling", "src/dfl/design/sampling.py", None),
    ("design/discretize", "src/dfl/design/discretize.py", None),
    ("design/drive_loop", "src/dfl/design/drive_loop.py", None),
    ("design/stability", "src/dfl/design/stability.py", None),
    ("design/zplane", "src/dfl/design/zplane.py", None),
    ("design/jury_table", "src/dfl/design/jury_table.py", None),
    ("design/hidden_modes", "src/dfl/design/hidden_modes.py", None),
    ("design/margins", "src/dfl/design/margins.py", None),
    ("design/pipeline", "src/dfl/design/pipeline.py", None),
    ("design/spec", "src/dfl/design/spec.py", None),
    ("design/result", "src/dfl/design/result.py", None),
    ("design/design_report", "src/dfl/design/design_report.py", None),
    ("models/motors", "src/dfl/models/motors.py", None),
    ("models/plant", "src/dfl/models/plant.py", None),
    ("models/arm", "src/dfl/models/arm.py", None),
    ("models/urdf", "src/dfl/models/urdf.py", None),
    ("models/builtin", "src/dfl/models/builtin.py", None),
    ("models/inertia", "src/dfl/models/inertia.py", None),
    ("report/tables", "src/dfl/report/tables.py", None),
    ("report/claims", "src/dfl/report/claims.py", None),
    ("report/captions", "src/dfl/report/captions.py", None),
    ("report/sensitivity text", "src/dfl/report/sensitivity.py",
     r"^(_worst|_mrad|_cell_text|sensitivity_findings|format_sensitivity_table|SensitivityCell\.to_dict"
     r"|SensitivityTable\.(cell|to_list))$"),
    ("report/inductance text", "src/dfl/report/inductance.py", r"^(inductance_section|insert_section)$"),
    ("report/browser", "src/dfl/report/browser.py", None),
    ("report/sweep_text", "src/dfl/report/sweep_text.py", None),
    ("report/scenario", "src/dfl/report/scenario.py", None),
    ("report/html", "src/dfl/report/html.py", r"^(?!sweep_context|render_sweep_html)"),
    ("report/html_format", "src/dfl/report/html_format.py", None),
    ("report/html_metadata", "src/dfl/report/html_metadata.py", None),
    ("report/html_figures", "src/dfl/report/html_figures.py", None),
    ("report/html_sections", "src/dfl/report/html_sections.py", None),
    ("report/figures", "src/dfl/report/figures.py", None),
    ("report/design_figures", "src/dfl/report/design_figures.py", None),
    ("report/reproduce helpers", "src/dfl/report/reproduce.py",
     r"^(_jsonable|_summary_dict|hold_pose|run_verdict|_stage|write_run|ReproduceResult\.summary_dict)$"),
    ("report/reproduce_figures", "src/dfl/report/reproduce_figures.py", None),
    ("study/schema", "src/dfl/study/schema.py", None),
    ("study/fields", "src/dfl/study/fields.py", None),
    ("study/checks", "src/dfl/study/checks.py", None),
    ("study/errors", "src/dfl/study/errors.py", None),
    # build.py's checks: the robot's resolution, the joint count, the rules across sections, the
    # trajectory's limits and the translation of the library's errors (not the builders)
    ("study/build (checks)", "src/dfl/study/build.py",
     r"^Study\.(__init__|_resolve_robot|_count_joints|arm|motors_section|trajectory_section|simulation_method"
     r"|_check_\w+|_build_trajectory|check)(\.within)?$"),
    ("study/sweep_schema", "src/dfl/study/sweep_schema.py", None),
    ("study/sweep_check", "src/dfl/study/sweep_check.py", None),
]

_CMP_SWAP = {ast.Lt: ast.LtE, ast.LtE: ast.Lt, ast.Gt: ast.GtE, ast.GtE: ast.Gt, ast.Eq: ast.NotEq,
             ast.NotEq: ast.Eq, ast.Is: ast.IsNot, ast.IsNot: ast.Is, ast.In: ast.NotIn, ast.NotIn: ast.In}
_BIN_SWAP = {ast.Add: ast.Sub, ast.Sub: ast.Add, ast.Mult: ast.Div, ast.Div: ast.Mult, ast.Pow: ast.Mult,
             ast.FloorDiv: ast.Div, ast.Mod: ast.FloorDiv, ast.BitAnd: ast.BitOr, ast.BitOr: ast.BitAnd}


@dataclass(frozen=True)
class Mutant:
    index: int
    line: int
    col: int
    end_line: int
    end_col: int
    original: str
    replacement: str
    kind: str
    function: str

    def describe(self) -> str:
        return f"L{self.line} [{self.kind}] {self.function}: {self.original!r} -> {self.replacement!r}"


def _offset(lines_start: list[int], line: int, col: int) -> int:
    return lines_start[line - 1] + col


class _Collector(ast.NodeVisitor):
    """Walks the tree, recording mutation sites; skips docstrings, f-strings, annotations,
    ``__all__`` and the arguments of ``raise`` (error messages)."""

    def __init__(self, source: str):
        self.src = source
        self.lines = source.splitlines(keepends=True)
        self.starts = [0]
        for ln in self.lines:
            self.starts.append(self.starts[-1] + len(ln))
        self.scope: list[str] = []
        self.sites: list[tuple] = []

    def seg(self, node) -> str:
        return ast.get_source_segment(self.src, node) or ""

    def add(self, node, replacement: str, kind: str):
        if getattr(node, "end_lineno", None) is None:
            return
        orig = self.seg(node)
        if not orig or orig == replacement:
            return
        self.sites.append((node.lineno, node.col_offset, node.end_lineno, node.end_col_offset, orig,
                           replacement, kind, ".".join(self.scope) or "<module>"))

    # scopes
    def _scoped(self, node):
        self.scope.append(node.name)
        body = node.body
        if body and isinstance(body[0], ast.Expr) and isinstance(getattr(body[0], "value", None), ast.Constant) \
                and isinstance(body[0].value.value, str):
            body = body[1:]
        for d in getattr(node, "decorator_list", []):
            self.visit(d)
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
            for dflt in node.args.defaults + [d for d in node.args.kw_defaults if d is not None]:
                self.visit(dflt)
        for st in body:
            self.visit(st)
        self.scope.pop()

    visit_FunctionDef = visit_AsyncFunctionDef = visit_ClassDef = _scoped

    def visit_Module(self, node):
        body = node.body
        if body and isinstance(body[0], ast.Expr) and isinstance(getattr(body[0], "value", None), ast.Constant):
            body = body[1:]
        for st in body:
            self.visit(st)

    def visit_JoinedStr(self, node):
        return

    def visit_AnnAssign(self, node):
        if node.value is not None:
            self.visit(node.value)

    def visit_Assign(self, node):
        if any(isinstance(t, ast.Name) and t.id == "__all__" for t in node.targets):
            return
        self.generic_visit(node)

    def visit_Raise(self, node):
        self.add(node, "pass", "raise->pass")

    def visit_Expr(self, node):
        if isinstance(node.value, ast.Constant) and isinstance(node.value.value, str):
            return
        self.generic_visit(node)

    # mutations
    def visit_Compare(self, node):
        for i, op in enumerate(node.ops):
            new = _CMP_SWAP.get(type(op))
            if new is not None:
                m = ast.Compare(left=node.left, ops=list(node.ops), comparators=node.comparators)
                m.ops[i] = new()
                self.add(node, "(" + ast.unparse(m) + ")", "compare")
        self.generic_visit(node)

    def visit_BoolOp(self, node):
        other = ast.Or() if isinstance(node.op, ast.And) else ast.And()
        self.add(node, "(" + ast.unparse(ast.BoolOp(op=other, values=node.values)) + ")", "and/or")
        self.generic_visit(node)

    def visit_BinOp(self, node):
        new = _BIN_SWAP.get(type(node.op))
        if new is not None:
            self.add(node, "(" + ast.unparse(ast.BinOp(left=node.left, op=new(), right=node.right)) + ")", "operator")
        if isinstance(node.op, (ast.Add, ast.Sub)):
            self.add(node, "(" + self.seg(node.left) + ")", "drop term")
        self.generic_visit(node)

    def visit_AugAssign(self, node):
        new = _BIN_SWAP.get(type(node.op))
        if new is not None:
            self.add(node, ast.unparse(ast.AugAssign(target=node.target, op=new(), value=node.value)), "operator")
        self.generic_visit(node)

    def visit_UnaryOp(self, node):
        if isinstance(node.op, ast.Not):
            self.add(node, "(" + self.seg(node.operand) + ")", "drop not")
        elif isinstance(node.op, ast.USub) and not isinstance(node.operand, ast.Constant):
            self.add(node, "(" + self.seg(node.operand) + ")", "drop minus")
        self.generic_visit(node)

    def visit_If(self, node):
        self.add(node.test, "not (" + self.seg(node.test) + ")", "negate if")
        self.generic_visit(node)

    visit_While = visit_If

    def visit_IfExp(self, node):
        self.add(node.test, "(not (" + self.seg(node.test) + "))", "negate if")
        self.generic_visit(node)

    def visit_Constant(self, node):
        v = node.value
        if isinstance(v, bool):
            self.add(node, repr(not v), "constant")
        elif isinstance(v, int):
            self.add(node, repr(v + 1), "constant")
        elif isinstance(v, float):
            self.add(node, repr(v * 2.0 if v != 0.0 else 1.0), "constant")


def collect(path: Path, functions: str | None = None) -> list[Mutant]:
    src = path.read_text()
    c = _Collector(src)
    c.visit(ast.parse(src))
    pat = re.compile(functions) if functions else None
    out = []
    for site in sorted(set(c.sites)):
        if pat is not None and not pat.search(site[7]):
            continue
        out.append(Mutant(len(out), *site))
    return out


def apply(src: str, m: Mutant) -> str:
    lines = src.splitlines(keepends=True)
    starts = [0]
    for ln in lines:
        starts.append(starts[-1] + len(ln))
    a = _offset(starts, m.line, m.col)
    b = _offset(starts, m.end_line, m.end_col)
    assert src[a:b] == m.original, (m, src[a:b])
    return src[:a] + m.replacement + src[b:]


def default_tests(module: str) -> list[str]:
    if module in TESTS:
        return TESTS[module]
    stem = Path(module).stem
    return sorted(str(p.relative_to(ROOT)) for p in ROOT.glob(f"tests/**/test_{stem}.py"))


def _scratch() -> Path:
    # inside the tree's build/ (git-ignored), so that tests finding files above the
    # repository find them from the copy too
    (ROOT / "build").mkdir(exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix="mutation-", dir=ROOT / "build"))
    ignore = shutil.ignore_patterns(".git", ".venv", "mutants", ".hypothesis", ".pytest_cache", "out", "*.egg-info")
    # tools/: tests run some of its scripts (tools/gen_builtin_arms.py --check)
    for name in ("src", "tests", "tools", "pyproject.toml", "README.md", "examples", "docs"):
        p = ROOT / name
        if p.is_dir():
            shutil.copytree(p, tmp / name, ignore=ignore)
        elif p.exists():
            shutil.copy2(p, tmp / name)
    return tmp


def _preload() -> None:
    """Import the third-party libraries the tests use in this process, before any fork: each
    mutant's pytest then starts from a copy of it (``os.fork``) instead of a new interpreter.
    Nothing of ``dfl`` is imported here, so each child imports the mutated tree afresh."""
    for name in ("numpy", "scipy.linalg", "scipy.signal", "scipy.integrate", "scipy.optimize", "numba",
                 "matplotlib", "hypothesis", "pytest", "_pytest.python", "coverage"):
        try:
            __import__(name)
        except ImportError:  # pragma: no cover - an optional library the tests skip without
            pass


class _TestContexts:
    """pytest plugin: records which test (node id) and phase executed each line, as coverage contexts
    ``<nodeid>|setup``, ``<nodeid>|call``, ``<nodeid>|teardown``; lines run outside any test
    (imports at collection: module constants, default arguments, class bodies) keep the empty context."""

    def __init__(self, cov):
        self.cov = cov

    def _switch(self, item, phase):
        self.cov.switch_context(f"{item.nodeid}|{phase}")

    def pytest_runtest_setup(self, item):
        self._switch(item, "setup")

    def pytest_runtest_call(self, item):
        self._switch(item, "call")

    def pytest_runtest_teardown(self, item):
        self._switch(item, "teardown")

    def pytest_runtest_logfinish(self, nodeid, location):
        self.cov.switch_context("")


def _pytest_args(tests: list[str]) -> list[str]:
    # a fixed hypothesis seed: the same examples for every mutant and for the unmutated run
    return ["-q", "-x", "-p", "no:cacheprovider", "--no-header", "-o", "addopts=", "--hypothesis-seed=0", *tests]


def _concurrency() -> list[str]:
    """Coverage's ``concurrency``: threads, and greenlets where the library is installed -- playwright's
    sync API runs the code inside ``with sync_playwright()`` in a greenlet, whose lines a plain trace
    misses (they would count as executed by no test and survive without a run)."""
    try:
        import greenlet  # noqa: F401
    except ImportError:
        return ["thread"]
    return ["thread", "greenlet"]


def _child(tmp: Path, tests: list[str], coverage_of: Path | None, data_file: Path | None) -> int:
    """In the forked child: run pytest on the scratch copy ``tmp`` (its ``src`` first on the path)."""
    os.setpgid(0, 0)
    devnull = os.open(os.devnull, os.O_WRONLY)
    os.dup2(devnull, 1)
    os.dup2(devnull, 2)
    os.chdir(tmp)
    here = {str(ROOT / "src"), str(ROOT / "tools"), str(ROOT)}
    sys.path[:] = [str(tmp / "src")] + [p for p in sys.path if p not in here and p != ""]
    os.environ["PYTHONPATH"] = str(tmp / "src")
    os.environ["PYTHONDONTWRITEBYTECODE"] = "1"
    sys.dont_write_bytecode = True
    import pytest
    if coverage_of is None:
        return int(pytest.main(_pytest_args(tests)))
    import coverage
    cov = coverage.Coverage(data_file=str(data_file), include=[str(coverage_of)], branch=False,
                            concurrency=_concurrency())
    cov.start()
    try:
        rc = int(pytest.main(_pytest_args(tests), plugins=[_TestContexts(cov)]))
    finally:
        cov.stop()
        cov.save()
    return rc


def _run_forked(tmp: Path, tests: list[str], timeout: float, coverage_of=None, data_file=None) -> tuple[str, float]:
    t0 = resource.getrusage(resource.RUSAGE_CHILDREN)
    pid = os.fork()
    if pid == 0:  # child
        code = 3
        try:
            code = _child(tmp, tests, coverage_of, data_file)
        finally:
            os._exit(code)
    deadline = time.monotonic() + timeout
    status = None
    while status is None:
        done, st = os.waitpid(pid, os.WNOHANG)
        if done:
            status = st
        elif time.monotonic() > deadline:
            try:
                os.killpg(pid, signal.SIGKILL)
            except ProcessLookupError:
                pass
            os.waitpid(pid, 0)
            return "timeout", _cpu_since(t0)
        else:
            time.sleep(0.02)
    rc = os.waitstatus_to_exitcode(status)
    return ("survived" if rc == 0 else "killed"), _cpu_since(t0)


def _cpu_since(t0) -> float:
    t1 = resource.getrusage(resource.RUSAGE_CHILDREN)
    return (t1.ru_utime - t0.ru_utime) + (t1.ru_stime - t0.ru_stime)


def _run_subprocess(tmp: Path, tests: list[str], timeout: float) -> tuple[str, float]:
    env = dict(os.environ, PYTHONPATH=str(tmp / "src"), PYTHONDONTWRITEBYTECODE="1")
    cmd = [sys.executable, "-m", "pytest", *_pytest_args(tests)]
    t0 = resource.getrusage(resource.RUSAGE_CHILDREN)
    try:
        r = subprocess.run(cmd, cwd=tmp, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                           timeout=timeout)
    except subprocess.TimeoutExpired:
        return "timeout", _cpu_since(t0)
    return ("survived" if r.returncode == 0 else "killed"), _cpu_since(t0)


def _statement_lines(tree: ast.AST) -> list[tuple[int, int]]:
    """(first, last) line of each statement's own code: a simple statement's lines, or a compound
    statement's header (``if``/``while`` test, ``for`` target, ``def`` line with its defaults)."""
    out = []
    for node in ast.walk(tree):
        if isinstance(node, ast.stmt):
            last = node.end_lineno or node.lineno
            body = getattr(node, "body", None)
            if isinstance(body, list) and body:
                first_body = body[0]
                last = max(node.lineno, min(last, getattr(first_body, "lineno", last) - 1))
            out.append((node.lineno, last))
    return out


class _Selection:
    """Which tests a mutant needs, from one coverage run of the unmutated tests.

    A test that never executes a mutated line runs exactly as on the unmutated code, so it cannot
    kill the mutant. The tests kept are those whose call executed a line of the mutated statement;
    where a line ran in a fixture's set-up or tear-down (its result may be shared with the other tests
    of that file), every test of those files; where it ran outside any test (at import: module
    constants, defaults, class bodies), every test. A statement no test executes needs no run: it
    survives.
    """

    def __init__(self, contexts_by_line: dict[int, set[str]], statements: list[tuple[int, int]],
                 tests: list[str]):
        self.by_line = contexts_by_line
        self.statements = statements
        self.tests = tests
        # options among the test arguments (``--deselect NODEID``) go with every selection
        self.options = [t for i, t in enumerate(tests)
                        if t.startswith("-") or (i > 0 and tests[i - 1] in ("--deselect", "-k", "-m"))]

    def lines(self, m: Mutant) -> set[int]:
        lines = set(range(m.line, m.end_line + 1))
        for a, b in self.statements:  # the statements the edit lies in (their header lines)
            if a <= m.line <= b or a <= m.end_line <= b or (m.line <= a and b <= m.end_line):
                lines.update(range(a, b + 1))
        return lines

    def tests_for(self, m: Mutant) -> list[str] | None:
        """Test arguments for pytest, or None: no test executes the mutant."""
        contexts: set[str] = set()
        for ln in self.lines(m):
            contexts |= self.by_line.get(ln, set())
        if not contexts:
            return None
        if "" in contexts:
            return self.tests
        calls, files = [], set()
        for c in sorted(contexts):
            nodeid, _, phase = c.rpartition("|")
            if phase == "call":
                calls.append(nodeid)
            else:
                files.add(nodeid.split("::")[0])
        keep = [t for t in calls if t.split("::")[0] not in files]
        return sorted(files) + keep + self.options


def _coverage_map(tmp: Path, module: str, tests: list[str], timeout: float) -> tuple[str, float, dict]:
    data_file = tmp / ".mutation-coverage"
    status, dt = _run_forked(tmp, tests, timeout, coverage_of=tmp / module, data_file=data_file)
    if status != "survived":
        return status, dt, {}
    import coverage
    data = coverage.CoverageData(basename=str(data_file))
    data.read()
    by_line: dict[int, set[str]] = {}
    for fname in data.measured_files():
        if Path(fname).resolve() == (tmp / module).resolve():
            for ln, ctxs in data.contexts_by_lineno(fname).items():
                by_line[ln] = set(ctxs)
    return status, dt, by_line


def run_module(module: str, tests: list[str], *, functions=None, sample=None, seed=0, show=False,
               label=None, quiet=False, select=True, fork=True) -> tuple[int, int, int, list[Mutant]]:
    """Returns (killed, run, total mutants, survivors).

    ``select``: run only the tests that execute the mutated statement (:class:`_Selection`);
    ``fork``: run each pytest in a fork of this process (third-party imports done once).
    Neither changes a mutant's verdict, only the time it takes.
    """
    path = ROOT / module
    mutants = collect(path, functions)
    total = len(mutants)
    chosen = mutants
    if sample is not None and sample < total:
        rng = random.Random(f"{seed}:{module}")
        chosen = sorted(rng.sample(mutants, sample), key=lambda m: m.index)
    if fork:
        _preload()
    tmp = _scratch()
    try:
        target = tmp / module
        original = target.read_text()
        if fork:
            status, base = _run_forked(tmp, tests, timeout=3600)
        else:
            status, base = _run_subprocess(tmp, tests, timeout=3600)
        if status != "survived":
            print(f"{label or module}: the unmutated tests fail ({' '.join(tests)}); skipped", file=sys.stderr)
            return 0, 0, total, []
        timeout = max(60.0, 4.0 * base)  # the first run also warms numba's and Python's caches
        selection = None
        if select:
            status, _, by_line = _coverage_map(tmp, module, tests, timeout=3600)
            if status != "survived":
                print(f"{label or module}: the coverage run failed; running every test per mutant", file=sys.stderr)
            else:
                selection = _Selection(by_line, _statement_lines(ast.parse(original)), tests)
        killed, survivors = 0, []
        cpu = 0.0
        timeouts = 0
        for i, m in enumerate(chosen, 1):
            run_tests = tests if selection is None else selection.tests_for(m)
            if run_tests is None:
                status, dt, note = "survived", 0.0, "  (no test executes it)"
            else:
                target.write_text(apply(original, m))
                if fork:
                    status, dt = _run_forked(tmp, run_tests, timeout)
                else:
                    status, dt = _run_subprocess(tmp, run_tests, timeout)
                target.write_text(original)
                note = ""
            cpu += dt
            if status == "survived":
                survivors.append(m)
            else:
                killed += 1
                timeouts += status == "timeout"
            if not quiet:
                print(f"  [{i}/{len(chosen)}] {status:8s} {dt:5.1f}s cpu  {m.describe()}{note}", flush=True)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    if timeouts:
        print(f"  {timeouts} of the {killed} kills were timeouts (a loaded machine can time out a surviving "
              f"mutant: re-run those)")
    if not quiet:
        print(f"  CPU time of the mutant runs: {cpu:.0f} s (unmutated run: {base:.1f} s)")
    if show or not quiet:
        for m in survivors:
            print(f"  survivor: {m.describe()}")
    return killed, len(chosen), total, survivors


def wilson(k: int, n: int, z: float = 1.959964) -> tuple[float, float]:
    """Wilson score interval (95 % by default) of a proportion k/n."""
    if n == 0:
        return 0.0, 1.0
    p = k / n
    d = 1.0 + z * z / n
    c = (p + z * z / (2 * n)) / d
    h = z * ((p * (1 - p) / n + z * z / (4 * n * n)) ** 0.5) / d
    return max(0.0, c - h), min(1.0, c + h)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("module", nargs="?", help="source file, e.g. src/dfl/design/stability.py")
    ap.add_argument("--all", action="store_true", help="every module in TARGETS, one after the other")
    ap.add_argument("--only", nargs="+", metavar="LABEL",
                    help="with --all: the targets whose label starts with one of these (e.g. design/ models/)")
    ap.add_argument("--tests", nargs="+", help="test files to run (default: TESTS / test_<stem>.py)")
    ap.add_argument("--functions", help="regex on the qualified function name (Class.method)")
    ap.add_argument("--sample", type=int, help="run a deterministic sample of N mutants")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--list", action="store_true", help="list the mutants and exit")
    ap.add_argument("--show-survivors", action="store_true")
    ap.add_argument("--quiet", action="store_true", help="no per-mutant lines")
    ap.add_argument("--no-select", action="store_true",
                    help="run every test of the module on each mutant (default: only those executing it)")
    ap.add_argument("--no-fork", action="store_true",
                    help="a new interpreter per pytest run (default: a fork of this one)")
    a = ap.parse_args(argv)
    signal.signal(signal.SIGPIPE, signal.SIG_DFL)
    if a.all:
        targets = [t for t in TARGETS if not a.only or any(t[0].startswith(o) for o in a.only)]
    elif a.module:
        mod = str(Path(a.module).resolve().relative_to(ROOT)) if Path(a.module).is_absolute() else a.module
        targets = [(mod, mod, a.functions)]
    else:
        ap.error("give a module or --all")
    if a.list:
        for label, mod, fn in targets:
            ms = collect(ROOT / mod, fn)
            print(f"{label}: {len(ms)} mutants")
            for m in ms:
                print("  " + m.describe())
        return 0
    rows = []
    broken = False
    for label, mod, fn in targets:
        tests = a.tests or default_tests(mod)
        print(f"{label}: {' '.join(tests)}", flush=True)
        k, n, total, surv = run_module(mod, tests, functions=fn, sample=a.sample, seed=a.seed,
                                       show=a.show_survivors, label=label, quiet=a.quiet or a.all,
                                       select=not a.no_select, fork=not a.no_fork)
        rows.append((label, k, n, total))
        broken |= n == 0 and total > 0
        print(f"{label}: {k}/{n} killed ({100.0 * k / max(n, 1):.0f} %) of {total} mutants", flush=True)
    print(f"\nsample {a.sample if a.sample is not None else 'all'}, seed {a.seed}")
    print("module                 killed    run  score   95 % (Wilson)  mutants")
    for label, k, n, total in rows:
        lo, hi = wilson(k, n)
        print(f"{label:22s} {k:6d} {n:6d} {100.0 * k / max(n, 1):5.0f} %  {100 * lo:5.1f}-{100 * hi:5.1f} %"
              f" {total:7d}")
    return 1 if broken else 0


if __name__ == "__main__":
    sys.exit(main())
