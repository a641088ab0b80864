"""What a run's Rerun recording holds and how the viewer lays it out: the application id and
timeline, the palette, where each sample key is plotted (:data:`SIGNALS`), the world paths,
entity names, the blueprint after the paper's Figures 3-6 and the top-down eye.

The writer (:mod:`auv_mj.viz.recording_writer`), the comparison
(:mod:`auv_mj.viz.recording_comparison`) and the reader (:mod:`auv_mj.viz.recording_reader`)
share these; :mod:`auv_mj.viz.recording` documents the entity layout.
"""

from __future__ import annotations

import re
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import rerun.blueprint as rrb

from auv_mj.signals import Panel, Schema

APPLICATION_ID = "auv_mj"
TIMELINE = "sim_time"
PATH_SAMPLES_PER_ROW = 4  # samples per strip row of a growing path
# Rows per LineStrips3D send. `rerun rrd verify` (0.41) spends time proportional to
# rows x points of a LineStrips3D chunk on each chunk (10k two-point rows: 3.5 s; the same
# as 40 chunks of 250 rows: 0.1 s), so path chunks are kept small.
PATH_ROWS_PER_CHUNK = 128

Rgb = tuple[int, int, int]

# Matplotlib's tab10, so the recordings match the project's matplotlib figures.
PALETTE: tuple[Rgb, ...] = (
    (31, 119, 180),
    (255, 127, 14),
    (44, 160, 44),
    (214, 39, 40),
    (148, 103, 189),
    (140, 86, 75),
    (227, 119, 194),
    (127, 127, 127),
    (188, 189, 34),
    (23, 190, 207),
)
_BLUE, _ORANGE, _GREEN, RED, _PURPLE, _BROWN, _PINK, GREY, _OLIVE, _CYAN = PALETTE
DARK = (60, 60, 60)
HULL_YELLOW = (240, 200, 40)  # the REMUS 100's hull colour, for a single run

PATH_RADIUS = 0.06  # m, line radius of the growing paths
DESIRED_PATH_RADIUS = 0.03  # m, the static whole desired path
REFERENCE_LIFT = 0.05  # m, height of the reference-point path above the plane
CURRENT_ARROW_SECONDS = 10.0  # arrow length per current speed (m per m/s): 0.2 m/s -> 2 m
CURRENT_GRID = 16  # arrows per side of a current field
CURRENT_COLOR = (23, 190, 207)  # tab:cyan, as in the figures


@dataclass(frozen=True)
class SignalStyle:
    """Where and how one sample key is plotted."""

    group: str  # entity path under plots/, also the view it belongs to
    name: str  # legend name
    unit: str
    color: Rgb  # colour in a single run
    shade: int = 0  # tint in a comparison: 0 vehicle colour, 1 lighter, 2 darker


def signal_table(schema: Schema) -> dict[str, SignalStyle]:
    """Where each sample key of ``schema`` is plotted: its panel (the entity group under
    ``plots/``), legend, unit and colour (the k-th curve of a panel gets the k-th palette
    colour and shade; a true value, style ``truth``, is dark)."""
    table: dict[str, SignalStyle] = {}
    count: dict[str, int] = {}
    for sig in schema.signals:
        if sig.name == "t":
            continue
        if sig.style == "truth":
            color, shade = DARK, 2
        else:  # counted per panel group (errors/position and errors/heading: one group)
            group = sig.panel.split("/")[0]
            k = count.get(group, 0)
            count[group] = k + 1
            color, shade = PALETTE[k % len(PALETTE)], k % 3
        table[sig.name] = SignalStyle(sig.panel, sig.label, sig.unit, color, shade)
    return table


SIGNALS: dict[str, SignalStyle] = signal_table(Schema.of())
"""The loop's signals (:data:`auv_mj.signals.LOOP_SIGNALS`); a run adds its controller's."""

# (entity under world/, x key, y key, colour in a single run, comparison shade)
PATHS: tuple[tuple[str, str, str, Rgb, int], ...] = (
    ("desired", "x_d", "y_d", DARK, 2),
    ("actual", "x", "y", _BLUE, 0),
    ("reference", "x_r", "y_r", _ORANGE, 1),
)

TEXTS = ("info", "status", "scenario", "metrics")


def entity_name(text: str) -> str:
    """A lower-case entity path part of [a-z0-9_] made from a label ("Case 1 (CT)" -> case_1_ct)."""
    name = re.sub(r"[^a-z0-9_]+", "_", text.lower()).strip("_")
    return name or "vehicle"


def top_view(bounds: np.ndarray | None) -> rrb.EyeControls3D | None:
    """An orbit eye looking (almost) straight down on the xy box ``bounds`` = [[x0, y0], [x1, y1]].

    The eye is offset a little toward -y so that "up" (+z) is well defined and +y points up
    the screen, like the paper's Figure 3.
    """
    if bounds is None or not np.all(np.isfinite(bounds)):
        return None
    centre = bounds.mean(axis=0)
    extent = float(np.max(bounds[1] - bounds[0]))
    height = 0.9 * extent + 5.0  # m; fits the box in a ~60 degree field of view
    return rrb.EyeControls3D(
        kind=rrb.Eye3DKind.Orbital,
        position=[float(centre[0]), float(centre[1]) - 0.02 * height, height],
        look_target=[float(centre[0]), float(centre[1]), 0.0],
        eye_up=[0.0, 0.0, 1.0],
    )


def _rows(panels: Sequence[Panel]) -> list[list[Panel]]:
    """Panels side by side in rows: those sharing a figure, or a key prefix before '/'
    (``errors/position`` beside ``errors/heading``), form one row, in first-seen order."""
    rows: dict[str, list[Panel]] = {}
    for p in panels:
        rows.setdefault(p.figure or p.key.split("/")[0], []).append(p)
    return list(rows.values())


def blueprint(
    prefixes: Sequence[str],
    *,
    panels: Sequence[Panel],
    eye: rrb.EyeControls3D | None = None,
    comparison: bool = False,
) -> rrb.Blueprint:
    """The layout of Figures 3-6 for the runs under ``prefixes`` ("" for a single run): the
    3D scene beside the ``main`` panels, the ``details`` panels in a grid of their own."""

    def series(name: str, group: str) -> rrb.TimeSeriesView:
        # the whole history up to the cursor (the default is a window around it), legend in
        # the corner where the curves of a converging run are least likely to be
        return rrb.TimeSeriesView(
            name=name,
            origin="/",
            contents=[f"{p}/plots/{group}/**" for p in prefixes],
            time_ranges=history,
            axis_x=rrb.TimeAxis(view_range=whole),
            plot_legend=rrb.PlotLegend(rrb.Corner2D.RightTop),
        )

    whole = rrb.TimeRange(
        start=rrb.TimeRangeBoundary.infinite(), end=rrb.TimeRangeBoundary.cursor_relative()
    )
    history = rrb.VisibleTimeRange(TIMELINE, range=whole)
    scene = rrb.Spatial3DView(
        name="Trajectory, top view (Fig. 3)",
        origin="/",
        contents=[f"{p}/world/**" for p in prefixes],
        line_grid=True,
        eye_controls=eye,
        # segments of the paths up to the cursor; transforms are always latest-at (#723)
        time_ranges=history,
    )
    rows: list[rrb.Container | rrb.View] = []
    for row in _rows([p for p in panels if p.tab == "main"]):
        views = [series(p.title, p.key) for p in row]
        rows.append(views[0] if len(views) == 1 else rrb.Horizontal(*views))
    run_tab = rrb.Horizontal(scene, rrb.Vertical(*rows), column_shares=[3, 2], name="Run")
    details = [series(p.title, p.key) for p in panels if p.tab == "details"]
    details_tab = rrb.Grid(*details, series("Other signals", "other"), name="Details")
    docs: list[rrb.View] = []
    if comparison:
        docs.append(rrb.TextDocumentView(name="Comparison", origin="/comparison/metrics"))
    for p in prefixes:
        for doc in TEXTS:
            title = f"{p.strip('/')} {doc}".strip()
            docs.append(rrb.TextDocumentView(name=title, origin=f"{p}/text/{doc}"))
    text_tab = rrb.Grid(*docs, grid_columns=4 if not comparison else len(TEXTS), name="Text")
    return rrb.Blueprint(
        rrb.Tabs(run_tab, details_tab, text_tab, active_tab=0),
        rrb.BlueprintPanel(state="collapsed"),
        rrb.SelectionPanel(state="collapsed"),
        # opens at the latest data (the whole run, for a finished file), panel kept small
        rrb.TimePanel(state="collapsed", timeline=TIMELINE, play_state="following"),
    )


class Bounds:
    """Running xy bounding box of the logged paths, m."""

    def __init__(self) -> None:
        self.lo = np.full(2, np.inf)
        self.hi = np.full(2, -np.inf)

    def add(self, x: np.ndarray, y: np.ndarray) -> None:
        ok = np.isfinite(x) & np.isfinite(y)
        if np.any(ok):
            self.lo = np.minimum(self.lo, [x[ok].min(), y[ok].min()])
            self.hi = np.maximum(self.hi, [x[ok].max(), y[ok].max()])

    def box(self) -> np.ndarray | None:
        return np.vstack([self.lo, self.hi]) if np.all(np.isfinite(self.lo)) else None
