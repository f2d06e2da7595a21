"""Where numba keeps dfl's compiled kernels: the user's cache directory, never the package.

numba's default writes each module's cache beside its source (``__pycache__``), which
for an installed package means inside site-packages: often read-only, shared between
users, and removed with the package. :func:`configure` points numba at
``<user cache>/dfl/numba`` instead, unless ``NUMBA_CACHE_DIR`` is set (numba reads it
itself, and it wins). numba keeps one subfolder per source directory below it, so
several checkouts or installs of dfl never share stale machine code.

The user cache is ``$XDG_CACHE_HOME`` or ``~/.cache`` on Linux, ``~/Library/Caches``
on macOS and ``%LOCALAPPDATA%`` on Windows.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path
from typing import Any

__all__ = ["default_cache_dir", "configure", "drop_stale_cache", "njit_borrowed", "njit_allocating", "is_cached",
           "COLD_START_NOTICE"]

#: What a command says before it compiles the kernels (``dfl simulate``, ``dfl reproduce``).
COLD_START_NOTICE = ("compiling the simulation kernels: the first run with this numba cache takes about half a "
                     "minute to a minute on two cores (up to 90 s for dfl reproduce); they are cached in {dir} "
                     "and later runs start in seconds")


def default_cache_dir() -> Path:
    """``<user cache>/dfl/numba`` for this platform (not created)."""
    if sys.platform == "win32":
        base = Path(os.environ.get("LOCALAPPDATA") or Path.home() / "AppData" / "Local")
    elif sys.platform == "darwin":
        base = Path.home() / "Library" / "Caches"
    else:
        base = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache")
    return base / "dfl" / "numba"


def configure() -> str:
    """Give numba a cache directory before dfl's kernels are decorated; return the one in use.

    ``NUMBA_CACHE_DIR`` (or a ``numba.config.CACHE_DIR`` set by the caller) is kept as it
    is; otherwise :func:`default_cache_dir`. Must run before the ``@njit(cache=True)``
    decorators of :mod:`dfl.models.rigid_body` (the kernels of :mod:`dfl.models.compiled`) and
    :mod:`dfl.simulate.kernels`, which is why both call it at import.
    """
    import numba

    config: Any = numba.config  # its settings are module attributes made at run time: no static types
    if not config.CACHE_DIR:
        config.CACHE_DIR = str(default_cache_dir())
    return str(config.CACHE_DIR)


def is_cached(dispatcher) -> bool:
    """Whether numba's on-disk cache holds an index for ``dispatcher`` (an ``@njit(cache=True)``
    function): its first call then loads machine code instead of compiling. False when numba's
    internals cannot tell (the answer only decides a notice or an optimization)."""
    try:
        # numba's private cache object, not in its stubs: getattr keeps it untyped
        return Path(getattr(dispatcher, "_cache")._cache_file._index_path).is_file()
    except Exception:
        return False


def njit_borrowed(func):
    """``numba.njit(cache=True)`` without the numba runtime's reference counting, for a kernel
    that only borrows the arrays it is given.

    numba's private ``_nrt=False`` option. With the runtime, numba emits an atomic increment
    and decrement for most arrays a kernel takes out of a tuple or slices (23 pairs in one
    :func:`dfl.simulate.plant_rhs._rhs`: ~0.2 us of its ~0.95 us). Without it numba refuses to
    compile an allocation or the return of an array the kernel was not given, so such a kernel
    cannot own an array, and the caller's references keep every array it sees alive. A callee
    that does not set the option is compiled with its caller's (numba inherits it); one that
    allocates must use :func:`njit_allocating`. numba's cache index does not record the option:
    a change here needs no cache drop (both settings compute the same numbers).
    """
    return _njit(func, False)


def njit_allocating(func):
    """``numba.njit(cache=True)`` with the runtime set explicitly: for a kernel that allocates
    and is called from an :func:`njit_borrowed` one (which would otherwise pass its setting on)."""
    return _njit(func, True)


def _njit(func, runtime: bool):
    import numba

    configure()
    options: dict[str, Any] = {"cache": True, "_nrt": runtime}   # ``_nrt``: private, not in numba's stubs
    return numba.njit(**options)(func)


def drop_stale_cache(dispatcher, stem: str, sources) -> None:
    """Delete module ``stem``'s numba cache when one of ``sources`` changed since it was written.

    numba checks a cached function against its own source file only. dfl's compiled
    loops call (and inline) code of other modules -- the rigid-body kernels each other's
    (``dfl.models.rigid_body``), the simulation kernels the rigid-body kernels (all of
    ``dfl.models.compiled.SOURCES``), the inductance loops (``dfl.simulate.electric``) the
    simulation kernels -- so an edit there (a new workspace layout, say) would leave stale
    machine code that writes past its buffers. A stamp of the sources' content next to the
    cache (``dfl_<stem>.sources.sha256``) decides; deleting the files makes numba compile
    afresh on the first call. Each module with compiled code that depends on another
    module's calls this once at import, after its decorators.

    Parameters
    ----------
    dispatcher : numba dispatcher
        Any ``@njit(cache=True)`` function of the module (it names the cache folder).
    stem : str
        The module's file name without ``.py`` (numba's cache files start with it).
    sources : iterable of path-like
        The source files the module's compiled code depends on.
    """
    import hashlib

    try:
        cache_dir = Path(getattr(dispatcher, "_cache")._cache_path)  # numba's private cache: not in its stubs
    except AttributeError:  # numba internals changed: nothing cached where we look
        return
    digest = hashlib.sha256()
    for source in sources:
        digest.update(Path(source).read_bytes())
    stamp = cache_dir / f"dfl_{stem}.sources.sha256"
    try:
        if stamp.is_file() and stamp.read_text() == digest.hexdigest():
            return
        for pattern in (f"{stem}.*.nbi", f"{stem}.*.nbc"):
            for stale in cache_dir.glob(pattern):
                stale.unlink(missing_ok=True)
        cache_dir.mkdir(parents=True, exist_ok=True)
        stamp.write_text(digest.hexdigest())
    except OSError:  # read-only install: numba then cannot cache either
        pass
