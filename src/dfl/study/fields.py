"""The building blocks of the study schema: the frozen strict section base, per-joint values, documented fields.

Every field carries its unit and meaning (``json_schema_extra``), read by the generated
reference (:mod:`dfl.study.reference`) and by the sweep's key resolution.
"""

from __future__ import annotations

from typing import Any

from pydantic import BaseModel, ConfigDict, Field, ValidationInfo
from pydantic_core import PydanticUndefined

__all__ = ["Number", "PerJoint"]


class _Section(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=True, strict=True)


Number = float | int
PerJoint = Number | list[Number]


def _f(default=PydanticUndefined, *, unit: str = "", desc: str = "", kinds: tuple[str, ...] = (), typ: str = ""):
    """A field with a unit and a description (read by :func:`~dfl.study.reference.reference_markdown`)."""
    extra: dict[str, Any] = {"unit": unit}
    if typ:
        extra["type"] = typ
    if kinds:
        extra["kinds"] = list(kinds)
    return Field(default, description=desc, json_schema_extra=extra)


def _extra(field) -> dict[str, Any]:
    """A field's ``json_schema_extra``: the dict :func:`_f` writes (pydantic would also allow a callable)."""
    extra = field.json_schema_extra
    return extra if isinstance(extra, dict) else {}


def joint_count(info: ValidationInfo) -> int | None:
    """The number of joints the validation checks per-joint lists against (``context={"n": n}``), or None.

    A study is validated twice: first without knowing ``n`` (structure, types, each
    value's range), then, once the robot is resolved, with it (lengths of per-joint lists,
    one provenance label per joint).
    """
    ctx = info.context
    return ctx.get("n") if isinstance(ctx, dict) else None
