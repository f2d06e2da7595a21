"""What neglecting the motors' armature inductance costs (``dfl reproduce``, issue 12).

The paper's model, and its controller, assume ``L = 0``: the armature current follows
the voltage instantly. :func:`inductance_study` puts the current back as a state of the
simulated plant and reports, for the study:

* the digital runs with inductance next to the ones without (max error, peak current,
  verdict), the controller unchanged (the paper's);
* the drive-loop spectral radius with the current states
  (:func:`dfl.design.drive_loop.drive_loop_matrix_inductance`) against ``L = 0``, for
  every discretization of the design;
* a sweep over the electrical time constant ``L/R`` and the smallest one at which the
  neglect stops being justified.

The neglect is called *justified* at an ``L/R`` when no loop changes its stability
verdict (spectral radius on the same side of 1 as with ``L = 0``) and the stable run's max
tracking error changes by less than :data:`ERROR_CHANGE_LIMIT`.

When the study's motors have no inductance, the *assumed* ``L = R *``
:data:`ASSUMED_TIME_CONSTANT_S` is used (labelled so in the output). :func:`inductance_section`
returns the markdown, :func:`inductance_figure` the figure, :func:`add_to_report` hooks both
into the reproduce output.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:   # matplotlib is imported by inductance_figure: the study's worker is forked without it
    from matplotlib.figure import Figure

__all__ = ["ASSUMED_TIME_CONSTANT_S", "SWEEP_TIME_CONSTANTS_S", "ERROR_CHANGE_LIMIT", "inductance_study",
           "inductance_section", "inductance_figure", "insert_section", "add_to_report", "FIGURE_FILE",
           "compile_kernels"]

#: Electrical time constant L/R assumed when the study gives no inductance, s (iron-core PM DC
#: servo motors of the PUMA 560's size; no public source gives the PUMA's, see the study file).
ASSUMED_TIME_CONSTANT_S = 1e-3
#: The sweep over L/R, s.
SWEEP_TIME_CONSTANTS_S = (1e-4, 3e-4, 1e-3, 3e-3, 1e-2)
#: Relative change of the stable run's max error beyond which the neglect is not justified.
ERROR_CHANGE_LIMIT = 0.10
FIGURE_FILE = "fig15_inductance.png"
_STABLE_METHOD = "backward"


def _run(plant, model, ctrl, traj, duration, opts, check_joint_limits: bool):
    from ..control.laws import DigitalComputedTorqueLaw, encoder_resolution
    from ..simulate.results import SimulationDiverged
    from ..simulate.sampled import simulate_sampled
    from ..simulate.verdict import classify_failure

    qres = None if opts.encoder_counts is None else encoder_resolution(plant.motors.r, np.array(opts.encoder_counts))
    law = DigitalComputedTorqueLaw(controller=ctrl, model=model, quantization=qres, velocity=opts.velocity)
    try:
        run = simulate_sampled(plant, law, traj, duration, saturate=opts.saturate, delay_samples=opts.delay_samples,
                               check_joint_limits=check_joint_limits)
        return run, None
    except SimulationDiverged as exc:
        return exc.partial_result, classify_failure(exc)


def _plants(study, opts):
    """The true plant without and with inductance, the controller's model (``L = 0``), ``L`` (H) and its source."""
    plant0, model = study.simulation_plants(opts)
    m = plant0.motors
    if m.has_inductance:
        L, source = np.asarray(m.L, float), "study"
        plant0 = plant0.with_motors(m.replace(L=0.0))
    else:
        L, source = np.asarray(m.R, float) * ASSUMED_TIME_CONSTANT_S, "assumed"
    model = model.with_motors(model.motors.replace(L=0.0))   # the controller keeps the paper's L = 0
    return plant0, plant0.with_motors(plant0.motors.replace(L=L)), model, L, source


def _sweep_sentence(rows) -> str:
    """Where over the swept L/R (``rows`` of :func:`inductance_study`'s sweep) the neglect is not justified."""
    rows = sorted(rows, key=lambda r: r["L_over_R_s"])
    bad = [r["L_over_R_s"] for r in rows if not r["justified"]]
    if not bad:
        return f"It stays justified over the whole sweep (L/R up to {1e3 * rows[-1]['L_over_R_s']:.3g} ms)."
    rule = (f"a loop changes its stability verdict or the error changes by more than "
            f"{100 * ERROR_CHANGE_LIMIT:g} %")
    good_after = [r["L_over_R_s"] for r in rows if r["justified"] and r["L_over_R_s"] > bad[0]]
    if not good_after:
        return f"It stops being justified from L/R = {1e3 * bad[0]:.3g} ms on (the smallest swept value where {rule})."
    ms = ", ".join(f"{1e3 * t:.3g}" for t in bad)
    return (f"It is not justified at L/R = {ms} ms of the swept values (where {rule}) and justified again at "
            f"{', '.join(f'{1e3 * t:.3g}' for t in good_after)} ms.")


def compile_kernels(study) -> None:
    """Compile the kernels of :func:`inductance_study`'s runs, without its work.

    One sample of the stable design's run without and with inductance (results dropped):
    the held-voltage integrators of :func:`dfl.simulate.sampled.simulate_sampled` with the
    argument types of the study's runs. ``dfl reproduce`` calls it while a cold cache's
    digital loop is still being compiled in another process, so that the forked process
    of :func:`inductance_study` finds them compiled.
    """
    from ..design.discretize import discretize_pd

    opts = study.simulation_options()
    plant0, plantL, model, _, _ = _plants(study, opts)
    ctrl = discretize_pd(study.gains(), Ts=opts.Ts_s, method=_STABLE_METHOD)
    for plant in (plant0, plantL):
        _run(plant, model, ctrl, study.trajectory(), opts.Ts_s, opts, study.check_joint_limits)


def inductance_study(study, *, duration: float | None = None, sweep=SWEEP_TIME_CONSTANTS_S) -> dict:
    """Runs, spectral radii and the L/R sweep (see the module docstring); plain data.

    Parameters
    ----------
    study : dfl.study.Study
    duration : float, optional
        Simulated time, s (default the study's).
    sweep : sequence of float
        Electrical time constants L/R of the sweep, s, each > 0.

    Returns
    -------
    dict
        ``L_H``, ``L_over_R_s``, ``source`` (``"study"`` or ``"assumed"``), ``runs`` (per
        method and L: max error, peak current, verdict), ``spectral_radius`` (per method:
        without and with L; of the loop on the simulated plant, the law cancelling with the
        study's model, as in the runs), ``sweep`` (per L/R: spectral radii and the stable run's max
        error), ``justified_at_study_L`` and ``limit_L_over_R_s`` (the smallest swept L/R
        where the neglect is not justified, None if none), ``stability_crossing_L_over_R_s``
        (per method whose spectral radius crosses 1 within the sweep: the L/R where it does,
        Brent's method on the analysis), ``statement``.
    """
    from scipy.optimize import brentq

    from ..design.discretize import discretize_pd
    from ..design.drive_loop import spectral_radius_inductance
    from ..simulate.verdict import classify_run
    from .scenario import hold_pose

    sweep = tuple(float(s) for s in sweep)
    if not sweep or any(not (s > 0) for s in sweep):
        raise ValueError(f"sweep: every L/R must be > 0 s, got {list(sweep)}")
    opts = study.simulation_options()
    T = opts.duration_s if duration is None else float(duration)
    plant0, plantL, model, L, source = _plants(study, opts)
    R = np.asarray(plant0.motors.R, float)
    gains = study.gains()
    pose = hold_pose(study, T)
    traj = study.trajectory()
    methods = list(dict.fromkeys([opts.method, _STABLE_METHOD]))
    ctrls = {}
    for meth in dict.fromkeys(list(study.design_values["methods"]) + methods):
        kw = {"Ts": opts.Ts_s, "method": meth}
        if meth == "prewarp":
            kw["prewarp"] = study.design_values["prewarp_rad_s"]
        if meth == "filtered_tustin" and study.design_values.get("derivative_filter_tau_s") is not None:
            kw["derivative_filter_tau"] = study.design_values["derivative_filter_tau_s"]
        ctrls[meth] = discretize_pd(gains, **kw)
    def radius(c, pl) -> float:
        # the runs' law cancels with the study's model (L = 0), not with the (mismatched) plant
        return spectral_radius_inductance(c, pl, pose, delay_samples=opts.delay_samples, velocity=opts.velocity,
                                          controller_plant=model)

    rho = {meth: {"without_L": radius(c, plant0), "with_L": radius(c, plantL)} for meth, c in ctrls.items()}
    runs = {}
    for meth in methods:
        for label, pl in (("without_L", plant0), ("with_L", plantL)):
            run, failed = _run(pl, model, ctrls[meth], traj, T, opts, study.check_joint_limits)
            r = rho[meth][label]
            v = failed if failed is not None else classify_run(run, spectral_radius=r)
            runs[f"{meth}_{label}"] = {"method": meth, "L_H": (L if label == "with_L" else 0 * L).tolist(),
                                       "max_error_rad": run.summary().max_abs_error_rad.tolist(),
                                       "peak_current_A": run.metadata["peak_current_A"],
                                       "peak_voltage_V": run.summary().max_abs_voltage_V.tolist(),
                                       "verdict": v.verdict, "spectral_radius": r}
    base_err = float(np.max(runs[f"{_STABLE_METHOD}_without_L"]["max_error_rad"]))
    rows = []
    for tau in sweep:
        pl = plant0.with_motors(plant0.motors.replace(L=R * tau))
        radii = {meth: radius(c, pl) for meth, c in ctrls.items()}
        run, failed = _run(pl, model, ctrls[_STABLE_METHOD], traj, T, opts, study.check_joint_limits)
        err = float(np.max(run.summary().max_abs_error_rad)) if failed is None else float("inf")
        flips = [meth for meth in ctrls if (radii[meth] < 1) != (rho[meth]["without_L"] < 1)]
        change = abs(err - base_err) / base_err
        rows.append({"L_over_R_s": tau, "spectral_radius": radii, "stable_run_max_error_rad": err,
                     "error_change": change, "stability_flips": flips,
                     "justified": (not flips) and change < ERROR_CHANGE_LIMIT})
    # where a spectral radius crosses 1 between swept values: the L/R at which that loop's verdict changes
    crossings = {}
    grid = [(0.0, {meth: rho[meth]["without_L"] for meth in ctrls})] + [(r["L_over_R_s"], r["spectral_radius"])
                                                                         for r in rows]
    for meth, c in ctrls.items():
        for (t0, r0), (t1, r1) in zip(grid, grid[1:]):
            if (r0[meth] - 1.0) * (r1[meth] - 1.0) < 0:
                def f(tau, c=c):
                    return radius(c, plant0.with_motors(plant0.motors.replace(L=R * tau))) - 1.0
                crossings[meth] = float(brentq(f, max(t0, 1e-9), t1, xtol=1e-9, rtol=1e-6))
                break
    flips_L = [meth for meth in ctrls if (rho[meth]["with_L"] < 1) != (rho[meth]["without_L"] < 1)]
    err_L = float(np.max(runs[f"{_STABLE_METHOD}_with_L"]["max_error_rad"]))
    change_L = abs(err_L - base_err) / base_err
    justified = (not flips_L) and change_L < ERROR_CHANGE_LIMIT
    limit = next((r["L_over_R_s"] for r in rows if not r["justified"]), None)
    tauL = float(np.max(L / R))
    why = []
    if flips_L:
        why.append("the stability verdict changes for " + ", ".join(
            f"{meth} ({'unstable -> stable' if rho[meth]['with_L'] < 1 else 'stable -> unstable'}: spectral radius "
            f"{rho[meth]['without_L']:.4f} -> {rho[meth]['with_L']:.4f})" for meth in flips_L))
    why.append(f"the {_STABLE_METHOD} run's max error changes by {100 * change_L:.3g} %")
    statement = (f"With L/R = {1e3 * tauL:.3g} ms ({source}) at Ts = {opts.Ts_s:g} s the neglect of the inductance is "
                 f"{'justified' if justified else 'not justified'}: {'; '.join(why)}. "
                 + _sweep_sentence(rows)
                 + "".join(f" The {meth} loop's spectral radius crosses 1 at L/R = {1e3 * t:.3g} ms."
                           for meth, t in crossings.items()))
    return {"L_H": L.tolist(), "L_over_R_s": (L / R).tolist(), "source": source, "Ts_s": opts.Ts_s,
            "runs": runs, "spectral_radius": rho, "sweep": rows, "justified_at_study_L": justified,
            "limit_L_over_R_s": limit, "stability_crossing_L_over_R_s": crossings,
            "error_change_limit": ERROR_CHANGE_LIMIT, "statement": statement}


def inductance_section(data: dict) -> list[str]:
    """Markdown lines of the "armature inductance" part of the report."""
    tau = ", ".join(f"{1e3 * x:.3g}" for x in data["L_over_R_s"])
    lines = ["### Armature inductance", "",
             f"The paper neglects the motors' inductance. Here the current is a state of the simulated plant "
             f"(L/R = {tau} ms, {data['source']}); the controller stays the paper's (L = 0). "
             + data["statement"], "",
             "| run | L | max abs error (rad) | peak abs current (A) | verdict | spectral radius |",
             "|---|---|---|---|---|---|"]
    for r in data["runs"].values():
        Ltxt = "0" if not any(r["L_H"]) else "L/R = " + f"{1e3 * max(data['L_over_R_s']):.3g} ms"
        lines.append(f"| {r['method']} | {Ltxt} | {max(r['max_error_rad']):.4g} | {max(r['peak_current_A']):.4g} | "
                     f"{r['verdict']} | {r['spectral_radius']:.4f} |")
    meths = list(data["spectral_radius"])
    lines += ["", "Drive-loop spectral radius at the hold pose, without / with the current states, then over the "
                  "sweep (the last column: max error of the "
              f"{_STABLE_METHOD} run, rad):", "",
              "| L/R (ms) | " + " | ".join(meths) + f" | {_STABLE_METHOD} max abs error | justified |",
              "|---|" + "---|" * len(meths) + "---|---|",
              "| 0 | " + " | ".join(f"{data['spectral_radius'][m]['without_L']:.4f}" for m in meths) + " | | |"]
    for r in data["sweep"]:
        lines.append(f"| {1e3 * r['L_over_R_s']:.3g} | " + " | ".join(f"{r['spectral_radius'][m]:.4f}" for m in meths)
                     + f" | {r['stable_run_max_error_rad']:.4g} | {'yes' if r['justified'] else 'no'} |")
    lines += ["", f"Figure: `{FIGURE_FILE}`.", ""]
    return lines


def inductance_figure(data: dict) -> Figure:
    """Spectral radius and the stable run's max error against L/R (log scale)."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=(7.5, 5.5), layout="constrained")
    ax1, ax2 = fig.subplots(2, 1, sharex=True)
    taus = np.array([r["L_over_R_s"] for r in data["sweep"]]) * 1e3
    for k, m in enumerate(data["spectral_radius"]):
        ax1.plot(taus, [r["spectral_radius"][m] for r in data["sweep"]], "o-", color=f"C{k}", label=m)
        ax1.axhline(data["spectral_radius"][m]["without_L"], color=f"C{k}", ls=":", lw=1)
    ax1.axhline(1.0, color="k", lw=1)
    ax1.set_ylabel("spectral radius")
    ax1.set_title("Drive loop with the armature currents (dotted: L = 0)")
    ax1.legend(fontsize="small")
    ax2.plot(taus, [r["stable_run_max_error_rad"] for r in data["sweep"]], "s-", color="C0")
    ax2.axhline(max(data["runs"][f"{_STABLE_METHOD}_without_L"]["max_error_rad"]), color="C0", ls=":")
    ax2.set_ylabel(f"max |error|, {_STABLE_METHOD} (rad)")
    ax2.set_xlabel("electrical time constant L/R (ms)")
    for ax in (ax1, ax2):
        ax.set_xscale("log")
        ax.grid(True, which="both", alpha=0.3)
    return fig


def insert_section(report: str, lines: list[str], heading: str = "## What the paper does not report") -> str:
    """Insert ``lines`` at the end of the ``heading`` section of ``report`` (at the end if absent)."""
    text = "\n".join(lines)
    i = report.find(heading)
    if i < 0:
        return report.rstrip("\n") + "\n\n" + text + "\n"
    j = report.find("\n## ", i + len(heading))
    if j < 0:
        return report.rstrip("\n") + "\n\n" + text + "\n"
    return report[:j].rstrip("\n") + "\n\n" + text + report[j:]


def add_to_report(study, directory, summary: dict, report: str, *, duration=None,
                  data: dict | None = None) -> tuple[str, list[str]]:
    """Run :func:`inductance_study` (or take its ``data``), put it under ``summary["inductance"]``, save the
    figure in ``directory`` and return the report with the section inserted and the new file names."""
    from .figures import save_figure

    if data is None:
        data = inductance_study(study, duration=duration)
    summary["inductance"] = data
    save_figure(inductance_figure(data), __import__("pathlib").Path(directory) / FIGURE_FILE)
    return insert_section(report, inductance_section(data)), [FIGURE_FILE]
