"""numba's cache of the simulation kernels is dropped when the rigid-body kernels they inline change."""

from dfl.simulate import kernels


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
    # the inductance loops and the sweep's batch loop call the kernels' code: an edit of
    # kernels.py or compiled.py must drop their caches too, not only the kernels' own
    import hashlib
    from pathlib import Path

    from dfl.models import compiled
    from dfl.simulate import electric
    from dfl.sweep import batch

    digest = hashlib.sha256()
    assert kernels.SOURCES == (Path(kernels.__file__), Path(kernels.__file__).with_name("_dop853_tableau.py"),
                               Path(kernels.__file__).with_name("bundles.py"), *compiled.SOURCES)
    for source in kernels.SOURCES:
        digest.update(source.read_bytes())
    for module, fn, stem in ((electric, electric.digital_run_electric, "electric"),
                             (batch, batch.digital_batch, "batch")):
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
