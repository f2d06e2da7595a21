"""The numba rigid-body kernels of :mod:`dfl.models.compiled`, one algorithm per module.

* :mod:`~dfl.models.rigid_body.workspace` -- ``WORK_COLUMNS``, ``make_workspace``, the
  workspace layout, the joint rotations, the force transform to the parent, shape checks;
* :mod:`~dfl.models.rigid_body.rnea` -- Recursive Newton-Euler (inverse dynamics, bias, gravity);
* :mod:`~dfl.models.rigid_body.crba` -- Composite-Rigid-Body (the mass matrix);
* :mod:`~dfl.models.rigid_body.aba` -- Articulated-Body (forward dynamics with armature);
* :mod:`~dfl.models.rigid_body.dynamics` -- the public ``*_kernel`` dispatchers.

Import them from :mod:`dfl.models.compiled` (the model, :class:`~dfl.models.compiled.ChainParameters`,
and the documentation of the calls are there).

The cores (joint rotations, RNEA, CRBA, ABA) allocate nothing and are compiled without
numba's reference counting (:func:`dfl._numba_cache.njit_borrowed`), whoever calls them first.

numba checks a cached function against its own source file only, and these modules call
(and inline) each other's code: :func:`_drop_stale_cache` deletes the cache of every module
that calls into another one when any file of :data:`SOURCES` changed
(:func:`dfl._numba_cache.drop_stale_cache`), as numba did for the one file they were before.
"""

from __future__ import annotations

from pathlib import Path

from ..._numba_cache import configure as _configure_numba_cache

_configure_numba_cache()   # before the @njit(cache=True) decorators of the modules below

from . import aba, crba, dynamics, rnea  # noqa: E402

__all__ = ["SOURCES"]

#: The source files of the kernels, in the order their content is hashed.
SOURCES: tuple[Path, ...] = tuple(Path(__file__).with_name(f"{name}.py")
                                  for name in ("workspace", "rnea", "crba", "aba", "dynamics"))


def _drop_stale_cache() -> None:
    """Delete the numba cache of each kernel module that calls another one's code when a file of
    :data:`SOURCES` changed since it was written (``workspace`` calls none: numba's own check suffices)."""
    from ..._numba_cache import drop_stale_cache

    for stem, dispatcher in (("rnea", rnea._rnea_core), ("crba", crba._crba_core), ("aba", aba._aba_core),
                             ("dynamics", dynamics.rnea_kernel)):
        drop_stale_cache(dispatcher, stem, SOURCES)


_drop_stale_cache()
