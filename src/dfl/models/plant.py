"""The electrically driven arm: rigid arm plus geared DC motors (paper eqs. 13-15).

With ``r, Jm, bm, kb, km, R`` the diagonal motor matrices (docs/method.md §1)::

    D(q) qdd + h(q, qd) = u
    D(q)    = M(q) + r^-2 Jm
    h(q,qd) = c(q, qd) + g(q) + r^-2 (bm + kb km / R) qd
    u       = r^-1 km R^-1 V            (V = R km^-1 r u)

The state is ``x = (q, qd)``, shape ``(2n,)``, rad and rad/s. Coulomb friction of
the motors (if any is set) acts in :meth:`Plant.state_derivative` and
:meth:`Plant.load_torque` only, not in ``h``: it models what the controller does
not know.
"""

from __future__ import annotations

import numpy as np

from .._validation import as_vector
from .arm import Arm
from .motors import Motors

__all__ = ["Plant"]


#: Smallest eigenvalue of ``D(q)`` relative to its largest that :meth:`Plant._check_invertible`
#: accepts from bounds without evaluating ``D`` (the evaluated check refuses at ``1e-12``).
_CERTAINLY_INVERTIBLE = 1e-9


class Plant:
    """An :class:`~dfl.models.arm.Arm` driven by :class:`~dfl.models.motors.Motors`.

    Parameters
    ----------
    arm : Arm
    motors : Motors
        Must have ``motors.n == arm.n``.
    name : str, optional
    coulomb_velocity_band : float
        rad/s; if > 0 the Coulomb sign function is smoothed by ``tanh(qd/band)``.
    """

    def __init__(self, arm: Arm, motors: Motors, name: str | None = None,
                 coulomb_velocity_band: float = 0.0):
        if motors.n != arm.n:
            raise ValueError(f"the motor table has {motors.n} joints but the arm has {arm.n}")
        self.arm = arm
        self.motors = motors
        self.name = name or arm.name
        self.coulomb_velocity_band = float(coulomb_velocity_band)
        self._check_invertible()

    def _check_invertible(self) -> None:
        """Refuse a plant whose ``D(q)`` is singular (a joint that moves no inertia), naming the joint.

        ``D(q) = M(q) + r^-2 Jm`` is positive semidefinite; it is singular when some
        direction of joint motion moves no mass, no link inertia and no rotor. This is
        checked at the middle of the joint limits (0 for unlimited joints): a zero
        diagonal entry names the joint; otherwise an eigenvalue below ``1e-12`` of the
        largest names the joint that dominates its direction.

        When the arm bounds its inertia (:meth:`~dfl.models.arm.Arm.inertia_bounds`, a DH
        arm) and ``D``'s eigenvalues, within ``[lo + min(r^-2 Jm), hi + max(r^-2 Jm)]``, are
        provably above :data:`_CERTAINLY_INVERTIBLE` times the largest (a thousand times the
        checks' ``1e-12``, for the rounding of ``M(q)`` and of its eigenvalues), neither
        check can fail and ``D`` is not evaluated (nor the arm's pinocchio model built).
        """
        bounds = self.arm.inertia_bounds() if hasattr(self.arm, "inertia_bounds") else None  # (or a stand-in arm)
        if bounds is not None:
            rotor = self.motors.reflected_inertia
            if bounds[0] + float(np.min(rotor)) > _CERTAINLY_INVERTIBLE * (bounds[1] + float(np.max(rotor))):
                return
        lim = np.asarray(self.arm.joint_limits, dtype=float)
        finite = np.all(np.isfinite(lim), axis=1)
        q = np.zeros(lim.shape[0])
        q[finite] = lim[finite].mean(axis=1)
        D = self.D(q)
        diag = np.diag(D)
        scale = float(np.max(np.abs(diag))) if diag.size else 0.0
        names = list(getattr(self.arm, "joint_names", None) or [])

        def who(j):
            name = f" ({names[j]})" if j < len(names) and names[j] and names[j] != f"joint{j + 1}" else ""
            return f"joint {j + 1}{name}"

        tiny = 1e-12 * scale if scale > 0 else 0.0
        zero = np.flatnonzero(diag <= tiny)
        if zero.size:
            j = int(zero[0])
            raise ValueError(f"{self.name}: the inertia matrix D(q) = M(q) + r^-2 Jm is singular: {who(j)} moves "
                             f"no inertia about its axis (link {j + 1} and the links beyond it have zero mass and "
                             f"inertia, and motor {j + 1} has no rotor inertia, Jm = 0): give link {j + 1} a mass "
                             f"or an inertia, or motor {j + 1} a rotor inertia Jm > 0")
        w, v = np.linalg.eigh(0.5 * (D + D.T))
        if w[0] <= 1e-12 * w[-1]:
            j = int(np.argmax(np.abs(v[:, 0])))
            raise ValueError(f"{self.name}: the inertia matrix D(q) = M(q) + r^-2 Jm is singular (smallest eigenvalue "
                             f"{w[0]:.3g} kg*m^2 of {w[-1]:.3g}): the motion of {who(j)} moves no inertia; check the "
                             f"masses and inertias of the links it moves and the rotor inertia Jm of motor {j + 1}")

    @property
    def n(self) -> int:
        """Number of joints."""
        return self.arm.n

    @property
    def joint_limits(self) -> np.ndarray:
        """``[lower, upper]`` per joint, rad, shape (n, 2)."""
        return self.arm.joint_limits

    # ------------------------------------------------------------------ eq. (15)
    def D(self, q) -> np.ndarray:
        """Combined inertia ``M(q) + r^-2 Jm``, kg*m^2, shape (n, n)."""
        return self.arm.mass_matrix(q) + np.diag(self.motors.reflected_inertia)

    def h(self, q, qd) -> np.ndarray:
        """Combined bias ``c(q,qd) + g(q) + r^-2 (bm + kb km/R) qd``, N*m, shape (n,)."""
        qd = as_vector("qd", qd, self.n)
        return self.arm.bias(q, qd) + self.motors.reflected_damping * qd

    def u_from_voltage(self, V) -> np.ndarray:
        """Generalised input ``u = r^-1 km R^-1 V``, N*m, from motor voltages V (V), shape (n,)."""
        return self.motors.voltage_gain * as_vector("V", V, self.n)

    def voltage_from_u(self, u) -> np.ndarray:
        """Motor voltages ``V = R km^-1 r u``, V, from the generalised input u (N*m), shape (n,)."""
        return as_vector("u", u, self.n) / self.motors.voltage_gain

    def friction(self, qd) -> np.ndarray:
        """Coulomb friction of the motors reflected to the joints, N*m, shape (n,)."""
        if not self.motors.has_coulomb:
            return np.zeros(self.n)
        return self.motors.coulomb_torque(as_vector("qd", qd, self.n), self.coulomb_velocity_band)

    def load_torque(self, q, qd, qdd, V) -> np.ndarray:
        """Torque the motors deliver to the arm (the paper's ``tau_l``, Fig. 10), N*m, shape (n,).

        ``tau_l = r^-1 km R^-1 V - r^-2 Jm qdd - r^-2 (bm + kb km/R) qd - tau_coulomb``.
        Along a motion of the plant it equals ``M qdd + c + g``.
        """
        qd = as_vector("qd", qd, self.n)
        qdd = as_vector("qdd", qdd, self.n)
        m = self.motors
        return (self.u_from_voltage(V) - m.reflected_inertia * qdd - m.reflected_damping * qd
                - self.friction(qd))

    def acceleration(self, q, qd, V) -> np.ndarray:
        """Joint accelerations under motor voltages V, rad/s^2, shape (n,)."""
        q = as_vector("q", q, self.n)
        qd = as_vector("qd", qd, self.n)
        rhs = self.u_from_voltage(V) - self.h(q, qd) - self.friction(qd)
        return np.linalg.solve(self.D(q), rhs)

    def state_derivative(self, x, V) -> np.ndarray:
        """``dx/dt`` for ``x = (q, qd)`` under motor voltages V, shape (2n,)."""
        x = as_vector("x", x, 2 * self.n)
        q, qd = x[: self.n], x[self.n:]
        return np.concatenate([qd, self.acceleration(q, qd, V)])

    # ------------------------------------------------------------------ inverse dynamics through the motors
    def required_current(self, q, qd, qdd) -> np.ndarray:
        """Armature currents that make this plant move with ``(q, qd, qdd)``, A, shape (n,).

        The motor equations (:mod:`dfl.models.motors`) solved for the current, with the arm's
        inverse dynamics as the load (:meth:`electric_state_derivative` read backwards)::

            i = (r / km) [M(q) qdd + c(q, qd) + g(q) + r^-2 Jm qdd + r^-2 bm qd + tau_coulomb(qd)]

        Parameters
        ----------
        q, qd, qdd : array_like, shape (n,)
            Joint angles (rad), velocities (rad/s) and accelerations (rad/s^2).
        """
        q = as_vector("q", q, self.n)
        qd = as_vector("qd", qd, self.n)
        qdd = as_vector("qdd", qdd, self.n)
        m = self.motors
        load = self.arm.inverse_dynamics(q, qd, qdd) + (m.Jm * qdd + m.bm * qd) / m.r**2 + self.friction(qd)
        return (m.r / m.km) * load

    def required_voltage(self, q, qd, qdd, di_dt=None) -> np.ndarray:
        """Armature voltages that make this plant move with ``(q, qd, qdd)``, V, shape (n,).

        ``V = R i + (kb / r) qd + L di/dt`` with ``i`` the :meth:`required_current`: the
        resistive drop, the back-EMF and, with an armature inductance, the inductive drop
        (``L = 0``: ``V = R km^-1 r (D(q) qdd + h(q, qd) + tau_coulomb(qd))``, what the
        computed-torque law with this plant as its model sends at zero tracking error).

        Parameters
        ----------
        q, qd, qdd : array_like, shape (n,)
            rad, rad/s, rad/s^2.
        di_dt : array_like, shape (n,), optional
            Rate of change of the required current along the motion, A/s; needed (and read)
            only when some motor has ``L > 0``.

        Raises
        ------
        ValueError
            ``di_dt`` not given for motors with ``L > 0``.
        """
        m = self.motors
        cur = self.required_current(q, qd, qdd)
        V = m.R * cur + (m.kb / m.r) * np.asarray(qd, dtype=float)
        if self.has_inductance:
            if di_dt is None:
                raise ValueError(f"{self.name}: the motors have an armature inductance (L > 0): give di_dt, the "
                                 f"rate of change of the required current (A/s)")
            V = V + m.L * as_vector("di_dt", di_dt, self.n)
        return V

    # ------------------------------------------------------------------ armature inductance
    @property
    def has_inductance(self) -> bool:
        """True if some motor has ``L > 0``: the simulated state is then ``(q, qd, i)``."""
        return self.motors.has_inductance

    def electric_state_derivative(self, x, V) -> np.ndarray:
        """``dx/dt`` for ``x = (q, qd, i)`` (shape (3n,): rad, rad/s, A) under voltages V (V).

        ``D(q) qdd = (km/r) i - (bm/r^2) qd - c - g - tau_coulomb``,
        ``L di/dt = V - R i - (kb/r) qd``; a joint with ``L = 0`` uses the algebraic
        current ``(V - (kb/r) qd)/R`` (its slot of ``x`` is ignored, its derivative 0).
        The readable pinocchio version of :func:`dfl.simulate.electric.rhs_electric`.
        """
        n = self.n
        x = as_vector("x", x, 3 * n)
        V = as_vector("V", V, n)
        q, qd, cur = x[:n], x[n:2 * n], x[2 * n:].copy()
        m = self.motors
        L = np.asarray(m.L, float)   # an array after Motors.__post_init__ (None -> zeros)
        has = L > 0
        cur = np.where(has, cur, m.current(V, qd))
        tau = (m.km / m.r) * cur - (m.bm / m.r**2) * qd - self.friction(qd) - self.arm.bias(q, qd)
        qdd = np.linalg.solve(self.D(q), tau)
        di = np.zeros(n)
        di[has] = (V[has] - m.R[has] * cur[has] - (m.kb / m.r)[has] * qd[has]) / L[has]
        return np.concatenate([qd, qdd, di])

    def magnetic_energy(self, i) -> float:
        """``sum L i^2 / 2`` of the armatures, J, for currents ``i`` (A, shape (n,))."""
        i = as_vector("i", i, self.n)
        return 0.5 * float(np.sum(self.motors.L * i**2))

    def energy(self, q, qd) -> float:
        """Kinetic (arm and rotors) plus potential energy, J."""
        qd = as_vector("qd", qd, self.n)
        rotor = 0.5 * float(np.sum(self.motors.reflected_inertia * qd**2))
        return self.arm.kinetic_energy(q, qd) + rotor + self.arm.potential_energy(q)

    def with_motors(self, motors: Motors) -> "Plant":
        """The same arm with other motors."""
        return Plant(self.arm, motors, self.name, self.coulomb_velocity_band)

    def __repr__(self) -> str:
        return f"Plant(name={self.name!r}, n={self.n})"
