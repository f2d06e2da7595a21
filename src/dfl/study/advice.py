"""What a valid study file probably did not mean: notes for ``dfl validate`` and ``dfl simulate``.

A study can pass every check and still ask for something it will not get: a motion faster
than the motors can turn, or one that needs more voltage than the amplifiers have (every
controller then saturates), or joint limits typed in degrees (a limit beyond a full turn
passes as radians). Nothing here refuses a study; each function returns sentences (SI units).
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["study_advisories", "voltage_note"]


def study_advisories(study) -> tuple[str, ...]:
    """Notes on a valid study that need no dynamics (what ``dfl validate`` prints).

    * The trajectory's peak desired speed beyond a motor's no-load speed ``V_max r / kb``
      (:attr:`dfl.models.motors.Motors.no_load_speed`, of the simulated plant): no controller
      can move the joint that fast.
    * A finite joint limit beyond one turn (``|limit| > 2 pi`` rad): probably degrees.

    Parameters
    ----------
    study : dfl.study.Study
        A checked study (:meth:`~dfl.study.Study.check`).

    Returns
    -------
    tuple of str
        Empty when there is nothing to say.
    """
    from ..simulate.required import required_voltage_grid

    notes = []
    motors = study.simulation_plants()[0].motors
    traj = study.trajectory()
    t = required_voltage_grid(traj, study.simulation_options().duration_s)   # the motion's grid and breakpoints
    qd = traj.evaluate(t)[1]
    peak = np.abs(qd).max(axis=0)
    limit = motors.no_load_speed
    over = [j for j in range(study.n) if peak[j] > limit[j]]
    if over:
        which = ", ".join(f"joint {j + 1} {peak[j]:.3g} rad/s (no-load speed {limit[j]:.3g} rad/s, at "
                          f"t = {t[np.argmax(np.abs(qd[:, j]))]:.3g} s)" for j in over)
        notes.append(f"the trajectory is faster than the motors can turn: {which}; no controller can track it and "
                     f"every run will saturate; slow the motion (trajectory.move_time_s) or check the motor "
                     f"table (V_max, r, kb)")
    limits = study.joint_limits
    wide = [j for j in range(study.n) if any(math.isfinite(x) and abs(x) > 2 * math.pi + 1e-9 for x in limits[j])]
    if wide:
        which = ", ".join(f"joint {j + 1} [{limits[j, 0]:g}, {limits[j, 1]:g}]" for j in wide)
        notes.append(f"robot.joint_limits beyond one turn (2 pi = 6.283 rad): {which} rad; if these are degrees, "
                     f"give radians (degrees x pi/180)")
    return tuple(notes)


def voltage_note(plant, trajectory, duration: float) -> str | None:
    """The sentence for a motion that needs more than ``V_max``, or None.

    :func:`dfl.simulate.required_voltage` of ``plant`` (the simulated plant) on ``trajectory``
    over ``[0, duration]`` s: where the armature voltage that makes the plant follow the motion
    exactly exceeds a joint's ``V_max``, no controller can track it.
    """
    from ..simulate.required import required_voltage

    req = required_voltage(plant, trajectory, duration)
    if not req.exceeds_V_max:
        return None
    j = req.worst_joint
    return (f"following the trajectory exactly needs {req.peak_V[j]:.3g} V on joint {j + 1} (at "
            f"t = {req.peak_time_s[j]:.3g} s), beyond its V_max = {req.V_max_V[j]:.3g} V: no controller can track "
            f"this motion")
