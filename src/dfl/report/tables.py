"""Plain-text and plain-data tables of a plant's parameters."""

from __future__ import annotations

import numpy as np

__all__ = ["parameter_table", "parameter_dict", "format_table"]

# (attribute, label, unit)
_MOTOR_ROWS = [
    ("Jm", "Jm  rotor inertia", "kg*m^2"),
    ("bm", "bm  viscous friction (motor side)", "N*m*s/rad"),
    ("gear_ratio", "|G| gear ratio = 1/r", "-"),
    ("r", "r   gear reduction", "-"),
    ("km", "km  torque constant", "N*m/A"),
    ("kb", "kb  back-EMF constant", "V*s/rad"),
    ("R", "R   armature resistance", "ohm"),
    ("V_max", "V_max voltage limit", "V"),
    ("coulomb_pos", "Tc+ Coulomb friction (motor side)", "N*m"),
    ("coulomb_neg", "Tc- Coulomb friction (motor side)", "N*m"),
    ("encoder_counts", "encoder counts per motor rev", "-"),
    ("L", "L   armature inductance", "H"),
    ("I_max", "I_max current limit", "A"),
    ("reflected_inertia", "Jm/r^2 reflected inertia", "kg*m^2"),
    ("reflected_damping", "(bm+kb*km/R)/r^2 joint damping", "N*m*s/rad"),
]
_PROVENANCE_ALIASES = {"gear_ratio": ("gear_ratio", "r"), "r": ("r", "gear_ratio")}


def format_table(header: list[str], rows: list[list[str]]) -> str:
    """Align columns of strings into a plain-text table."""
    widths = [max(len(str(x)) for x in col) for col in zip(header, *rows)]
    line = "  ".join(h.ljust(w) for h, w in zip(header, widths))
    rule = "  ".join("-" * w for w in widths)
    body = ["  ".join(str(c).ljust(w) for c, w in zip(r, widths)) for r in rows]
    return "\n".join([line, rule, *body])


def _fmt(v: float) -> str:
    return f"{v:.6g}"


def _vec(values) -> str:
    return "[" + ", ".join(_fmt(float(x)) for x in values) + "]"


def _provenance(motors, key: str, j: int) -> str:
    for alias in _PROVENANCE_ALIASES.get(key, (key,)):
        labels = motors.labels.get(alias)
        if labels:
            return labels[j]
    return ""


def parameter_dict(plant) -> dict:
    """All parameters of ``plant`` as plain data (SI units named in the keys)."""
    arm, motors = plant.arm, plant.motors
    links = []
    for j in range(1, arm.model.njoints):
        inertia = arm.model.inertias[j]
        links.append({"mass_kg": float(inertia.mass), "com_m": np.asarray(inertia.lever).tolist(),
                      "inertia_about_com_kg_m2": np.asarray(inertia.inertia).tolist()})
    motor = {}
    for key, _, unit in _MOTOR_ROWS:
        value = getattr(motors, key)
        if value is None:
            continue
        motor[key] = {"unit": unit, "values": np.asarray(value).tolist(),
                      "provenance": [_provenance(motors, key, j) or "derived" for j in range(plant.n)]}
    return {
        "name": plant.name,
        "n_joints": plant.n,
        "gravity_m_s2": arm.gravity_vector.tolist(),
        "joint_names": list(arm.joint_names),
        # continuous joints have no position limits: null (JSON has no infinity)
        "joint_limits_rad": [[float(v) if np.isfinite(v) else None for v in pair] for pair in arm.joint_limits],
        "continuous_joints": [n for n, c in zip(arm.joint_names, arm.continuous) if c],
        "urdf": getattr(arm, "urdf_path", None),
        "locked_joints": [{"name": lj.name, "type": lj.type, "value": lj.value,
                           "unit": "m" if lj.type == "prismatic" else "rad",
                           "welded_to": lj.welded_to or "base", "given_in_study": lj.given}
                          for lj in arm.locked_joints],
        "links_in_joint_frames": links,
        "motors": motor,
    }


def parameter_table(plant, *, table_has_coulomb: bool | None = None) -> str:
    """Human-readable parameter table with units and source/assumed labels.

    Parameters
    ----------
    plant : dfl.models.plant.Plant
    table_has_coulomb : bool, optional
        Whether the motor table the plant was built from gives Coulomb friction
        (:attr:`dfl.study.Study.has_coulomb_friction`). With the friction off in ``plant``,
        True (or None: not known) adds how to turn it on, False says the table has none.
    """
    arm, motors = plant.arm, plant.motors
    n = plant.n
    out = [f"{plant.name}: {n} revolute joints, gravity {arm.gravity_vector.tolist()} m/s^2 (base frame)", ""]
    if getattr(arm, "urdf_path", None):
        out += [f"URDF: {arm.urdf_path}", ""]
    out.append("Joint limits (rad)")
    out.append(format_table(["joint", "name", "lower", "upper", "lower (deg)", "upper (deg)"],
                            [[str(j + 1), name + (" (continuous)" if cont else ""), _fmt(lo), _fmt(hi),
                              f"{np.degrees(lo):.1f}", f"{np.degrees(hi):.1f}"]
                             for j, (name, cont, (lo, hi)) in enumerate(zip(arm.joint_names, arm.continuous,
                                                                             arm.joint_limits))]))
    out.append("")
    if arm.locked_joints:
        out.append("Locked joints (not controlled: welded at this value, their links' inertia moved onto the "
                   "listed joint's body or the base)")
        out.append(format_table(
            ["joint", "type", "locked at", "welded onto", "set by"],
            [[lj.name, lj.type, "neutral placement" if lj.value is None else
              f"{_fmt(lj.value)} {'m' if lj.type == 'prismatic' else 'rad'}", lj.welded_to or "base",
              "study (robot.locked)" if lj.given else "default"] for lj in arm.locked_joints]))
        out.append("")
    if arm.dh is not None:
        convention, joints, links = arm.dh
        out.append(f"Kinematics: {convention} DH (a, d in m; alpha, offset in rad) and link data in DH frames "
                   "(COM in m, inertia about COM in kg*m^2)")
        rows = []
        for j, (dh, link) in enumerate(zip(joints, links), start=1):
            I = link.tensor()
            rows.append([str(j), _fmt(dh.a), _fmt(dh.d), _fmt(dh.alpha), _fmt(dh.offset), _fmt(link.mass),
                         _vec(link.com), _vec(np.diag(I))])
        out.append(format_table(["joint", "a", "d", "alpha", "offset", "mass (kg)", "COM (m)",
                                 "principal inertia (kg*m^2)"], rows))
    else:
        out.append("Link inertial parameters (pinocchio joint frames; COM in m, inertia about COM in kg*m^2)")
        rows = []
        for j in range(1, arm.model.njoints):
            inertia = arm.model.inertias[j]
            rows.append([str(j), _fmt(inertia.mass), _vec(inertia.lever), _vec(np.diag(np.asarray(inertia.inertia)))])
        out.append(format_table(["link", "mass (kg)", "COM (m)", "diag inertia (kg*m^2)"], rows))
    out.append("")
    out.append("Motors and gears (label per joint: sourced / derived / assumed)")
    header = ["parameter", "unit"] + [f"joint {j + 1}" for j in range(n)]
    rows = []
    for key, label, unit in _MOTOR_ROWS:
        value = getattr(motors, key)
        if value is None:
            continue
        cells = []
        for j in range(n):
            tag = _provenance(motors, key, j)
            cells.append(_fmt(value[j]) + (f" ({tag})" if tag and tag != "sourced" else ""))
        rows.append([label, unit] + cells)
    out.append(format_table(header, rows))
    if not motors.has_coulomb:
        out.append("Coulomb friction is off (the paper's model has none); enable it with "
                   "[motors] coulomb = true for model-mismatch studies." if table_has_coulomb is not False else
                   "The motor table has no Coulomb friction (motors.coulomb_pos and motors.coulomb_neg are 0).")
    assumed = sorted({k for k, v in motors.labels.items() if "assumed" in v})
    if assumed:
        out.append("")
        out.append("Values marked (assumed) have no public source; they are plausible choices, "
                   f"overridable in a study file: {', '.join(assumed)}.")
    return "\n".join(out)
