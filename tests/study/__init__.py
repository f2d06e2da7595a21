"""Tests of the study validation, one file per module of ``dfl.study`` (mirrored)."""
