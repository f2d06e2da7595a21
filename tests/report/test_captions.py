"""Figure captions (dfl.report.captions) on synthetic runs: each caption's text in full, with the numbers it must
quote worked out here from the runs built below, on the paper's design and on designs, drives and arms built to
take the other branch (per-joint gains, an unstable or stable drive, no hidden mode, a 3-joint arm, no samples)."""

import dataclasses
from types import SimpleNamespace

import numpy as np
import pytest

from dfl.design import DesignSpec, run_design
from dfl.report.captions import figure_captions, inductance_caption
from dfl.report.figures import ROUND_OFF_RAD
from dfl.report.reproduce import FIGURE_FILES
from dfl.study import builtin_study_path, load_study
from synthetic_runs import make_run

ROUND_OFF = ("Round-off only: the error never exceeds {peak} rad (below 1e-09 rad), floating-point noise. With the "
             "exact model and the state starting on the trajectory, feedback linearization leaves e'' + Kd e' + Kp e = "
             "0 with e(0) = 0, so the error is zero; there is nothing else to see in this figure.")


@pytest.fixture(scope="module")
def study():
    return load_study(builtin_study_path("puma560"))


@pytest.fixture(scope="module")
def paper_design():
    return run_design(DesignSpec())


def ramp_errors(run, peaks):
    """The run with joint j's error rising linearly from 0 to peaks[j] (distinct curves: no joints coincide)."""
    s = np.linspace(0.0, 1.0, len(run.t))[:, None]
    e = s * np.asarray(peaks, float)[None, :]
    return dataclasses.replace(run, error=e, q=run.q_d - e, error_samples=e if run.t_samples is not None else None)


def drive(rho, *, stable, method="tustin", delay=0, pole=None):
    return SimpleNamespace(method=method, delay_samples=delay, stable=stable, max_pole_magnitude=rho,
                           dominant_pole=pole)


def runs(**over):
    base = {"continuous": make_run(kind="continuous"),
            "digital_tustin": ramp_errors(make_run(V=12.0), [1e-3, 3e-3, 2e-3, 5e-4, 5e-4, 5e-4]),
            "digital_prewarp": ramp_errors(make_run(method="prewarp"), [1e-3, 2.5e-3, 2e-3, 5e-4, 5e-4, 5e-4])}
    return {**base, **over}


def test_paper_design_captions(study, paper_design):
    r = runs()
    caps = figure_captions(study, paper_design, r, (drive(1.05, stable=False, pole=-1.05 + 0j),
                                                    drive(0.97, stable=True, delay=1)))
    assert list(caps) == list(FIGURE_FILES)
    # the quintic 0.7 rad in 1 s: peak speed 15/8 D/T, peak acceleration 10/sqrt(3) D/T^2
    assert caps["fig03_desired_trajectory.png"] == (
        f"Desired joint position, velocity and acceleration. Peak speed {15 / 8 * 0.7:.3g} rad/s, peak acceleration "
        f"{10 / np.sqrt(3) * 0.7:.3g} rad/s^2: the tracking error of the digital loop scales with them. All 6 joints' "
        "curves coincide: one line, dashed in the 6 colours.")
    assert "Peak speed 1.31 rad/s, peak acceleration 4.04 rad/s^2" in caps["fig03_desired_trajectory.png"]
    assert caps["fig04_tracking_error_continuous.png"] == (
        "Tracking error q_d - q of each joint, continuous loop. " + ROUND_OFF.format(peak="0.0e+00"))
    assert caps["fig05_output_continuous.png"] == (
        "Joint angles of the continuous loop (solid) over the desired trajectory (dashed): the output lies on the "
        "desired curve. All 6 joints' curves coincide: one line, dashed in the 6 colours.")
    assert caps["fig06_closed_loop_bode.png"] == (
        "Bode diagram of the continuous closed loop T(s) = (Kd s + Kp)/(s^2 + Kd s + Kp). What to see: the magnitude "
        "crosses -3 dB at the bandwidth 65.01 rad/s, which sets the sampling range of Step 2. Every joint has the same "
        "gains (Kp = 1000 1/s^2, Kd = 44.72 1/s), so all 6 joints' curves coincide: one line, dashed in the 6 colours.")
    # the error ramps apart: largest 3 mrad on joint 2; joints 4-6 share one curve
    assert caps["fig07_output_digital.png"] == (
        "Joint angles of the digital loop (Tustin, Ts = 0.01 s) over the desired trajectory: at this scale the output "
        "cannot be told from the desired curve (largest error 0.003 rad; see Fig. 8). Joints 4-6 coincide.")
    assert caps["fig08_tracking_error_digital.png"] == (
        "Tracking error q_d - q of each joint, digital loop (Tustin, Ts = 0.01 s). Largest: 0.003 rad on joint 2. "
        "Joints 4-6 coincide. The paper reports under about 0.008 rad.")
    # constant 12 V: no chatter; the drive's pole at |z| = 1.05 grows x1.05 per sample, 1.05^100 per second
    assert caps["fig09_motor_voltages.png"] == (
        "Motor voltages of the digital loop (Tustin), held over each sample (steps), with the limits +-V_max = 40 V. "
        "Largest |V| = 12 V, saturated samples 0.0%. What to see: the voltage chatters from sample to sample (the "
        "mode at z = -1); its alternating part reaches 0 V on joint 1. On the electrically driven arm that mode sits "
        f"at |z| = 1.050 > 1: the chatter grows x1.050 per sample (x{1.05 ** 100:.3g} per second) instead of "
        "decaying. All 6 joints' curves coincide: one line, dashed in the 6 colours.")
    assert "(x132 per second)" in caps["fig09_motor_voltages.png"]
    assert caps["fig10_load_torques.png"] == (
        "Load torque each motor delivers to the arm (Tustin). Largest |tau_l| = 10 N*m. What to see: joints 4-6 (the "
        "wrist) stay near zero, at most 0.01 N*m against 10 N*m for joints 1-3. Joints 1-3 coincide; joints 4-6 "
        "coincide.")
    assert caps["fig11_tracking_error_prewarp.png"] == (
        "Tracking error q_d - q of each joint, digital loop (prewarped Tustin, w = 20 rad/s). Largest: 0.0025 rad on "
        "joint 2. Joints 4-6 coincide. Compare Fig. 8: Tustin's largest error is 0.003 rad, the prewarped one's "
        "0.0025 rad.")
    assert caps["fig13_z_plane.png"] == (
        "Closed-loop poles (x) and zeros (o) of the Tustin loop in the z-plane with the unit circle, for no "
        "computation delay and one sample of delay. The inset zooms on z = -1, where the report's finding is: "
        "Tustin's controller pole (square) sits on the zero of the zero-order hold (diamond), the two cancel, and the "
        "unreduced loop keeps that mode on the unit circle (red ring: hidden mode). On the electrically driven arm (+) "
        "that pole moves to z = -1.050, |z| = 1.050: outside the unit circle, so the loop is unstable.")
    assert "fig14_long_horizon.png" not in caps or caps["fig14_long_horizon.png"] == (
        FIGURE_FILES["fig14_long_horizon.png"][:1].upper() + FIGURE_FILES["fig14_long_horizon.png"][1:] + ".")


def test_chatter_and_the_drive_of_the_run_delay(study, paper_design):
    # joint 5 alternates +-0.3 V: its alternating part is 0.3 V; the run has one sample of delay, so the drive
    # analysis it is compared with is the delay-1 one (here stable: no growth sentence)
    r = make_run(V=5.0)
    V = r.V.copy()
    V[:, 4] += 0.3 * (-1.0) ** np.arange(len(V))
    r = dataclasses.replace(r, V=V, V_samples=V, V_applied_samples=V, delay_samples=1)
    caps = figure_captions(study, paper_design, runs(digital_tustin=r),
                           (drive(1.05, stable=False), drive(0.97, stable=True, delay=1)))
    text = caps["fig09_motor_voltages.png"]
    assert "Largest |V| = 5.3 V" in text and "its alternating part reaches 0.3 V on joint 5." in text
    assert "On the electrically driven arm" not in text
    # the same run at delay 0 meets the unstable delay-0 analysis
    caps = figure_captions(study, paper_design, runs(digital_tustin=dataclasses.replace(r, delay_samples=0)),
                           (drive(1.05, stable=False), drive(0.97, stable=True, delay=1)))
    assert "that mode sits at |z| = 1.050 > 1" in caps["fig09_motor_voltages.png"]
    # a prewarp drive never stands in for Tustin's
    caps = figure_captions(study, paper_design, runs(), (drive(1.05, stable=False, method="prewarp"),))
    assert "On the electrically driven arm" not in caps["fig09_motor_voltages.png"]
    assert "On the electrically driven arm" not in caps["fig13_z_plane.png"]
    # a run without samples has no chatter sentence
    bare = dataclasses.replace(make_run(V=5.0), V_samples=None)
    assert "chatters" not in figure_captions(study, paper_design, runs(digital_tustin=bare))["fig09_motor_voltages.png"]


def test_stable_drive_and_no_hidden_mode(study, paper_design):
    pc = dataclasses.replace(paper_design.paper_case, hidden_modes=())
    design = SimpleNamespace(gains=paper_design.gains, bandwidth_rad_s=paper_design.bandwidth_rad_s,
                             spec=paper_design.spec, paper_case=pc)
    caps = figure_captions(study, design, runs(), (drive(0.9, stable=True),))
    assert caps["fig13_z_plane.png"].endswith(
        "Tustin's controller pole (square) sits on the zero of the zero-order hold (diamond). On the electrically "
        "driven arm (+) that pole moves to |z| = 0.900, |z| = 0.900: inside the unit circle.")
    design = SimpleNamespace(gains=paper_design.gains, bandwidth_rad_s=paper_design.bandwidth_rad_s,
                             spec=paper_design.spec, paper_case=None)
    assert figure_captions(study, design, runs())["fig13_z_plane.png"].endswith("sits on the zero of the zero-order "
                                                                                "hold (diamond).")


def test_per_joint_gains_and_bandwidths(study, paper_design):
    gains = SimpleNamespace(Kp=np.array([1000.0] * 5 + [400.0]), Kd=np.array([44.72] * 5 + [28.28]), n_joints=6)
    design = SimpleNamespace(gains=gains, bandwidth_rad_s=np.array([65.01] * 5 + [41.2]), spec=paper_design.spec,
                             paper_case=paper_design.paper_case)
    text = figure_captions(study, design, runs())["fig06_closed_loop_bode.png"]
    assert text == ("Bode diagram of the continuous closed loop T(s) = (Kd s + Kp)/(s^2 + Kd s + Kp). What to see: "
                    "the magnitude crosses -3 dB at the bandwidth 41.20 rad/s (up to 65.01 rad/s), which sets the "
                    "sampling range of Step 2.")
    # bandwidths that differ below the printed 0.01 rad/s: one number, not "65.01 (up to 65.01)"
    design = SimpleNamespace(gains=gains, bandwidth_rad_s=np.array([65.01] * 5 + [65.012]), spec=paper_design.spec,
                             paper_case=paper_design.paper_case)
    assert "at the bandwidth 65.01 rad/s, which" in figure_captions(study, design, runs())["fig06_closed_loop_bode.png"]
    # the same Kp with other Kd: not the same gains either
    gains = SimpleNamespace(Kp=np.full(6, 1000.0), Kd=np.array([44.72] * 5 + [40.0]), n_joints=6)
    design = SimpleNamespace(gains=gains, bandwidth_rad_s=np.full(6, 65.01), spec=paper_design.spec,
                             paper_case=paper_design.paper_case)
    assert figure_captions(study, design, runs())["fig06_closed_loop_bode.png"].endswith("range of Step 2.")


def test_error_caption_at_the_round_off_bound(study, paper_design):
    at = make_run(kind="continuous", error=ROUND_OFF_RAD)
    below = make_run(kind="continuous", error=0.5 * ROUND_OFF_RAD)
    assert figure_captions(study, paper_design, runs(continuous=below))["fig04_tracking_error_continuous.png"] == (
        "Tracking error q_d - q of each joint, continuous loop. " + ROUND_OFF.format(peak="5.0e-10"))
    assert figure_captions(study, paper_design, runs(continuous=at))["fig04_tracking_error_continuous.png"] == (
        "Tracking error q_d - q of each joint, continuous loop. Largest: 1e-09 rad on joint 1. All 6 joints' curves "
        "coincide: one line, dashed in the 6 colours.")


def test_long_horizon_caption(study, paper_design):
    long_t = make_run(6.0, error=0.002, V=12.0, sat_from=3.0)
    long_p = make_run(6.0, error=0.001, method="prewarp")
    caps = figure_captions(study, paper_design, runs(digital_tustin_long=long_t, digital_prewarp_long=long_p))
    # 3 s of 6 saturated: 301 of 601 samples (t = 3.00 ... 6.00)
    assert caps["fig14_long_horizon.png"] == (
        "Motor voltages (top) and tracking errors (bottom) of the digital runs over 6 s; the dashed line marks the "
        "paper's horizon, 2 s. What to see: whether the chatter of Fig. 9 keeps growing after the paper stops "
        f"looking. Tustin: largest |e| 0.002 rad, saturated samples {301 / 601:.1%}, saturates from 3.00 s; "
        "prewarped Tustin: largest |e| 0.001 rad, saturated samples 0.0%, never saturates.")
    only = figure_captions(study, paper_design, runs(digital_prewarp_long=long_p))["fig14_long_horizon.png"]
    assert "digital runs over 6 s" in only and "Tustin: largest" not in only.replace("prewarped Tustin: largest", "")


def test_a_three_joint_arm_and_a_figure_without_a_caption():
    study = load_study(builtin_study_path("puma560"))
    design = run_design(DesignSpec())
    r3 = {"continuous": make_run(kind="continuous", n=3), "digital_tustin": make_run(error=0.002, n=3),
          "digital_prewarp": make_run(error=0.002, n=3, method="prewarp")}
    files = {"fig10_load_torques.png": "load torques", "fig99_extra.png": "an extra figure"}
    caps = figure_captions(study, design, r3, (), files)
    assert list(caps) == list(files)
    # three joints: no wrist sentence
    assert caps["fig10_load_torques.png"] == ("Load torque each motor delivers to the arm (Tustin). Largest |tau_l| = "
                                              "10 N*m. All 3 joints' curves coincide: one line, dashed in the 3 "
                                              "colours.")
    assert caps["fig99_extra.png"] == "An extra figure."


def test_inductance_caption():
    data = {"sweep": [{"L_over_R_s": 1e-4}, {"L_over_R_s": 1e-3}, {"L_over_R_s": 1e-2}], "statement": "It holds."}
    head = ("Drive-loop spectral radius of each design (top) and the largest error of the stable run (bottom) against "
            "the motors' electrical time constant L/R")
    tail = (". What to see: whether a design's spectral radius crosses 1, and from which L/R on the paper's neglect of "
            "the inductance stops being justified. ")
    assert inductance_caption(data) == head + ", swept from 0.1 to 10 ms" + tail + "It holds."
    assert inductance_caption({}) == head + tail


def test_trajectory_peaks_over_the_runs_horizon(study, paper_design):
    # runs of 0.2 s of the 1 s quintic (0.7 rad): the peaks within [0, 0.2 s] are at its end, tau = 0.2:
    # speed D/T 30 tau^2 (1 - tau)^2, acceleration D/T^2 60 tau (1 - tau)(1 - 2 tau)
    short = {"continuous": make_run(0.2, kind="continuous"), "digital_tustin": make_run(0.2, error=0.001),
             "digital_prewarp": make_run(0.2, error=0.001, method="prewarp")}
    tau = 0.2
    speed, acc = 0.7 * 30 * tau ** 2 * (1 - tau) ** 2, 0.7 * 60 * tau * (1 - tau) * (1 - 2 * tau)
    text = figure_captions(study, paper_design, short)["fig03_desired_trajectory.png"]
    assert f"Peak speed {speed:.3g} rad/s, peak acceleration {acc:.3g} rad/s^2:" in text
    assert "Peak speed 0.538 rad/s, peak acceleration 4.03 rad/s^2:" in text
