"""The figures of an output directory, embedded in its page, and the data of the interactive chart.

PNG figures become data URIs, SVG figures are inlined (without their XML prolog);
:func:`_chart_data` reads the Tustin run's voltages and errors at its sampling
instants from its CSV for the zoomable chart.
"""

from __future__ import annotations

import base64
import re
from pathlib import Path

import numpy as np

from .scenario import FIGURE_FILES

__all__: list[str] = []

#: The figures that show the key finding (the growing voltage chatter of the Tustin loop on the driven arm):
#: the chatter (over the long horizon when there is one, else at the paper's) and the pole outside the circle.
_KEY_FIGURES = (("fig14_long_horizon.png", "fig09_motor_voltages.png"), ("fig13_z_plane.png",))
_FIGURE_SUFFIXES = (".png", ".svg")


def _figures(summary: dict, directory: Path, prefix: str = "fig") -> list[dict]:
    captions = dict(summary.get("figures") or {})
    if not captions:   # a summary.json written before captions were stored: the short descriptions
        captions = {k: f"{v[:1].upper()}{v[1:]}." for k, v in FIGURE_FILES.items()}
    names = [n for n in captions if (directory / n).is_file()]
    names += sorted(p.name for p in directory.iterdir()
                    if p.suffix in _FIGURE_SUFFIXES and p.name.startswith(prefix) and p.name not in captions)
    figures = []
    for i, name in enumerate(names, start=1):
        path = directory / name
        fig = {"name": name, "id": name, "n": i, "caption": captions.get(name, ""),
               "title": _figure_title(name), "svg": "", "src": ""}
        if path.suffix == ".svg":
            text = path.read_text(encoding="utf-8")
            fig["svg"] = re.sub(r"^\s*<\?xml[^>]*\?>\s*(<!DOCTYPE[^>]*>\s*)?", "", text)
        else:
            fig["src"] = "data:image/png;base64," + base64.b64encode(path.read_bytes()).decode("ascii")
        figures.append(fig)
    return figures


def _figure_title(name: str) -> str:
    m = re.match(r"fig(\d+)_(.*)\.\w+$", name)
    if not m:
        return name
    return f"Fig. {int(m.group(1))}: " + m.group(2).replace("_", " ")


#: Runs whose voltages and errors the page plots interactively, the first one found in the directory.
_CHART_RUNS = ("digital_tustin_long", "digital_tustin")

#: At most this many points per curve in the interactive chart (the page stays small).
_CHART_MAX_POINTS = 4000

#: A time within this fraction of the sampling period before a sampling instant k Ts is that instant
#: (the integrator's round-off of k Ts); a time farther before belongs to the sample before.
_SAMPLE_TOL = 1e-9


def _chart_data(summary: dict, directory: Path) -> dict | None:
    """Voltages and errors of the Tustin run at its sampling instants, from its CSV, for the zoomable chart.

    With the run's sampling period ``Ts_s`` the chart takes, for each sampling instant ``k Ts`` up to
    the last time, the first row at or after it (within :data:`_SAMPLE_TOL` ``Ts``): the held voltage is
    constant over a sample, so one point per sample shows every step. Without one, every row. Of
    ``m`` such points it keeps every ``s``-th from the first, ``s = ceil(m / 4000)``: at most
    :data:`_CHART_MAX_POINTS` (4000) per curve, all of them up to that. ``None`` where the directory
    has no such run or its CSV cannot be plotted.
    """
    import csv

    runs = summary.get("runs") or {}
    for name in _CHART_RUNS:
        path = directory / f"timeseries_{name}.csv"
        if name in runs and path.is_file():
            break
    else:
        return None
    try:
        with open(path, newline="", encoding="utf-8") as fh:
            reader = csv.reader(fh)
            header = next(reader)
            rows = np.array([[float(x) for x in row] for row in reader if row], dtype=float)
    except (OSError, ValueError, StopIteration, UnicodeDecodeError):
        return None
    v_cols = [i for i, h in enumerate(header) if re.fullmatch(r"V\d+_V", h)]
    e_cols = [i for i, h in enumerate(header) if re.fullmatch(r"error\d+_rad", h)]
    if rows.ndim != 2 or rows.shape[0] < 2 or not v_cols or header[0] != "t_s":
        return None
    t = rows[:, 0]
    ts = runs[name].get("Ts_s")
    if ts:   # the last sampling instant at or before each time; the first row of each sample
        sample = np.floor(t / ts + _SAMPLE_TOL)
        idx = np.flatnonzero(np.diff(sample, prepend=-np.inf) > 0)
    else:
        idx = np.arange(len(t))
    idx = idx[:: int(np.ceil(idx.size / _CHART_MAX_POINTS))]   # the smallest stride within the limit

    def col(i):
        return [float(f"{x:.4g}") for x in rows[idx, i]]

    return {"run": name, "Ts_s": ts, "t": [float(f"{x:.6g}") for x in t[idx]],
            "panels": [{"label": "motor voltage V (V)", "step": bool(ts), "series": [col(i) for i in v_cols]},
                       {"label": "tracking error q_d - q (rad)", "step": False, "series": [col(i) for i in e_cols]}]}

