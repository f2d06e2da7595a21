"""The built-in studies shipped in ``dfl/data`` and the validation of study data against the schema.

A built-in robot is a study file of the package (``dfl/data/<name>.toml``); ``[robot]
builtin = "<name>"`` in a study reuses its robot and, when absent, its motors and its
trajectory. Each is validated once per process and cached.
"""

from __future__ import annotations

import tomllib
from importlib import resources
from pathlib import Path

from pydantic import ValidationError

from .errors import StudyError, _translate
from .schema import BUILTIN_ROBOTS, StudySchema

__all__ = ["builtin_study_path", "builtin_robot_list"]


def _validate_schema(data: dict, *, n: int | None = None) -> StudySchema:
    """Validate study data; ``n``: also check every per-joint list against ``n`` joints.

    Raises
    ------
    StudyError
        The most specific problem, naming its key path.
    """
    try:
        return StudySchema.model_validate(data, context=None if n is None else {"n": n})
    except ValidationError as exc:
        raise _translate(exc, StudySchema) from None


def builtin_study_path(name: str) -> Path:
    """Path of a built-in study file shipped in the package."""
    if name not in BUILTIN_ROBOTS:
        raise StudyError("robot.builtin", f"unknown built-in robot {name!r}; available: {', '.join(BUILTIN_ROBOTS)}")
    return Path(str(resources.files("dfl") / "data" / f"{name}.toml"))


def builtin_robot_list() -> list[dict]:
    """The built-in robots: ``name``, ``description``, ``n_joints`` and ``source`` (DH table or URDF) each."""
    rows = []
    for name in BUILTIN_ROBOTS:
        schema = _builtin_schema(name)
        r = schema.robot
        n = len(r.dh) if r.dh is not None else len(r.joints or ())
        rows.append({"name": name, "description": schema.study.description or r.name or name, "n_joints": n,
                     "source": "DH table" if r.dh is not None else f"URDF {r.urdf}"})
    return rows



_BUILTIN_CACHE: dict[str, StudySchema] = {}


def _builtin_schema(name: str) -> StudySchema:
    """The validated study of a built-in robot (cached)."""
    if name not in _BUILTIN_CACHE:
        data = tomllib.loads(builtin_study_path(name).read_text())
        _BUILTIN_CACHE[name] = schema = _validate_schema(data)
        if schema.robot.n_joints is not None:
            _BUILTIN_CACHE[name] = _validate_schema(data, n=schema.robot.n_joints)
    return _BUILTIN_CACHE[name]
