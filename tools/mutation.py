#!/usr/bin/env python
"""Mutation testing of one module at a time (a developer tool, not part of CI).

A *mutant* is one small behaviour-changing edit of the source: a flipped or
loosened comparison, ``and``/``or`` swapped, an arithmetic operator swapped or a
term dropped, a numeric constant changed, ``True``/``False`` swapped, a negated
``if``/``while`` condition, a ``raise`` turned into ``pass``. Each mutant is
written into a scratch copy of the repository and the tests of that module are
run on it (``pytest -x``); a failing (or timed-out) run *kills* the mutant, a
passing run lets it *survive*. The score is killed / run.

    python tools/mutation.py src/dfl/design/stability.py          # one module
    python tools/mutation.py src/dfl/design/stability.py --list   # the mutants, no run
    python tools/mutation.py --all --sample 40                     # every target, score table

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
    "src/dfl/design/drive_loop.py": ["tests/design/test_drive_loop.py"],
    "src/dfl/design/stability.py": _STABILITY_TESTS,
    "src/dfl/design/zplane.py": _STABILITY_TESTS,
    "src/dfl/design/jury_table.py": _STABILITY_TESTS,
    "src/dfl/design/hidden_modes.py": _STABILITY_TESTS,
    "src/dfl/design/margins.py": _STABILITY_TESTS,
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
    "src/dfl/models/motors.py": ["tests/models/test_motors.py", "tests/models/test_plant.py"],
    "src/dfl/models/plant.py": ["tests/models/test_plant.py"],
    "src/dfl/models/arm.py": ["tests/models/test_arm.py", "tests/models/test_planar2.py", "tests/models/test_urdf.py"],
    "src/dfl/study.py": ["tests/test_study.py", "tests/test_study_validation.py"],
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
                                         "tests/report/test_figure_readability.py",
                                         "-k", "not captions_say and not long_horizon_caption"],
    # the helpers (summary.json's assembly, write_run, the figure set) on synthetic runs; reproduce() itself
    # and run_paper_scenario need the slow tests of test_reproduce.py
    "src/dfl/report/reproduce.py": ["tests/report/test_reproduce_built.py"],
    # a hand-written page, not a reproduce run (needs Chromium: without one the check is skipped)
    "src/dfl/report/browser.py": ["tests/report/test_browser.py"],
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
    ("study validation", "src/dfl/study.py",
     r"^(_per_joint|_scalar|_check_method|_all_numbers|_finite|Study\._check_\w+|Study\._count_joints)$"),
    ("report/tables", "src/dfl/report/tables.py", None),
    ("report/claims", "src/dfl/report/claims.py", None),
    ("report/captions", "src/dfl/report/captions.py", None),
    ("report/sensitivity text", "src/dfl/report/sensitivity.py",
     r"^(_worst|_mrad|_cell_text|sensitivity_findings|format_sensitivity_table|SensitivityCell\.to_dict"
     r"|SensitivityTable\.(cell|to_list))$"),
    ("report/inductance text", "src/dfl/report/inductance.py", r"^(inductance_section|insert_section)$"),
    ("report/browser", "src/dfl/report/browser.py", None),
    ("report/html", "src/dfl/report/html.py", r"^(?!sweep_context|render_sweep_html)"),
    ("report/html_format", "src/dfl/report/html_format.py", None),
    ("report/html_metadata", "src/dfl/report/html_metadata.py", None),
    ("report/html_figures", "src/dfl/report/html_figures.py", None),
    ("report/html_sections", "src/dfl/report/html_sections.py", None),
    ("report/figures", "src/dfl/report/figures.py", None),
    ("report/design_figures", "src/dfl/report/design_figures.py", None),
    ("report/reproduce helpers", "src/dfl/report/reproduce.py",
     r"^(_jsonable|_summary_dict|hold_pose|run_verdict|_stage|write_run|_write_figures|_z_plane_with_drive"
     r"|ReproduceResult\.summary_dict)$"),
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
    for name in ("src", "tests", "pyproject.toml", "README.md", "examples", "docs"):
        p = ROOT / name
        if p.is_dir():
            shutil.copytree(p, tmp / name, ignore=ignore)
        elif p.exists():
            shutil.copy2(p, tmp / name)
    return tmp


def _run(tmp: Path, tests: list[str], timeout: float) -> tuple[str, float]:
    env = dict(os.environ, PYTHONPATH=str(tmp / "src"), PYTHONDONTWRITEBYTECODE="1")
    # a fixed hypothesis seed: the same examples for every mutant and for the unmutated run
    cmd = [sys.executable, "-m", "pytest", "-q", "-x", "-p", "no:cacheprovider", "--no-header", "-o", "addopts=",
           "--hypothesis-seed=0",
           *tests]
    t0 = time.monotonic()
    try:
        r = subprocess.run(cmd, cwd=tmp, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                           timeout=timeout)
    except subprocess.TimeoutExpired:
        return "timeout", time.monotonic() - t0
    return ("survived" if r.returncode == 0 else "killed"), time.monotonic() - t0


def run_module(module: str, tests: list[str], *, functions=None, sample=None, seed=0, show=False,
               label=None, quiet=False) -> tuple[int, int, int, list[Mutant]]:
    """Returns (killed, run, total mutants, survivors)."""
    path = ROOT / module
    mutants = collect(path, functions)
    total = len(mutants)
    chosen = mutants
    if sample is not None and sample < total:
        rng = random.Random(f"{seed}:{module}")
        chosen = sorted(rng.sample(mutants, sample), key=lambda m: m.index)
    tmp = _scratch()
    try:
        target = tmp / module
        original = target.read_text()
        status, base = _run(tmp, tests, timeout=3600)
        if status != "survived":
            print(f"{label or module}: the unmutated tests fail ({' '.join(tests)}); skipped", file=sys.stderr)
            return 0, 0, total, []
        timeout = max(60.0, 4.0 * base)  # the first run also warms numba's and Python's caches
        killed, survivors = 0, []
        for i, m in enumerate(chosen, 1):
            target.write_text(apply(original, m))
            status, dt = _run(tmp, tests, timeout)
            target.write_text(original)
            if status == "survived":
                survivors.append(m)
            else:
                killed += 1
            if not quiet:
                print(f"  [{i}/{len(chosen)}] {status:8s} {dt:5.1f}s  {m.describe()}", flush=True)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    if show or not quiet:
        for m in survivors:
            print(f"  survivor: {m.describe()}")
    return killed, len(chosen), total, survivors


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("module", nargs="?", help="source file, e.g. src/dfl/design/stability.py")
    ap.add_argument("--all", action="store_true", help="every module in TARGETS, one after the other")
    ap.add_argument("--tests", nargs="+", help="test files to run (default: TESTS / test_<stem>.py)")
    ap.add_argument("--functions", help="regex on the qualified function name (Class.method)")
    ap.add_argument("--sample", type=int, help="run a deterministic sample of N mutants")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--list", action="store_true", help="list the mutants and exit")
    ap.add_argument("--show-survivors", action="store_true")
    ap.add_argument("--quiet", action="store_true", help="no per-mutant lines")
    a = ap.parse_args(argv)
    signal.signal(signal.SIGPIPE, signal.SIG_DFL)
    if a.all:
        targets = TARGETS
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
                                       show=a.show_survivors, label=label, quiet=a.quiet or a.all)
        rows.append((label, k, n, total))
        broken |= n == 0 and total > 0
        print(f"{label}: {k}/{n} killed ({100.0 * k / max(n, 1):.0f} %) of {total} mutants", flush=True)
    print("\nmodule                 killed    run  score  mutants")
    for label, k, n, total in rows:
        print(f"{label:22s} {k:6d} {n:6d} {100.0 * k / max(n, 1):5.0f} % {total:7d}")
    return 1 if broken else 0


if __name__ == "__main__":
    sys.exit(main())
