"""The design figures a reader can read: line weights, marker nesting, the zoom's place, legends, labels.

Every check is made on the figure as drawn: the Agg canvas at the dpi the figures are saved with
(:func:`dfl.report.figures.save_figure`), positions in display pixels, sizes in points. The bounds come
from legibility, not from the values the figures use: a stroke of at least a pixel, a guide lighter than
the curve it frames, no two things drawn on top of each other, nothing outside the figure.
"""

import inspect

import numpy as np
import pytest
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.markers import MarkerStyle
from matplotlib.text import Text
from matplotlib.transforms import Bbox

from dfl.report.design_figures import plot_closed_loop_bode, plot_step_comparison, plot_z_plane
from dfl.report.figures import save_figure

#: The dpi of the saved PNGs: the figures are read at this resolution.
DPI = inspect.signature(save_figure).parameters["dpi"].default


def _drawn(fig):
    """The figure drawn on an Agg canvas at the saved dpi, and its renderer."""
    fig.set_dpi(DPI)
    canvas = FigureCanvasAgg(fig)
    canvas.draw()
    return fig, canvas.get_renderer()


@pytest.fixture(scope="module")
def z_plane(design, drive):
    return _drawn(plot_z_plane(design, methods=("tustin",), drive=drive))


def _has_marker(line) -> bool:
    return line.get_marker() not in (None, "None", "", " ")


def _marker_radius_pt(line) -> float:
    """Outer radius of the line's marker (pt): the farthest point of its outline plus half its edge."""
    m = MarkerStyle(line.get_marker())
    v = m.get_path().transformed(m.get_transform()).vertices
    return float(np.max(np.hypot(v[:, 0], v[:, 1]))) * line.get_markersize() + line.get_markeredgewidth() / 2


def _marker_box(line, x, y):
    """Display-pixel box of the line's marker at data point (x, y): its outline's extent plus half its edge."""
    m = MarkerStyle(line.get_marker())
    v = m.get_path().transformed(m.get_transform()).vertices
    half = (np.max(np.abs(v), axis=0) * line.get_markersize() + line.get_markeredgewidth() / 2) * DPI / 72
    c = line.get_transform().transform((x, y))
    return Bbox([c - half, c + half])


def _marker_boxes(ax):
    """Display-pixel boxes of every marker of ``ax``: (line, point, box)."""
    out = []
    for line in ax.get_lines():
        if not (_has_marker(line) and line.get_visible()):
            continue
        for x, y in zip(np.asarray(line.get_xdata(), float), np.asarray(line.get_ydata(), float)):
            out.append((line, complex(x, y), _marker_box(line, x, y)))
    return out


def _guides(ax):
    """The axes' lines at Re z = 0 / Im z = 0 (axhline, axvline: one coordinate spans the axes, [0, 1])."""
    return [ln for ln in ax.get_lines() if not _has_marker(ln)
            and ([0, 1] in (list(ln.get_xdata()), list(ln.get_ydata())))]


def _unit_circle(ax):
    return max((ln for ln in ax.get_lines() if not _has_marker(ln)), key=lambda ln: len(ln.get_xdata()))


def test_every_stroke_is_a_pixel_wide_and_guides_are_lighter_than_what_they_frame(z_plane, design):
    """A line thinner than a pixel at the saved dpi is anti-aliased to a faint grey, so every line and
    marker edge is at least one pixel. Weights rank the elements: the axes' lines, the grid and the
    zoom label's arrow are guides, strictly thinner than the unit circle (the stability boundary);
    the circle is no heavier than any pole's or zero's edge, so a mode on the circle (z = -1) is not
    covered by it. In the Bode plot the level and bandwidth lines are thinner than the joints' curves."""
    pixel_pt = 72 / DPI
    fig, renderer = z_plane
    (ax,) = fig.axes
    (ins,) = ax.child_axes
    for a in (ax, ins):
        circle = _unit_circle(a)
        guides = [ln.get_linewidth() for ln in _guides(a)]
        guides += [gl.get_linewidth() for gl in a.xaxis.get_gridlines() + a.yaxis.get_gridlines()]
        guides += [t.arrow_patch.get_linewidth() for t in a.texts if t.arrow_patch is not None]
        edges = [ln.get_markeredgewidth() for ln in a.get_lines() if _has_marker(ln)]
        assert len(guides) >= 3 and edges
        assert min(guides) >= pixel_pt and min(edges) >= pixel_pt
        assert max(guides) < circle.get_linewidth() <= min(edges), a
    assert ins.texts                                   # the arrow was among the guides

    bode, _ = _drawn(plot_closed_loop_bode(design))
    for a in bode.axes:
        curves = [ln.get_linewidth() for ln in a.get_lines() if ln.get_label().startswith("joint ")]
        marks = [ln.get_linewidth() for ln in a.get_lines() if not ln.get_label().startswith("joint ")]
        grid = [gl.get_linewidth() for gl in a.xaxis.get_gridlines() + a.yaxis.get_gridlines()]
        assert curves and marks and grid
        assert min(grid + marks) >= pixel_pt
        assert max(grid) <= max(marks) < min(curves), a


def test_a_hidden_modes_ring_encloses_the_pole_and_zero_it_marks(z_plane):
    """A cancelled pole-zero pair sits at one point: the cross of the pole and the circle of the zero are
    drawn on top of each other, and the red ring says they cancel. Its inner edge lies outside both,
    so the pair shows inside the ring, in the main axes and in the zoom."""
    fig, _ = z_plane
    (ax,) = fig.axes
    for a in (ax, *ax.child_axes):
        rings = [ln for ln in a.get_lines() if _has_marker(ln) and ln.get_markeredgecolor() == "red"]
        assert len(rings) == 1
        (ring,) = rings
        inner = ring.get_markersize() / 2 - ring.get_markeredgewidth() / 2
        for z in np.asarray(ring.get_xdata(), float) + 1j * np.asarray(ring.get_ydata(), float):
            inside = [ln for ln, p, _ in _marker_boxes(a) if ln is not ring and ln.get_marker() in ("x", "o")
                      and abs(p - z) < 1e-9]
            assert {ln.get_marker() for ln in inside} == {"x", "o"}
            assert all(_marker_radius_pt(ln) < inner for ln in inside)


def _zoom_parts(ins, renderer):
    """Display boxes of what the zoom draws: its axes, tick labels, title, legend and label texts."""
    parts = [ins.get_window_extent(renderer), ins.title.get_window_extent(renderer),
             ins.get_legend().get_window_extent(renderer)]
    parts += [tk.label1.get_window_extent(renderer) for axis in (ins.xaxis, ins.yaxis)
              for tk in axis.get_major_ticks() if tk.label1.get_visible() and tk.label1.get_text()
              and _in_view(axis, tk.get_loc())]
    parts += [Text.get_window_extent(t, renderer) for t in ins.texts]
    return parts


def _in_view(axis, loc) -> bool:
    lo, hi = sorted(axis.get_view_interval())
    return lo - 1e-9 * (hi - lo) <= loc <= hi + 1e-9 * (hi - lo)


def test_the_zoom_lies_inside_the_figure_and_covers_nothing_of_the_main_axes(z_plane):
    """The zoom is drawn over the main axes: each of its parts (axes, tick labels, title, legend, label)
    stays inside the figure and the main axes, and covers neither the main legend, nor the rectangle
    that marks where it zooms, nor any pole, zero or ring of the main axes (with the marker's size)."""
    fig, renderer = z_plane
    (ax,) = fig.axes
    (ins,) = ax.child_axes
    main = ax.get_window_extent(renderer)
    legend = ax.get_legend().get_window_extent(renderer)
    indicator = next(c for c in ax.get_children() if hasattr(c, "rectangle")).rectangle.get_window_extent(renderer)
    markers = _marker_boxes(ax)
    assert len(markers) > 10
    for part in _zoom_parts(ins, renderer):
        assert fig.bbox.containsx(part.x0) and fig.bbox.containsx(part.x1), part
        assert main.x0 <= part.x0 and part.x1 <= main.x1 and main.y0 <= part.y0 and part.y1 <= main.y1, part
        assert not part.overlaps(legend) and not part.overlaps(indicator), part
        covered = [p for _, p, box in markers if part.overlaps(box)]
        assert not covered, (part, covered)


def _legends(fig):
    """(axes, legend) of every axes of ``fig`` (the zoom included) that has a legend."""
    return [(a, leg) for a in fig.axes + [c for a in fig.axes for c in a.child_axes]
            for leg in [a.get_legend()] if leg is not None]


def test_legend_markers_stay_in_their_rows(z_plane, design):
    """A legend entry's marker, at its outer size (the marker's outline and edge), lies inside the
    legend's frame and overlaps no other entry's marker or label: otherwise a large marker (the hidden
    mode's 20 pt ring) runs into the entries around it and out of the frame. It is the marker of the
    axes, at the axes' size where that fits; a smaller one is still at least as tall as its label,
    so it reads as the mark beside that text."""
    figs = [z_plane[0], _drawn(plot_closed_loop_bode(design))[0], _drawn(plot_step_comparison(design))[0]]
    checked = reduced = 0
    for fig in figs:
        renderer = fig.canvas.get_renderer()
        for a, leg in _legends(fig):
            frame = leg.get_frame().get_window_extent(renderer)
            texts = [t.get_window_extent(renderer) for t in leg.get_texts()]
            drawn = {ln.get_label(): ln for ln in a.get_lines()}
            boxes = {}
            for i, h in enumerate(leg.legend_handles):
                if not _has_marker(h):
                    continue
                boxes[i] = _marker_box(h, np.mean(h.get_xdata()), np.mean(h.get_ydata()))
                line = drawn[leg.get_texts()[i].get_text()]
                assert h.get_marker() == line.get_marker() and h.get_markersize() <= line.get_markersize()
                if h.get_markersize() < line.get_markersize():
                    assert boxes[i].height >= texts[i].height, leg.get_texts()[i].get_text()
                    reduced += 1
            for i, box in boxes.items():
                assert frame.x0 <= box.x0 and box.x1 <= frame.x1 and frame.y0 <= box.y0 and box.y1 <= frame.y1, \
                    (leg.get_texts()[i].get_text(), box, frame)
                assert not any(box.overlaps(b) for j, b in boxes.items() if j != i), leg.get_texts()[i].get_text()
                assert not any(box.overlaps(t) for j, t in enumerate(texts) if j != i), leg.get_texts()[i].get_text()
                checked += 1
    assert checked >= 9     # 6 markers of the main z-plane legend, 2 of the zoom's, 1 of the step's
    assert reduced >= 2     # at least the ring and the diamond do not fit a row at their axes size


def test_the_zoom_label_stands_above_the_pole_it_names(z_plane):
    """The label of the worst pole on the driven arm is read with its arrow: it stands straight above
    that pole (its centre within half a pixel of the pole's x: the other poles of the driven arm lie on
    the same real axis, left and right of it), inside the zoom, and overlaps no other text of the figure
    (tick labels, titles, legends) nor any marker of the zoom, the named pole's included."""
    fig, renderer = z_plane
    (ax,) = fig.axes
    (ins,) = ax.child_axes
    (label,) = ins.texts
    box = Text.get_window_extent(label, renderer)
    px, py = ins.transData.transform(label.xy)
    assert abs((box.x0 + box.x1) / 2 - px) <= 0.5 and box.y0 > py
    inner = ins.get_window_extent(renderer)
    assert inner.x0 <= box.x0 and box.x1 <= inner.x1 and inner.y0 <= box.y0 and box.y1 <= inner.y1
    others = [t for a in (ax, ins) for t in _texts(a, renderer)]
    assert len(others) > 20
    assert not [t for t in others if box.overlaps(t)]
    assert not [p for _, p, b in _marker_boxes(ins) if box.overlaps(b)]


def _texts(a, renderer):
    out = [a.title.get_window_extent(renderer), a.xaxis.label.get_window_extent(renderer),
           a.yaxis.label.get_window_extent(renderer)]
    out += [tk.label1.get_window_extent(renderer) for axis in (a.xaxis, a.yaxis) for tk in axis.get_major_ticks()
            if tk.label1.get_visible() and tk.label1.get_text() and _in_view(axis, tk.get_loc())]
    leg = a.get_legend()
    if leg is not None:
        out += [t.get_window_extent(renderer) for t in leg.get_texts()] + [leg.get_title().get_window_extent(renderer)]
    return [b for b in out if b.width > 0]


def test_tick_labels_do_not_overlap_and_mark_at_least_two_intervals(z_plane, design):
    """On every axis of the three figures and the zoom, the tick labels inside the view are apart
    (adjacent boxes do not overlap) and there are at least three, so a reader sees the step of the
    scale. (The zoom's end labels on x stand half a label, ~15 px, beyond its box, as tick labels
    centred on the view's ends do: test_the_zoom_lies_inside_the_figure_and_covers_nothing_of_the_main_axes
    keeps them inside the main axes and off its legend and markers.)"""
    figs = [z_plane[0], _drawn(plot_closed_loop_bode(design))[0], _drawn(plot_step_comparison(design))[0]]
    for fig in figs:
        renderer = fig.canvas.get_renderer()
        for a in fig.axes + [c for a in fig.axes for c in a.child_axes]:
            for axis in (a.xaxis, a.yaxis):
                labels = [tk.label1 for tk in axis.get_major_ticks()
                          if tk.label1.get_visible() and tk.label1.get_text() and _in_view(axis, tk.get_loc())]
                if not labels:
                    continue   # the upper axes of a shared x: labels on the lower one only
                boxes = [lb.get_window_extent(renderer) for lb in labels]
                assert len(boxes) >= 3, (a.get_title(), axis.axis_name)
                assert not any(b.overlaps(c) for i, b in enumerate(boxes) for c in boxes[i + 1:]), \
                    (a.get_title(), axis.axis_name, [lb.get_text() for lb in labels])


def test_poles_and_zeros_of_two_analyses_in_one_place_are_both_visible(z_plane):
    # tustin without and with the one-sample delay keep zeros (and the pole near z = -1) in place:
    # where two analyses' markers of one kind sit on the same pixel, the one drawn first must stick
    # out of the other by at least two pixels all round, else it is hidden under it
    fig, _ = z_plane
    ax = fig.axes[0]
    pairs = 0
    for kind in ("poles: ", "zeros: "):
        lines = [ln for ln in ax.get_lines() if str(ln.get_label()).startswith(kind)]
        for i, first in enumerate(lines):
            for later in lines[i + 1:]:
                a = first.get_transform().transform(np.column_stack([first.get_xdata(), first.get_ydata()]))
                b = later.get_transform().transform(np.column_stack([later.get_xdata(), later.get_ydata()]))
                close = np.hypot(*(a[:, None, :] - b[None, :, :]).transpose(2, 0, 1)) < 1.0
                if close.any():
                    pairs += int(close.sum())
                    stick_out_px = (_marker_radius_pt(first) - _marker_radius_pt(later)) * DPI / 72
                    assert stick_out_px >= 2.0, (first.get_label(), later.get_label(), stick_out_px)
    assert pairs > 0   # the PUMA 560's design has such points: the check is not empty
