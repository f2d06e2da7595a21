"""Helpers of the study validation tests: a valid two-joint study to change, and its first error."""

from __future__ import annotations

import pytest
from test_study import base  # tests/ is on the path (this folder is a package)

from dfl.study import StudyError
from dfl.study.builtins import _validate_schema

__all__ = ["base", "changed", "schema_error", "message"]


def changed(**sections) -> dict:
    """tests/test_study.py's valid two-joint study with some keys replaced: ``changed(motors={"R": -1.0})``.

    A value ``None`` deletes the key, a section ``None`` the section.
    """
    d = base()
    for name, keys in sections.items():
        if keys is None:
            d.pop(name, None)
            continue
        sec = d.setdefault(name, {})
        for k, v in keys.items():
            if v is None:
                sec.pop(k, None)
            else:
                sec[k] = v
    return d


def schema_error(data: dict, n: int | None = None) -> StudyError:
    """The :class:`StudyError` of validating ``data`` against the schema (``n``: with the joint count)."""
    with pytest.raises(StudyError) as err:
        _validate_schema(data, n=n)
    return err.value


def message(data: dict, n: int | None = None) -> str:
    """``"key.path: message"`` of the schema's error on ``data``; checks that the path leads the text."""
    err = schema_error(data, n)
    text = str(err)
    assert text == (f"{err.path}: {err.message}" if err.path else err.message)
    return text
