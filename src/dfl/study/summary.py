"""The short human-readable summary of a study (what ``dfl validate`` prints)."""

from __future__ import annotations

import math

import numpy as np

__all__ = ["study_summary"]


def study_summary(study) -> str:
    """Robot, motors, design, trajectory and simulation of a :class:`dfl.study.build.Study`, a line each."""
    r = study.schema.robot
    src = (f"builtin {r.builtin!r}" if r.builtin else f"URDF {r.urdf}" if r.urdf else
           f"DH table ({study.robot.dh_convention})")
    ms = study.motors_spec
    dv = study.design_values
    g = study.gains()
    kp, kd = _range_text(np.asarray(g.Kp)), _range_text(np.asarray(g.Kd))
    if dv["gains"] == "lqr":
        from ..design.gains import PAPER_Q1, PAPER_Q2, PAPER_RHO
        q1, q2, rho = (PAPER_Q1 if dv["q1"] is None else dv["q1"], PAPER_Q2 if dv["q2"] is None else dv["q2"],
                       PAPER_RHO if dv["rho"] is None else dv["rho"])
        how = (f"LQR q1 = {_weight_text(q1)}, q2 = {_weight_text(q2)}, rho = {_weight_text(rho)}"
               + (" (paper)" if dv["q1"] is None else ""))
    else:
        how = {"pd": "PD gains", "wn": "natural frequency and damping"}[dv["gains"]]
    gains = f"{how} -> Kp = {kp}, Kd = {kd}"
    Ts = "auto" if dv["Ts_s"] is None else f"{dv['Ts_s']:g} s"
    tv = study.trajectory_values
    extra = {"quintic": lambda: f"{tv['move_time_s']:g} s move",
             "via_points": lambda: f"{len(tv['points_rad'])} points, {tv['continuity']}",
             "sinusoid": lambda: "",
             "csv": lambda: f"{tv['csv_path'].name}, {tv.get('samples', '?')} samples"}[tv["kind"]]()
    sv = study.simulation_values
    arm = study.arm()
    lines = [
        f"study:      {study.name}",
        f"robot:      {arm.name} ({src}), {study.n} joints: {', '.join(arm.joint_names)}"
        + (f"; continuous (no limits): {', '.join(n for n, c in zip(arm.joint_names, arm.continuous) if c)}"
           if arm.continuous.any() else "")
        + (f"; locked: {', '.join(_locked_text(lj) for lj in arm.locked_joints)}" if arm.locked_joints else ""),
        f"motors:     {study.n} motors, gear ratio {_range_text(1.0 / ms['r'])}, "
        f"V_max {_range_text(ms['V_max'])} V",
        f"design:     {gains}; Ts = {Ts}; methods {', '.join(dv['methods'])}; "
        f"delays {', '.join(str(k) for k in dv['delays_samples'])} samples",
        f"trajectory: {tv['kind']}" + (f" ({extra})" if extra else "")
        + ("" if tv["check_limits"] else ", joint limits not checked"),
        f"simulation: {sv['duration_s']:g} s, {sv['method']}, delay {sv['delay_samples']}, "
        f"velocity {sv['velocity_source']}" + (", quantized" if sv["encoder_counts"] is not None else "")
        + (", with model mismatch" if study.simulation_options().has_mismatch else ""),
    ]
    return "\n".join(lines)


def _locked_text(lj) -> str:
    """``name at value unit`` of a :class:`dfl.models.urdf.LockedJoint`."""
    if lj.value is None:
        return f"{lj.name} (neutral)"
    return f"{lj.name} at {lj.value:.4g} {'m' if lj.type == 'prismatic' else 'rad'}"


def _weight_text(value) -> str:
    """An LQR weight: one number (``%g``), or the range of its per-joint values."""
    if np.ndim(value) == 0:
        return f"{float(value):g}"
    lo, hi = float(np.min(value)), float(np.max(value))
    return f"{lo:g}" if math.isclose(lo, hi) else f"{lo:g}..{hi:g}"


def _range_text(values: np.ndarray) -> str:
    lo, hi = float(np.min(values)), float(np.max(values))
    return f"{lo:.4g}" if math.isclose(lo, hi) else f"{lo:.4g}..{hi:.4g}"
