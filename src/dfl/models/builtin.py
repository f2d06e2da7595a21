"""Built-in robots, read as plain data from the study files shipped in ``dfl/data``.

A built-in robot is the ``[robot]`` and ``[motors]`` tables of ``dfl/data/<name>.toml``
(a DH table or a URDF of the ``example-robot-data`` package with its joint selection,
and the motor table). The model layer reads them itself (:func:`builtin_arm`,
:func:`puma560`), without the study layer; the study layer builds its objects with the
same two readers (:func:`arm_from_table`, :func:`dfl.models.motors.motors_from_table`),
so the mapping from the file's tables to the library objects is written once.
"""

from __future__ import annotations

import tomllib
from importlib import resources
from pathlib import Path

from .motors import COULOMB_VELOCITY_BAND_RAD_S, motors_from_table

__all__ = ["puma560", "builtin_arm", "builtin_names", "arm_from_table", "builtin_plant"]


def builtin_names() -> tuple[str, ...]:
    """Names of the built-in robots (the study files ``dfl/data/<name>.toml`` with a ``[robot]`` table)."""
    folder = resources.files("dfl") / "data"
    names = []
    for entry in folder.iterdir():
        # other data files (the study template, the [sweep] section of `dfl init --sweep`) have no [robot]
        if entry.name.endswith(".toml") and entry.name != "template.toml" and "robot" in tomllib.loads(
                entry.read_text()):
            names.append(entry.name[:-5])
    return tuple(sorted(names))


def _builtin_tables(name: str) -> dict:
    if name not in builtin_names():
        raise ValueError(f"unknown built-in robot {name!r}; available: {', '.join(builtin_names())}")
    return tomllib.loads((resources.files("dfl") / "data" / f"{name}.toml").read_text())


def arm_from_table(robot, base_dir: str | Path = ".", *, name: str | None = None):
    """The rigid :class:`~dfl.models.arm.Arm` of a study file's ``[robot]`` table (plain data).

    Parameters
    ----------
    robot : mapping
        A DH table (``dh``: rows of ``a``, ``d``, ``alpha``, ``offset``, ``m``, ``com``,
        ``I``; ``dh_convention``) or a URDF (``urdf``, ``joints``, ``locked``), with
        optional ``gravity`` (m/s^2), ``joint_limits`` (rad) and ``name``. Absent or None
        keys take the study defaults.
    base_dir : str or Path
        Folder a relative ``urdf`` path is resolved against.
    name : str, optional
        Name of the arm (default the table's ``name``).

    Returns
    -------
    dfl.models.arm.Arm
    """
    import numpy as np

    from .arm import Arm, DHJoint, LinkInertia

    def get(key, default=None):
        v = robot.get(key)
        return default if v is None else v

    gravity = get("gravity", (0.0, 0.0, -9.81))
    label = get("name") if name is None else name
    named = {} if label is None else {"name": label}  # no name: the constructor's default
    if get("dh") is not None:
        rows = robot["dh"]
        joints = [DHJoint(r["a"], r["d"], r["alpha"], r.get("offset") or 0.0) for r in rows]
        links = [LinkInertia(r["m"], tuple(r["com"]), np.asarray(r["I"], dtype=float)) for r in rows]
        return Arm.from_dh(joints, links, convention=get("dh_convention", "standard"), gravity=gravity,
                           joint_limits=get("joint_limits"), **named)
    from .urdf import resolve_urdf_path
    return Arm.from_urdf(resolve_urdf_path(robot["urdf"], base_dir), get("joints"), locked=get("locked"),
                         gravity=gravity, joint_limits=get("joint_limits"), **named)


def builtin_arm(name: str):
    """The rigid arm of a built-in robot, from its study file's ``[robot]`` table.

    Parameters
    ----------
    name : str
        A built-in robot (``dfl info --list``): ``"puma560"``, ``"panda"``, ...

    Returns
    -------
    dfl.models.arm.Arm
        Joint limits as the file gives them (continuous joints: ``[-inf, inf]``);
        for URDF arms, the unlisted joints locked as the file says.

    Raises
    ------
    ValueError
        Unknown name.
    """
    robot = _builtin_tables(name)["robot"]
    return arm_from_table(robot, name=robot.get("name", name))


def builtin_plant(name: str, *, coulomb: bool | None = None):
    """The electrically driven plant of a built-in robot: its arm and its ``[motors]`` table.

    ``coulomb``: include the motors' Coulomb friction (default: the table's ``coulomb``),
    smoothed over :data:`dfl.models.motors.COULOMB_VELOCITY_BAND_RAD_S`.
    """
    from .plant import Plant

    arm = builtin_arm(name)
    motors = motors_from_table(_builtin_tables(name)["motors"], arm.n, coulomb=coulomb)
    band = COULOMB_VELOCITY_BAND_RAD_S if motors.has_coulomb else 0.0
    return Plant(arm, motors, name=arm.name, coulomb_velocity_band=band)


def puma560(*, coulomb: bool = False):
    """The electrically driven PUMA 560 of the paper.

    Rigid body: standard-DH kinematics and link data of Corke's Robotics Toolbox
    (AKB 1986 data), Wang & Chen joint limits, gravity 9.81 m/s^2 along -z.
    Motors: toolbox rotor inertia, viscous friction and gear ratios; km = 0.228
    N*m/A (joint 2, sourced); other electrical constants assumed (see
    ``dfl info puma560`` and ``dfl/data/puma560.toml``).

    Parameters
    ----------
    coulomb : bool
        Include the toolbox's motor Coulomb friction in the plant (off in the paper),
        smoothed over ``dfl.models.motors.COULOMB_VELOCITY_BAND_RAD_S`` (0.01 rad/s).

    Returns
    -------
    dfl.models.plant.Plant
    """
    return builtin_plant("puma560", coulomb=coulomb)
