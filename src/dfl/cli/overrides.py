"""The command-line options that set keys of the study file: one table, applied through the study.

Each option of ``dfl design`` and ``dfl simulate`` that changes the study names its key
path in :data:`OVERRIDES` (``--Ts`` -> ``design.Ts_s``). :func:`overridden_study` writes
the options given into the study's data and validates the result again with the study's
own validators (:meth:`dfl.study.Study.with_changes`), so an option is checked exactly as
the same key of a study file, by the rule written there once. A failure names the option
through the same table: ``--Ts: design.Ts_s must be > 0 s, got -0.01``; a failure at a
key that no given option set (a rule across keys, such as the prewarp rule after
``--Ts``) is the study's message followed by the options given (``(with --Ts 0.2)``).
The commands then use the study's objects (``design_spec()``, ``simulation_options()``,
``controller()``, ``trajectory()``).

Nothing here imports the library at module level: ``dfl --help`` stays light.
"""

from __future__ import annotations

import dataclasses
import operator
import typing
from collections.abc import Callable
from typing import Any

if typing.TYPE_CHECKING:
    from ..study import Study, StudyError

__all__ = ["Override", "OVERRIDES", "given_overrides", "option_names", "overridden_study"]


def _one(values: list) -> Any:
    """A per-joint option (``nargs="+"``): one number for all joints, else the list."""
    return values[0] if len(values) == 1 else list(values)


def _as_parsed(value: Any) -> Any:
    return value


def _zero_and(delay: int) -> list[int]:
    """``dfl design --delay D`` analyses the delays 0 and D (samples)."""
    return sorted({0, delay})


@dataclasses.dataclass(frozen=True)
class Override:
    """One command-line option that sets a key of the study file.

    Attributes
    ----------
    option : str
        The option, ``"--Ts"``; its argparse destination is its name without the
        dashes (``Ts``, ``encoder_counts``).
    key : str
        The dotted key path it sets, ``"design.Ts_s"``.
    commands : tuple of str
        The commands in which the option has this meaning.
    value : callable
        The study value of the parsed option (default: as parsed).
    also : tuple of (str, object)
        Keys set to a fixed value with it (``--encoder-counts`` turns
        ``simulation.quantize`` on).
    clears : tuple of str
        Keys removed when the option is given and they are not: giving the gains one
        way replaces the study's other ways.
    own : tuple
        Parsed values that belong to the command, not to the study (``--method continuous``).
    """

    option: str
    key: str
    commands: tuple[str, ...]
    value: Callable[[Any], Any] = _as_parsed
    also: tuple[tuple[str, Any], ...] = ()
    clears: tuple[str, ...] = ()
    own: tuple = ()

    @property
    def dest(self) -> str:
        """The argparse destination of the option (``"encoder_counts"`` for ``--encoder-counts``)."""
        return self.option.lstrip("-").replace("-", "_")

    def parsed(self, args) -> Any:
        """The option's parsed value in ``args``, or None when it is not given (a flag: when it is off)."""
        v = getattr(args, self.dest, None)
        return None if v is None or v is False or (isinstance(v, str) and v in self.own) else v


_LQR = ("design.q1", "design.q2", "design.rho")
_PD = ("design.Kp", "design.Kd")
_WN = ("design.wn_rad_s", "design.zeta")
_BOTH = ("design", "simulate")
_DESIGN = ("design",)
_SIMULATE = ("simulate",)

#: Every command-line option that sets a study key: option, key path, commands (see :class:`Override`).
OVERRIDES: tuple[Override, ...] = (
    Override("--Ts", "design.Ts_s", _BOTH),
    Override("--prewarp", "design.prewarp_rad_s", _BOTH),
    Override("--delay", "design.delays_samples", _DESIGN, value=_zero_and),
    Override("--factor-range", "design.factor_range", _DESIGN, value=list),
    Override("--kp", "design.Kp", _BOTH, value=_one, clears=_LQR + _WN),
    Override("--kd", "design.Kd", _BOTH, value=_one, clears=_LQR + _WN),
    Override("--q1", "design.q1", _BOTH, value=_one, clears=_PD + _WN),
    Override("--q2", "design.q2", _BOTH, value=_one, clears=_PD + _WN),
    Override("--rho", "design.rho", _BOTH, value=_one, clears=_PD + _WN),
    Override("--wn", "design.wn_rad_s", _BOTH, value=_one, clears=_LQR + _PD),
    Override("--zeta", "design.zeta", _BOTH, value=_one, clears=_LQR + _PD),
    Override("--method", "simulation.method", _SIMULATE, own=("continuous",)),
    Override("--delay", "simulation.delay_samples", _SIMULATE),
    Override("--encoder-counts", "simulation.encoder_counts", _SIMULATE, value=_one,
             also=(("simulation.quantize", True),)),
    Override("--velocity", "simulation.velocity_source", _SIMULATE),
    Override("--duration", "simulation.duration_s", _SIMULATE),
    Override("--mass-scale", "simulation.mismatch.mass_scale", _SIMULATE, value=_one),
    Override("--payload", "simulation.mismatch.payload_kg", _SIMULATE),
    Override("--coulomb", "simulation.mismatch.coulomb", _SIMULATE),
    Override("--no-saturation", "simulation.saturate", _SIMULATE, value=operator.not_),
)


def given_overrides(args, command: str) -> list[tuple[Override, Any]]:
    """The options of :data:`OVERRIDES` that ``command`` has and ``args`` gives, with their parsed values."""
    return [(o, v) for o in OVERRIDES if command in o.commands and (v := o.parsed(args)) is not None]


def option_names(args, command: str) -> dict[str, str]:
    """``{key path: option}`` for the options given: how a message names a key that an option set."""
    return {o.key: o.option for o, _ in given_overrides(args, command)}


def _flat_changes(given: list[tuple[Override, Any]]) -> dict[str, Any]:
    keys = {o.key for o, _ in given}
    flat: dict[str, Any] = {}
    for o, _ in given:
        flat.update((k, None) for k in o.clears if k not in keys)
    for o, v in given:
        flat[o.key] = o.value(v)
        flat.update(o.also)
    return flat


def _nested(flat: dict[str, Any]) -> dict:
    """``{"design.Ts_s": 0.02}`` as the file's nesting, ``{"design": {"Ts_s": 0.02}}``."""
    out: dict = {}
    for key, value in flat.items():
        *sections, leaf = key.split(".")
        node = out
        for section in sections:
            node = node.setdefault(section, {})
        node[leaf] = value
    return out


def _shown(value: Any) -> str:
    if value is True:
        return ""
    if isinstance(value, list):
        return " ".join(_shown(v) for v in value)
    return f"{value:g}" if isinstance(value, float) else str(value)


def _named(exc: StudyError, given: list[tuple[Override, Any]]) -> str:
    """The study's error, named by the option that set its key, else followed by the options given."""
    def under(key: str) -> bool:
        return exc.path == key or exc.path.startswith((key + ".", key + "["))

    hits = list(dict.fromkeys(o.option for o, _ in given if under(o.key)))
    if hits:
        return f"{', '.join(hits)}: {exc.path} {exc.message}"
    return f"{exc} (with {', '.join((o.option + ' ' + _shown(v)).rstrip() for o, v in given)})"


def overridden_study(study: Study, args, command: str, *, fixed: dict[str, Any] | None = None,
                     build: Callable[[Study], object] | None = None) -> Study:
    """``study`` with the options of ``command`` in ``args`` written into its keys, validated as a file.

    Parameters
    ----------
    study : dfl.study.Study
        The study as loaded.
    args : argparse.Namespace
        The parsed command line.
    command : str
        ``"design"`` or ``"simulate"`` (the options of :data:`OVERRIDES` it has).
    fixed : dict, optional
        Further ``{dotted key path: value}`` the command sets when options are given.
    build : callable, optional
        Called with the resulting study inside the same error naming: it builds the
        objects the command uses (``design_spec()``, ``controller()``, ...), so that a
        rule only their constructors check is reported naming the options too.

    Returns
    -------
    dfl.study.Study
        The new study, or ``study`` itself when no option of the table is given.

    Raises
    ------
    ValueError
        An option's value the study refuses, naming the option (see the module docstring).
    dfl.study.StudyError
        A problem of the study file itself (no option given).
    """
    from ..study import StudyError

    given = given_overrides(args, command)
    try:
        new = study.with_changes(_nested({**_flat_changes(given), **(fixed or {})})) if given else study
        if build is not None:
            build(new)
    except StudyError as exc:
        if not given:
            raise
        raise ValueError(_named(exc, given)) from None
    return new
