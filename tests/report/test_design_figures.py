"""Design figures: Bode (Fig. 6), z-plane (Fig. 13), step comparison."""

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402

from dfl.design import DesignSpec, run_design  # noqa: E402
from dfl.report.design_figures import (plot_closed_loop_bode, plot_step_comparison, plot_z_plane,  # noqa: E402
                                       step_comparison_data)


@pytest.fixture(scope="module")
def result():
    return run_design()


@pytest.fixture(autouse=True)
def no_show(monkeypatch):
    def boom(*a, **k):
        raise AssertionError("plt.show must not be called")

    monkeypatch.setattr(plt, "show", boom)
    before = plt.get_fignums()
    yield
    assert plt.get_fignums() == before  # nothing registered with pyplot


def _joint_lines(ax):
    return [ln for ln in ax.get_lines() if ln.get_label().startswith("joint ")]


def test_bode(result):
    fig = plot_closed_loop_bode(result)
    assert isinstance(fig, Figure)
    ax_m, ax_p = fig.axes
    assert "(dB)" in ax_m.get_ylabel() and "(deg)" in ax_p.get_ylabel() and "(rad/s)" in ax_p.get_xlabel()
    assert ax_m.get_xscale() == "log"
    assert len(_joint_lines(ax_m)) == 6 and len(_joint_lines(ax_p)) == 6
    bw = [ln for ln in ax_m.get_lines() if ln.get_label().startswith("bandwidth")]
    assert len(bw) == 1 and bw[0].get_xdata()[0] == pytest.approx(65.0079391, rel=1e-8)
    labels = [t.get_text() for t in ax_m.get_legend().get_texts()]
    assert "joint 1" in labels and "bandwidth 65.01 rad/s" in labels
    # magnitude at the DC end is 0 dB, phase heads to -90 deg
    y = _joint_lines(ax_m)[0].get_ydata()
    assert abs(y[0]) < 0.01 and _joint_lines(ax_p)[0].get_ydata()[-1] == pytest.approx(-90, abs=1)


def test_z_plane(result):
    fig = plot_z_plane(result, methods=("tustin",))
    (ax,) = fig.axes
    assert "Re z" in ax.get_xlabel() and "Im z" in ax.get_ylabel()
    lines = {ln.get_label(): ln for ln in ax.get_lines()}
    circle = lines["unit circle |z| = 1"]
    np.testing.assert_allclose(np.hypot(circle.get_xdata(), circle.get_ydata()), 1.0, atol=1e-12)
    poles = [ln for lbl, ln in lines.items() if lbl.startswith("poles:")]
    assert len(poles) == 2  # tustin d = 0 and d = 1
    assert sorted(len(ln.get_xdata()) for ln in poles) == [3, 4]
    hidden = lines["hidden mode (pole-zero cancellation)"]
    np.testing.assert_allclose(hidden.get_xdata(), -1.0, atol=1e-12)
    assert ax.get_legend() is not None


def test_z_plane_without_hidden_modes(result):
    fig = plot_z_plane(result.analysis("backward", 0))
    labels = [ln.get_label() for ln in fig.axes[0].get_lines()]
    assert not any(lbl.startswith("hidden") for lbl in labels)
    with pytest.raises(ValueError, match="no analysis matches"):
        plot_z_plane(result, methods=("nope",))
    with pytest.raises(ValueError, match="source must be"):
        plot_z_plane(42)


def test_step_comparison(result):
    fig = plot_step_comparison(result, "tustin", joint=0)
    ax_y, ax_u = fig.axes
    assert "(rad)" in ax_y.get_ylabel() and "(rad/s^2)" in ax_u.get_ylabel() and "(s)" in ax_u.get_xlabel()
    assert len(ax_y.get_lines()) == 3 and len(ax_u.get_lines()) == 1
    assert ax_y.get_legend() is not None and ax_u.get_legend() is not None


@pytest.mark.parametrize("method, d", [("tustin", 0), ("tustin", 1), ("backward", 0), ("filtered_tustin", 1)])
def test_step_data_is_consistent(result, method, d):
    s = step_comparison_data(result, method, 0, d, t_final=0.5)
    # the exact intersample output passes through python-control's sampled response
    idx = np.searchsorted(s.t, s.t_samples - 1e-12)
    np.testing.assert_allclose(s.y_digital[idx], s.y_samples, rtol=0, atol=1e-9)
    # the continuous loop settles at the step (type-2 loop, zero steady-state error)
    assert s.y_continuous[0] == pytest.approx(0.0, abs=1e-12)
    assert s.y_continuous[-1] == pytest.approx(1.0, abs=1e-3)
    assert s.t[-1] == pytest.approx(0.5)


def test_step_shows_the_hidden_mode(result):
    tus = step_comparison_data(result, "tustin")
    back = step_comparison_data(result, "backward")
    # Tustin: v[k] keeps alternating (mode at z = -1); backward: it dies out
    assert abs(tus.u_samples[-1] + tus.u_samples[-2]) < 1e-6 * abs(tus.u_samples[-1])
    assert abs(tus.u_samples[-1]) > 1e4
    assert abs(back.u_samples[-1]) < 1e-3


def test_step_bad_input(result):
    with pytest.raises(ValueError, match="method must be one of"):
        plot_step_comparison(result, "zoh")
    with pytest.raises(ValueError, match="delay_samples must be an integer >= 0"):
        plot_step_comparison(result, "tustin", delay_samples=-1)
    with pytest.raises(ValueError, match="t_final must be a finite number > 0 s"):
        plot_step_comparison(result, t_final=0.0)
    with pytest.raises(ValueError, match="result must be a DesignResult"):
        plot_closed_loop_bode(None)


def test_bode_per_joint_bandwidths():
    r = run_design(DesignSpec(Kp=[1000.0, 400.0], Kd=[44.72, 28.28], n_joints=2, methods=("tustin",),
                              delays=(0,), compare_Ts=()))
    ax_m = plot_closed_loop_bode(r).axes[0]
    assert len(_joint_lines(ax_m)) == 2
    assert len([ln for ln in ax_m.get_lines() if ln.get_label().startswith("bandwidth")]) == 2


# ----------------------------------------------------------------------------- checked against the numbers
def _small(**kw):
    return run_design(DesignSpec(Kp=[1000.0], Kd=[44.72], n_joints=1, methods=("tustin",), delays=(0,),
                                 compare_Ts=(), **kw))


def test_bode_level_line_is_the_spec_drop_or_half_power():
    from dfl.design.frequency import HALF_POWER_DB

    for spec, level in (({}, -3.0), ({"bandwidth_dbdrop": -6.0}, -6.0), ({"bandwidth_dbdrop": None}, HALF_POWER_DB)):
        ax_m = plot_closed_loop_bode(_small(**spec)).axes[0]
        (line,) = [ln for ln in ax_m.get_lines() if ln.get_label().endswith(" dB")]
        assert list(line.get_ydata()) == [level, level] and line.get_label() == f"{level:.2f} dB"
    assert f"{HALF_POWER_DB:.2f}" == "-3.01"


def _closed(x, y):
    """The curve is the whole unit circle: on it, from z = 1 back to z = 1, no gap wider than 1 degree."""
    z = np.asarray(x) + 1j * np.asarray(y)
    np.testing.assert_allclose(np.abs(z), 1.0, atol=1e-12)
    assert abs(z[0] - 1.0) < 1e-12 and abs(z[-1] - 1.0) < 1e-12
    ang = np.unwrap(np.angle(z))
    return ang[-1] - ang[0] == pytest.approx(2 * np.pi, abs=1e-9) and np.max(np.diff(ang)) < np.radians(1.0)


def test_z_plane_circles_and_real_axis(result):
    fig = plot_z_plane(result, methods=("tustin",), delays=(0,))
    (ax,) = fig.axes
    (ins,) = ax.child_axes
    circle = next(ln for ln in ax.get_lines() if ln.get_label() == "unit circle |z| = 1")
    assert _closed(circle.get_xdata(), circle.get_ydata())
    inset_circle = max(ins.get_lines(), key=lambda ln: len(ln.get_xdata()))
    assert _closed(inset_circle.get_xdata(), inset_circle.get_ydata())

    def horizontal(a):   # axhline: x data [0, 1] in axes coordinates, y at the level
        return [list(ln.get_ydata()) for ln in a.get_lines() if list(ln.get_xdata()) == [0, 1]]

    assert horizontal(ax) == [[0.0, 0.0]] and horizontal(ins) == [[0.0, 0.0]]   # the real axis, Im z = 0
    assert [list(ln.get_xdata()) for ln in ax.get_lines() if list(ln.get_ydata()) == [0, 1]] == [[0.0, 0.0]]


def test_z_plane_of_a_list_of_analyses(result):
    pool = [result.analysis("tustin", 0), result.analysis("backward", 0)]
    labels = [ln.get_label() for ln in plot_z_plane(pool).axes[0].get_lines()]
    assert [lb for lb in labels if lb.startswith("poles:")] == ["poles: tustin, d = 0, Ts = 0.01 s",
                                                              "poles: backward, d = 0, Ts = 0.01 s"]
    for bad in ([], [pool[0], 1], "tustin"):
        with pytest.raises(ValueError, match="source must be a DesignResult, a LoopAnalysis or a non-empty"):
            plot_z_plane(bad)


@pytest.mark.parametrize("method, d", [("tustin", 0), ("backward", 1)])
def test_step_between_samples_is_the_double_integrator_under_the_held_input(result, method, d):
    from scipy import signal

    s = step_comparison_data(result, method, 0, d, t_final=0.1, amplitude=0.5)
    ts = result.controllers[method].Ts
    # the input the plant gets over each sample, v[k - d], on the fine grid; then scipy's ZOH simulation of
    # q'' = v from rest (lsim with interp=False holds each input value until the next time)
    k = np.minimum(np.floor(s.t / ts + 1e-9).astype(int), len(s.u_samples) - 1)
    v = np.concatenate([np.zeros(d), s.u_samples])[k]
    _, y, _ = signal.lsim(signal.lti([[0.0, 1.0], [0.0, 0.0]], [[0.0], [1.0]], [[1.0, 0.0]], [[0.0]]), v, s.t,
                          interp=False)
    scale = float(np.max(np.abs(y)))
    np.testing.assert_allclose(s.y_digital, y, rtol=0, atol=1e-12 * scale)   # found: 2.5e-15 relative
    assert s.amplitude == 0.5


def test_step_data_grid_and_amplitude(result):
    s = step_comparison_data(result, "tustin", t_final=0.05)            # Ts = 0.01 s: 6 instants, 5 samples
    np.testing.assert_allclose(s.t_samples, np.arange(6) * 0.01, rtol=0, atol=1e-15)
    assert s.t.size == 5 * 20 + 1                                       # 20 points a sample by default
    np.testing.assert_allclose(np.diff(s.t), 0.01 / 20, rtol=0, atol=1e-15)
    assert step_comparison_data(result, "tustin", t_final=0.05, points_per_sample=3).t.size == 5 * 3 + 1
    double = step_comparison_data(result, "tustin", t_final=0.05, amplitude=-2.0)
    for name in ("y_continuous", "y_digital", "y_samples", "u_samples"):
        np.testing.assert_allclose(getattr(double, name), -2.0 * getattr(s, name), rtol=1e-12, atol=0)


@pytest.mark.parametrize("kw, message", [
    ({"amplitude": 0.0}, "amplitude must be a finite nonzero number"),
    ({"amplitude": float("nan")}, "amplitude must be a finite nonzero number"),
    ({"amplitude": "1"}, "amplitude must be a finite nonzero number"),
    ({"t_final": float("inf")}, "t_final must be a finite number > 0 s"),
    ({"points_per_sample": 1}, "points_per_sample must be an integer >= 2"),
    ({"points_per_sample": True}, "points_per_sample must be an integer >= 2"),
    ({"points_per_sample": 2.0}, "points_per_sample must be an integer >= 2"),
])
def test_step_data_bad_input(result, kw, message):
    with pytest.raises(ValueError, match=message):
        step_comparison_data(result, **kw)


def test_step_figure_defaults_name_joint_1_without_delay(result):
    ax_y, _ = plot_step_comparison(result, t_final=0.05).axes
    assert ax_y.get_ylabel() == "joint 1 position q (rad)"
    assert ax_y.get_title() == "Step of 1 rad: continuous vs digital, Ts = 0.01 s"
    labels = [ln.get_label() for ln in ax_y.get_lines()]
    assert labels[1] == "digital loop (tustin, d = 0), exact ZOH"
    assert plot_step_comparison(result, joint=2, t_final=0.05).axes[0].get_ylabel() == "joint 3 position q (rad)"


def test_step_data_arrays_are_read_only(result):
    s = step_comparison_data(result, "tustin", t_final=0.05)
    for name in ("t", "y_continuous", "y_digital", "t_samples", "y_samples", "u_samples"):
        assert not getattr(s, name).flags.writeable, name


def test_z_plane_zoom_rings_the_hidden_mode(result):
    (ins,) = plot_z_plane(result, methods=("tustin",), delays=(0,)).axes[0].child_axes
    rings = [ln for ln in ins.get_lines() if ln.get_marker() == "o" and ln.get_markeredgecolor() == "red"]
    assert len(rings) == 1 and list(rings[0].get_xdata()) == pytest.approx([-1.0], abs=1e-12)
    (ins,) = plot_z_plane(result.analysis("backward", 0)).axes[0].child_axes   # no hidden mode: no ring
    assert not [ln for ln in ins.get_lines() if ln.get_markeredgecolor() == "red"]


@pytest.mark.filterwarnings("error")
def test_design_figures_are_built_without_warnings(result):
    # a matplotlib warning (a grid switched off with line properties given, a bad style) fails the test
    figs = [plot_closed_loop_bode(result), plot_z_plane(result, methods=("tustin",)),
            plot_step_comparison(result, t_final=0.05)]
    for fig in figs:
        fig.canvas.draw()
        for ax in fig.axes + [c for a in fig.axes for c in a.child_axes]:
            lines = ax.xaxis.get_gridlines() + ax.yaxis.get_gridlines()
            assert lines and all(gl.get_visible() for gl in lines), ax


def test_zoom_widens_for_the_points_within_0_25_of_its_centre(result):
    # backward, d = 0: poles 0.571 +- 0.238j and 0.584, zeros -1 and 0.817
    a = result.analysis("backward", 0)

    def limits(center):
        (ins,) = plot_z_plane(a, zoom_center=center).axes[0].child_axes
        return ins.get_xlim(), ins.get_ylim()

    (lo, hi), (bottom, top) = limits(-0.7)          # the zero at -1 is 0.3 away: not near, the default 0.08
    assert (lo, hi) == pytest.approx((-0.78, -0.62), abs=1e-12)
    assert (bottom, top) == pytest.approx((-0.048, 0.048), abs=1e-12)   # 0.6 of the half width
    assert limits(-0.75)[0] == pytest.approx((-0.83, -0.67), abs=1e-12)   # exactly 0.25 away: not near
    (lo, hi), (bottom, top) = limits(-0.85)         # 0.15 away: 1.3 times that
    assert (lo, hi) == pytest.approx((-0.85 - 0.195, -0.85 + 0.195), abs=1e-12)
    assert (bottom, top) == pytest.approx((-0.117, 0.117), abs=1e-12)


def test_step_comparison_is_compared_by_identity(result):
    a = step_comparison_data(result, "tustin", t_final=0.05)
    b = step_comparison_data(result, "tustin", t_final=0.05)
    assert a == a and a != b and len({a, b}) == 2          # arrays have no single truth value: identity
    with pytest.raises(AttributeError):
        a.amplitude = 2.0                                   # frozen


def test_step_figure_shares_its_time_axis(result):
    ax_y, ax_u = plot_step_comparison(result, t_final=0.05).axes
    assert ax_y.get_shared_x_axes().joined(ax_y, ax_u)


def test_step_data_defaults(result):
    s = step_comparison_data(result, "tustin")
    assert s.t[-1] == pytest.approx(0.5, abs=1e-12) and s.amplitude == 1.0           # 0.5 s of a 1 rad step
    two = _two_joints()                                    # joints with different gains: joint 0 tells
    s = step_comparison_data(two, "tustin")
    ref = step_comparison_data(two, "tustin", joint=0, delay_samples=0, t_final=0.5, amplitude=1.0)
    np.testing.assert_array_equal(s.y_digital, ref.y_digital)                          # joint 0, no delay
    for other in (step_comparison_data(two, "tustin", joint=1), step_comparison_data(two, "tustin", delay_samples=1)):
        assert not np.array_equal(s.y_digital, other.y_digital)


def _two_joints():
    return run_design(DesignSpec(Kp=[1000.0, 400.0], Kd=[44.72, 28.28], n_joints=2, methods=("tustin",),
                                 delays=(0,), compare_Ts=()))


def test_design_figure_sizes(result):
    assert tuple(plot_closed_loop_bode(result).get_size_inches()) == (7.5, 6.0)
    assert tuple(plot_z_plane(result.analysis("tustin", 0)).get_size_inches()) == (6.5, 6.5)
    assert tuple(plot_step_comparison(result, t_final=0.05).get_size_inches()) == (7.5, 6.0)


def test_drive_poles_picks_the_method_without_delay_from_a_mixed_list():
    # the electrically driven loop's poles come from the requested method at delay 0, wherever
    # it sits in the list: not from another method at delay 0 nor from the method delayed
    from types import SimpleNamespace

    from dfl.report.design_figures import _drive_poles

    backward0 = SimpleNamespace(method="backward", delay_samples=0, poles=[0.5 + 0.1j, 0.5 - 0.1j])
    tustin1 = SimpleNamespace(method="tustin", delay_samples=1, poles=[0.2, 0.3])
    tustin0 = SimpleNamespace(method="tustin", delay_samples=0, poles=[-0.99, 0.0, 0.7])
    poles, analysis = _drive_poles([backward0, tustin1, tustin0])
    assert analysis is tustin0
    np.testing.assert_array_equal(poles, [-0.99, 0.7])      # the pole at 0 is dropped
    poles, analysis = _drive_poles([backward0, tustin1, tustin0], method="backward")
    assert analysis is backward0
    poles, analysis = _drive_poles([backward0, tustin1])
    assert analysis is None and poles.size == 0


def test_drive_poles_leave_out_those_within_1e_9_of_the_origin():
    # a pole at exactly 1e-9 is the origin (left out), one at 1.5e-9 is not
    from types import SimpleNamespace

    from dfl.report.design_figures import _drive_poles

    loop = SimpleNamespace(method="tustin", delay_samples=0, poles=[1e-9, -1e-9j, 1.5e-9, 0.7])
    poles, _ = _drive_poles([loop])
    np.testing.assert_array_equal(poles, [1.5e-9, 0.7])


def test_bode_default_frequencies_and_shared_axis(result):
    # the documented default: 400 points log-spaced over 1 .. 1e4 rad/s, on both axes, one frequency axis
    ax_m, ax_p = plot_closed_loop_bode(result).axes
    for ax in (ax_m, ax_p):
        for line in _joint_lines(ax):
            np.testing.assert_array_equal(line.get_xdata(), np.logspace(0.0, 4.0, 400))
    assert ax_m.get_shared_x_axes().joined(ax_m, ax_p)


def test_bode_coinciding_joints_are_dashed_in_turn(result):
    # the six joints' curves coincide (same gains): each is dashed, starting its dash elsewhere, so every
    # colour shows along the shared curve; joints that differ stay solid
    for ax in plot_closed_loop_bode(result).axes:
        lines = _joint_lines(ax)
        assert all(ln.get_linestyle() == "--" for ln in lines)
        assert len({ln._unscaled_dash_pattern[0] for ln in lines}) == 6   # noqa: SLF001
    two = run_design(DesignSpec(Kp=[1000.0, 400.0], Kd=[44.72, 28.28], n_joints=2, methods=("tustin",),
                                delays=(0,), compare_Ts=()))
    assert all(ln.get_linestyle() == "-" for ax in plot_closed_loop_bode(two).axes for ln in _joint_lines(ax))


def test_z_plane_keeps_only_the_requested_delays(result):
    for delays, tags in (((1,), ["d = 1"]), ((0,), ["d = 0"]), ((0, 1), ["d = 0", "d = 1"])):
        labels = [ln.get_label() for ln in plot_z_plane(result, methods=("tustin",), delays=delays).axes[0].get_lines()
                  if ln.get_label().startswith("poles:")]
        assert [lb.split(", ")[1] for lb in labels] == tags


def test_step_data_grid_reaches_t_final_within_1e_9_of_a_sample(result):
    # the sampling instants run up to t_final, an instant at most 1e-9 Ts after it included (t_final / Ts
    # in floating point: 0.29 / 0.01 = 28.999999999999996); 2 points a sample is the least allowed
    ts = result.controllers["tustin"].Ts
    assert step_comparison_data(result, "tustin", t_final=0.29).t_samples[-1] == pytest.approx(0.29, abs=1e-15)
    for frac, last in ((0.5e-9, 30), (1.5e-9, 29)):
        s = step_comparison_data(result, "tustin", t_final=(30 - frac) * ts, points_per_sample=2)
        assert s.t_samples.size == last + 1 and s.t.size == 2 * last + 1


def test_step_figure_default_horizon_is_half_a_second(result):
    ax_y, ax_u = plot_step_comparison(result).axes
    assert max(ln.get_xdata()[-1] for ln in ax_y.get_lines()) == pytest.approx(0.5, abs=1e-12)
