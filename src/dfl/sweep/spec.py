"""The ``[sweep]`` section of a study file, as the sweep uses it: schema, key paths, validation, template.

The section is part of the study file, so its schema and its validation live with the
study's (:mod:`dfl.study.sweep_schema`, :mod:`dfl.study.sweep_check`); they are imported
here under their old names. Here: the template of ``dfl init --sweep`` and
:func:`build_study`.
"""

from __future__ import annotations

from ..study import template_text as study_template
from ..study.load import build_study
from ..study.sweep_check import SweepKey, apply_overrides, check_sweep, resolve_key, shown, study_data, support
from ..study.sweep_schema import (DEFAULT_SPEC_RAD, DEFAULT_SWEEP_ATOL, DEFAULT_SWEEP_RTOL, DISTRIBUTIONS, FAST_KEYS,
                                  NORMAL_TRUNCATION_SIGMAS, Distribution, SweepSection)

__all__ = ["SweepSection", "Distribution", "DISTRIBUTIONS", "FAST_KEYS", "SweepKey", "resolve_key",
           "apply_overrides", "study_data", "check_sweep", "NORMAL_TRUNCATION_SIGMAS",
           "DEFAULT_SPEC_RAD", "DEFAULT_SWEEP_RTOL", "DEFAULT_SWEEP_ATOL", "build_study", "support", "shown",
           "sweep_section_text", "template_text"]


def sweep_section_text() -> str:
    """The commented ``[sweep]`` section that ``dfl init --sweep`` appends to a study template."""
    from importlib import resources

    return (resources.files("dfl") / "data" / "sweep_section.toml").read_text()


def template_text() -> str:
    """The commented study template with a ``[sweep]`` section (what ``dfl init --sweep`` writes)."""
    return study_template() + sweep_section_text()
