"""The rigid-body kernels live in several files (dfl.models.rigid_body) that call and inline each
other's code; numba checks a cached function against its own file only, so each module that calls
another one drops its cache when any of the kernels' files changed, and compiled.SOURCES lists them all
for the compiled code elsewhere that depends on them."""

import hashlib
from pathlib import Path

from dfl.models import compiled, rigid_body
from dfl.models.rigid_body import aba, crba, dynamics, rnea

# (module stem, one of its dispatchers): the modules whose compiled code calls another module's
DEPENDENT = (("rnea", rnea._rnea_core), ("crba", crba._crba_core), ("aba", aba._aba_core),
             ("dynamics", dynamics.rnea_kernel))


def test_sources_are_every_file_of_the_model_and_its_kernels():
    folder = Path(rigid_body.__file__).parent
    kernel_files = {p for p in folder.glob("*.py") if p.name != "__init__.py"}
    assert set(rigid_body.SOURCES) == kernel_files
    assert len(rigid_body.SOURCES) == len(kernel_files)            # each once
    assert compiled.SOURCES == (Path(compiled.__file__), *rigid_body.SOURCES)
    assert all(p.is_file() for p in compiled.SOURCES)


def test_a_change_of_any_kernel_file_drops_the_cache_of_every_module_calling_another(tmp_path, monkeypatch):
    digest = hashlib.sha256()
    for source in rigid_body.SOURCES:
        digest.update(source.read_bytes())
    folders = {}
    for stem, fn in DEPENDENT:
        folder = folders[stem] = tmp_path / stem
        folder.mkdir()
        monkeypatch.setattr(fn._cache, "_cache_path", str(folder))
        for name in (f"{stem}.{fn.__name__}-1.py311.1.nbc", f"{stem}.{fn.__name__}-1.py311.nbi",
                     "workspace._joint_rotations-1.py311.nbi"):   # the last: another module's, not to drop
            (folder / name).write_bytes(b"x")
        (folder / f"dfl_{stem}.sources.sha256").write_text("an older aba.py")
    rigid_body._drop_stale_cache()
    for stem, fn in DEPENDENT:
        folder = folders[stem]
        assert sorted(p.name for p in folder.iterdir()) == [f"dfl_{stem}.sources.sha256",
                                                            "workspace._joint_rotations-1.py311.nbi"]
        assert (folder / f"dfl_{stem}.sources.sha256").read_text() == digest.hexdigest()
        (folder / f"{stem}.{fn.__name__}-1.py311.nbi").write_bytes(b"x")
    rigid_body._drop_stale_cache()          # the stamps match now: the caches stay
    for stem, fn in DEPENDENT:
        assert (folders[stem] / f"{stem}.{fn.__name__}-1.py311.nbi").exists()
