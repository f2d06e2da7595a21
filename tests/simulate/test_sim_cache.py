"""numba's cache of the simulation kernels is dropped when a file they inline changes: the rigid-body
kernels, the bundles, the DOP853 tableau, or one of the kernels' own modules (kernels, loop_status,
plant_rhs, dop853_step, dop853_advance), which call and inline each other's code."""

import ast
import hashlib
import shutil
from pathlib import Path

import pytest

from dfl.models import compiled
from dfl.simulate import dop853_advance, dop853_step, electric, kernels, plant_rhs

SIMULATE = Path(kernels.__file__).parent

#: The kernels' own modules: each is one of kernels.SOURCES.
KERNEL_FILES = ("kernels.py", "loop_status.py", "plant_rhs.py", "dop853_step.py", "dop853_advance.py")

#: (cache file stem, one of its dispatchers): every module whose compiled code calls (and inlines)
#: code of another kernel file.
DEPENDENT = (("kernels", kernels.digital_run), ("plant_rhs", plant_rhs._rhs), ("dop853_step", dop853_step._dop853_step),
             ("dop853_advance", dop853_advance._advance), ("electric", electric.digital_run_electric))


def _drop_all():
    # the kernel modules' caches are dropped by kernels (their facade), the others' by themselves
    kernels._drop_stale_cache()
    electric._drop_stale_cache()


def test_stale_cache_is_dropped_and_stamped(tmp_path, monkeypatch):
    monkeypatch.setattr(kernels.digital_run._cache, "_cache_path", str(tmp_path))
    stale = tmp_path / "kernels.digital_run-1.py311.1.nbc"
    index = tmp_path / "kernels.digital_run-1.py311.nbi"
    other = tmp_path / "unrelated.nbi"
    for f in (stale, index, other):
        f.write_bytes(b"x")
    (tmp_path / "dfl_kernels.sources.sha256").write_text("an older source")
    kernels._drop_stale_cache()
    assert not stale.exists() and not index.exists() and other.exists()
    stamp = (tmp_path / "dfl_kernels.sources.sha256").read_text()
    assert len(stamp) == 64
    # a matching stamp keeps the cache
    stale.write_bytes(b"x")
    kernels._drop_stale_cache()
    assert stale.exists()


def test_every_module_compiling_against_the_kernels_drops_its_stale_cache(tmp_path, monkeypatch):
    # the inductance loops call the kernels' code: an edit of kernels.py or compiled.py must
    # drop their caches too, not only the kernels' own (the sweep's batch loop is Python)
    digest = hashlib.sha256()
    assert kernels.SOURCES == (*(SIMULATE / name for name in KERNEL_FILES), SIMULATE / "_dop853_tableau.py",
                               SIMULATE / "bundles.py", *compiled.SOURCES)
    for source in kernels.SOURCES:
        digest.update(source.read_bytes())
    for module, fn, stem in ((electric, electric.digital_run_electric, "electric"),):
        folder = tmp_path / stem
        folder.mkdir()
        monkeypatch.setattr(fn._cache, "_cache_path", str(folder))
        stale = folder / f"{stem}.{fn.__name__}-1.py311.1.nbc"
        other = folder / "kernels.digital_run-1.py311.1.nbc"     # another module's file: not this one's to drop
        for f in (stale, other):
            f.write_bytes(b"x")
        (folder / f"dfl_{stem}.sources.sha256").write_text("an older kernels.py")
        module._drop_stale_cache()
        assert not stale.exists() and other.exists()
        assert (folder / f"dfl_{stem}.sources.sha256").read_text() == digest.hexdigest()
        stale.write_bytes(b"x")
        module._drop_stale_cache()          # the stamp matches now: the cache stays
        assert stale.exists()


def _local_imports(path: Path) -> set[str]:
    """The modules of dfl.simulate that ``from .x import ...`` / ``from . import x`` in ``path`` name."""
    names = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom) and node.level == 1:
            names.update([node.module] if node.module else [a.name for a in node.names])
    return names


def test_sources_cover_every_file_the_kernels_compile_against():
    sources = set(kernels.SOURCES)
    assert len(sources) == len(kernels.SOURCES)                      # each once
    assert all(p.is_file() for p in kernels.SOURCES)
    # every module of dfl.simulate with compiled code, but electric.py (it compiles against the
    # kernels and drops its own cache: the kernels do not call it)
    njit = {p for p in SIMULATE.glob("*.py") if "numba.njit" in p.read_text()}
    assert njit - sources == {SIMULATE / "electric.py"}
    # and every module of dfl.simulate a kernel module imports (its constants and bundles are compiled in)
    for name in KERNEL_FILES:
        for module in _local_imports(SIMULATE / name):
            assert SIMULATE / f"{module}.py" in sources, (name, module)
    assert set(compiled.SOURCES) <= sources


@pytest.mark.parametrize("edited", KERNEL_FILES + ("_dop853_tableau.py", "bundles.py"))
def test_an_edit_of_a_kernel_file_drops_the_cache_of_every_module_that_inlines_it(edited, tmp_path, monkeypatch):
    # copies of the sources stand for the files, so that one can be edited
    copies = tmp_path / "src"
    copies.mkdir()
    assert len({p.name for p in kernels.SOURCES}) == len(kernels.SOURCES)
    monkeypatch.setattr(kernels, "SOURCES", tuple(Path(shutil.copy(p, copies / p.name)) for p in kernels.SOURCES))
    folders = {}
    for stem, fn in DEPENDENT:
        folder = folders[stem] = tmp_path / stem
        folder.mkdir()
        monkeypatch.setattr(fn._cache, "_cache_path", str(folder))
    _drop_all()                                   # stamps of the unedited sources
    for stem, fn in DEPENDENT:
        for name in (f"{stem}.{fn.__name__}-1.py311.1.nbc", f"{stem}.{fn.__name__}-1.py311.nbi", "other.f-1.py311.nbi"):
            (folders[stem] / name).write_bytes(b"x")
    _drop_all()                                   # nothing changed: every cache stays
    for stem, _fn in DEPENDENT:
        assert len(list(folders[stem].glob("*.nb*"))) == 3
    with (copies / edited).open("a") as f:
        f.write("# an edit\n")
    digest = hashlib.sha256()
    for source in kernels.SOURCES:
        digest.update(source.read_bytes())
    _drop_all()
    for stem, _fn in DEPENDENT:
        folder = folders[stem]
        assert sorted(p.name for p in folder.iterdir()) == [f"dfl_{stem}.sources.sha256", "other.f-1.py311.nbi"]
        assert (folder / f"dfl_{stem}.sources.sha256").read_text() == digest.hexdigest()
