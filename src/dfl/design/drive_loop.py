"""Stability of the digital loop on the electrically driven arm, not on double integrators.

The design of docs/method.md §5 assumes that feedback linearization turns every joint
into a double integrator *between samples*. The digital controller does not
hold ``v``; it holds the motor voltage, i.e. ``u_k = D(q_k) v_k + h(q_k, qd_k)``.
Between samples the back-EMF and viscous damping of the motors,
``B = r^-2 (bm + kb km / R)`` (and, less, the change of gravity), act on the
*current* velocity while the controller cancelled them at the *sampled* one::

    D qdd + B qd + g(q) = D v_k + B qd_k + g(q_k)        on [t_k, t_k+1)

Linearized about a pose ``q*`` at rest this is exactly linear with held inputs
``(v_k, qd_k, q_k)``; its exact discretization, closed with the compensator
``D(z)`` on ``e = -q`` (the reference does not change stability), the
computation delay and the velocity source, gives the closed-loop poles of the
real sampled-data loop. With ``B = 0`` they are the poles of
:func:`dfl.design.stability.analyze_loop`'s unreduced loop; with the motors'
damping the hidden mode at ``z = -1`` of the Tustin designs moves off the unit
circle, and this module says where.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
import scipy.linalg

from .._validation import as_vector
from .discretize import DiscreteController

__all__ = ["DriveLoopAnalysis", "DriveLoopLaw", "RestLinearization", "analyze_drive_loop", "drive_loop_matrix",
           "drive_loop_matrix_inductance", "spectral_radius_inductance", "pid_loop_matrix"]

VELOCITY_SOURCES = ("sampled", "backward_difference")


@dataclass(frozen=True)
class DriveLoopAnalysis:
    """Closed-loop poles of the digital loop on the linearized electrically driven arm.

    Attributes
    ----------
    method : str
        Discretization method of the compensator.
    Ts : float
        Sampling period, s.
    delay_samples : int
        Computation delay, samples.
    velocity : str
        ``"sampled"`` or ``"backward_difference"``.
    pose : ndarray, shape (n,)
        Linearization pose, rad.
    electrical_poles_rad_s : ndarray, shape (n,)
        Eigenvalues of ``D^-1 B`` (1/s): how fast the motors' damping acts
        relative to ``Ts``.
    poles : ndarray, complex
        Every closed-loop pole (all joints, compensator, delay and estimator states).
    max_pole_magnitude : float
    dominant_pole : complex
        The pole of largest magnitude.
    stable : bool
        ``max_pole_magnitude < 1``.
    verdict : str
    current_states : int
        Number of armature currents among the states (the joints whose motors have ``L > 0``).
    """

    method: str
    Ts: float
    delay_samples: int
    velocity: str
    pose: np.ndarray
    electrical_poles_rad_s: np.ndarray
    poles: np.ndarray
    max_pole_magnitude: float
    dominant_pole: complex
    stable: bool
    verdict: str
    current_states: int = 0

    def to_dict(self) -> dict:
        return {"method": self.method, "Ts_s": self.Ts, "delay_samples": self.delay_samples,
                "velocity": self.velocity, "pose_rad": self.pose.tolist(),
                "electrical_poles_rad_s": self.electrical_poles_rad_s.tolist(),
                "max_pole_magnitude": self.max_pole_magnitude,
                "dominant_pole": [self.dominant_pole.real, self.dominant_pole.imag],
                "stable": self.stable, "verdict": self.verdict, "current_states": self.current_states}


def _compensator_ss(num, den):
    """State space (A, B, C, D) of ``num(z)/den(z)`` (proper), one joint."""
    num = np.trim_zeros(np.asarray(num, dtype=float), "f")
    den = np.asarray(den, dtype=float)
    if len(num) > len(den):
        raise ValueError("the compensator must be proper (deg num <= deg den)")
    if len(den) == 1:
        return np.zeros((0, 0)), np.zeros((0, 1)), np.zeros((1, 0)), np.array([[num[-1] / den[0]]])
    return _tf2ss(num, den)


def _tf2ss(num, den):
    """``scipy.signal.tf2ss(num, den)`` for one proper ``num(z)/den(z)`` with ``len(den) > 1``.

    The same arrays, by the same operations (the controllable canonical form after scipy's
    ``normalize``), without importing :mod:`scipy.signal` (0.6 s at the start of
    ``dfl reproduce`` and ``dfl simulate``); tests/design/test_drive_loop.py compares them.
    """
    num = np.atleast_2d(np.asarray(num, dtype=float))
    den = np.trim_zeros(np.atleast_1d(np.asarray(den, dtype=float)), "f")
    num, den = num / den[0], den / den[0]
    lead = 0
    for col in num.T:
        if not np.allclose(col, 0, atol=1e-14):
            break
        lead += 1
    if lead:
        warnings.warn("Badly conditioned filter coefficients (numerator): the results may be meaningless",
                      UserWarning, stacklevel=3)
        num = num[:, min(lead, num.shape[1] - 1):]
    K = len(den)
    num = np.hstack((np.zeros((num.shape[0], K - num.shape[1])), num))
    A = np.r_[-np.array([den[1:]]), np.eye(K - 2, K - 1)]
    B = np.eye(K - 1, 1)
    C = num[:, 1:] - np.outer(num[:, 0], den[1:])
    D = np.atleast_2d(num[:, 0]).reshape((C.shape[0], B.shape[1]))
    return A, B, C, D


def _checked_delay(delay_samples) -> int:
    """The computation delay as an int (ValueError unless an integer >= 0)."""
    if isinstance(delay_samples, bool) or int(delay_samples) != delay_samples or delay_samples < 0:
        raise ValueError(f"delay_samples must be an integer >= 0, got {delay_samples!r}")
    return int(delay_samples)


def _check_velocity(velocity) -> None:
    if velocity not in VELOCITY_SOURCES:
        raise ValueError(f"velocity must be one of {VELOCITY_SOURCES}, got {velocity!r}")


def _compensator_blocks(controller) -> tuple:
    """Block-diagonal state space ``(Ac, Bc, Cc, Dc)`` of every joint's ``D(z)``."""
    n = controller.num.shape[0]
    comps = [_compensator_ss(controller.num[j], controller.den[j]) for j in range(n)]
    Ac = scipy.linalg.block_diag(*[c[0] for c in comps]) if comps[0][0].size else np.zeros((0, 0))
    Bc = scipy.linalg.block_diag(*[c[1] for c in comps]) if comps[0][0].size else np.zeros((0, n))
    Cc = scipy.linalg.block_diag(*[c[2] for c in comps]) if comps[0][0].size else np.zeros((n, 0))
    Dc = np.diag([float(c[3][0, 0]) for c in comps])
    return Ac, Bc, Cc, Dc


def _close_digital_loop(Phi, Gv, Gqd, Gq, controller, d: int, velocity: str, blocks=None) -> np.ndarray:
    """Close the digital loop around a plant discretized with held inputs ``(v, qd_k, q_k)``.

    The plant's one-sample map is ``x+ = Phi x + Gv v + Gqd qd_k + Gq q_k`` with
    ``x = (q, qd, ...)`` (positions and velocities first; an inductance model appends the
    currents). Stacked after it: the compensator ``D(z)`` of every joint (on ``e = -q``),
    the delay line of the ``d`` commands in flight (``3n`` each) and, for the
    backward-difference velocity, the previous measured position. Returns the (N, N)
    closed-loop state matrix. ``blocks``: :func:`_compensator_blocks` of the controller, when
    the caller has them.
    """
    Np, n = Phi.shape[0], controller.num.shape[0]
    Ts = float(controller.Ts)
    I = np.eye(n)
    Ac, Bc, Cc, Dc = _compensator_blocks(controller) if blocks is None else blocks
    mc = Ac.shape[0]
    # state layout
    iq, iqd = slice(0, n), slice(n, 2 * n)
    ic = slice(Np, Np + mc)
    idel = [slice(Np + mc + k * 3 * n, Np + mc + (k + 1) * 3 * n) for k in range(d)]
    ip = Np + mc + 3 * n * d
    iprev = slice(ip, ip + n) if velocity == "backward_difference" else None
    N = ip + (n if iprev is not None else 0)
    # measurement rows (as linear maps of the state): q_k, qd_k estimate
    Sq = np.zeros((n, N))
    Sq[:, iq] = I
    Sqd = np.zeros((n, N))
    if iprev is None:
        Sqd[:, iqd] = I
    else:
        Sqd[:, iq] = I / Ts
        Sqd[:, iprev] = -I / Ts
    # compensator: e = -q; w_out = Cc xc + Dc e; v_k = w_out
    Sv = np.zeros((n, N))
    Sv[:, ic] = Cc
    Sv -= Dc @ Sq
    # command issued now: (v_k, qd_k, q_k) -- the controller cancels B qd and g at the samples
    cmd = np.vstack([Sv, Sqd, Sq])
    if d == 0:
        applied = cmd
    else:
        # with a delay the held (v, qd, q) are those of the command computed d samples ago
        applied = np.zeros((3 * n, N))
        applied[:, idel[-1]] = np.eye(3 * n)
    Acl = np.zeros((N, N))
    Acl[:Np, :Np] += Phi
    Acl[:Np, :] += Gv @ applied[:n] + Gqd @ applied[n:2 * n] + Gq @ applied[2 * n:]
    if mc:
        Acl[ic, ic] = Ac
        Acl[ic, :] += -Bc @ Sq
    for k in range(d):
        if k == 0:
            Acl[idel[0], :] = cmd
        else:
            Acl[idel[k], idel[k - 1]] = np.eye(3 * n)
    if iprev is not None:
        Acl[iprev, :] = Sq
    return Acl


def drive_loop_matrix(controller, inertia, damping, gravity_stiffness=None, delay_samples: int = 0,
                      velocity: str = "sampled") -> np.ndarray:
    """Closed-loop state matrix of the digital loop on ``D qdd + B qd + G q = held inputs``.

    Parameters
    ----------
    controller : DiscreteController
        ``num``/``den`` per joint and ``Ts``.
    inertia : array_like, shape (n, n)
        ``D(q*)``, kg*m^2 (symmetric positive definite).
    damping : array_like, shape (n, n) or (n,)
        ``B``, N*m*s/rad.
    gravity_stiffness : array_like, shape (n, n), optional
        ``G = dg/dq (q*)``, N*m/rad (default zero).
    delay_samples : int
        Computation delay ``d >= 0``.
    velocity : {"sampled", "backward_difference"}

    Returns
    -------
    ndarray, shape (N, N)
        State ``(q, qd, compensator states, delayed commands, previous q)``.
    """
    n = controller.num.shape[0]
    Dm = np.asarray(inertia, dtype=float)
    if Dm.shape != (n, n):
        raise ValueError(f"inertia must have shape ({n}, {n}), got {Dm.shape}")
    B = np.asarray(damping, dtype=float)
    B = np.diag(B) if B.ndim == 1 else B
    if B.shape != (n, n):
        raise ValueError(f"damping must have shape ({n},) or ({n}, {n}), got {B.shape}")
    G = np.zeros((n, n)) if gravity_stiffness is None else np.asarray(gravity_stiffness, dtype=float)
    d = _checked_delay(delay_samples)
    _check_velocity(velocity)
    Ts = float(controller.Ts)
    Dinv = np.linalg.inv(Dm)
    I, Z = np.eye(n), np.zeros((n, n))
    # x = (q, qd); held inputs w = (v, qd_k, q_k): D qdd = D v + B qd_k + G q_k - B qd - G q
    A = np.block([[Z, I], [-Dinv @ G, -Dinv @ B]])
    E = np.block([[Z, Z, Z], [I, Dinv @ B, Dinv @ G]])
    big = np.zeros((5 * n, 5 * n))
    big[:2 * n, :2 * n] = A
    big[:2 * n, 2 * n:] = E
    M = scipy.linalg.expm(big * Ts)
    Phi, Gam = M[:2 * n, :2 * n], M[:2 * n, 2 * n:]
    Gv, Gqd, Gq = Gam[:, :n], Gam[:, n:2 * n], Gam[:, 2 * n:]
    return _close_digital_loop(Phi, Gv, Gqd, Gq, controller, d, velocity)


def analyze_drive_loop(controller, plant, pose, *, delay_samples: int = 0, velocity: str = "sampled",
                       include_gravity: bool = True, controller_plant=None) -> DriveLoopAnalysis:
    """Closed-loop poles of the digital loop on the plant linearized at rest at ``pose``.

    A plant whose motors have an armature inductance (``motors.L > 0``), or a law whose model
    is not the plant (``controller_plant``), is analysed by :func:`drive_loop_matrix_inductance`
    (the currents of the motors with ``L > 0`` as states, the law the paper's, which assumes
    ``L = 0``); otherwise by :func:`drive_loop_matrix`.

    Parameters
    ----------
    controller : DiscreteController
    plant : dfl.models.plant.Plant
        The simulated (true) plant.
    pose : array_like, shape (n,)
        Linearization pose, rad.
    delay_samples : int
    velocity : {"sampled", "backward_difference"}
    include_gravity : bool
        Include the gravity stiffness ``dg/dq`` (central differences, step 1e-6 rad).
    controller_plant : dfl.models.plant.Plant, optional
        The model the law cancels with (``D``, ``h``, motor constants); default the plant
        itself (perfect knowledge, as in :func:`drive_loop_matrix`).

    Returns
    -------
    DriveLoopAnalysis
    """
    n = plant.n
    q = as_vector("pose", pose, n)
    if controller.num.shape[0] != n:
        raise ValueError(f"the controller has {controller.num.shape[0]} joints but the plant has {n}")
    Dm = plant.D(q)
    B = np.diag(plant.motors.reflected_damping)
    nL = 0
    if plant.motors.has_inductance or _is_mismatched(plant, controller_plant):   # (it linearizes on its own)
        Acl, nL = drive_loop_matrix_inductance(controller, plant, q, delay_samples=delay_samples, velocity=velocity,
                                              include_gravity=include_gravity, controller_plant=controller_plant)
    else:
        G = _gravity_stiffness(plant, q) if include_gravity else None
        Acl = drive_loop_matrix(controller, Dm, B, G, delay_samples, velocity)
    poles = np.linalg.eigvals(Acl)
    k = int(np.argmax(np.abs(poles)))
    rmax = float(np.abs(poles[k]))
    dom = complex(poles[k])
    elec = np.sort(np.real(np.linalg.eigvals(np.linalg.solve(Dm, B))))
    if rmax < 1.0:
        verdict = f"asymptotically stable (max |z| = {rmax:.4f})"
    else:
        growth = rmax ** (1.0 / controller.Ts)
        verdict = (f"unstable: pole at z = {dom.real:.4f}{dom.imag:+.4f}j, |z| = {rmax:.4f} "
                   f"(grows x{rmax:.3f} per sample, x{growth:.3g} per second)")
    return DriveLoopAnalysis(method=controller.method, Ts=float(controller.Ts), delay_samples=int(delay_samples),
                             velocity=velocity, pose=q, electrical_poles_rad_s=elec, poles=poles,
                             max_pole_magnitude=rmax, dominant_pole=dom, stable=rmax < 1.0, verdict=verdict,
                             current_states=int(nL))


def analyze_drive_loops(design, plant, pose, *, velocity: str = "sampled") -> tuple:
    """:func:`analyze_drive_loop` for every controller and delay of a design, at its sampling period.

    Parameters
    ----------
    design : DesignResult
    plant : Plant
    pose : array_like, shape (n,)
        Linearization pose, rad (for example the trajectory's hold pose).
    velocity : {"sampled", "backward_difference"}

    Returns
    -------
    tuple of DriveLoopAnalysis
        Ordered by method, then delay.
    """
    return tuple(analyze_drive_loop(ctrl, plant, pose, delay_samples=d, velocity=velocity)
                 for ctrl in design.controllers.values() for d in design.spec.delays)


def format_drive_loop_table(analyses) -> str:
    """Plain-text table of drive-loop analyses."""
    if not analyses:
        return ""
    a0 = analyses[0]
    pose = ", ".join(f"{x:.3g}" for x in a0.pose)
    elec = ", ".join(f"{x:.3g}" for x in a0.electrical_poles_rad_s)
    currents = (f"; the armature currents of {a0.current_states} joint{'s' if a0.current_states != 1 else ''} "
                f"(motors with L > 0) are states" if a0.current_states else "")
    lines = [f"  linearized at rest at q = [{pose}] rad; velocity: {a0.velocity}; "
             f"motor damping D^-1 B has eigenvalues [{elec}] 1/s{currents}",
             f"  {'method':<16s} {'Ts [s]':>7s} {'d':>2s} {'max|z|':>8s}  verdict"]
    for a in analyses:
        lines.append(f"  {a.method:<16s} {a.Ts:>7.4g} {a.delay_samples:>2d} {a.max_pole_magnitude:>8.4f}  {a.verdict}")
    return "\n".join(lines)


# --------------------------------------------------------------------------- with armature inductance
def drive_loop_matrix_inductance(controller, plant, pose, *, delay_samples: int = 0, velocity: str = "sampled",
                                 include_gravity: bool = True, controller_plant=None) -> tuple[np.ndarray, int]:
    """Closed-loop state matrix of the digital loop on the arm whose motors have inductance.

    The plant linearized at rest at ``pose`` with the armature currents of the joints
    with ``L > 0`` as states (joints with ``L = 0`` keep the algebraic current)::

        q' = qd
        D qd' = (km/r) i - (bm/r^2) qd - G q
        L i'  = V - R i - (kb/r) qd

    held voltage ``V_k = (R r/km)^ (D^ v_k + B^ qd_k + G^ q_k)`` (the paper's law, which
    assumes ``L = 0``: ``B = r^-2 (bm + kb km/R)``; ``^`` the law's model, the
    ``controller_plant``, by default the plant), exact discretization over ``Ts``
    (matrix exponential), closed with ``D(z)``, the delay and the velocity source as
    :func:`drive_loop_matrix`. With every ``L = 0`` and the plant as model it equals
    :func:`drive_loop_matrix`. With a model that is not the plant the pose is the
    linearization point, not an equilibrium of the loop: the law's gravity and the
    plant's differ by a constant there, which shifts the rest point (a steady error)
    but not the matrix, up to the change of ``D``, ``G`` over that shift.

    Parameters
    ----------
    controller : DiscreteController
    plant : dfl.models.plant.Plant
        Its ``motors.L`` (H) sets the current states.
    pose : array_like, shape (n,)
        rad.
    delay_samples : int
    velocity : {"sampled", "backward_difference"}
    include_gravity : bool
        Gravity stiffness ``dg/dq`` by central differences (step 1e-6 rad).
    controller_plant : dfl.models.plant.Plant, optional
        The model the law cancels with; default the plant.

    Returns
    -------
    Acl : ndarray, shape (N, N)
        State ``(q, qd, i_L, compensator states, delayed commands, previous q)``; ``i_L``
        the currents of the joints with ``L > 0`` (A), in joint order.
    n_current : int
        Number of current states.
    """
    n = plant.n
    q = as_vector("pose", pose, n)
    if controller.num.shape[0] != n:
        raise ValueError(f"the controller has {controller.num.shape[0]} joints but the plant has {n}")
    law = controller_plant if _is_mismatched(plant, controller_plant) else plant
    return DriveLoopLaw.of(controller, law, q, delay_samples=delay_samples, velocity=velocity,
                           include_gravity=include_gravity).matrix(plant)


@dataclass(frozen=True)
class DriveLoopLaw:
    """The law's side of :func:`drive_loop_matrix_inductance`, for analysing many plants with one law.

    Configure once (:meth:`of`: the controller, the model it cancels with, the pose), then
    :meth:`matrix` or :meth:`spectral_radius` for each simulated plant, for example every run
    of a robustness sweep.

    Attributes
    ----------
    controller : DiscreteController
    pose : ndarray, shape (n,)
        Linearization pose, rad.
    delay_samples : int
    velocity : str
    include_gravity : bool
    voltage_map : ndarray, shape (n, 3n)
        The law's held voltage as a linear map of ``(v_k, qd_k, q_k)``, V per (rad/s^2, rad/s, rad):
        ``(R r/km) [D, B, G]`` of the model at the pose.
    compensator_blocks : tuple of ndarray
        Block-diagonal state space ``(Ac, Bc, Cc, Dc)`` of every joint's ``D(z)``.
    """

    controller: DiscreteController
    pose: np.ndarray
    delay_samples: int
    velocity: str
    include_gravity: bool
    voltage_map: np.ndarray
    compensator_blocks: tuple

    @classmethod
    def of(cls, controller, model, pose, *, delay_samples: int = 0, velocity: str = "sampled",
           include_gravity: bool = True) -> "DriveLoopLaw":
        """The law of ``controller`` cancelling with ``model`` (a Plant), linearized at rest at ``pose`` (rad)."""
        n = model.n
        q = as_vector("pose", pose, n)
        if controller.num.shape[0] != n:
            raise ValueError(f"the controller has {controller.num.shape[0]} joints but the model has {n}")
        d = _checked_delay(delay_samples)
        _check_velocity(velocity)
        G = _gravity_stiffness(model, q) if include_gravity else np.zeros((n, n))
        ginv = np.diag(1.0 / model.motors.voltage_gain)
        Vw = np.hstack([ginv @ model.D(q), ginv @ np.diag(model.motors.reflected_damping), ginv @ G])
        return cls(controller, q, d, velocity, bool(include_gravity), Vw,
                   _compensator_blocks(controller))

    def matrix(self, plant) -> tuple[np.ndarray, int]:
        """``(Acl, n_current)`` of :func:`drive_loop_matrix_inductance` on the simulated ``plant``."""
        n = self.pose.shape[0]
        if plant.n != n:
            raise ValueError(f"the law has {n} joints but the plant has {plant.n}")
        return self.matrix_at(RestLinearization.of(plant, self.pose, include_gravity=self.include_gravity))

    def matrix_at(self, plant_at_rest: RestLinearization) -> tuple[np.ndarray, int]:
        """:meth:`matrix` of a plant given by its :class:`RestLinearization` at the law's pose."""
        n = self.pose.shape[0]
        Ts = float(self.controller.Ts)
        A, Bv, nL = _voltage_model(plant_at_rest)
        Np = A.shape[0]
        big = np.zeros((Np + 3 * n, Np + 3 * n))
        big[:Np, :Np] = A
        big[:Np, Np:] = Bv @ self.voltage_map
        Mx = scipy.linalg.expm(big * Ts)
        Phi, Gam = Mx[:Np, :Np], Mx[:Np, Np:]
        Gv, Gqd, Gq = Gam[:, :n], Gam[:, n:2 * n], Gam[:, 2 * n:]
        return _close_digital_loop(Phi, Gv, Gqd, Gq, self.controller, self.delay_samples, self.velocity,
                                   self.compensator_blocks), nL

    def spectral_radius(self, plant) -> float:
        """Largest closed-loop pole magnitude of :meth:`matrix` on ``plant`` (a Plant or a
        :class:`RestLinearization` at the law's pose)."""
        Acl = (self.matrix_at(plant) if isinstance(plant, RestLinearization) else self.matrix(plant))[0]
        return float(np.max(np.abs(np.linalg.eigvals(Acl))))


def spectral_radius_inductance(controller, plant, pose, *, delay_samples: int = 0, velocity: str = "sampled",
                               include_gravity: bool = True, controller_plant=None) -> float:
    """Largest closed-loop pole magnitude of :func:`drive_loop_matrix_inductance`."""
    Acl, _ = drive_loop_matrix_inductance(controller, plant, pose, delay_samples=delay_samples, velocity=velocity,
                                          include_gravity=include_gravity, controller_plant=controller_plant)
    return float(np.max(np.abs(np.linalg.eigvals(Acl))))


def _is_mismatched(plant, controller_plant) -> bool:
    """Whether the law's model is another plant than the simulated one."""
    return controller_plant is not None and controller_plant is not plant


def _gravity_stiffness(plant, q) -> np.ndarray:
    """``dg/dq`` at ``q`` (n, n), N m/rad, by central differences with a step of 1e-6 rad."""
    return central_gravity_stiffness(plant.arm.gravity, q)


def central_gravity_stiffness(gravity, q) -> np.ndarray:
    """``dg/dq`` at ``q`` (n, n), N m/rad, of the gravity torques ``gravity(q)`` (N m), by central
    differences with a step of 1e-6 rad (truncation ~1e-12 relative, rounding ~1e-10)."""
    h = 1e-6
    return np.column_stack([(gravity(q + h * e) - gravity(q - h * e)) / (2 * h) for e in np.eye(q.shape[0])])


class RestLinearization(NamedTuple):
    """What the drive-loop analysis reads of a simulated plant linearized at rest at a pose.

    Attributes
    ----------
    inertia : ndarray, shape (n, n)
        ``D(q*)`` with the rotors' reflected inertia, kg*m^2.
    gravity_stiffness : ndarray, shape (n, n)
        ``dg/dq (q*)``, N*m/rad (zero without gravity).
    km, kb : ndarray, shape (n,)
        Torque constant N*m/A and back-EMF constant V*s/rad.
    bm : ndarray, shape (n,)
        Motor viscous friction, N*m*s/rad (motor side).
    r : ndarray, shape (n,)
        Gear ratio (joint speed / motor speed).
    R : ndarray, shape (n,)
        Armature resistance, ohm.
    L : ndarray, shape (n,)
        Armature inductance, H.
    """

    inertia: np.ndarray
    gravity_stiffness: np.ndarray
    km: np.ndarray
    kb: np.ndarray
    bm: np.ndarray
    r: np.ndarray
    R: np.ndarray
    L: np.ndarray

    @classmethod
    def of(cls, plant, pose, *, include_gravity: bool = True, G=None) -> "RestLinearization":
        """The plant's at ``pose`` (rad); ``G``: its gravity stiffness when the caller has it."""
        n = plant.n
        q = as_vector("pose", pose, n)
        if G is None:
            G = _gravity_stiffness(plant, q) if include_gravity else np.zeros((n, n))
        m = plant.motors
        return cls(plant.D(q), G, m.km, m.kb, m.bm, m.r, np.asarray(m.R, float), np.asarray(m.L, float))


def _plant_voltage_model(plant, pose, include_gravity: bool = True, G=None):
    """Continuous linearization at rest at ``pose`` with the voltage as input.

    Returns ``(A, Bv, nL)``: ``dx/dt = A x + Bv dV`` for ``x = (dq, dqd, di_L)`` (the currents
    of the joints with ``L > 0``), about the equilibrium that holds the pose. ``G``: the
    gravity stiffness at the pose when the caller has it (:func:`_gravity_stiffness`).
    """
    return _voltage_model(RestLinearization.of(plant, pose, include_gravity=include_gravity, G=G))


def _voltage_model(lin: RestLinearization):
    """:func:`_plant_voltage_model` of a :class:`RestLinearization`."""
    n = lin.inertia.shape[0]
    Dinv = np.linalg.inv(lin.inertia)
    G = lin.gravity_stiffness
    kmr, kbr, bmr = lin.km / lin.r, lin.kb / lin.r, lin.bm / lin.r**2
    Lh, R = lin.L, lin.R
    has = Lh > 0
    idx = np.flatnonzero(has)
    nL = idx.size
    Np = 2 * n + nL
    A = np.zeros((Np, Np))
    Bv = np.zeros((Np, n))
    A[:n, n:2 * n] = np.eye(n)
    mech_qd = -np.diag(bmr)
    mech_V = np.zeros((n, n))
    for j in range(n):
        if not has[j]:
            mech_qd[j, j] -= kmr[j] * kbr[j] / R[j]
            mech_V[j, j] = kmr[j] / R[j]
    A[n:2 * n, :n] = -Dinv @ G
    A[n:2 * n, n:2 * n] = Dinv @ mech_qd
    Bv[n:2 * n] = Dinv @ mech_V
    for c, j in enumerate(idx.tolist()):   # Python ints, as j of the loop above
        A[n:2 * n, 2 * n + c] = Dinv[:, j] * kmr[j]
        A[2 * n + c, 2 * n + c] = -R[j] / Lh[j]
        A[2 * n + c, n + j] = -kbr[j] / Lh[j]
        Bv[2 * n + c, j] = 1.0 / Lh[j]
    return A, Bv, nL


def pid_loop_matrix(gains, Ts: float, plant, pose, *, delay_samples: int = 0,
                    include_gravity: bool = True) -> np.ndarray:
    """Closed-loop state matrix of the digital PID on the voltage (:mod:`dfl.control.pid`).

    The plant linearized at rest at ``pose`` (with the current states of the motors with
    ``L > 0``), ZOH over ``Ts``, closed with ``V_k = Kp e_k + Ki I_k + Kd (e_k - e_{k-1})/Ts``,
    ``I_k = I_{k-1} + Ts e_k``, ``e_k = -dq_k`` (the feed-forwards are constant at rest and the
    anti-windup is inactive off saturation), and ``d`` samples of delay.

    Parameters
    ----------
    gains : dfl.control.pid.PIDGains
    Ts : float
        s.
    plant : Plant
    pose : array_like, shape (n,)
        rad.
    delay_samples : int
    include_gravity : bool

    Returns
    -------
    ndarray, shape (N, N)
        State ``(dq, dqd, di_L, I_{k-1}, e_{k-1}, delayed commands)``.
    """
    n = plant.n
    d = _checked_delay(delay_samples)
    A, Bv, _ = _plant_voltage_model(plant, pose, include_gravity)
    Np = A.shape[0]
    big = np.zeros((Np + n, Np + n))
    big[:Np, :Np] = A
    big[:Np, Np:] = Bv
    Mx = scipy.linalg.expm(big * float(Ts))
    Phi, Gam = Mx[:Np, :Np], Mx[:Np, Np:]
    Kp, Ki, Kd = (np.diag(np.asarray(v, float)) for v in (gains.Kp, gains.Ki, gains.Kd))
    iI = slice(Np, Np + n)
    ie = slice(Np + n, Np + 2 * n)
    idel = [slice(Np + 2 * n + k * n, Np + 2 * n + (k + 1) * n) for k in range(d)]
    N = Np + 2 * n + d * n
    Sq = np.zeros((n, N))
    Sq[:, :n] = -np.eye(n)                      # e_k = -dq_k
    I_new = np.zeros((n, N))
    I_new[:, iI] = np.eye(n)
    I_new += Ts * Sq
    e_prev = np.zeros((n, N))
    e_prev[:, ie] = np.eye(n)
    V = Kp @ Sq + Ki @ I_new + Kd @ (Sq - e_prev) / Ts
    applied = V if d == 0 else np.zeros((n, N))
    if d:
        applied[:, idel[-1]] = np.eye(n)
    Acl = np.zeros((N, N))
    Acl[:Np, :Np] = Phi
    Acl[:Np, :] += Gam @ applied
    Acl[iI, :] = I_new
    Acl[ie, :] = Sq
    for k in range(d):
        Acl[idel[k], :] = V if k == 0 else 0.0
        if k:
            Acl[idel[k], idel[k - 1]] = np.eye(n)
    return Acl
