"""Start-up stays light: the CLI's parser and ``import dfl`` import none of the heavy
libraries (numba, pinocchio, scipy, matplotlib); the package ``__init__``s load their
public names lazily (PEP 562) and every name in an ``__all__`` still resolves.

Property tests (which modules a fresh process imported), not timed tests.
"""

import importlib
import subprocess
import sys

import pytest

HEAVY = ("numba", "pinocchio", "scipy", "matplotlib", "control")

PACKAGES = ("dfl", "dfl.models", "dfl.design", "dfl.control", "dfl.simulate", "dfl.compare")


def _imported_after(code: str) -> set[str]:
    probe = (code + "\nimport sys\nprint(' '.join(sorted({m.split('.')[0] for m in sys.modules})))\n")
    out = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, check=True, timeout=120)
    return set(out.stdout.split())


def test_dfl_help_imports_no_heavy_library():
    code = ("import runpy, sys\nsys.argv = ['dfl', '--help']\n"
            "try:\n    runpy.run_module('dfl', run_name='__main__', alter_sys=True)\n"
            "except SystemExit as exc:\n    assert exc.code in (0, None), exc.code\n")
    assert not _imported_after(code) & {*HEAVY, "numpy"}     # the parser needs no array library either


def test_import_dfl_and_its_packages_imports_no_heavy_library():
    assert not _imported_after("import " + ", ".join(PACKAGES)) & set(HEAVY)


@pytest.mark.parametrize("package", PACKAGES)
def test_every_public_name_resolves(package):
    module = importlib.import_module(package)
    for name in module.__all__:
        assert getattr(module, name) is not None, name
    assert set(module.__all__) <= set(dir(module))
    with pytest.raises(AttributeError):
        module.no_such_name  # noqa: B018


def test_dfl_validate_of_the_builtin_study_imports_neither_pinocchio_nor_scipy_signal_nor_matplotlib():
    # the validation builds the arm's description, the plant (its inertia check from the DH table's
    # bounds), the design spec, trajectory and controller; none needs pinocchio's model
    code = ("import contextlib, io, sys\nfrom dfl.cli import main\nfrom dfl.study import builtin_study_path\n"
            "with contextlib.redirect_stdout(io.StringIO()) as out:\n"
            "    assert main(['validate', str(builtin_study_path('puma560'))]) == 0\n"
            "assert out.getvalue().splitlines()[0].endswith(': valid'), out.getvalue()\n"
            "print(' '.join(m for m in sys.modules if m.startswith(('pinocchio', 'scipy', 'matplotlib', 'numba'))))\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, timeout=120)
    imported = set(out.stdout.split())
    assert not {m for m in imported if m.split(".")[0] in ("pinocchio", "matplotlib", "numba")}, imported
    assert not {m for m in imported if m == "scipy.signal" or m.startswith("scipy.signal.")}, imported


def test_reproduce_imports_matplotlib_only_for_its_figures():
    # what dfl reproduce imports until the perturbation table's workers are forked (the report modules, the
    # table, the inductance study, the figure helpers the captions use): no matplotlib, so the workers are
    # forked without it and this process imports it while they run
    code = ("import dfl.cli.paper, dfl.report.reproduce, dfl.report.inductance, dfl.report.sensitivity, "
            "dfl.report.figures, dfl.report.captions, dfl.sweep.points")
    assert "matplotlib" not in _imported_after(code)
    assert "matplotlib" in _imported_after(code + "\nimport dfl.report.figures as f\nf._figure()")
