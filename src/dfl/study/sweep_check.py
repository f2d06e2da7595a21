"""The ``[sweep]`` section of a study file: dotted key paths, distributions, validation.

A sweep varies fields *of the study file itself*, named by their dotted key path
(``"design.Ts_s"``, ``"simulation.mismatch.payload_kg"``)::

    [sweep]
    seed = 2026
    runs = 500                      # random draws per grid point
    [sweep.grid]                    # full factorial
    "design.Ts_s" = [0.005, 0.01, 0.02]
    "simulation.method" = ["tustin", "backward"]
    [sweep.random]                  # one draw per run (per joint where the field is per joint)
    "simulation.mismatch.mass_scale" = { uniform = [0.8, 1.2] }
    "simulation.mismatch.km_scale" = { normal = [1.0, 0.05], clip = [0.8, 1.2] }

:func:`check_sweep` validates, before any run starts, every grid value and each
distribution's support through the same validation as the study file: the value
is written into the study's data at its key path and the study is validated
again; an error names the sweep key (``sweep.grid."design.Ts_s"[2]``) and the
study's own message.

The study it checks is rebuilt with each value through :meth:`dfl.study.build.Study.rebuilt`,
so this module needs only the schema (no import of the builder: no circle).
"""

from __future__ import annotations

import copy
import difflib
import json
import math
import types
import typing
from typing import Any

from .errors import StudyError, _model_in
from .fields import PerJoint
from .schema import StudySchema
from .sweep_schema import DISTRIBUTIONS, FAST_KEYS, NORMAL_TRUNCATION_SIGMAS, Distribution, SweepSection

__all__ = ["SweepKey", "resolve_key", "apply_overrides", "study_data", "check_sweep", "support", "shown"]


# --------------------------------------------------------------------- key paths
class SweepKey(typing.NamedTuple):
    """A resolved dotted key path.

    Attributes
    ----------
    key : str
        ``"design.Ts_s"``.
    parts : tuple of str
        ``("design", "Ts_s")``.
    kind : str
        ``"number"``, ``"integer"``, ``"per_joint"`` (number or list of n numbers) or
        ``"other"`` (strings, booleans, lists).
    fast : bool
        One of :data:`FAST_KEYS`.
    """

    key: str
    parts: tuple
    kind: str
    fast: bool


def _leaf_kind(ann) -> str:
    if ann is PerJoint or ann == PerJoint:
        return "per_joint"
    origin = typing.get_origin(ann)
    args = [a for a in typing.get_args(ann) if a is not type(None)] if origin in (types.UnionType, typing.Union) \
        else [ann]
    lists = [a for a in args if typing.get_origin(a) is list]
    if float in args and any(set(typing.get_args(typing.get_args(a)[0]) or typing.get_args(a)) <= {float, int}
                             for a in lists):
        return "per_joint"
    if float in args:
        return "number"       # also float | "auto" (design.Ts_s): the number is what a distribution draws
    if int in args and bool not in args:
        return "integer"
    return "other"


def _model_of(ann):
    return _model_in(ann)


def resolve_key(key: str, where: str) -> SweepKey:
    """Resolve a dotted key path of the study schema; ``where`` names it in errors.

    Raises
    ------
    StudyError
        Unknown section or key (with a suggestion), a path into a table that is not a
        value, or into ``[sweep]`` itself.
    """

    if not isinstance(key, str) or not key or any(not p for p in key.split(".")):
        raise StudyError(where, f"must be a dotted key path of the study file such as \"design.Ts_s\", got {key!r}")
    parts = tuple(key.split("."))
    if parts[0] in ("sweep", "study"):
        raise StudyError(where, f"[{parts[0]}] cannot be swept (sweep keys name fields of [robot], [motors], "
                                "[design], [trajectory] or [simulation])")
    model: Any = StudySchema
    for k, part in enumerate(parts):
        fields = model.model_fields
        if part not in fields:
            allowed = [f for f in fields if not (k == 0 and f in ("sweep", "study"))]
            guess = difflib.get_close_matches(part, allowed, n=1, cutoff=0.5)
            hint = f"; did you mean {'.'.join(parts[:k] + (guess[0],))!r}?" if guess else "."
            section = ".".join(parts[:k]) or "the study file"
            raise StudyError(where, f"{key!r}: {section} has no key {part!r}{hint} Allowed: {', '.join(allowed)}")
        ann = fields[part].annotation
        sub = _model_of(ann)
        last = k == len(parts) - 1
        # a list of tables ([[robot.dh]], also when optional) is not a section to go into
        rows = any(typing.get_origin(a) is list for a in (ann, *typing.get_args(ann)))
        if sub is not None and not rows and not last:
            model = sub
            continue
        if not last:
            what = "a table list" if sub is not None else "a value"
            raise StudyError(where, f"{key!r}: {'.'.join(parts[:k + 1])} is {what}, not a section")
        if sub is not None:
            raise StudyError(where, f"{key!r} is a section or a table list, not a value; sweep one of its keys "
                                    f"({', '.join(sub.model_fields)})")
        return SweepKey(key, parts, _leaf_kind(ann), key in FAST_KEYS)
    raise AssertionError("unreachable")  # pragma: no cover


# --------------------------------------------------------------------- study data
def study_data(study) -> dict:
    """The study's file content as plain data (keys given in the file only, ``[sweep]`` removed)."""
    data = study.schema.model_dump(exclude_unset=True)
    data.pop("sweep", None)
    return data


def apply_overrides(data: dict, overrides: dict) -> dict:
    """A deep copy of ``data`` with ``{"dotted.key": value}`` written at their paths."""
    out = copy.deepcopy(data)
    for key, value in overrides.items():
        node = out
        parts = key.split(".")
        for part in parts[:-1]:
            nxt = node.get(part)
            if not isinstance(nxt, dict):
                nxt = {}
                node[part] = nxt
            node = nxt
        node[parts[-1]] = copy.deepcopy(value)
    return out


def shown(value) -> str:
    """A short text of a sweep value for messages and table cells."""
    if isinstance(value, float):
        return f"{value:g}"
    if isinstance(value, str):
        return value
    return json.dumps(value)


# --------------------------------------------------------------------- distributions
def _pair(where: str, dist: str, value) -> tuple[float, float]:
    if value is None or len(value) != 2:
        raise StudyError(where, f"{dist} needs 2 numbers, got {value!r}")
    a, b = float(value[0]), float(value[1])
    if not (math.isfinite(a) and math.isfinite(b)):
        raise StudyError(where, f"{dist} needs finite numbers, got {value!r}")
    return a, b


def support(dist: Distribution, where: str) -> tuple[str, list]:
    """``(name, values)``: the distribution's name and the values that bound its support.

    Checks the distribution's own parameters (exactly one distribution, ordered bounds,
    ``std >= 0``, positive log-uniform bounds, ``clip`` only with a normal).
    """
    given = [d for d in DISTRIBUTIONS if getattr(dist, d) is not None]
    if len(given) != 1:
        raise StudyError(where, f"give exactly one distribution of {', '.join(DISTRIBUTIONS)}"
                                + (f" (got {', '.join(given)})" if given else ""))
    name = given[0]
    if dist.clip is not None and name != "normal":
        raise StudyError(f"{where}.clip", f"only used with normal, not with {name}")
    if name == "uniform":
        a, b = _pair(f"{where}.uniform", "uniform", dist.uniform)
        if a > b:
            raise StudyError(f"{where}.uniform", f"needs low <= high, got [{a:g}, {b:g}]")
        return name, [a, b]
    if name == "loguniform":
        a, b = _pair(f"{where}.loguniform", "loguniform", dist.loguniform)
        if not (0 < a <= b):
            raise StudyError(f"{where}.loguniform", f"needs 0 < low <= high, got [{a:g}, {b:g}]")
        return name, [a, b]
    if name == "normal":
        mean, std = _pair(f"{where}.normal", "normal", dist.normal)
        if std < 0:
            raise StudyError(f"{where}.normal", f"needs std >= 0, got {std:g}")
        if dist.clip is not None:
            lo, hi = _pair(f"{where}.clip", "clip", dist.clip)
            if lo > hi:
                raise StudyError(f"{where}.clip", f"needs low <= high, got [{lo:g}, {hi:g}]")
            return name, [lo, hi]
        k = NORMAL_TRUNCATION_SIGMAS
        return name, [mean - k * std, mean + k * std]
    if not dist.choice:
        raise StudyError(f"{where}.choice", "needs at least one value")
    return name, list(dist.choice)


# --------------------------------------------------------------------- validation
#: Deprecated, unused: the reason dfl sweep gave for refusing motors with an armature inductance
#: before its batch ran them (``motors.L > 0``: the loop of dfl.simulate.electric, as dfl simulate).
NO_INDUCTANCE = ("gives the motors an armature inductance (motors.L > 0), which dfl sweep does not "
                 "simulate: its runs use the paper's motor model, L = 0 (run such a study with "
                 "`dfl simulate` or `dfl compare`, whose runs carry the armature currents)")


def _check_value(study, data: dict, overrides: dict, where: str, what: str, *, full: bool):
    try:
        return study.rebuilt(apply_overrides(data, overrides), check=full)
    except StudyError as exc:
        raise StudyError(where, f"{what}: {exc}") from None


def check_sweep(study, section: SweepSection | None = None, *, runs: int | None = None,
                seed: int | None = None) -> dict:
    """Validate a study's ``[sweep]`` before any run: keys, every grid value, each distribution's support.

    Parameters
    ----------
    study : dfl.study.Study
        The base study (its ``[sweep]`` section unless ``section`` is given).
    section : SweepSection, optional
    runs, seed : int, optional
        Command-line overrides of ``sweep.runs`` and ``sweep.seed``.

    Returns
    -------
    dict
        ``keys`` (``{key: SweepKey}``), ``grid`` (list of ``(key, values)``), ``random`` (list of
        ``(key, Distribution, name)``), ``runs``, ``seed``, ``spec_rad``, ``rtol``, ``atol``.

    Raises
    ------
    StudyError
        Naming the sweep key path, the value and the study's own message; nothing has run.
    """
    import itertools


    sec = study.schema.sweep if section is None else section
    if sec is None:
        raise StudyError("sweep", "the study has no [sweep] section (see `dfl init --sweep` and docs/sweep.md)")
    seed = sec.seed if seed is None else seed
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise StudyError("sweep.seed", f"must be an integer >= 0, got {seed!r}")
    if not (math.isfinite(sec.spec_max_abs_error_rad) and sec.spec_max_abs_error_rad > 0):
        raise StudyError("sweep.spec_max_abs_error_rad", f"must be > 0 rad, got {sec.spec_max_abs_error_rad:g}")
    if not (math.isfinite(sec.rtol) and 1e-14 <= sec.rtol < 1):
        raise StudyError("sweep.rtol", f"must be >= 1e-14 and < 1, got {sec.rtol:g}")
    if not (math.isfinite(sec.atol) and sec.atol > 0):
        raise StudyError("sweep.atol", f"must be > 0, got {sec.atol:g}")
    keys: dict[str, SweepKey] = {}
    grid = []
    for key, values in sec.grid.items():
        where = f'sweep.grid."{key}"'
        keys[key] = resolve_key(key, where)
        if not values:
            raise StudyError(where, "needs at least one value")
        grid.append((key, list(values)))
    random = []
    for key, dist in sec.random.items():
        where = f'sweep.random."{key}"'
        if key in keys:
            raise StudyError(where, f"{key!r} is also in [sweep.grid]; sweep a key one way only")
        sk = resolve_key(key, where)
        keys[key] = sk
        name, _ = support(dist, where)
        if name != "choice" and sk.kind not in ("number", "per_joint"):
            what = "an integer" if sk.kind == "integer" else "not a number"
            raise StudyError(where, f"{key!r} is {what}: {name} draws real numbers; use choice = [...]")
        random.append((key, dist, name))
    n_runs = sec.runs if runs is None else runs
    if n_runs is None:
        n_runs = 1
    if isinstance(n_runs, bool) or not isinstance(n_runs, int) or n_runs < 1:
        raise StudyError("sweep.runs", f"must be an integer >= 1, got {n_runs!r}")
    if n_runs > 1 and not random:
        raise StudyError("sweep.runs", f"is {n_runs}, but without [sweep.random] every draw of a grid point is "
                                       "the same run; add [sweep.random] or set runs = 1")
    if not grid and not random:
        raise StudyError("sweep", "sweeps nothing: give [sweep.grid] or [sweep.random]")

    data = study_data(study)
    # every grid value alone (so that an error names the value that is wrong) ...
    for key, values in grid:
        for i, v in enumerate(values):
            _check_value(study, data, {key: v}, f'sweep.grid."{key}"[{i}]', f"{key} = {shown(v)}",
                         full=not keys[key].fast)
    # ... then every grid point (combinations: e.g. prewarp_rad_s * Ts_s < pi)
    combos = list(itertools.product(*[range(len(v)) for _, v in grid]))
    for combo in combos:
        over = {key: values[i] for (key, values), i in zip(grid, combo)}
        text = ", ".join(f"{k} = {shown(v)}" for k, v in over.items())
        where = "sweep.grid" + "".join(f'."{k}"[{i}]' for (k, _), i in zip(grid, combo))
        _check_value(study, data, over, where, f"grid point {text}", full=True)
    # each distribution's support, at every grid point for keys that the study checks against others
    for key, dist, name in random:
        _, bounds = support(dist, f'sweep.random."{key}"')
        points = combos[:1] if keys[key].fast else combos
        for combo in points:
            gover = {k: values[i] for (k, values), i in zip(grid, combo)}
            for j, b in enumerate(bounds):
                label = {"uniform": ("low", "high"), "loguniform": ("low", "high")}.get(name)
                if name == "normal":
                    label = ("clip low", "clip high") if dist.clip is not None else (
                        f"mean - {NORMAL_TRUNCATION_SIGMAS:g} std", f"mean + {NORMAL_TRUNCATION_SIGMAS:g} std")
                part = label[j] if label else f"choice[{j}]"
                sub = f".{name}" if name != "normal" or dist.clip is None else ".clip"
                where = f'sweep.random."{key}"{sub}' + (f"[{j}]" if name == "choice" else "")
                ctx = f" at grid point {', '.join(f'{k} = {shown(v)}' for k, v in gover.items())}" if gover and \
                    len(points) > 1 else ""
                _check_value(study, data, {**gover, key: b}, where,
                             f"{key} = {shown(b)} ({name} {part}){ctx}", full=not keys[key].fast)
    return {"keys": keys, "grid": grid, "random": random, "runs": n_runs, "seed": seed,
            "spec_rad": float(sec.spec_max_abs_error_rad), "rtol": float(sec.rtol), "atol": float(sec.atol)}



