"""Figures of the digital design (the paper's Figs. 6 and 13, and a step comparison).

Every function returns a :class:`matplotlib.figure.Figure` built without
pyplot's global state (nothing is shown); axes carry units; joint lines are
labelled "joint 1" .. "joint n".
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from matplotlib.figure import Figure
from matplotlib.markers import MarkerStyle
from matplotlib.ticker import MaxNLocator

from dfl.design.discretize import DiscreteController
from dfl.design.frequency import HALF_POWER_DB, closed_loop_frequency_response, closed_loop_tf
from dfl.design.pipeline import DesignResult
from dfl.design.stability import LoopAnalysis, _check_delay, zoh_double_integrator

from .figures import _grid, _mark_coinciding, _solid_legend_handles, coinciding_joints, describe_coinciding

__all__ = ["plot_closed_loop_bode", "plot_z_plane", "StepComparison", "step_comparison_data",
           "plot_step_comparison"]


#: The z-plane's elements (Fig. 13), each styled once for the main axes, the zoom and the legends
#: (line widths, marker sizes and edges in pt). The unit circle is no heavier than any marker's edge,
#: so a pole or zero on it shows; the axes' lines and the label's arrow, guides, are lighter still;
#: a hidden mode's ring encloses the pole and zero it marks (tests/report/test_design_figure_legibility.py).
_Z_STYLE: dict[str, dict[str, Any]] = {
    "unit_circle": dict(color="0.3", lw=1),
    "axis": dict(color="0.8", lw=0.8),
    "pole": dict(marker="x", ms=9, mew=2, ls="none"),
    "zero": dict(marker="o", mfc="none", ms=8, ls="none"),
    "drive_pole": dict(marker="+", color="C3", ms=11, mew=2, ls="none"),
    "hidden_mode": dict(marker="o", mfc="none", mec="red", ms=20, mew=2, ls="none"),
    "controller_pole": dict(marker="s", mfc="none", mec="k", ms=13, mew=1.5, ls="none"),
    "zoh_zero": dict(marker="D", mfc="none", mec="C2", ms=17, mew=1.5, ls="none"),
    "arrow": dict(arrowstyle="->", color="C3", lw=0.8),
}
#: How much larger the first analysis's pole and zero markers are than the last one's (relative):
#: where two analyses put a pole or zero in the same place, both stay visible, one inside the other.
_Z_NEST_GROWTH = 0.45
#: The zoom's box in the main axes' coordinates (x0, y0, width, height): below and right of z = -1,
#: clear of the legend (upper left) and of the poles near z = 1; its legend to its right.
_ZOOM_BOX = (0.09, 0.06, 0.45, 0.39)
#: At most this many intervals between the zoom's tick labels, on either axis (xx-small labels).
_ZOOM_BINS = 5
#: Height of the zoom's label of the worst driven-arm pole above that pole (pt).
_LABEL_RISE_PT = 18


def _fit_legend_markers(leg) -> None:
    """Legend markers no taller than a row of the legend (the label's font size plus the row spacing).

    A marker drawn at its size in the axes (the hidden mode's ring, 20 pt) would overlap the entries
    above and below it and stick out of the legend's frame; a smaller one keeps its size.
    """
    row_pt = leg.prop.get_size_in_points() * (1.0 + leg.labelspacing)
    for handle in leg.legend_handles:
        marker = MarkerStyle(handle.get_marker())
        v = np.asarray(marker.get_path().transformed(marker.get_transform()).vertices)
        if not v.size:
            continue   # a line without marker
        height = float(np.ptp(v[:, 1]))   # of a marker of size 1
        fit = (row_pt - handle.get_markeredgewidth()) / height
        handle.set_markersize(min(handle.get_markersize(), fit))


def _check_result(result) -> DesignResult:
    if not isinstance(result, DesignResult):
        raise ValueError(f"result must be a DesignResult (from dfl.design.run_design), got {type(result).__name__}")
    return result


def plot_closed_loop_bode(result: DesignResult, omega=None) -> Figure:
    """Bode plot of ``T(s) = (Kd s + Kp)/(s^2 + Kd s + Kp)`` per joint (paper Fig. 6).

    Parameters
    ----------
    result : DesignResult
    omega : array_like, optional
        Frequencies [rad/s]; default 400 points log-spaced over 1 .. 1e4 rad/s.

    Returns
    -------
    Figure
        Two axes (magnitude [dB], phase [deg]) sharing a log frequency axis,
        one line per joint labelled "joint i", the bandwidth(s) marked by
        dashed vertical lines and the bandwidth level by a dotted horizontal
        line.
    """
    res = _check_result(result)
    w = np.logspace(0.0, 4.0, 400) if omega is None else np.asarray(omega, dtype=float)
    fr = closed_loop_frequency_response(res.gains, w)
    fig = Figure(figsize=(7.5, 6.0), layout="constrained")
    ax_m, ax_p = fig.subplots(2, 1, sharex=True)
    lines_m, lines_p = [], []
    for j in range(res.gains.n_joints):
        kw = dict(color=f"C{j % 10}", label=f"joint {j + 1}")
        lines_m += ax_m.semilogx(w, fr.magnitude_db[j], **kw)
        lines_p += ax_p.semilogx(w, fr.phase_deg[j], **kw)
    groups = coinciding_joints(np.asarray(fr.magnitude_db).T, np.asarray(fr.phase_deg).T)
    if groups:
        _mark_coinciding(lines_m, groups)
        _mark_coinciding(lines_p, groups)
    level = HALF_POWER_DB if res.spec.bandwidth_dbdrop is None else float(res.spec.bandwidth_dbdrop)
    ax_m.axhline(level, color="0.4", ls=":", lw=1, label=f"{level:.2f} dB")
    for wb in np.unique(np.round(res.bandwidth_rad_s, 9)):
        for ax in (ax_m, ax_p):
            ax.axvline(wb, color="k", ls="--", lw=1,
                       label=f"bandwidth {wb:.2f} rad/s" if ax is ax_m else None)
    ax_m.set_ylabel("magnitude |T(jw)| (dB)")
    ax_p.set_ylabel("phase (deg)")
    ax_p.set_xlabel("frequency w (rad/s)")
    ax_m.set_title("Closed-loop frequency response T(s) = (Kd s + Kp)/(s^2 + Kd s + Kp)")
    for ax in (ax_m, ax_p):
        _grid(ax, which="both")
    text = describe_coinciding(groups, res.gains.n_joints)
    leg = ax_m.legend(fontsize="small", ncol=2, title=text or None, title_fontsize="small")
    _solid_legend_handles(leg, lines_m)
    return fig


def _analyses(source, methods=None, delays=None) -> list[LoopAnalysis]:
    if isinstance(source, DesignResult):
        pool = list(source.stability)
    elif isinstance(source, LoopAnalysis):
        pool = [source]
    else:
        try:
            pool = list(source)
        except TypeError:
            pool = []
        if not pool or not all(isinstance(a, LoopAnalysis) for a in pool):
            raise ValueError("source must be a DesignResult, a LoopAnalysis or a non-empty sequence of LoopAnalysis")
    if methods is not None:
        pool = [a for a in pool if a.method in tuple(methods)]
    if delays is not None:
        pool = [a for a in pool if a.delay_samples in tuple(delays)]
    if not pool:
        raise ValueError(f"no analysis matches methods={methods!r}, delays={delays!r}")
    return pool


#: Poles of the driven arm's loop within this of z = 0 are the origin (a delay's poles there are
#: computed at 0 .. 1e-20) and are not drawn.
_ORIGIN_TOL = 1e-9


def _drive_poles(drive, method: str = "tustin"):
    """Poles (nonzero) of the loop on the electrically driven arm for ``method`` without delay, and the analysis."""
    for a in drive or ():
        if a.method == method and a.delay_samples == 0:
            p = np.asarray(a.poles)
            return p[np.abs(p) > _ORIGIN_TOL], a
    return np.zeros(0, dtype=complex), None


def plot_z_plane(source, methods=None, delays=None, drive=(), zoom_center: complex = -1.0) -> Figure:
    """Closed-loop poles and zeros in the z-plane with the unit circle (paper Fig. 13).

    Parameters
    ----------
    source : DesignResult, LoopAnalysis or sequence of LoopAnalysis
        A DesignResult contributes its ``stability`` analyses.
    methods, delays : sequence, optional
        Keep only these methods / delays.
    drive : sequence of DriveLoopAnalysis, optional
        The loop on the electrically driven arm (:func:`dfl.design.analyze_drive_loops`);
        the poles of its first method's (Tustin's) undelayed loop are added as ``+``.
    zoom_center : complex
        Centre of the zoomed inset (default z = -1, where Tustin puts its controller pole).

    Returns
    -------
    Figure
        One axes: the unit circle, for each analysis its closed-loop poles
        (x, all modes of the unreduced loop) and zeros (o), hidden modes
        (cancelled pole-zero pairs) ringed in red, and an inset (a child axes,
        ``fig.axes[0].child_axes[0]``) zoomed on ``zoom_center`` that separates
        the controller pole (square), the ZOH zero of the plant (diamond), the
        closed-loop poles and the poles on the electrically driven arm.
    """
    pool = _analyses(source, methods, delays)
    fig = Figure(figsize=(6.5, 6.5), layout="constrained")
    ax = fig.subplots()
    th = np.linspace(0.0, 2.0 * np.pi, 721)
    ax.plot(np.cos(th), np.sin(th), label="unit circle |z| = 1", **_Z_STYLE["unit_circle"])
    hidden = []
    marks: list[tuple[np.ndarray, dict[str, Any]]] = []   # (points, plot kwargs): main axes and inset
    for i, a in enumerate(pool):
        c = f"C{i % 10}"
        tag = f"{a.method}, d = {a.delay_samples}, Ts = {a.Ts:g} s"
        # the analyses' markers nest where they coincide (a delay often keeps a pole or zero in
        # place): the first drawn the largest, down to the style's size for the last
        grow = _Z_NEST_GROWTH * (len(pool) - 1 - i) / max(len(pool) - 1, 1)
        pole = dict(_Z_STYLE["pole"], color=c, label=f"poles: {tag}")
        pole["ms"] *= 1.0 + grow
        marks.append((a.poles, pole))
        if a.zeros.size:
            zero = dict(_Z_STYLE["zero"], color=c, label=f"zeros: {tag}")
            zero["ms"] *= 1.0 + grow
            marks.append((a.zeros, zero))
        hidden += [h.location for h in a.hidden_modes]
    drive_p, drive_a = _drive_poles(drive, pool[0].method)
    if drive_a is not None:
        marks.append((drive_p, dict(_Z_STYLE["drive_pole"],
                                    label=f"poles on the electrically driven arm, {drive_a.method}, d = 0 "
                                          f"(max |z| = {drive_a.max_pole_magnitude:.3f})")))
    if hidden:
        ring = dict(_Z_STYLE["hidden_mode"], label="hidden mode (pole-zero cancellation)")
        if len(pool) > 1:   # around the largest of the nested markers
            ring["ms"] *= 1.0 + _Z_NEST_GROWTH
        marks.append((np.array(hidden), ring))
    for pts, kw in marks:
        pts = np.asarray(pts)
        ax.plot(pts.real, pts.imag, **kw)
    ax.axhline(0.0, **_Z_STYLE["axis"])
    ax.axvline(0.0, **_Z_STYLE["axis"])
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("Re z (-)")
    ax.set_ylabel("Im z (-)")
    ax.set_title("Closed-loop poles (x) and zeros (o) in the z-plane")
    _grid(ax)
    _fit_legend_markers(ax.legend(fontsize="x-small", loc="upper left"))
    _z_zoom_inset(ax, pool[0], marks, zoom_center, drive_p)
    return fig


def _z_zoom_inset(ax, analysis: LoopAnalysis, marks, center: complex, drive_poles=(),
                  half_width: float = 0.08) -> None:
    """Inset of the z-plane around ``center``: controller pole, ZOH zero, closed-loop and drive-loop poles."""
    center = complex(center)
    pts = np.concatenate([np.asarray(p, dtype=complex).ravel() for p, _ in marks])   # the poles at least
    near = pts[np.abs(pts - center) < 0.25]
    if near.size:   # wide enough for every point near the centre, e.g. the drive-loop pole at -1.05
        half_width = max(half_width, 1.3 * float(np.max(np.abs(near - center))))
    ins = ax.inset_axes(list(_ZOOM_BOX))
    th = np.linspace(0.0, 2.0 * np.pi, 4001)
    ins.plot(np.cos(th), np.sin(th), **_Z_STYLE["unit_circle"])
    ins.axhline(0.0, **_Z_STYLE["axis"])
    for p, kw in marks:
        p = np.asarray(p, dtype=complex)
        ins.plot(p.real, p.imag, **{**kw, "label": None})
    ctrl_poles = np.roots(np.asarray(analysis.controller_den, dtype=float))
    zoh_zeros = np.roots(np.asarray(analysis.plant_num, dtype=float))
    ins.plot(ctrl_poles.real, ctrl_poles.imag, label=f"controller pole ({analysis.method})",
             **_Z_STYLE["controller_pole"])
    ins.plot(zoh_zeros.real, zoh_zeros.imag, label="ZOH zero of the plant G(z)", **_Z_STYLE["zoh_zero"])
    ins.set_xlim(center.real - half_width, center.real + half_width)
    ins.set_ylim(center.imag - 0.6 * half_width, center.imag + 0.6 * half_width)
    drive_poles = np.asarray(drive_poles, dtype=complex)
    if drive_poles.size:   # name the worst pole on the driven arm: the one the report is about
        worst = drive_poles[np.argmax(np.abs(drive_poles))]
        if abs(worst - center) < half_width:
            ins.annotate(f"z = {worst.real:.3f}\n|z| = {abs(worst):.3f} > 1", (worst.real, worst.imag),
                         xytext=(0, _LABEL_RISE_PT), textcoords="offset points", ha="center", fontsize="xx-small",
                         color="C3", arrowprops=_Z_STYLE["arrow"])
    ins.set_title(f"zoom around z = {center.real:g}", fontsize="x-small")
    ins.tick_params(labelsize="xx-small")
    _grid(ins)
    for axis in (ins.xaxis, ins.yaxis):
        axis.set_major_locator(MaxNLocator(_ZOOM_BINS))
    _fit_legend_markers(ins.legend(fontsize="xx-small", loc="upper left", bbox_to_anchor=(1.02, 1.0),
                                   title="in the zoom", title_fontsize="xx-small"))
    ax.indicate_inset_zoom(ins, edgecolor="0.4")


@dataclass(frozen=True, eq=False)
class StepComparison:
    """Continuous vs digital step response of one joint.

    Attributes
    ----------
    t : ndarray, shape (k,)
        Fine time grid [s].
    y_continuous : ndarray, shape (k,)
        Output of the continuous loop ``T(s)`` [rad].
    y_digital : ndarray, shape (k,)
        Exact (intersample) output of the sampled-data loop: the plant
        ``q'' = v`` driven by the zero-order-held controller output [rad].
    t_samples : ndarray, shape (K,)
        Sampling instants ``k Ts`` [s].
    y_samples : ndarray, shape (K,)
        Digital loop output at the instants, from python-control's step
        response of ``feedback(D G z^-d, 1)`` [rad].
    u_samples : ndarray, shape (K,)
        Controller output ``v[k]`` from ``feedback(D, G z^-d)`` [rad/s^2];
        the plant receives ``v[k-d]``.
    amplitude : float
        Step size [rad].
    """

    t: np.ndarray
    y_continuous: np.ndarray
    y_digital: np.ndarray
    t_samples: np.ndarray
    y_samples: np.ndarray
    u_samples: np.ndarray
    amplitude: float


def step_comparison_data(result: DesignResult, method: str = "tustin", joint: int = 0, delay_samples: int = 0,
                         t_final: float = 0.5, amplitude: float = 1.0, points_per_sample: int = 20) -> StepComparison:
    """Step responses of the continuous and the digital loop (python-control).

    The digital loop is the unreduced ``D(z) G(z) z^-d`` with the exact ZOH
    equivalent of the double integrator; between samples the plant output is
    the exact parabola ``q_k + qd_k tau + v tau^2/2`` of the held input.

    Parameters
    ----------
    result : DesignResult
    method : str
        A key of ``result.controllers``.
    joint : int
        Joint index (0-based).
    delay_samples : int
        Computation delay d >= 0 [samples].
    t_final : float
        Duration [s], > 0.
    amplitude : float
        Step size [rad], finite, nonzero.
    points_per_sample : int
        Fine-grid points per sampling period (>= 2).
    """
    import control

    res = _check_result(result)
    if method not in res.controllers:
        raise ValueError(f"method must be one of {sorted(res.controllers)}, got {method!r}")
    ctrl: DiscreteController = res.controllers[method]
    d = _check_delay(delay_samples)
    if not (isinstance(t_final, (int, float)) and np.isfinite(t_final) and t_final > 0):
        raise ValueError(f"t_final must be a finite number > 0 s, got {t_final!r}")
    if not (isinstance(amplitude, (int, float)) and np.isfinite(amplitude) and amplitude != 0):
        raise ValueError(f"amplitude must be a finite nonzero number (rad), got {amplitude!r}")
    if isinstance(points_per_sample, bool) or not isinstance(points_per_sample, int) or points_per_sample < 2:
        raise ValueError(f"points_per_sample must be an integer >= 2, got {points_per_sample!r}")
    ts = ctrl.Ts
    D = ctrl.tf(joint)
    num_g, den_g = zoh_double_integrator(ts)
    Gd = control.tf(num_g, np.polymul(den_g, np.concatenate([[1.0], np.zeros(d)])), ts)
    K = int(np.floor(t_final / ts + 1e-9)) + 1
    tk = np.arange(K) * ts
    y_k = amplitude * np.asarray(control.step_response(control.feedback(D * Gd, 1), T=tk).outputs).ravel()
    u_k = amplitude * np.asarray(control.step_response(control.feedback(D, Gd), T=tk).outputs).ravel()
    # exact intersample response of q'' = v[k - d] held over each sample
    v_applied = np.concatenate([np.zeros(d), u_k])[:K]
    q, qd = 0.0, 0.0
    t_parts: list[np.ndarray] = []
    y_parts: list[np.ndarray] = []
    tau = np.arange(points_per_sample) * (ts / points_per_sample)
    for k in range(K - 1):
        a = v_applied[k]
        t_parts.append(tk[k] + tau)
        y_parts.append(q + qd * tau + 0.5 * a * tau**2)
        q, qd = q + qd * ts + 0.5 * a * ts * ts, qd + a * ts
    t_parts.append(tk[-1:])
    y_parts.append(np.array([q]))
    t_fine = np.concatenate(t_parts)
    y_fine = np.concatenate(y_parts)
    y_c = amplitude * np.asarray(control.step_response(closed_loop_tf(res.gains, joint), T=t_fine).outputs).ravel()
    for arr in (t_fine, y_c, y_fine, tk, y_k, u_k):
        arr.setflags(write=False)
    return StepComparison(t=t_fine, y_continuous=y_c, y_digital=y_fine, t_samples=tk, y_samples=y_k,
                          u_samples=u_k, amplitude=float(amplitude))


def plot_step_comparison(result: DesignResult, method: str = "tustin", joint: int = 0, delay_samples: int = 0,
                         t_final: float = 0.5, amplitude: float = 1.0) -> Figure:
    """Continuous closed-loop step vs the digital loop's step (exact ZOH).

    Top: joint position (rad) -- continuous loop, digital loop between
    samples, and at the samples. Bottom: the digital controller output
    ``v[k]`` (rad/s^2) as held by the ZOH; for Tustin its persistent
    sign alternation is the hidden mode at z = -1.

    Returns
    -------
    Figure
        Two axes sharing the time axis (s).
    """
    data = step_comparison_data(result, method, joint, delay_samples, t_final, amplitude)
    ts = result.controllers[method].Ts
    fig = Figure(figsize=(7.5, 6.0), layout="constrained")
    ax_y, ax_u = fig.subplots(2, 1, sharex=True)
    ax_y.plot(data.t, data.y_continuous, color="C0", label="continuous loop T(s)")
    ax_y.plot(data.t, data.y_digital, color="C1", label=f"digital loop ({method}, d = {delay_samples}), exact ZOH")
    ax_y.plot(data.t_samples, data.y_samples, ".", color="C1", ms=4, label="digital loop at the samples")
    ax_y.set_ylabel(f"joint {joint + 1} position q (rad)")
    ax_y.set_title(f"Step of {amplitude:g} rad: continuous vs digital, Ts = {ts:g} s")
    ax_y.legend(fontsize="small")
    ax_u.step(data.t_samples, data.u_samples, where="post", color="C2", label="controller output v[k] (held)")
    ax_u.set_ylabel("v (rad/s^2)")
    ax_u.set_xlabel("time t (s)")
    ax_u.legend(fontsize="small")
    for ax in (ax_y, ax_u):
        _grid(ax)
    return fig
