"""Figures of simulation runs (the paper's Figs. 3-5 and 7-11).

Every function returns a :class:`matplotlib.figure.Figure` built without pyplot's
global state (so nothing is shown and nothing leaks between calls); axes are
labelled with units, one line per joint with a legend.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:   # imported where a figure is made: the helpers (captions, reproduce) do without matplotlib
    from matplotlib.figure import Figure

__all__ = ["plot_desired_trajectory", "plot_tracking_error", "plot_output", "plot_motor_voltages",
           "plot_load_torques", "plot_long_horizon", "save_figure", "coinciding_joints", "describe_coinciding",
           "ROUND_OFF_RAD"]

#: A tracking error below this (rad) is floating-point round-off, not a controller effect.
ROUND_OFF_RAD = 1e-9

#: Two joints' curves closer than this fraction of the plotted range are drawn on top of each other.
COINCIDE_FRACTION = 5e-3


def coinciding_joints(*panels, fraction: float = COINCIDE_FRACTION) -> list[list[int]]:
    """Groups of joints whose curves coincide on every panel at plot resolution.

    Parameters
    ----------
    *panels : array_like, shape (k, n)
        One array per axes (e.g. position, velocity, acceleration), columns = joints.
    fraction : float
        Two curves coincide when they differ by at most ``fraction`` of the panel's
        plotted range (max - min over all joints); 0.5 % is about one pixel.

    Returns
    -------
    list of list of int
        Groups of two or more 0-based joint indices, in joint order; joints that
        coincide with no other are left out.
    """
    arrays = [np.asarray(Y, dtype=float) for Y in panels]
    n = arrays[0].shape[1]
    tols = []
    for Y in arrays:
        finite = Y[np.isfinite(Y)]
        span = float(np.ptp(finite)) if finite.size else 0.0
        tols.append(fraction * span)

    def same(i, j):
        for Y, tol in zip(arrays, tols):
            d = np.abs(Y[:, i] - Y[:, j])
            if not (np.all(np.isfinite(d)) and float(np.max(d, initial=0.0)) <= tol):
                return False
        return True

    groups, taken = [], set()
    for i in range(n):
        if i in taken:
            continue
        group = [i] + [j for j in range(i + 1, n) if j not in taken and same(i, j)]
        if len(group) > 1:
            groups.append(group)
            taken.update(group)
    return groups


def _joint_list(group) -> str:
    numbers = [j + 1 for j in group]
    if numbers == list(range(numbers[0], numbers[-1] + 1)) and len(numbers) > 2:
        return f"joints {numbers[0]}-{numbers[-1]}"
    return "joints " + ", ".join(str(k) for k in numbers[:-1]) + f" and {numbers[-1]}"


def describe_coinciding(groups, n: int) -> str:
    """Words for :func:`coinciding_joints`: ``"all 6 joints' curves coincide"``, ``"joints 4-6 coincide"`` or ``""``."""
    if not groups:
        return ""
    if len(groups) == 1 and len(groups[0]) == n:
        return f"all {n} joints' curves coincide: one line, dashed in the {n} colours"
    return "; ".join(f"{_joint_list(g)} coincide" for g in groups)


def _mark_coinciding(lines, groups, dash: float = 4.0) -> None:
    """Draw coinciding lines with interleaved dashes, so each joint's colour shows along the shared curve."""
    for group in groups:
        m = len(group)
        for k, j in enumerate(group):
            # joint k of the group inks [k, k + 1) dash lengths of every m-dash period
            lines[j].set_linestyle((dash * k, (dash, dash * (m - 1))))


def _joint_lines(ax, t, Y, label="joint", style="-", **kw):
    n = Y.shape[1]
    lines = []
    for j in range(n):
        lines += ax.plot(t, Y[:, j], style, label=f"{label} {j + 1}", color=f"C{j}", **kw)
    return lines


def _legend(ax, lines, groups, n, **kw):
    """The legend, titled with which joints coincide (if any), coinciding lines dashed in turn."""
    text = describe_coinciding(groups, n)
    if text:
        _mark_coinciding(lines, groups)
    leg = ax.legend(title=text or None, title_fontsize="small", **kw)
    _solid_legend_handles(leg, lines)
    return leg


def _solid_legend_handles(leg, lines) -> None:
    """Joint entries of a legend drawn solid (an offset dash pattern can leave a short handle blank)."""
    labels = {ln.get_label() for ln in lines}
    for handle, text in zip(leg.legend_handles, leg.get_texts()):
        if text.get_text() in labels and hasattr(handle, "set_linestyle"):
            handle.set_linestyle("-")


#: The voltage limits +-V_max: thin dotted black lines, and their legend entry.
_LIMIT_STYLE = {"color": "k", "lw": 0.8, "ls": ":"}


def _voltage_limits(ax, V_max) -> None:
    """Lines at ``+-V_max`` (V), one pair per distinct limit."""
    for level in np.unique(np.asarray(V_max, dtype=float)):
        ax.axhline(level, **_LIMIT_STYLE)
        ax.axhline(-level, **_LIMIT_STYLE)


def _grid(ax, which: str = "major") -> None:
    """The faint grid of every axes (of the run figures and the design figures); ``which`` ticks."""
    ax.grid(True, which=which, alpha=0.3)


def _figure(rows=1, height=3.4):
    from matplotlib.figure import Figure

    fig = Figure(figsize=(7.5, height * rows), layout="constrained")
    axes = fig.subplots(rows, 1, sharex=True, squeeze=False)[:, 0]
    for ax in axes:
        _grid(ax)
    return fig, axes


def plot_desired_trajectory(trajectory, t) -> Figure:
    """Desired position, velocity and acceleration of every joint (paper Fig. 3).

    Parameters
    ----------
    trajectory : dfl.simulate.trajectories.Trajectory
    t : array_like, shape (k,)
        Times, s.
    """
    t = np.asarray(t, dtype=float)
    q_d, qd_d, qdd_d = trajectory.evaluate(t)
    fig, axes = _figure(3, 2.4)
    groups = coinciding_joints(q_d, qd_d, qdd_d)
    panels = []
    for ax, Y, label in zip(axes, (q_d, qd_d, qdd_d), ("q_d (rad)", "qd_d (rad/s)", "qdd_d (rad/s^2)")):
        panels.append(_joint_lines(ax, t, Y))
        ax.set_ylabel(label)
    for lines in panels[1:]:   # the first panel's lines are marked with its legend
        _mark_coinciding(lines, groups)
    axes[0].set_title("Desired trajectory")
    _legend(axes[0], panels[0], groups, q_d.shape[1], ncol=3, fontsize="small")
    axes[-1].set_xlabel("time (s)")
    return fig


def _per_joint_figure(result, Y, ylabel: str, title: str, **kw) -> Figure:
    fig, (ax,) = _figure()
    lines = _joint_lines(ax, result.t, Y, **kw)
    ax.set_xlabel("time (s)")
    ax.set_ylabel(ylabel)
    ax.set_title(title)
    _legend(ax, lines, coinciding_joints(Y), Y.shape[1], ncol=3, fontsize="small")
    return fig


def plot_tracking_error(result, title: str = "Tracking error") -> Figure:
    """Tracking error ``q_d - q`` of every joint, rad (paper Figs. 4, 8, 11).

    An error below :data:`ROUND_OFF_RAD` everywhere is floating-point round-off;
    the axes then say so, so that nobody reads a controller effect into it.
    """
    fig = _per_joint_figure(result, result.error, "error q_d - q (rad)", title)
    err = np.asarray(result.error, dtype=float)
    peak = float(np.max(np.abs(err), initial=0.0))
    if peak < ROUND_OFF_RAD:
        fig.axes[0].text(0.5, 0.04, f"round-off only: max |e| = {peak:.1e} rad (below {ROUND_OFF_RAD:g} rad)",
                         transform=fig.axes[0].transAxes, ha="center", va="bottom", fontsize="small",
                         bbox=dict(boxstyle="round", fc="lightyellow", ec="0.6"))
    return fig


def plot_output(result, title: str = "Output trajectory") -> Figure:
    """Joint angles ``q`` (solid) against the desired ``q_d`` (dashed), rad (paper Figs. 5, 7)."""
    fig, (ax,) = _figure()
    lines = _joint_lines(ax, result.t, result.q)
    q_d = np.asarray(result.q_d, dtype=float)
    desired = coinciding_joints(q_d)
    if len(desired) == 1 and len(desired[0]) == q_d.shape[1]:   # one desired curve for every joint
        ax.plot(result.t, q_d[:, 0], "k--", lw=1, label="desired q_d (all joints)")
    else:
        for j in range(q_d.shape[1]):
            ax.plot(result.t, q_d[:, j], "--", color=f"C{j}", lw=1, alpha=0.7,
                    label="desired q_d (dashed, joint colours)" if j == 0 else None)
    ax.set_xlabel("time (s)")
    ax.set_ylabel("joint angle q (rad)")
    ax.set_title(title)
    _legend(ax, lines, coinciding_joints(result.q), result.q.shape[1], ncol=4, fontsize="small")
    return fig


def plot_motor_voltages(result, V_max=None, title: str = "Motor voltages") -> Figure:
    """Motor voltages, V, with the limits ``+-V_max`` if given (paper Fig. 9).

    Parameters
    ----------
    result : SimulationResult
    V_max : array_like, shape (n,), optional
        Voltage limits, V.
    """
    fig, (ax,) = _figure()
    # Held (ZOH) voltages are drawn as steps so that sample-to-sample chatter stays visible.
    style = {"drawstyle": "steps-post"} if getattr(result, "kind", "") == "digital" else {}
    lines = _joint_lines(ax, result.t, result.V, **style)
    if V_max is not None:
        _voltage_limits(ax, V_max)
        ax.plot([], [], label="+-V_max", **_LIMIT_STYLE)
    ax.set_xlabel("time (s)")
    ax.set_ylabel("motor voltage V (V)")
    ax.set_title(title)
    _legend(ax, lines, coinciding_joints(result.V), result.V.shape[1], ncol=4, fontsize="small")
    return fig


def plot_load_torques(result, title: str = "Load torques") -> Figure:
    """Load torque ``tau_l`` each motor delivers to the arm, N*m (paper Fig. 10)."""
    return _per_joint_figure(result, result.tau_l, "load torque tau_l (N*m)", title)


def plot_long_horizon(runs: dict, V_max=None, paper_horizon_s: float | None = None) -> Figure:
    """Motor voltages (V) and tracking errors (rad) of digital runs over a long horizon.

    One column per run (e.g. ``{"Tustin": run, "prewarped Tustin": run}``): voltages
    on top (with ``+-V_max``), tracking error ``q_d - q`` below; a vertical line marks
    the paper's horizon.

    Parameters
    ----------
    runs : dict
        Title -> SimulationResult.
    V_max : array_like, shape (n,), optional
        Voltage limits, V.
    paper_horizon_s : float, optional
        The paper's simulated time, s.
    """
    from matplotlib.figure import Figure

    cols = max(1, len(runs))
    fig = Figure(figsize=(6.0 * cols, 6.4), layout="constrained")
    axes = fig.subplots(2, cols, sharex=True, squeeze=False)
    for c, (title, r) in enumerate(runs.items()):
        top, bottom = axes[0, c], axes[1, c]
        style = {"drawstyle": "steps-post"} if getattr(r, "kind", "") == "digital" else {}
        lines = _joint_lines(top, r.t, r.V, lw=0.7, **style)
        _joint_lines(bottom, r.t, r.error, lw=0.9)
        if c == 0:
            first_lines, first_V = lines, np.asarray(r.V)
        if V_max is not None:
            _voltage_limits(top, V_max)
        for ax in (top, bottom):
            _grid(ax)
            if paper_horizon_s is not None:
                ax.axvline(paper_horizon_s, color="0.4", lw=1.0, ls="--")
        top.set_title(f"{title}, {float(r.t[-1]):g} s" + (f" (dashed: the paper's {paper_horizon_s:g} s)"
                                                         if paper_horizon_s is not None else ""))
        top.set_ylabel("motor voltage V (V)")
        bottom.set_ylabel("error q_d - q (rad)")
        bottom.set_xlabel("time (s)")
    if runs:
        _legend(axes[0, 0], first_lines, coinciding_joints(first_V), first_V.shape[1], ncol=3, fontsize="small")
    return fig


def save_figure(fig: Figure, path, dpi: int = 110) -> None:
    """Save ``fig`` as PNG at ``path``, drawing it once.

    ``Figure.savefig`` of a figure with a layout engine draws it twice: once (without
    output) to run the engine, once to render. Here the engine (constrained layout) runs
    alone, at the saved resolution and with the renderer the PNG is drawn with, then the
    figure is saved without it: the same pixels for half the drawing. The figure keeps
    its layout engine, dpi and canvas.

    Parameters
    ----------
    fig : Figure
    path : str or Path
        The PNG file.
    dpi : int
        Resolution, pixels per inch.
    """
    from matplotlib import rc_context
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    engine = fig.get_layout_engine()
    if engine is None or not fig.axes:
        fig.savefig(path, dpi=dpi)
        return
    dpi_before, canvas_before = fig.dpi, fig.canvas
    try:
        # one Agg canvas for the layout and the PNG: one renderer, so the text sizes measured
        # for the layout are found in its cache when the PNG is drawn
        FigureCanvasAgg(fig)
        fig.dpi = dpi
        try:
            engine.execute(fig)   # what Figure.draw does first when it has a layout engine
        except ValueError:        # as Figure.draw: a layout that does not fit is left as it is
            pass
        # no engine (None would be the rcParams' figure.autolayout or constrained_layout.use one)
        with rc_context({"figure.autolayout": False, "figure.constrained_layout.use": False}):
            fig.set_layout_engine(None)
        fig.savefig(path, dpi=dpi)
    finally:
        fig.set_layout_engine(engine)
        fig.dpi = dpi_before
        fig.set_canvas(canvas_before)
