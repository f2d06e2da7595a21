"""Geared permanent-magnet DC motors, one per joint.

The motor of joint ``i`` (armature inductance neglected, docs/method.md §1, paper eq. 1)::

    Jm*thm'' + bm*thm' + (kb*km/R)*thm' + tau_c(thm') = (km/R)*V - r*tau_l,   q = r*thm

With an armature inductance ``L > 0`` the armature current ``i`` (A) is a state::

    L*i' = V - R*i - kb*thm'          Jm*thm'' + bm*thm' + tau_c(thm') = km*i - r*tau_l

and ``L = 0`` (the default, the paper's model) gives back the equation above with
``i = (V - kb*thm')/R``.

with ``thm`` the motor angle (rad), ``q`` the joint angle (rad), ``r = 1/|G|`` the
gear reduction (joint angle per motor angle), ``tau_l`` the load torque the arm
feels (N*m, joint side) and ``tau_c`` an optional Coulomb friction torque on the
motor side (N*m, ``coulomb_pos`` for positive velocity, ``coulomb_neg`` for
negative velocity; off by default, as in the paper).
"""

from __future__ import annotations

from dataclasses import dataclass, field, fields

import numpy as np

from .._validation import as_per_joint

__all__ = ["Motors", "motors_from_table", "COULOMB_VELOCITY_BAND_RAD_S"]

#: Joint velocity (rad/s) over which a study's Coulomb friction goes from -Tc to +Tc
#: (``tanh(qd / band)``). The discontinuous sign would make every zero crossing of the
#: velocity a stiff stick-slip event that no explicit integrator steps through; 0.01 rad/s
#: is 1 % of the paper's peak joint speed.
COULOMB_VELOCITY_BAND_RAD_S = 0.01


@dataclass(frozen=True)
class Motors:
    """Per-joint motor and gear parameters, SI units, arrays of shape ``(n,)``.

    Parameters
    ----------
    Jm : array_like, shape (n,)
        Rotor (armature) inertia, kg*m^2, motor side, >= 0.
    bm : array_like, shape (n,)
        Viscous friction, N*m*s/rad, motor side, >= 0.
    kb : array_like, shape (n,)
        Back-EMF constant, V*s/rad, >= 0.
    km : array_like, shape (n,)
        Torque constant, N*m/A, > 0.
    R : array_like, shape (n,)
        Armature resistance, ohm, > 0.
    r : array_like, shape (n,)
        Gear reduction ``1/|G|`` (joint rad per motor rad), > 0.
    V_max : array_like, shape (n,)
        Voltage limit of the amplifier, V, > 0 (the command saturates at +-V_max).
    coulomb_pos, coulomb_neg : array_like, shape (n,), optional
        Coulomb friction on the motor side, N*m: ``coulomb_pos >= 0`` acts for
        positive velocity, ``coulomb_neg <= 0`` for negative velocity. Zero by default.
    encoder_counts : array_like, shape (n,), optional
        Encoder counts per motor revolution (> 0), used for quantization studies.
    L : array_like, shape (n,), optional
        Armature inductance, H, >= 0. Zero by default (the paper's model: the current
        follows the voltage instantly); with any ``L > 0`` the simulated plant carries the
        armature current as a state (:class:`dfl.models.plant.Plant`).
    I_max : array_like, shape (n,), optional
        Amplifier current limit, A, > 0. Checked and reported (peak current, fraction of
        time beyond it), not enforced: the amplifier is a voltage source. None: no limit.
    labels : dict, optional
        Provenance of each parameter (``{"R": "assumed", ...}``) for reports.

    Every scalar is broadcast to all joints. Bad values raise :class:`ValueError`
    naming the parameter, the joint and the allowed range.
    """

    Jm: np.ndarray
    bm: np.ndarray
    kb: np.ndarray
    km: np.ndarray
    R: np.ndarray
    r: np.ndarray
    V_max: np.ndarray
    coulomb_pos: np.ndarray | None = None
    coulomb_neg: np.ndarray | None = None
    encoder_counts: np.ndarray | None = None
    L: np.ndarray | None = None
    I_max: np.ndarray | None = None
    labels: dict = field(default_factory=dict, compare=False)

    # (name, lower bound, strict, unit)
    _RULES = {
        "Jm": (0.0, False, "kg*m^2"),
        "bm": (0.0, False, "N*m*s/rad"),
        "kb": (0.0, False, "V*s/rad"),
        "km": (0.0, True, "N*m/A"),
        "R": (0.0, True, "ohm"),
        "r": (0.0, True, ""),
        "V_max": (0.0, True, "V"),
    }

    def __post_init__(self):
        n = np.size(self.Jm) if np.ndim(self.Jm) else None
        for name in self._RULES:
            v = getattr(self, name)
            if np.ndim(v):
                n = np.size(v) if n is None else n
        if n is None:
            raise ValueError("Motors needs at least one per-joint array to know the number of joints; "
                             "use Motors.uniform(n, ...) for scalars")
        for name, (lower, strict, unit) in self._RULES.items():
            object.__setattr__(self, name, as_per_joint(name, getattr(self, name), n,
                                                        lower=lower, strict=strict, unit=unit))
        cp = 0.0 if self.coulomb_pos is None else self.coulomb_pos
        cn = 0.0 if self.coulomb_neg is None else self.coulomb_neg
        cp = as_per_joint("coulomb_pos", cp, n, lower=0.0, strict=False, unit="N*m")
        cn_neg = as_per_joint("coulomb_neg", -np.asarray(cn, dtype=float), n, lower=0.0, strict=False)
        cn = -cn_neg
        cn.setflags(write=False)
        object.__setattr__(self, "coulomb_pos", cp)
        object.__setattr__(self, "coulomb_neg", cn)
        if self.encoder_counts is not None:
            object.__setattr__(self, "encoder_counts",
                               as_per_joint("encoder_counts", self.encoder_counts, n, lower=0.0))
        L = 0.0 if self.L is None else self.L
        object.__setattr__(self, "L", as_per_joint("L", L, n, lower=0.0, strict=False, unit="H"))
        if self.I_max is not None:
            object.__setattr__(self, "I_max", as_per_joint("I_max", self.I_max, n, lower=0.0, strict=True, unit="A"))
        object.__setattr__(self, "labels", dict(self.labels))

    @classmethod
    def uniform(cls, n: int, **values) -> "Motors":
        """Build motors from scalars (or arrays) broadcast to ``n`` joints."""
        arrays: dict = {k: (np.full(n, float(v)) if np.ndim(v) == 0 and k in cls._RULES else v)
                  for k, v in values.items()}
        return cls(**arrays)

    @property
    def n(self) -> int:
        """Number of joints."""
        return int(self.Jm.size)

    @property
    def gear_ratio(self) -> np.ndarray:
        """``|G| = 1/r``, motor rad per joint rad, shape (n,)."""
        return 1.0 / self.r

    @property
    def reflected_inertia(self) -> np.ndarray:
        """``Jm / r^2``, the rotor inertia seen at the joint, kg*m^2, shape (n,)."""
        return self.Jm / self.r**2

    @property
    def reflected_damping(self) -> np.ndarray:
        """``(bm + kb*km/R) / r^2``, viscous plus back-EMF damping at the joint, N*m*s/rad."""
        return (self.bm + self.kb * self.km / self.R) / self.r**2

    @property
    def voltage_gain(self) -> np.ndarray:
        """``km / (R r)``: joint torque per volt at stall, N*m/V, shape (n,)."""
        return self.km / (self.R * self.r)

    @property
    def no_load_speed(self) -> np.ndarray:
        """``V_max r / kb``, rad/s at the joint, shape (n,): the speed at which the back-EMF equals
        the amplifier's voltage limit (no torque is left, no controller moves the joint faster);
        ``inf`` for ``kb = 0``."""
        kb = np.asarray(self.kb, dtype=float)
        with np.errstate(divide="ignore"):
            return np.where(kb > 0, np.asarray(self.V_max) * np.asarray(self.r) / np.where(kb > 0, kb, 1.0), np.inf)

    @property
    def has_inductance(self) -> bool:
        """True if any armature inductance ``L`` is non-zero (the plant then has current states)."""
        return self.L is not None and bool(np.any(self.L > 0.0))   # L is an array after __post_init__

    @property
    def electrical_time_constant(self) -> np.ndarray:
        """``L / R``, s, shape (n,) (zero without inductance)."""
        return self.L / self.R

    def current(self, V, qd) -> np.ndarray:
        """Armature current with ``L = 0``: ``(V - kb qd / r) / R``, A, shape (n,).

        Parameters
        ----------
        V : array_like, shape (n,) or (k, n)
            Motor voltages, V.
        qd : array_like, shape (n,) or (k, n)
            Joint velocities, rad/s.
        """
        return (np.asarray(V, dtype=float) - self.kb * np.asarray(qd, dtype=float) / self.r) / self.R

    @property
    def has_coulomb(self) -> bool:
        """True if any Coulomb friction coefficient is non-zero."""
        return bool(np.any(self.coulomb_pos) or np.any(self.coulomb_neg))

    def coulomb_torque(self, qd, velocity_band: float = 0.0) -> np.ndarray:
        """Coulomb friction reflected to the joint side, N*m, shape (n,).

        Parameters
        ----------
        qd : array_like, shape (n,)
            Joint velocity, rad/s.
        velocity_band : float
            If > 0, the sign function is smoothed as ``tanh(qd / velocity_band)``
            (rad/s); 0 gives the discontinuous sign (zero at ``qd == 0``).
        """
        qd = np.asarray(qd, dtype=float)
        s = np.tanh(qd / velocity_band) if velocity_band > 0 else np.sign(qd)
        level = np.where(qd >= 0.0, np.asarray(self.coulomb_pos), -np.asarray(self.coulomb_neg))  # set by __post_init__
        return level * s / self.r

    def replace(self, **changes) -> "Motors":
        """Return a copy with some parameters changed (validated again)."""
        values = {f.name: getattr(self, f.name) for f in fields(self) if not f.name.startswith("_")}
        values.update(changes)
        return Motors(**values)

    def as_dict(self) -> dict:
        """Plain-data view (lists), for JSON output."""
        out = {}
        for f in fields(self):
            v = getattr(self, f.name)
            if f.name == "labels":
                continue
            out[f.name] = None if v is None else np.asarray(v).tolist()
        return out


def motors_from_table(table, n: int, *, coulomb: bool | None = None) -> "Motors":
    """The :class:`Motors` of a study file's ``[motors]`` table (plain data, already read).

    Parameters
    ----------
    table : mapping
        The keys of ``[motors]`` (docs/study-reference.md): ``Jm``, ``bm``, ``kb``, ``km``,
        ``R``, ``V_max``, ``gear_ratio`` (``|G|``) or ``r`` (``1/|G|``), optional
        ``coulomb_pos``/``coulomb_neg``/``coulomb``, ``encoder_counts``, ``L``, ``I_max``,
        ``provenance``; each a number (all joints) or one per joint. Absent or None
        keys take the study defaults.
    n : int
        Number of joints.
    coulomb : bool, optional
        Include the Coulomb friction; default the table's ``coulomb`` (false).

    Returns
    -------
    Motors
        Its own checks apply (:class:`ValueError` naming the parameter).
    """
    def get(key, default=None):
        v = table.get(key)
        return default if v is None else v

    def per_joint(key, default=None):
        v = get(key, default)
        return None if v is None else np.broadcast_to(np.asarray(v, dtype=float), (n,)).copy()

    ratio = get("gear_ratio")
    r = 1.0 / per_joint("gear_ratio") if ratio is not None else per_joint("r")
    use = bool(get("coulomb", False)) if coulomb is None else coulomb
    return Motors(Jm=per_joint("Jm"), bm=per_joint("bm", 0.0), kb=per_joint("kb"), km=per_joint("km"),
                  R=per_joint("R"), r=r, V_max=per_joint("V_max"),
                  coulomb_pos=per_joint("coulomb_pos", 0.0) if use else None,
                  coulomb_neg=per_joint("coulomb_neg", 0.0) if use else None,
                  encoder_counts=per_joint("encoder_counts"), L=per_joint("L", 0.0), I_max=per_joint("I_max"),
                  labels=dict(get("provenance", {})))
