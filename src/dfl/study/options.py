"""The options of one simulation of a study: :class:`SimulationOptions` (plain, hashable data).

Built by :meth:`dfl.study.build.Study.simulation_options` from ``[design]`` and
``[simulation]``; its methods give the keyword arguments of the library calls.
"""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np

from ..design.discretize import discretize_pd

__all__ = ["SimulationOptions", "OPTION_KEYS", "DIGITAL_ONLY_FIELDS", "option_study_keys", "method_fields",
           "digital_only_keys"]

_MOTOR_SCALES = (("Jm_scale", "Jm"), ("bm_scale", "bm"), ("km_scale", "km"), ("kb_scale", "kb"), ("R_scale", "R"))

#: The study file's key path of each :class:`SimulationOptions` field that is one key of the file
#: (``encoder_counts`` and ``motor_scale`` are several: see :func:`option_study_keys`).
OPTION_KEYS = {"duration_s": "simulation.duration_s", "Ts_s": "design.Ts_s", "method": "simulation.method",
               "prewarp_rad_s": "design.prewarp_rad_s", "derivative_filter_tau_s": "design.derivative_filter_tau_s",
               "delay_samples": "simulation.delay_samples", "velocity": "simulation.velocity_source",
               "saturate": "simulation.saturate", "mass_scale": "simulation.mismatch.mass_scale",
               "payload_kg": "simulation.mismatch.payload_kg", "payload_com_m": "simulation.mismatch.payload_com_m",
               "coulomb": "simulation.mismatch.coulomb"}

#: The :class:`SimulationOptions` fields that only the digital loop reads: the continuous loop has no
#: sampler, prewarping, derivative filter, computation delay, encoder or velocity estimate. The one table
#: of them: ``dfl simulate --method continuous`` refuses the options that set them
#: (:func:`digital_only_keys`), and a continuous run records them as None (:meth:`SimulationOptions.recorded`).
DIGITAL_ONLY_FIELDS = ("Ts_s", "prewarp_rad_s", "derivative_filter_tau_s", "delay_samples", "encoder_counts",
                       "velocity")

#: The study file's keys of the fields that are several keys of the file (the others: :data:`OPTION_KEYS`).
_FIELD_KEYS = {"encoder_counts": ("simulation.quantize", "simulation.encoder_counts"),
               "motor_scale": tuple(f"simulation.mismatch.{key}" for key, _ in _MOTOR_SCALES)}


def digital_only_keys() -> frozenset:
    """The study file's key paths that set a field of :data:`DIGITAL_ONLY_FIELDS` (``"design.Ts_s"``, ...)."""
    return frozenset(k for name in DIGITAL_ONLY_FIELDS
                     for k in (_FIELD_KEYS[name] if name in _FIELD_KEYS else (OPTION_KEYS[name],)))


@dataclasses.dataclass(frozen=True)
class SimulationOptions:
    """The options of one simulation, from ``[design]`` and ``[simulation]`` (plain, hashable data).

    The methods turn them into the keyword arguments of the library calls::

        ctrl = discretize_pd(gains, **opts.discretize_kwargs())
        true = mismatched_plant(plant, **opts.mismatch_kwargs())
        simulate_digital(true, ctrl, gains, traj, opts.duration_s, controller_plant=plant,
                         **opts.digital_kwargs())
        simulate_continuous(true, gains, traj, opts.duration_s, controller_plant=plant,
                            **opts.continuous_kwargs())

    :meth:`Study.simulate_digital` and :meth:`Study.simulate_continuous` do exactly that.

    Attributes
    ----------
    duration_s : float
        Simulated time, s.
    Ts_s : float
        Sampling period, s.
    method : str
        Discretization of the outer-loop PD (a key of ``DISCRETIZATION_METHODS``).
    prewarp_rad_s : float or None
        Prewarping frequency, rad/s, when ``method == "prewarp"``.
    derivative_filter_tau_s : float or None
        Derivative filter time constant, s, for ``method == "filtered_tustin"`` (None: default).
    delay_samples : int
        Computation delay, samples.
    velocity : str
        ``"sampled"`` or ``"backward_difference"`` (study key ``velocity_source``).
    encoder_counts : tuple of float or None
        Counts per motor revolution per joint when quantizing, else None.
    saturate : bool
        Clip the voltages at ``V_max``.
    mass_scale : tuple of float
        Per-link factor on the true plant's masses and inertias.
    payload_kg : float
        Point mass on the last link of the true plant, kg.
    payload_com_m : tuple of float
        Its position in the last link's frame, m.
    motor_scale : tuple of (str, tuple of float)
        True / nominal factors of motor constants, e.g. ``(("km", (0.9, 0.9)),)``; only
        the factors that differ from 1.
    coulomb : bool
        Coulomb friction of the motors in the true plant only.
    """

    duration_s: float = 2.0
    Ts_s: float = 0.01
    method: str = "tustin"
    prewarp_rad_s: float | None = None
    derivative_filter_tau_s: float | None = None
    delay_samples: int = 0
    velocity: str = "sampled"
    encoder_counts: tuple | None = None
    saturate: bool = True
    mass_scale: tuple = ()
    payload_kg: float = 0.0
    payload_com_m: tuple = (0.0, 0.0, 0.0)
    motor_scale: tuple = ()
    coulomb: bool = False

    @property
    def has_mismatch(self) -> bool:
        """True if the true plant differs from the controller's model."""
        return (any(s != 1.0 for s in self.mass_scale) or self.payload_kg != 0.0 or bool(self.motor_scale)
                or self.coulomb)

    def recorded(self, names, *, continuous: bool = False) -> dict:
        """The fields ``names`` as a run's record gives them: ``{name: value}`` in the order of ``names``.

        A continuous run (``continuous``) reads none of :data:`DIGITAL_ONLY_FIELDS`: those are None
        in its record, not the study's values. Values as the fields hold them (tuples stay tuples).
        """
        return {name: None if continuous and name in DIGITAL_ONLY_FIELDS else getattr(self, name)
                for name in names}

    def discretize_kwargs(self) -> dict:
        """Keyword arguments of :func:`dfl.design.discretize.discretize_pd` after ``gains``."""
        kw: dict[str, Any] = {"Ts": self.Ts_s, "method": self.method}
        if self.method == "prewarp":
            kw["prewarp"] = self.prewarp_rad_s
        if self.method == "filtered_tustin" and self.derivative_filter_tau_s is not None:
            kw["derivative_filter_tau"] = self.derivative_filter_tau_s
        return kw

    def controller(self, gains):
        """The :class:`~dfl.design.discretize.DiscreteController` simulated, for ``gains``."""
        return discretize_pd(gains, **self.discretize_kwargs())

    def digital_kwargs(self) -> dict:
        """Keyword arguments of :func:`dfl.simulate.simulate_digital` (besides ``controller_plant``)."""
        return {"delay_samples": self.delay_samples,
                "encoder_counts": None if self.encoder_counts is None else np.array(self.encoder_counts),
                "velocity": self.velocity, "saturate": self.saturate}

    def continuous_kwargs(self) -> dict:
        """Keyword arguments of :func:`dfl.simulate.simulate_continuous` (besides ``controller_plant``)."""
        return {"saturate": self.saturate}

    def mismatch_kwargs(self) -> dict:
        """Keyword arguments of :func:`dfl.simulate.mismatched_plant` (Coulomb friction aside)."""
        return {"mass_scale": np.array(self.mass_scale) if self.mass_scale else 1.0,
                "payload_kg": self.payload_kg, "payload_com": np.array(self.payload_com_m),
                "motor_scale": {k: np.array(v) for k, v in self.motor_scale} or None}


def method_fields(method: str, prewarp_rad_s: float, derivative_filter_tau_s: float | None) -> dict:
    """The :class:`SimulationOptions` fields that one method only reads, for ``method``.

    ``prewarp_rad_s`` (rad/s) is the options' only for ``"prewarp"`` and
    ``derivative_filter_tau_s`` (s, None: the default filter) only for ``"filtered_tustin"``;
    otherwise both are None. The design's values are given: the study's ``[design]``
    (:meth:`dfl.study.Study.simulation_options`), or its design spec when a perturbation
    changes the method (:mod:`dfl.report.sensitivity_runs`).
    """
    return {"prewarp_rad_s": float(prewarp_rad_s) if method == "prewarp" else None,
            "derivative_filter_tau_s": (None if method != "filtered_tustin" or derivative_filter_tau_s is None
                                        else float(derivative_filter_tau_s))}


def _plain(value):
    return [_plain(v) for v in value] if isinstance(value, (tuple, list)) else value


def option_study_keys(changes: dict) -> dict:
    """The study file's ``{"dotted.key": value}`` that change :class:`SimulationOptions` fields as ``changes`` does.

    The inverse of :meth:`dfl.study.Study.simulation_options` for the fields given: a study
    rebuilt with these keys has the options ``dataclasses.replace(options, **changes)``
    (``encoder_counts`` sets ``simulation.quantize`` and ``simulation.encoder_counts``, None
    turns quantization off; ``motor_scale`` sets every ``simulation.mismatch.<name>_scale``,
    1 where it names none; ``prewarp_rad_s`` None and ``derivative_filter_tau_s`` None leave
    the design's). Values become plain lists and numbers, as a study file holds them.

    Raises
    ------
    ValueError
        A key that is no field of :class:`SimulationOptions`.
    """
    fields = {f.name for f in dataclasses.fields(SimulationOptions)}
    unknown = sorted(set(changes) - fields)
    if unknown:
        raise ValueError(f"not fields of SimulationOptions: {', '.join(unknown)}")
    out: dict[str, Any] = {}
    for name, value in changes.items():
        if name == "encoder_counts":
            out["simulation.quantize"] = value is not None
            if value is not None:
                out["simulation.encoder_counts"] = [float(c) for c in value]
        elif name == "motor_scale":
            given = dict(value)
            for key, motor in _MOTOR_SCALES:
                out[f"simulation.mismatch.{key}"] = _plain(given.pop(motor, 1.0))
            if given:
                raise ValueError(f"motor_scale: no motor constant {', '.join(sorted(given))}")
        elif name in ("prewarp_rad_s", "derivative_filter_tau_s") and value is None:
            continue
        else:
            out[OPTION_KEYS[name]] = _plain(value)
    return out
