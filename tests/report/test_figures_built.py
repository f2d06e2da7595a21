"""The run figures on synthetic runs (no simulation), checked through their data: the plotted lines, labels,
titles, limits, legends and line styles of the matplotlib Figure objects."""

import dataclasses
from types import SimpleNamespace

import numpy as np
import pytest
from synthetic_runs import make_run

from dfl.report import figures as rf


def _set(run, name, j, value):
    """``run`` with column ``j`` of array ``name`` set to ``value`` (the results' arrays are read-only)."""
    a = np.array(getattr(run, name))
    a[:, j] = value
    return dataclasses.replace(run, **{name: a})


def _lines(ax):
    return [ln for ln in ax.get_lines() if ln.get_label().startswith("joint")]


def _hlines(ax):
    """y levels of the horizontal lines across the axes (axhline: x data [0, 1] in axes coordinates)."""
    return sorted(float(ln.get_ydata()[0]) for ln in ax.get_lines()
                  if list(ln.get_xdata()) == [0, 1] and ln.get_ydata()[0] == ln.get_ydata()[1])


# ----------------------------------------------------------------------------- coinciding joints
def test_coinciding_joints_at_the_fraction_of_the_span():
    t = np.linspace(0.0, 1.0, 11)
    base = np.column_stack([t, t + 0.004, t + 0.0051, 2 * t, t])     # span 2: tolerance 0.01 at 0.5 %
    assert rf.coinciding_joints(base) == [[0, 1, 2, 4]]
    assert rf.coinciding_joints(base, fraction=2.4e-3) == [[0, 1, 4]]   # tolerance 0.0048
    assert rf.coinciding_joints(base, fraction=1.9e-3) == [[0, 4], [1, 2]]   # tolerance 0.0038
    # a second panel where joint 4 (index 4) differs: it leaves the group
    other = np.column_stack([t, t, t, t, -t])
    assert rf.coinciding_joints(base, other) == [[0, 1, 2]]
    # two groups, in joint order
    Y = np.column_stack([t, 3 * t, t, 3 * t + 1e-4])
    assert rf.coinciding_joints(Y) == [[0, 2], [1, 3]]
    # a non-finite sample: its joints coincide with no other, the span is over the finite values
    Z = np.column_stack([t, t, t]).copy()
    Z[3, 1] = np.nan
    assert rf.coinciding_joints(Z) == [[0, 2]]
    assert rf.coinciding_joints(np.zeros((5, 3))) == [[0, 1, 2]]       # span 0: equal curves still coincide
    assert rf.coinciding_joints(np.column_stack([t, -t])) == []
    assert rf.coinciding_joints(np.full((4, 2), np.nan)) == []


def test_coinciding_words():
    assert rf.describe_coinciding([], 6) == ""
    assert rf.describe_coinciding([[0, 1, 2, 3, 4, 5]], 6) == "all 6 joints' curves coincide: one line, dashed in " \
                                                              "the 6 colours"
    assert rf.describe_coinciding([[3, 4, 5]], 6) == "joints 4-6 coincide"
    assert rf.describe_coinciding([[0, 1]], 6) == "joints 1 and 2 coincide"
    assert rf.describe_coinciding([[0, 2, 4], [1, 3]], 6) == "joints 1, 3 and 5 coincide; joints 2 and 4 coincide"
    assert rf.describe_coinciding([[0, 1, 2]], 3) == "all 3 joints' curves coincide: one line, dashed in the 3 colours"
    assert rf.describe_coinciding([[0, 1, 3, 4]], 6) == "joints 1, 2, 4 and 5 coincide"


# ----------------------------------------------------------------------------- per-joint figures
def test_tracking_error_figure_data():
    run = make_run(0.5, error_fn=lambda t: 1e-3 * np.sin(t), n=2)
    run = _set(run, "error", 1, 3.0 * run.error[:, 1])
    fig = rf.plot_tracking_error(run, title="Tustin error")
    (ax,) = fig.axes
    lines = _lines(ax)
    assert [ln.get_label() for ln in lines] == ["joint 1", "joint 2"]
    assert [ln.get_color() for ln in lines] == ["C0", "C1"]
    for j, ln in enumerate(lines):
        np.testing.assert_array_equal(ln.get_xdata(), run.t)
        np.testing.assert_array_equal(ln.get_ydata(), run.error[:, j])
    assert ax.get_title() == "Tustin error" and ax.get_xlabel() == "time (s)"
    assert ax.get_ylabel() == "error q_d - q (rad)"
    assert len(ax.texts) == 0                                        # a real error: no round-off note
    assert ax.get_legend().get_title().get_text() == ""              # the two joints differ
    assert rf.plot_tracking_error(run).axes[0].get_title() == "Tracking error"


def test_round_off_error_is_labelled_with_its_peak():
    run = make_run(0.2, error=-4e-10, n=3)
    (ax,) = rf.plot_tracking_error(run).axes
    (note,) = ax.texts
    assert note.get_text() == "round-off only: max |e| = 4.0e-10 rad (below 1e-09 rad)"
    assert note.get_position() == (0.5, 0.04) and note.get_transform() == ax.transAxes
    assert len(rf.plot_tracking_error(make_run(0.2, error=1e-9, n=3)).axes[0].texts) == 0   # at the bound: real
    assert ax.get_legend().get_title().get_text() == rf.describe_coinciding([[0, 1, 2]], 3)


def test_coinciding_lines_are_dashed_in_turn_and_the_legend_solid():
    run = make_run(0.2, error=1e-3, n=4)
    run = _set(run, "error", 3, -1e-3)
    (ax,) = rf.plot_tracking_error(run).axes
    lines = _lines(ax)
    assert ax.get_legend().get_title().get_text() == "joints 1-3 coincide"
    # joint k of a group of m inks dash k of every m-dash period of 4 points
    assert [ln._unscaled_dash_pattern for ln in lines[:3]] == [(0.0, (4.0, 8.0)), (4.0, (4.0, 8.0)),
                                                               (8.0, (4.0, 8.0))]
    assert lines[3].get_linestyle() == "-"
    handles = ax.get_legend().legend_handles
    assert [h.get_linestyle() for h in handles] == ["-"] * 4


def test_output_figure_with_one_or_several_desired_curves():
    run = make_run(0.3, error=1e-3, n=2)
    (ax,) = rf.plot_output(run, title="Out").axes
    assert ax.get_title() == "Out" and ax.get_ylabel() == "joint angle q (rad)" and ax.get_xlabel() == "time (s)"
    lines = ax.get_lines()
    assert [ln.get_label() for ln in lines] == ["joint 1", "joint 2", "desired q_d (all joints)"]
    np.testing.assert_array_equal(lines[0].get_ydata(), run.q[:, 0])
    np.testing.assert_array_equal(lines[2].get_ydata(), run.q_d[:, 0])
    assert lines[2].get_color() == "k" and lines[2].get_linestyle() == "--" and lines[2].get_linewidth() == 1
    run = _set(_set(run, "q_d", 1, 0.5), "q", 1, 0.5)
    lines = rf.plot_output(run).axes[0].get_lines()
    assert [ln.get_label() for ln in lines] == ["joint 1", "joint 2", "desired q_d (dashed, joint colours)",
                                                "_child3"]
    assert [ln.get_color() for ln in lines[2:]] == ["C0", "C1"]
    assert all(ln.get_linestyle() == "--" and ln.get_alpha() == 0.7 for ln in lines[2:])
    np.testing.assert_array_equal(lines[3].get_ydata(), run.q_d[:, 1])
    assert rf.plot_output(run).axes[0].get_title() == "Output trajectory"


def test_output_figure_draws_joint_1s_desired_curve_for_all():
    # joint 2's desired curve 0.1 % of the span off joint 1's: within the 0.5 % the two coincide at
    run = make_run(0.3, error=1e-3, n=2)
    q_d = np.column_stack([run.t, run.t + 1e-3 * float(np.ptp(run.t))])
    run = dataclasses.replace(run, q_d=q_d)
    assert rf.coinciding_joints(q_d) == [[0, 1]]
    lines = rf.plot_output(run).axes[0].get_lines()
    assert [ln.get_label() for ln in lines] == ["joint 1", "joint 2", "desired q_d (all joints)"]
    np.testing.assert_array_equal(lines[2].get_xdata(), run.t)
    np.testing.assert_array_equal(lines[2].get_ydata(), q_d[:, 0])


def test_motor_voltage_figure_steps_and_limits():
    run = make_run(0.3, V=2.0, n=3)
    run = _set(run, "V", 2, -5.0)
    (ax,) = rf.plot_motor_voltages(run, V_max=[40.0, 40.0, 30.0], title="Volts").axes
    lines = _lines(ax)
    assert [ln.get_drawstyle() for ln in lines] == ["steps-post"] * 3   # held voltages drawn as steps
    np.testing.assert_array_equal(lines[2].get_ydata(), run.V[:, 2])
    assert _hlines(ax) == [-40.0, -30.0, 30.0, 40.0]
    assert "+-V_max" in [t.get_text() for t in ax.get_legend().get_texts()]
    assert ax.get_title() == "Volts" and ax.get_ylabel() == "motor voltage V (V)" and ax.get_xlabel() == "time (s)"
    cont = make_run(0.3, kind="continuous", n=2)
    (ax,) = rf.plot_motor_voltages(cont).axes
    assert [ln.get_drawstyle() for ln in _lines(ax)] == ["default"] * 2
    assert _hlines(ax) == [] and "+-V_max" not in [t.get_text() for t in ax.get_legend().get_texts()]
    assert ax.get_title() == "Motor voltages"
    assert ax.get_legend().get_title().get_text() == "all 2 joints' curves coincide: one line, dashed in the 2 colours"


def _style(ln):
    return ln.get_color(), ln.get_linewidth(), ln.get_linestyle()


def test_voltage_limit_lines_and_their_legend_entry_look_alike():
    run = make_run(0.3, V=2.0, n=2)
    (ax,) = rf.plot_motor_voltages(run, V_max=[40.0, 30.0]).axes
    limits = [ln for ln in ax.get_lines() if list(ln.get_xdata()) == [0, 1]]
    (entry,) = [ln for ln in ax.get_lines() if ln.get_label() == "+-V_max"]
    assert len(limits) == 4 and {_style(ln) for ln in limits} == {_style(entry)} == {("k", 0.8, ":")}
    assert list(entry.get_xdata()) == [] and list(entry.get_ydata()) == []      # a legend entry, nothing drawn
    handle = ax.get_legend().legend_handles[[t.get_text() for t in ax.get_legend().get_texts()].index("+-V_max")]
    assert _style(handle) == _style(entry)
    top = rf.plot_long_horizon({"a": run}, V_max=[40.0, 30.0]).axes[0]        # the same lines there
    assert [_style(ln) for ln in top.get_lines() if list(ln.get_xdata()) == [0, 1]] == [_style(entry)] * 4


def test_long_horizon_figure_is_6_inches_wide_per_run():
    run = make_run(0.3, n=2)
    assert tuple(rf.plot_long_horizon({"a": run, "b": run, "c": run}).get_size_inches()) == (18.0, 6.4)
    assert tuple(rf.plot_long_horizon({"a": run}).get_size_inches()) == (6.0, 6.4)
    assert tuple(rf.plot_long_horizon({}).get_size_inches()) == (6.0, 6.4)      # one empty column


def test_load_torque_figure():
    run = make_run(0.2, tau=(10.0, 2.0), n=2)
    (ax,) = rf.plot_load_torques(run).axes
    assert ax.get_title() == "Load torques" and ax.get_ylabel() == "load torque tau_l (N*m)"
    assert [list(ln.get_ydata()[:1]) for ln in _lines(ax)] == [[10.0], [2.0]]
    assert rf.plot_load_torques(run, title="T").axes[0].get_title() == "T"


def test_desired_trajectory_panels():
    t = np.linspace(0.0, 1.0, 21)

    def evaluate(tt):
        tt = np.asarray(tt)
        q = np.column_stack([tt, tt, tt ** 2])
        return q, np.column_stack([np.ones_like(tt)] * 2 + [2 * tt]), np.column_stack([0 * tt] * 2 + [2 + 0 * tt])

    fig = rf.plot_desired_trajectory(SimpleNamespace(evaluate=evaluate), t)
    axes = fig.axes
    assert len(axes) == 3
    assert [ax.get_ylabel() for ax in axes] == ["q_d (rad)", "qd_d (rad/s)", "qdd_d (rad/s^2)"]
    assert axes[0].get_title() == "Desired trajectory" and axes[-1].get_xlabel() == "time (s)"
    q, qd, qdd = evaluate(t)
    for ax, Y in zip(axes, (q, qd, qdd)):
        for j, ln in enumerate(_lines(ax)):
            np.testing.assert_array_equal(ln.get_ydata(), Y[:, j])
        # joints 1 and 2 coincide on every panel: dashed in turn on each
        assert [ln._unscaled_dash_pattern for ln in _lines(ax)[:2]] == [(0.0, (4.0, 4.0)), (4.0, (4.0, 4.0))]
        assert _lines(ax)[2].get_linestyle() == "-"
    assert axes[0].get_legend().get_title().get_text() == "joints 1 and 2 coincide"
    assert axes[1].get_legend() is None
    assert all(axes[0].get_shared_x_axes().joined(axes[0], ax) for ax in axes[1:])   # one time axis


def test_long_horizon_columns():
    a = make_run(2.0, V=3.0, error=1e-3, n=2)
    b = make_run(1.0, V=1.0, error=2e-3, kind="continuous", n=2)
    b = _set(b, "V", 1, 7.0)
    fig = rf.plot_long_horizon({"Tustin": a, "cont": b}, V_max=[40.0, 30.0], paper_horizon_s=0.5)
    axes = np.array(fig.axes).reshape(2, 2)
    assert axes[0, 0].get_title() == "Tustin, 2 s (dashed: the paper's 0.5 s)"
    assert axes[0, 1].get_title() == "cont, 1 s (dashed: the paper's 0.5 s)"
    assert [ax.get_ylabel() for ax in axes[:, 0]] == ["motor voltage V (V)", "error q_d - q (rad)"]
    assert [ax.get_xlabel() for ax in axes[1]] == ["time (s)", "time (s)"]
    np.testing.assert_array_equal(_lines(axes[0, 1])[1].get_ydata(), b.V[:, 1])
    np.testing.assert_array_equal(_lines(axes[1, 0])[0].get_ydata(), a.error[:, 0])
    assert [ln.get_drawstyle() for ln in _lines(axes[0, 0])] == ["steps-post"] * 2
    assert [ln.get_drawstyle() for ln in _lines(axes[0, 1])] == ["default"] * 2
    assert [ln.get_linewidth() for ln in _lines(axes[0, 0]) + _lines(axes[1, 0])] == [0.7, 0.7, 0.9, 0.9]
    for ax in axes[0]:
        assert _hlines(ax) == [-40.0, -30.0, 30.0, 40.0]
    for ax in axes.ravel():
        vert = [ln for ln in ax.get_lines() if list(ln.get_ydata()) == [0, 1]]
        assert [float(ln.get_xdata()[0]) for ln in vert] == [0.5]
    assert axes[1, 0].get_lines() and _hlines(axes[1, 0]) == []
    # the first run's voltages (the second's differ)
    assert axes[0, 0].get_legend().get_title().get_text() == "all 2 joints' curves coincide: one line, dashed in " \
                                                              "the 2 colours"
    assert axes[0, 1].get_legend() is None and axes[1, 0].get_legend() is None
    fig = rf.plot_long_horizon({"only": a})
    (top, bottom) = fig.axes
    assert top.get_title() == "only, 2 s" and _hlines(top) == []
    assert [ln for ln in top.get_lines() if list(ln.get_ydata()) == [0, 1]] == []
    assert len(rf.plot_long_horizon({}).axes) == 2


def test_save_figure_size(tmp_path):
    from PIL import Image

    run = make_run(0.1, n=2)
    rf.save_figure(rf.plot_load_torques(run), tmp_path / "a.png")
    rf.save_figure(rf.plot_load_torques(run), tmp_path / "b.png", dpi=50)
    with Image.open(tmp_path / "a.png") as a, Image.open(tmp_path / "b.png") as b:
        assert a.size == (round(7.5 * 110), round(3.4 * 110))
        assert b.size == (round(7.5 * 50), round(3.4 * 50))


def test_figure_sizes():
    run = make_run(0.1, n=2)

    def evaluate(tt):
        tt = np.asarray(tt)
        return np.column_stack([tt, 2 * tt]), np.ones((tt.size, 2)), np.zeros((tt.size, 2))

    # one 7.5 x 3.4 in axes per run figure; the desired trajectory's three panels 2.4 in tall each
    for fig in (rf.plot_tracking_error(run), rf.plot_output(run), rf.plot_motor_voltages(run),
                rf.plot_load_torques(run)):
        assert tuple(fig.get_size_inches()) == (7.5, 3.4)
    assert tuple(rf.plot_desired_trajectory(SimpleNamespace(evaluate=evaluate), run.t).get_size_inches()) == \
        (7.5, 3 * 2.4)


def test_every_axes_has_its_grid():
    run = make_run(0.3, error=1e-3, n=2)
    figs = [rf.plot_tracking_error(run), rf.plot_output(run), rf.plot_motor_voltages(run), rf.plot_load_torques(run),
            rf.plot_long_horizon({"a": run, "b": run})]
    for fig in figs:
        for ax in fig.axes:
            lines = ax.xaxis.get_gridlines() + ax.yaxis.get_gridlines()
            assert lines and all(gl.get_visible() for gl in lines), fig


@pytest.mark.filterwarnings("error")
def test_figures_are_built_without_warnings():
    # a matplotlib warning (a grid switched off with line properties given, a bad style) fails the test
    run = make_run(0.3, error=1e-3, n=2)

    def evaluate(tt):
        tt = np.asarray(tt)
        return np.column_stack([tt, 2 * tt]), np.ones((tt.size, 2)), np.zeros((tt.size, 2))

    figs = [rf.plot_desired_trajectory(SimpleNamespace(evaluate=evaluate), run.t), rf.plot_tracking_error(run),
            rf.plot_output(run), rf.plot_motor_voltages(run, V_max=[40.0, 30.0]), rf.plot_load_torques(run),
            rf.plot_long_horizon({"a": run, "b": run}, V_max=[40.0, 30.0], paper_horizon_s=0.1)]
    for fig in figs:
        fig.canvas.draw()   # the layout, drawn
        for ax in fig.axes:
            lines = ax.xaxis.get_gridlines() + ax.yaxis.get_gridlines()
            assert lines and all(gl.get_visible() for gl in lines), fig


def _draws(fig):
    """A list that counts the figure's draws (one entry per ``draw_event``)."""
    events = []
    fig.canvas.mpl_connect("draw_event", events.append)
    return events


def _long_horizon(run):
    return rf.plot_long_horizon({"a": run, "b": run}, V_max=[40.0, 30.0], paper_horizon_s=0.1)


@pytest.mark.parametrize("build", [rf.plot_load_torques, rf.plot_output, _long_horizon])
def test_save_figure_draws_once_and_saves_what_savefig_saves(tmp_path, build):
    from PIL import Image

    run = make_run(0.3, error=1e-3, n=2)
    fig, reference = build(run), build(run)
    events, reference_events = _draws(fig), _draws(reference)
    canvas = fig.canvas
    rf.save_figure(fig, tmp_path / "once.png")
    assert fig.canvas is canvas
    reference.savefig(tmp_path / "savefig.png", dpi=110)   # matplotlib's own: a layout draw, then the PNG's
    assert len(events) == 1 and len(reference_events) == 2
    with Image.open(tmp_path / "once.png") as a, Image.open(tmp_path / "savefig.png") as b:
        width, height = (12.0, 6.4) if build is _long_horizon else (7.5, 3.4)   # inches
        assert a.size == b.size == (round(width * 110), round(height * 110))
        assert np.array_equal(np.asarray(a), np.asarray(b))     # every pixel
    # the figure keeps its layout engine and resolution: a second save draws it the same
    assert type(fig.get_layout_engine()).__name__ == "ConstrainedLayoutEngine" and fig.dpi == reference.dpi
    rf.save_figure(fig, tmp_path / "again.png")
    assert (tmp_path / "again.png").read_bytes() == (tmp_path / "once.png").read_bytes()


def test_save_figure_without_layout_engine(tmp_path):
    from matplotlib.figure import Figure

    fig = Figure(figsize=(2.0, 1.0))
    fig.subplots().plot([0, 1], [0, 1])
    events = _draws(fig)
    rf.save_figure(fig, tmp_path / "plain.png", dpi=50)
    assert len(events) == 1 and fig.get_layout_engine() is None


def test_save_figure_measures_each_text_once(tmp_path, monkeypatch):
    # the layout and the PNG share one renderer (and its cache of text sizes), as in Figure.savefig
    from matplotlib.backends.backend_agg import RendererAgg

    measured = []
    measure = RendererAgg.get_text_width_height_descent
    monkeypatch.setattr(RendererAgg, "get_text_width_height_descent",
                        lambda self, s, prop, ismath: measured.append(s) or measure(self, s, prop, ismath))
    run = make_run(0.3, error=1e-3, n=2)
    rf.plot_output(run).savefig(tmp_path / "savefig.png", dpi=110)
    by_savefig = sorted(measured)
    measured.clear()
    rf.save_figure(rf.plot_output(run), tmp_path / "once.png")
    assert by_savefig and sorted(measured) == by_savefig


@pytest.mark.parametrize("rc", ["figure.autolayout", "figure.constrained_layout.use"])
def test_save_figure_keeps_its_layout_under_a_layout_rcparam(tmp_path, rc):
    # with a layout switched on in the rcParams the figure is still laid out once, by its own engine
    import matplotlib
    from PIL import Image

    run = make_run(0.3, error=1e-3, n=2)
    with matplotlib.rc_context({rc: True}):
        fig, reference = rf.plot_output(run), rf.plot_output(run)
        events = _draws(fig)
        rf.save_figure(fig, tmp_path / "once.png")
        reference.savefig(tmp_path / "savefig.png", dpi=110)
    assert len(events) == 1
    with Image.open(tmp_path / "once.png") as a, Image.open(tmp_path / "savefig.png") as b:
        assert np.array_equal(np.asarray(a), np.asarray(b))
