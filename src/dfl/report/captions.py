"""Figure captions of ``dfl reproduce``: what each figure shows and what to see in it.

The captions are computed from the same data the figures are drawn from (the
runs, the design, the loop on the electrically driven arm), so that they can say
when the joints' curves coincide, when a figure shows only round-off, and the
numbers a reader should look for. :func:`dfl.report.reproduce.reproduce` stores
them in ``summary.json["figures"]``; ``report.md`` and ``report.html`` both print
them from there.
"""

from __future__ import annotations

import numpy as np

from .claims import alternating_component
from .figures import ROUND_OFF_RAD, coinciding_joints, describe_coinciding
from .scenario import FIGURE_FILES

__all__ = ["figure_captions", "inductance_caption"]


def _coincide_sentence(*panels) -> str:
    n = np.asarray(panels[0]).shape[1]
    text = describe_coinciding(coinciding_joints(*panels), n)
    return f" {text[:1].upper()}{text[1:]}." if text else ""


def _error_caption(run, label: str) -> str:
    err = np.abs(np.asarray(run.error, dtype=float))
    peak = float(np.max(err)) if err.size else 0.0
    if peak < ROUND_OFF_RAD:
        return (f"Tracking error q_d - q of each joint, {label}. Round-off only: the error never exceeds "
                f"{peak:.1e} rad (below {ROUND_OFF_RAD:g} rad), floating-point noise. With the exact model and "
                "the state starting on the trajectory, feedback linearization leaves e'' + Kd e' + Kp e = 0 with "
                "e(0) = 0, so the error is zero; there is nothing else to see in this figure.")
    j = int(np.argmax(np.max(err, axis=0)))
    return (f"Tracking error q_d - q of each joint, {label}. Largest: {peak:.3g} rad on joint {j + 1}."
            + _coincide_sentence(run.error))


def figure_captions(study, design, runs, drive=(), figure_files=None) -> dict:
    """Caption of every figure of ``dfl reproduce``, from the data it is drawn from.

    Parameters
    ----------
    study : dfl.study.Study
    design : dfl.design.DesignResult
    runs : dict
        ``continuous``, ``digital_tustin``, ``digital_prewarp`` SimulationResults.
    drive : sequence of DriveLoopAnalysis
        The loop on the electrically driven arm at the hold pose.
    figure_files : dict, optional
        Figure file -> short description (default
        :data:`dfl.report.scenario.FIGURE_FILES`); a figure without a caption of
        its own here gets its description, so every listed figure has a caption.

    Returns
    -------
    dict
        Figure file name -> caption (plain text, one paragraph), in the order of
        ``figure_files``.
    """
    if figure_files is None:
        figure_files = FIGURE_FILES
    cont, tustin, prewarp = runs["continuous"], runs["digital_tustin"], runs["digital_prewarp"]
    captions = {}

    t = np.linspace(0.0, float(cont.t[-1]), 801)
    q_d, qd_d, qdd_d = study.trajectory().evaluate(t)
    captions["fig03_desired_trajectory.png"] = (
        "Desired joint position, velocity and acceleration. Peak speed "
        f"{np.max(np.abs(qd_d)):.3g} rad/s, peak acceleration {np.max(np.abs(qdd_d)):.3g} rad/s^2: the tracking "
        "error of the digital loop scales with them." + _coincide_sentence(q_d, qd_d, qdd_d))

    captions["fig04_tracking_error_continuous.png"] = _error_caption(cont, "continuous loop")
    captions["fig05_output_continuous.png"] = (
        "Joint angles of the continuous loop (solid) over the desired trajectory (dashed): the output lies on the "
        "desired curve." + _coincide_sentence(cont.q))

    gains = design.gains
    wb = np.asarray(design.bandwidth_rad_s, dtype=float)
    same_gains = np.allclose(gains.Kp, gains.Kp[0]) and np.allclose(gains.Kd, gains.Kd[0])
    lowest, highest = f"{np.min(wb):.2f}", f"{np.max(wb):.2f}"
    captions["fig06_closed_loop_bode.png"] = (
        "Bode diagram of the continuous closed loop T(s) = (Kd s + Kp)/(s^2 + Kd s + Kp). What to see: the "
        f"magnitude crosses -3 dB at the bandwidth {lowest} rad/s"
        + (f" (up to {highest} rad/s)" if highest != lowest else "")
        + ", which sets the sampling range of Step 2."
        + (f" Every joint has the same gains (Kp = {gains.Kp[0]:.4g} 1/s^2, Kd = {gains.Kd[0]:.4g} 1/s), so all "
           f"{gains.n_joints} joints' curves coincide: one line, dashed in the {gains.n_joints} colours."
           if same_gains else ""))

    sd = tustin.summary()
    err_d = np.asarray(sd.max_abs_error_rad, dtype=float)
    captions["fig07_output_digital.png"] = (
        f"Joint angles of the digital loop (Tustin, Ts = {tustin.Ts:g} s) over the desired trajectory: at this "
        f"scale the output cannot be told from the desired curve (largest error {np.max(err_d):.3g} rad; "
        "see Fig. 8)." + _coincide_sentence(tustin.q))
    captions["fig08_tracking_error_digital.png"] = _error_caption(
        tustin, f"digital loop (Tustin, Ts = {tustin.Ts:g} s)") + " The paper reports under about 0.008 rad."

    vmax = np.asarray(study.plant().motors.V_max, dtype=float)
    text = (f"Motor voltages of the digital loop (Tustin), held over each sample (steps), with the limits +-V_max "
            f"= {np.max(vmax):g} V. Largest |V| = {np.max(sd.max_abs_voltage_V):.3g} V, saturated samples "
            f"{np.max(sd.saturated_fraction):.1%}.")
    if tustin.V_samples is not None:
        alt = alternating_component(tustin.V_samples)
        j = int(np.argmax(alt))
        text += (f" What to see: the voltage chatters from sample to sample (the mode at z = -1); its alternating "
                 f"part reaches {alt[j]:.3g} V on joint {j + 1}.")
    worst = next((a for a in drive if a.method == "tustin" and a.delay_samples == tustin.delay_samples), None)
    if worst is not None and not worst.stable:
        rho = worst.max_pole_magnitude
        text += (f" On the electrically driven arm that mode sits at |z| = {rho:.3f} > 1: the chatter grows "
                 f"x{rho:.3f} per sample (x{rho ** (1.0 / tustin.Ts):.3g} per second) instead of decaying.")
    captions["fig09_motor_voltages.png"] = text + _coincide_sentence(tustin.V)

    tl = np.asarray(sd.max_abs_load_torque_Nm, dtype=float)
    text = f"Load torque each motor delivers to the arm (Tustin). Largest |tau_l| = {np.max(tl):.3g} N*m."
    if tl.size == 6:
        text += (f" What to see: joints 4-6 (the wrist) stay near zero, at most {np.max(tl[3:]):.3g} N*m against "
                 f"{np.max(tl[:3]):.3g} N*m for joints 1-3.")
    captions["fig10_load_torques.png"] = text + _coincide_sentence(tustin.tau_l)

    sp = prewarp.summary()
    captions["fig11_tracking_error_prewarp.png"] = (
        _error_caption(prewarp, f"digital loop (prewarped Tustin, w = {design.spec.prewarp_rad_s:g} rad/s)")
        + f" Compare Fig. 8: Tustin's largest error is {np.max(err_d):.3g} rad, the prewarped one's "
          f"{np.max(sp.max_abs_error_rad):.3g} rad.")

    pc = design.paper_case
    text = ("Closed-loop poles (x) and zeros (o) of the Tustin loop in the z-plane with the unit circle, for no "
            "computation delay and one sample of delay. The inset zooms on z = -1, where the report's finding is: "
            "Tustin's controller pole (square) sits on the zero of the zero-order hold (diamond)")
    if pc is not None and pc.hidden_modes:
        text += ", the two cancel, and the unreduced loop keeps that mode on the unit circle (red ring: hidden mode)"
    text += "."
    real = next((a for a in drive if a.method == "tustin" and a.delay_samples == 0), None)
    if real is not None:
        p = real.dominant_pole if getattr(real, "dominant_pole", None) is not None else None
        where = f"z = {complex(p).real:.3f}" if p is not None else f"|z| = {real.max_pole_magnitude:.3f}"
        text += (f" On the electrically driven arm (+) that pole moves to {where}, |z| = "
                 f"{real.max_pole_magnitude:.3f}: " + ("outside the unit circle, so the loop is unstable."
                                                        if not real.stable else "inside the unit circle."))
    captions["fig13_z_plane.png"] = text

    long_runs = [(label, runs[name]) for label, name in (("Tustin", "digital_tustin_long"),
                                                         ("prewarped Tustin", "digital_prewarp_long")) if name in runs]
    if long_runs:
        horizon = float(cont.t[-1])
        parts = []
        for label, r in long_runs:
            s = r.summary()
            sat = np.asarray(r.saturated, dtype=bool)
            first = np.flatnonzero(np.any(sat, axis=1))
            when = f"saturates from {float(r.t[first[0]]):.2f} s" if first.size else "never saturates"
            parts.append(f"{label}: largest |e| {np.max(s.max_abs_error_rad):.3g} rad, saturated samples "
                         f"{np.max(s.saturated_fraction):.1%}, {when}")
        captions["fig14_long_horizon.png"] = (
            "Motor voltages (top) and tracking errors (bottom) of the digital runs over "
            f"{float(long_runs[0][1].t[-1]):g} s; "
            f"the dashed line marks the paper's horizon, {horizon:g} s. What to see: whether the chatter of Fig. 9 "
            "keeps growing after the paper stops looking. " + "; ".join(parts) + ".")
    return {name: captions.get(name, f"{what[:1].upper()}{what[1:]}.") for name, what in figure_files.items()}


def inductance_caption(data: dict) -> str:
    """Caption of the armature-inductance figure (``fig15_inductance.png``), from ``summary.json["inductance"]``.

    Parameters
    ----------
    data : dict
        :func:`dfl.report.inductance.inductance_study`.

    Returns
    -------
    str
    """
    sweep = data.get("sweep") or []
    taus = [1e3 * float(r["L_over_R_s"]) for r in sweep]
    text = ("Drive-loop spectral radius of each design (top) and the largest error of the stable run (bottom) "
            "against the motors' electrical time constant L/R" + (f", swept from {min(taus):.3g} to {max(taus):.3g} ms"
                                                                  if taus else "") + ". What to see: whether a "
            "design's spectral radius crosses 1, and from which L/R on the paper's neglect of the inductance "
            "stops being justified. ")
    return text + str(data.get("statement", ""))
