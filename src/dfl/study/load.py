"""Reading a study: :func:`load_study` (a file), :func:`parse_study` (TOML text), :func:`build_study` (data).

Each validates the schema (structure, types, each section's values) and then builds the
:class:`~dfl.study.build.Study` (the joint count, the rules across sections, files and
joint limits); any problem is a :class:`~dfl.study.errors.StudyError` naming the key path
before anything runs.
"""

from __future__ import annotations

import tomllib
from pathlib import Path

from .build import Study
from .builtins import _validate_schema
from .errors import StudyError

__all__ = ["load_study", "parse_study", "build_study"]


def parse_study(text: str, base_dir: str | Path = ".", source: str = "<string>", *,
                allow_outside_limits: bool = False) -> Study:
    """Validate a study given as TOML text; relative paths resolve against ``base_dir``.

    ``allow_outside_limits=True`` acts as ``trajectory.check_limits = false`` (the
    command-line option ``--allow-outside-limits``).
    """
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise StudyError("", f"{source} is not valid TOML: {exc}") from None
    schema = _validate_schema(data)
    if allow_outside_limits:
        schema = schema.model_copy(update={"trajectory": schema.trajectory.model_copy(update={"check_limits": False})})
    return Study(schema, Path(base_dir), source)


def load_study(path: str | Path, *, allow_outside_limits: bool = False) -> Study:
    """Read and validate a study file (``allow_outside_limits``: see :func:`parse_study`).

    Raises
    ------
    StudyError
        With the key path, the value and what is allowed; nothing has run.
    """
    path = Path(path)
    if path.is_dir():
        raise StudyError("", f"study file {path} is a directory, not a TOML file")
    if not path.is_file():
        raise StudyError("", f"study file not found: {path}")
    try:
        raw = path.read_bytes()
    except PermissionError:
        raise StudyError("", f"study file {path} is not readable (permission denied)") from None
    except OSError as exc:
        raise StudyError("", f"study file {path} is not readable ({exc.strerror or exc})") from None
    if b"\x00" in raw:
        raise StudyError("", f"study file {path} is a binary file, not UTF-8 text, not a TOML file")
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise StudyError("", f"study file {path} is not UTF-8 text, not a TOML file (byte {exc.start})") from None
    return parse_study(text, path.parent, str(path), allow_outside_limits=allow_outside_limits)




def build_study(data: dict, base_dir, source: str, *, check: bool = True) -> Study:
    """Validate study data (as :func:`parse_study` does) and optionally :meth:`Study.check` it."""
    study = Study(_validate_schema(data), base_dir, source)
    return study.check() if check else study
