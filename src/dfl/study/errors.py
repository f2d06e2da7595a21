"""Study errors: :class:`StudyError` and the translation of pydantic's errors into it.

Every problem with a study file is reported as a :class:`StudyError` naming the key
path (``motors.R[3]``), the value and what is allowed. Pydantic reports structure and
type errors with a location tuple; :func:`_translate` turns the most specific one into
a key path and a sentence ("did you mean" for unknown keys). The value checks of the
schema (:mod:`dfl.study.schema`) raise a :class:`StudyError` whose path is relative to
the field or section that raised it; :func:`_translate` prefixes pydantic's location.
"""

from __future__ import annotations

import difflib
import typing
from typing import Any

from pydantic import BaseModel, ValidationError

__all__ = ["StudyError"]


class StudyError(ValueError):
    """An invalid study file. ``path`` is the key path (``"motors.R[3]"``)."""

    def __init__(self, path: str, message: str):
        self.path = path
        self.message = message
        super().__init__(f"{path}: {message}" if path else message)

    def __reduce__(self):
        # pickled by its arguments (a forked worker sends it back so): the default, by ``args``
        # (the joined text alone), cannot call __init__ again
        return type(self), (self.path, self.message)


def _join(path: str, inner: str) -> str:
    """``path`` followed by a key path relative to it (``"R[1]"``, ``"[1]"``, ``""``)."""
    if not inner:
        return path
    if not path or inner.startswith("["):
        return path + inner
    return f"{path}.{inner}"


def _raised(err: Any) -> StudyError | None:
    """The :class:`StudyError` a schema validator raised, if that is what pydantic reports."""
    exc = (err.get("ctx") or {}).get("error")
    return exc if err["type"] == "value_error" and isinstance(exc, StudyError) else None



# --------------------------------------------------------------------- errors
_TYPE_WORDS = {
    "float_type": "a number", "int_type": "an integer", "int_from_float": "an integer",
    "list_type": "a list", "string_type": "a string", "bool_type": "true or false",
    "dict_type": "a table", "model_type": "a table", "model_attributes_type": "a table",
    "finite_number": "a finite number",
}


def _is_tag(part) -> bool:
    return isinstance(part, str) and ("[" in part or part in ("float", "int", "str", "bool", "list")
                                      or part.startswith(("list", "literal", "function")))


def _loc_to_path(loc, keep_last: bool = False) -> str:
    out = ""
    for k, part in enumerate(loc):
        if isinstance(part, int):
            out += f"[{part}]"
        elif _is_tag(part) and not (keep_last and k == len(loc) - 1):
            continue  # union-branch tags that pydantic inserts
        else:
            out += ("." if out else "") + str(part)
    return out


def _model_in(ann) -> type[BaseModel] | None:
    stack = [ann]
    while stack:
        c = stack.pop()
        if isinstance(c, type) and issubclass(c, BaseModel):
            return c
        stack.extend(getattr(c, "__args__", ()))
    return None


def _fields_at(schema: type[BaseModel], loc) -> list[str]:
    model: Any = schema
    table = False  # the previous part is a table of sections (``dict[str, Model]``): this part is one of its keys
    for part in loc[:-1]:
        if table:
            table = False
            continue
        if isinstance(part, int) or _is_tag(part):
            continue
        field = getattr(model, "model_fields", {}).get(part)
        if field is None:
            return []
        model = _model_in(field.annotation)
        if model is None:
            return []
        table = typing.get_origin(field.annotation) is dict
    return list(getattr(model, "model_fields", {}))


def _shown(value) -> str:
    if isinstance(value, dict):
        return "a table"
    if isinstance(value, bool):
        return "true" if value else "false"
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


def _translate(exc: ValidationError, schema: type[BaseModel]) -> StudyError:
    errors = exc.errors()
    # Structure and types first (a value check of a file that is not well-formed is beside the point),
    # then the first value check that failed, in the order of the file's sections and keys.
    structure = [e for e in errors if _raised(e) is None]
    if not structure:
        err = errors[0]
        raised = _raised(err)
        assert raised is not None
        return StudyError(_join(_loc_to_path(err["loc"]), raised.path), raised.message)
    errors = structure
    # Prefer the most specific error: for unions pydantic reports one per branch.
    err = max(errors, key=lambda e: (e["type"] == "extra_forbidden", len(_loc_to_path(e["loc"]))))
    path = _loc_to_path(err["loc"], keep_last=err["type"] == "extra_forbidden")
    if err["type"] == "extra_forbidden":
        key = str(err["loc"][-1])
        allowed = _fields_at(schema, err["loc"])
        guess = difflib.get_close_matches(key, allowed, n=1, cutoff=0.5)
        if not guess:
            lowered = {a.lower(): a for a in allowed}
            guess = [lowered[key.lower()]] if key.lower() in lowered else []
        hint = f"; did you mean {guess[0]!r}?" if guess else "."
        return StudyError(path, f"unknown key {key!r}{hint} Allowed keys: {', '.join(allowed)}")
    if err["type"] == "missing":
        return StudyError(path, "required key is missing")
    same = [e for e in errors if _loc_to_path(e["loc"]) == path]
    if err["type"] == "literal_error":
        return StudyError(path, f"{err['msg']} (got {_shown(err.get('input'))})")
    words = []
    for e in same:
        if e["type"] == "literal_error":
            w: str | None = "one of " + str((e.get("ctx") or {}).get("expected", "the allowed values"))
        else:
            w = _TYPE_WORDS.get(e["type"])
        if w and w not in words:
            words.append(w)
    if "a number" in words and "an integer" in words:
        words.remove("an integer")
    if words:
        return StudyError(path, f"must be {' or '.join(words)}, got {_shown(err.get('input'))}")
    return StudyError(path, f"{err['msg']} (got {_shown(err.get('input'))})")


