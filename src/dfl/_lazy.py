"""Lazy package attributes (PEP 562): a package's public names load on first use.

``import dfl`` or ``python -m dfl --help`` then import neither numba, pinocchio, scipy nor
matplotlib; a name such as ``dfl.puma560`` imports its submodule when first read. Each
package ``__init__`` keeps a ``TYPE_CHECKING`` import of its names for type checkers and
calls :func:`lazy_attributes` once::

    __getattr__, __dir__ = lazy_attributes(__name__, globals(), {"Plant": ".models", ...})

A module that needs a heavy library only in some of its functions names it with
:func:`lazy_module` (``pin = lazy_module("pinocchio")``): the library is imported when one
of its names is first read.
"""

from __future__ import annotations

import importlib
import types
from collections.abc import Callable
from typing import Any

__all__ = ["lazy_attributes", "lazy_module"]


def lazy_attributes(package: str, namespace: dict, names: dict[str, str]
                    ) -> tuple[Callable[[str], Any], Callable[[], list[str]]]:
    """The module-level ``__getattr__`` and ``__dir__`` of a package with lazy names.

    Parameters
    ----------
    package : str
        The package's ``__name__``.
    namespace : dict
        Its ``globals()``: a name is stored there once loaded, so later reads are plain.
    names : dict
        Public name -> relative submodule that defines it (``".models"``).
    """

    def __getattr__(name: str) -> Any:
        try:
            module = names[name]
        except KeyError:
            raise AttributeError(f"module {package!r} has no attribute {name!r}") from None
        value = getattr(importlib.import_module(module, package), name)
        namespace[name] = value
        return value

    def __dir__() -> list[str]:
        return sorted(set(namespace) | set(names))

    return __getattr__, __dir__


class _LazyModule(types.ModuleType):
    """Stands for a module not imported yet; reading a name imports it (see :func:`lazy_module`)."""

    def __init__(self, target: str):
        super().__init__(f"<lazy {target}>")
        self.__dict__["_lazy_target"] = target

    def __getattr__(self, name: str) -> Any:
        value = getattr(importlib.import_module(self.__dict__["_lazy_target"]), name)
        self.__dict__[name] = value   # later reads are plain attribute reads
        return value


def lazy_module(name: str) -> types.ModuleType:
    """A stand-in for module ``name`` that imports it when one of its names is first read.

    ``pin = lazy_module("pinocchio")`` at module level, then ``pin.crba(...)`` as usual:
    pinocchio is imported at the first ``pin.<name>``, not when the module is. Each name
    read is kept on the stand-in, so later reads cost what a module attribute read costs.
    (A name the module rebinds after its first read keeps its first value here.)
    """
    return _LazyModule(name)
