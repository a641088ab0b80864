"""Headless Rerun recordings (``.rrd``) of simulation runs, and their read-back summary.

A run streams blocks of samples (``Mapping[str, np.ndarray]`` of equal-length 1-D float
arrays, SI units and radians) to a :class:`RunRecorder`, which appends them to a Rerun
recording file with ``send_columns`` (one call per signal per block, never one per sample)
and flushes after every block, so a run that dies midway leaves a readable file holding every
block logged so far. :func:`write_comparison` puts several finished runs in one recording,
one vehicle each in its own colour, sharing the plots. :func:`summarize` reads a file back
(``rerun.chunk.RrdReader``) for ``auv-mj replay`` when there is no display.

Nothing here spawns a viewer or opens a socket: the stream's only sink is the file
(``RecordingStream.save``). Open a recording with ``rerun FILE.rrd``.

Entity layout (single run; a comparison puts each run under ``/<vehicle>/``), all temporal
data on the ``sim_time`` timeline (a duration, s):

- ``world``: view coordinates (right-handed, z up; the paper's x, y plane, psi about z; a
  6-DOF run's world is NED: x forward (north), y right (east), z down).
- ``world/auv``: the body pose at every sample, ``Transform3D`` (translation (x, y, 0),
  rotation psi about z); ``world/auv/hull``: the hull mesh (static, logged once).
- ``world/desired``, ``world/actual``, ``world/reference``: the paths of (x_d, y_d), (x, y)
  and the reference point (x_r, y_r) of eq. (6). Every ``PATH_SAMPLES_PER_ROW`` samples add
  one row: the strip from the previous row's last point through those samples, at the time
  of its last sample. A path thus grows at (almost) sample resolution, each block costs
  O(its samples), and nothing is ever re-logged. The 3D view's visible time range
  (-inf, cursor] shows every strip up to the time cursor, while transforms stay latest-at
  (rerun-io/rerun#723), so the hull sits at the cursor's pose.
- ``world/desired_path``: the whole desired path as one static strip, logged by ``finish``.
- With an ocean current (not the paper; the run logs ``u_c``, ``v_c``):
  ``world/auv/current``, an arrow at the vehicle along the water's velocity at every sample
  (body frame, under the hull's transform; :data:`CURRENT_ARROW_SECONDS` m per m/s), and for
  a spatial current (``info["current"]["spatial"]``) ``world/current_field``, static arrows
  on a grid over the run's paths, logged by ``finish``.
- ``plots/...``: one ``Scalars`` entity per sample key (styled by a static ``SeriesLines``):
  ``errors/position`` (eta_e1, eta_e2, and l for CT), ``errors/heading`` (psi_e),
  ``inputs/surge`` and ``inputs/yaw`` (tau_u, tau_r with the constant series +-tau_max),
  ``observer/x`` and ``observer/y`` (the true Delta of eq. (13) beside the DO estimate),
  ``velocities`` (u, v, r), ``disturbances`` (tau_d1..3 of eq. (40)), ``controller``
  (tau_cu, tau_cr or s1, s2), ``pose/x``, ``pose/y``, ``pose/heading``, ``other/<key>``.
- ``text/info``, ``text/scenario``, ``text/metrics``, ``text/status`` (``TextDocument``,
  markdown); the status reads "running" until ``finish`` replaces it.

The blueprint (sent only by the owner of the stream) lays the views out like the paper's
Figures 3-6: the 3D view large on the left; position and heading error, surge force and yaw
moment, the DO estimate (CT), and the body velocities stacked on the right; a "Details" tab
with the disturbances, controller internals and pose; a "Text" tab with the documents.
"""

from __future__ import annotations

import math
import re
import warnings
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.compute as pc
import rerun as rr
import rerun.blueprint as rrb
from rerun.chunk import RrdReader

from auv_mj.hull import ASSET_PATH
from auv_mj.signals import Panel, Schema
from auv_mj.textio import flatten

APPLICATION_ID = "auv_mj"
TIMELINE = "sim_time"
COMPARISON_BLOCK = 10_000  # samples per send_columns call when writing a comparison
PATH_SAMPLES_PER_ROW = 4  # samples per strip row of a growing path
# Rows per LineStrips3D send. `rerun rrd verify` (0.41) spends time proportional to
# rows x points of a LineStrips3D chunk on each chunk (10k two-point rows: 3.5 s; the same
# as 40 chunks of 250 rows: 0.1 s), so path chunks are kept small.
PATH_ROWS_PER_CHUNK = 128
FLUSH_TIMEOUT = 10.0
"""s a flush may take before it counts as failed: Rerun 0.41's flush waits forever once its
file writer has died (e.g. on a full disk); a healthy flush of one block takes milliseconds."""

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
_BLUE, _ORANGE, _GREEN, _RED, _PURPLE, _BROWN, _PINK, _GREY, _OLIVE, _CYAN = PALETTE
_DARK = (60, 60, 60)
_HULL_YELLOW = (240, 200, 40)  # the REMUS 100's hull colour, for a single run

_PATH_RADIUS = 0.06  # m, line radius of the growing paths
_DESIRED_PATH_RADIUS = 0.03  # m, the static whole desired path
_REFERENCE_LIFT = 0.05  # m, height of the reference-point path above the plane
CURRENT_ARROW_SECONDS = 10.0  # arrow length per current speed (m per m/s): 0.2 m/s -> 2 m
CURRENT_GRID = 16  # arrows per side of a current field
_CURRENT_COLOR = (23, 190, 207)  # tab:cyan, as in the figures


@dataclass(frozen=True)
class _Signal:
    """Where and how one sample key is plotted."""

    group: str  # entity path under plots/, also the view it belongs to
    name: str  # legend name
    unit: str
    color: Rgb  # colour in a single run
    shade: int = 0  # tint in a comparison: 0 vehicle colour, 1 lighter, 2 darker


def _signal_table(schema: Schema) -> dict[str, _Signal]:
    """Where each sample key of ``schema`` is plotted: its panel (the entity group under
    ``plots/``), legend, unit and colour (the k-th curve of a panel gets the k-th palette
    colour and shade; a true value, style ``truth``, is dark)."""
    table: dict[str, _Signal] = {}
    count: dict[str, int] = {}
    for sig in schema.signals:
        if sig.name == "t":
            continue
        if sig.style == "truth":
            color, shade = _DARK, 2
        else:  # counted per panel group (errors/position and errors/heading: one group)
            group = sig.panel.split("/")[0]
            k = count.get(group, 0)
            count[group] = k + 1
            color, shade = PALETTE[k % len(PALETTE)], k % 3
        table[sig.name] = _Signal(sig.panel, sig.label, sig.unit, color, shade)
    return table


SIGNALS: dict[str, _Signal] = _signal_table(Schema.of())
"""The loop's signals (:data:`auv_mj.signals.LOOP_SIGNALS`); a run adds its controller's."""

# (entity under world/, x key, y key, colour in a single run, comparison shade)
_PATHS: tuple[tuple[str, str, str, Rgb, int], ...] = (
    ("desired", "x_d", "y_d", _DARK, 2),
    ("actual", "x", "y", _BLUE, 0),
    ("reference", "x_r", "y_r", _ORANGE, 1),
)

_TEXTS = ("info", "status", "scenario", "metrics")


# ----------------------------------------------------------------------------- helpers


_STUCK: list[rr.RecordingStream] = []  # streams whose writer died: kept, never dropped


def _flush(rec: rr.RecordingStream) -> None:
    """Flush ``rec`` within :data:`FLUSH_TIMEOUT`; if its writer is stuck (a full disk), raise.
    Such a stream would wait forever when it is dropped or flushed at interpreter exit, so it
    is kept, Rerun's exit-time flush is dropped, and :func:`writer_stuck` says so."""
    try:
        rec.flush(timeout_sec=FLUSH_TIMEOUT)
    except Exception:
        rr.unregister_shutdown()
        _STUCK.append(rec)
        raise


def writer_stuck() -> bool:
    """True if a recording's file writer died in this process (the program then ends with
    ``os._exit`` once its outputs are final: see :func:`auv_mj.errors.exit_program`)."""
    return bool(_STUCK)


def _rgb(color: object) -> Rgb:
    """An (r, g, b) tuple of ints 0-255 from a sequence of 3 or 4 numbers or '#rrggbb'."""
    if isinstance(color, str):
        text = color.lstrip("#")
        if len(text) != 6:
            raise ValueError(f"colour {color!r} is not #rrggbb")
        return (int(text[0:2], 16), int(text[2:4], 16), int(text[4:6], 16))
    values = [round(float(c)) for c in color]  # type: ignore[attr-defined]
    if len(values) not in (3, 4) or not all(0 <= c <= 255 for c in values):
        raise ValueError(f"colour {color!r} is not 3 or 4 numbers in 0..255")
    return (values[0], values[1], values[2])


def _shade(color: Rgb, shade: int) -> Rgb:
    """The vehicle colour (0), lighter (1) or darker (2), for several series of one vehicle."""
    if shade == 1:
        return tuple(round(c + 0.45 * (255 - c)) for c in color)  # type: ignore[return-value]
    if shade == 2:
        return tuple(round(0.6 * c) for c in color)  # type: ignore[return-value]
    return color


def _entity_name(text: str) -> str:
    """A lower-case entity path part of [a-z0-9_] made from a label ("Case 1 (CT)" -> case_1_ct)."""
    name = re.sub(r"[^a-z0-9_]+", "_", text.lower()).strip("_")
    return name or "vehicle"


def _sim_time(t: np.ndarray) -> rr.TimeColumn:
    """The ``sim_time`` column for times ``t`` in s, rounded to the nearest ns.

    Rerun itself converts float seconds with ``(t * 1e9).astype(timedelta64[ns])``, which
    truncates (0.07 s can become 69 999 999 ns); rounding here makes read-back exact.
    """
    ns = np.rint(np.asarray(t, dtype=np.float64) * 1e9).astype(np.int64)
    return rr.TimeColumn(TIMELINE, duration=ns.astype("timedelta64[ns]"))


def _format_value(value: object) -> str:
    if isinstance(value, bool | np.bool_):
        return str(bool(value))
    if isinstance(value, int | np.integer):
        return str(int(value))
    if isinstance(value, float | np.floating):
        return f"{float(value):.6g}"
    if isinstance(value, np.ndarray):
        return np.array2string(value, precision=6)
    return str(value)


def _markdown_table(title: str, rows: Mapping[str, object]) -> str:
    flat = flatten(rows)
    if not flat:
        return f"# {title}\n\n(none)\n"
    lines = [f"# {title}", "", "| key | value |", "|---|---|"]
    lines += [f"| {k} | {_format_value(v).replace('|', '/')} |" for k, v in flat.items()]
    return "\n".join(lines) + "\n"


def _property_values(rows: Mapping[str, object]) -> rr.AnyValues:
    """Scalars and strings of ``rows`` (flattened) as recording-property values."""
    values: dict[str, object] = {}
    for key, value in flatten(rows).items():
        name = re.sub(r"[^A-Za-z0-9_]+", "_", key)
        if value is None:  # "not available" (e.g. never settled): in the text table only
            continue
        if isinstance(value, bool | np.bool_):
            values[name] = bool(value)
        elif isinstance(value, int | float | np.integer | np.floating):
            values[name] = float(value)
        else:
            values[name] = _format_value(value)
    return rr.AnyValues(**values)


def read_obj(path: Path) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(vertices, triangles, vertex normals) of a triangle-mesh OBJ (``v`` and ``f`` lines,
    1-based indices, optional ``/`` texture and normal indices ignored). Plain numpy: loading
    trimesh (and the SciPy it imports) costs 0.7 s of every ``auv-mj run``; a test holds the
    result equal to ``trimesh.load``. Normals: each face's area-weighted normal summed at its
    vertices, normalised (smooth shading of the viewer only)."""
    vertices: list[list[float]] = []
    faces: list[list[int]] = []
    for line in path.read_text().splitlines():
        fields = line.split()
        if not fields:
            continue
        if fields[0] == "v":
            vertices.append([float(x) for x in fields[1:4]])
        elif fields[0] == "f":
            corners = [int(f.split("/")[0]) for f in fields[1:]]
            faces += [[corners[0], corners[i], corners[i + 1]] for i in range(1, len(corners) - 1)]
    v = np.asarray(vertices, dtype=np.float64).reshape(-1, 3)
    f = np.asarray(faces, dtype=np.int64).reshape(-1, 3)
    f = np.where(f < 0, f + len(v), f - 1)  # OBJ: 1-based, negative counts from the end
    if len(f) and (f.min() < 0 or f.max() >= len(v)):
        raise ValueError(f"{path}: a face refers to a vertex that is not there")
    face_normals = np.cross(v[f[:, 1]] - v[f[:, 0]], v[f[:, 2]] - v[f[:, 0]])
    normals = np.zeros_like(v)
    for corner in range(3):
        np.add.at(normals, f[:, corner], face_normals)
    length = np.linalg.norm(normals, axis=1, keepdims=True)
    return v, f, normals / np.where(length > 0, length, 1.0)


def _hull_mesh(path: Path, color: Rgb) -> rr.Mesh3D:
    """The hull OBJ of the MJCF (m, body frame, x forward) as a Mesh3D."""
    vertices, faces, normals = read_obj(path)
    return rr.Mesh3D(
        vertex_positions=vertices.astype(np.float32),
        triangle_indices=faces.astype(np.uint32),
        vertex_normals=normals.astype(np.float32),
        albedo_factor=color,
    )


def _validate(block: Mapping[str, np.ndarray]) -> dict[str, np.ndarray]:
    """The block as float64 1-D arrays of one length; raises ValueError otherwise."""
    if "t" not in block:
        raise ValueError("a block needs the key 't' (simulation time, s)")
    arrays = {str(k): np.asarray(v, dtype=np.float64) for k, v in block.items()}
    n = arrays["t"].shape
    for key, arr in arrays.items():
        if arr.ndim != 1:
            raise ValueError(f"block[{key!r}] has shape {arr.shape}; expected 1-D")
        if arr.shape != n:
            raise ValueError(f"block[{key!r}] has {arr.shape[0]} samples, 't' has {n[0]}")
    return arrays


def _top_view(bounds: np.ndarray | None) -> rrb.EyeControls3D | None:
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


def _blueprint(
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
        for doc in _TEXTS:
            title = f"{p.strip('/')} {doc}".strip()
            docs.append(rrb.TextDocumentView(name=title, origin=f"{p}/text/{doc}"))
    text_tab = rrb.Grid(*docs, grid_columns=4 if not comparison else len(_TEXTS), name="Text")
    return rrb.Blueprint(
        rrb.Tabs(run_tab, details_tab, text_tab, active_tab=0),
        rrb.BlueprintPanel(state="collapsed"),
        rrb.SelectionPanel(state="collapsed"),
        # opens at the latest data (the whole run, for a finished file), panel kept small
        rrb.TimePanel(state="collapsed", timeline=TIMELINE, play_state="following"),
    )


class _Bounds:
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


# ----------------------------------------------------------------------------- recorder


class RunRecorder:
    """Records one run to a Rerun ``.rrd`` file, block by block, without any viewer.

    Args:
        path: the ``.rrd`` file to write (parents are created). Ignored with ``recording``.
        info: run description: ``label`` (str), ``controller`` ("ct"/"smc"), ``tau_u_max``
            (N) and ``tau_r_max`` (N m) drawn as +-limits, ``l`` (m, CT: drawn on the
            position-error plot, the offset eta_e1 settles at); optionally ``scenario``
            (TOML text, as for ``set_scenario``); other entries are shown in the info text.
        vehicle: entity path prefix (``/<vehicle>``, sanitised to [a-z0-9_]) used when the
            stream is shared; ignored otherwise.
        color: the vehicle's colour (hull, actual path, and every plotted series as shades
            of it), (r, g, b) 0-255 or "#rrggbb"; default: yellow hull, per-signal colours.
        recording: a ``rr.RecordingStream`` owned by the caller (comparisons): nothing is
            opened, no blueprint sent, and ``finish`` does not close it.

    Use as a context manager to have ``finish`` called on exit (status "error: ..." when
    the body raised). A recorder never finished leaves status "running" in the file.
    """

    def __init__(
        self,
        path: Path,
        info: Mapping[str, object],
        *,
        vehicle: str = "vehicle",
        color: object = None,
        recording: rr.RecordingStream | None = None,
        recording_id: str | None = None,
    ) -> None:
        self._info = dict(info)
        scenario = self._info.pop("scenario", None)
        schema = self._info.pop("schema", None)
        self._schema: Schema = schema if isinstance(schema, Schema) else Schema.of()
        self._signals = _signal_table(self._schema)
        self._ned = self._schema.signal("z") is not None
        """A 6-DOF run (it logs the depth z): the world is NED (z down), the pose 3-D."""
        current = self._info.pop("current", None)
        self._current = current if isinstance(current, Mapping) else None
        if self._current is not None:
            self._info["current"] = str(self._current.get("label", "on"))
        hull = self._info.pop("hull_mesh", ASSET_PATH)
        self._hull = None if hull is None else Path(str(hull))
        self._label = str(self._info.get("label", vehicle))
        self._color: Rgb | None = None if color is None else _rgb(color)
        self._owner = recording is None
        self._finished = False
        self._styled: set[str] = set()
        self._last_point: dict[str, np.ndarray] = {}
        self._desired: list[np.ndarray] = []
        self._bounds = _Bounds()
        self.samples = 0
        """Number of samples logged so far."""

        if recording is None:
            self.path: Path | None = Path(path)
            self.path.parent.mkdir(parents=True, exist_ok=True)
            # the same recording id and no wall-clock start time for the same run (the
            # recording is a function of the scenario; docs/performance.md, determinism)
            self._rec = rr.RecordingStream(
                APPLICATION_ID, recording_id=recording_id, send_properties=recording_id is None
            )
            self._rec.save(self.path)  # the only sink: no viewer, no network
            self._rec.send_recording_name(self._label)
            self._prefix = ""
            self._rec.send_blueprint(
                _blueprint([""], panels=self._schema.panels),
                make_active=True,
                make_default=True,
            )
            self._rec.send_property("info", _property_values(self._info))
        else:
            self.path = None
            self._rec = recording
            self._prefix = f"/{_entity_name(vehicle)}"
            self._rec.send_property(f"{self._prefix[1:]}_info", _property_values(self._info))
        self._log_static()
        if isinstance(scenario, str):
            self.set_scenario(scenario)
        self._flush()

    def _flush(self) -> None:
        _flush(self._rec)

    # -- entity paths and styles

    def _path(self, relative: str) -> str:
        return f"{self._prefix}/{relative}"

    def _series_name(self, name: str) -> str:
        return name if self._owner else f"{self._label}: {name}"

    def _series_color(self, default: Rgb, shade: int) -> Rgb:
        return default if self._color is None else _shade(self._color, shade)

    def _style_series(self, entity: str, name: str, color: Rgb, width: float = 1.5) -> None:
        if entity not in self._styled:
            self._rec.log(
                entity,
                rr.SeriesLines(colors=[color], names=[self._series_name(name)], widths=[width]),
                static=True,
            )
            self._styled.add(entity)

    def _signal_entity(self, key: str) -> str:
        """The plots/ entity of sample key ``key``, styled (static SeriesLines) on first use."""
        signal = self._signals.get(key)
        if signal is None:
            signal = _Signal("other", key, "", PALETTE[len(self._styled) % len(PALETTE)])
            entity = self._path(f"plots/other/{_entity_name(key)}")
        else:
            entity = self._path(f"plots/{signal.group}/{key}")
        label = f"{signal.name} [{signal.unit}]" if signal.unit else signal.name
        self._style_series(entity, label, self._series_color(signal.color, signal.shade))
        return entity

    def _constant_lines(self) -> list[tuple[str, float]]:
        """(entity, value) of the constant series: +-tau_max, and l for CT."""
        lines: list[tuple[str, float]] = []
        for key, group in (("tau_u", "inputs/surge"), ("tau_r", "inputs/yaw")):
            limit = self._info.get(f"{key}_max")
            if limit is not None:
                lines.append((self._path(f"plots/{group}/{key}_max"), float(limit)))
                lines.append((self._path(f"plots/{group}/{key}_min"), -float(limit)))
        if self._info.get("l") is not None:  # the reference-point offset of eq. (6)
            lines.append((self._path("plots/errors/position/l"), float(self._info["l"])))
        return lines

    def _log_static(self) -> None:
        rec = self._rec
        coords = rr.ViewCoordinates
        view = coords.FRD if self._ned else coords.RIGHT_HAND_Z_UP  # NED: x fwd, y right, z down
        rec.log(self._path("world"), view, static=True)
        hull_color = _HULL_YELLOW if self._color is None else self._color
        if self._hull is not None:  # a vehicle without a mesh is shown by its marker alone
            rec.log(self._path("world/auv/hull"), _hull_mesh(self._hull, hull_color), static=True)
        # the 1.3 m hull is sub-pixel on a 300 m path: a marker of fixed screen size shows it
        if self._current is not None:
            rec.log(
                self._path("world/auv/current"),
                rr.Arrows3D.from_fields(colors=[_CURRENT_COLOR], radii=[0.06]),
                static=True,
            )
        rec.log(
            self._path("world/auv/marker"),
            rr.Points3D([[0.0, 0.0, 0.0]], radii=rr.Radius.ui_points(7.0), colors=[hull_color]),
            static=True,
        )
        for name, _, _, default, shade in _PATHS:
            color = _DARK if name == "desired" else self._series_color(default, shade)
            rec.log(
                self._path(f"world/{name}"),
                rr.LineStrips3D.from_fields(colors=[color], radii=[_PATH_RADIUS]),
                static=True,
            )
        for entity, value in self._constant_lines():
            if entity.endswith("/l"):
                name, color = f"l = {value:g} m (eq. 6)", _GREY
            else:
                sign = "+" if value >= 0 else "-"
                name, color = f"{sign}{entity.rsplit('/', 1)[-1][:-4]},max", _RED
            self._style_series(entity, name, color, width=1.0)
        info_text = _markdown_table(f"Run: {self._label}", self._info)
        rec.log(
            self._path("text/info"),
            rr.TextDocument(info_text, media_type="text/markdown"),
            static=True,
        )
        self._log_status("running")

    def _log_status(self, status: str) -> None:
        text = f"# Status\n\n**{status}**\n\n{self.samples} samples logged.\n"
        self._rec.log(
            self._path("text/status"),
            rr.TextDocument(text, media_type="text/markdown"),
            static=True,
        )

    # -- public API

    def set_scenario(self, toml_text: str) -> None:
        """Log the resolved scenario (TOML text) as a markdown TextDocument, static."""
        text = f"# Scenario: {self._label}\n\n```toml\n{toml_text.rstrip()}\n```\n"
        self._rec.log(
            self._path("text/scenario"),
            rr.TextDocument(text, media_type="text/markdown"),
            static=True,
        )
        self._flush()

    def log_block(self, block: Mapping[str, np.ndarray]) -> None:
        """Append a block of samples (``t`` in s, SI units, rad) and flush it to the file.

        Every key becomes one ``Scalars`` column (keys absent from the block are not logged);
        (x, y, psi) the hull pose; (x_d, y_d), (x, y), (x_r, y_r) the growing paths.
        Raises ValueError for ragged or non-1-D arrays, RuntimeError after ``finish``.
        """
        if self._finished:
            raise RuntimeError("log_block after finish")
        cols = _validate(block)
        t = cols["t"]
        n = t.shape[0]
        if n == 0:
            return
        rec = self._rec
        times = [_sim_time(t)]
        for key, values in cols.items():
            if key != "t":
                rec.send_columns(
                    self._signal_entity(key),
                    indexes=times,
                    columns=rr.Scalars.columns(scalars=values),
                )
        ends = [_sim_time(t[[0, -1]])]
        for entity, value in self._constant_lines():
            rec.send_columns(entity, indexes=ends, columns=rr.Scalars.columns(scalars=[value] * 2))
        if "x" in cols and "y" in cols:
            self._log_pose(times, cols)
        if "u_c" in cols and "v_c" in cols:  # the water's velocity at the vehicle, body frame
            k = CURRENT_ARROW_SECONDS
            vectors = np.column_stack([k * cols["u_c"], k * cols["v_c"], np.zeros(n)])
            self._rec.send_columns(
                self._path("world/auv/current"),
                indexes=times,
                columns=rr.Arrows3D.columns(vectors=vectors),
            )
        for name, kx, ky, _, _ in _PATHS:
            if kx in cols and ky in cols:
                self._log_path(name, t, cols[kx], cols[ky], self._depth(name, cols))
        if "x_d" in cols and "y_d" in cols:
            depth = self._depth("desired", cols)
            self._desired.append(
                np.column_stack([cols["x_d"], cols["y_d"], np.zeros(n) if depth is None else depth])
            )
        self.samples += n
        self._flush()  # a run killed after this call leaves these samples in the file

    def _depth(self, path: str, cols: Mapping[str, np.ndarray]) -> np.ndarray | None:
        """The NED z of path ``path`` in a 6-DOF run (the desired path at z_d), else None."""
        if not self._ned:
            return None
        return cols.get("z_d" if path == "desired" else "z")

    def _log_pose(self, times: list[rr.TimeColumn], cols: Mapping[str, np.ndarray]) -> None:
        x, y = cols["x"], cols["y"]
        zero = np.zeros_like(x)
        z = cols.get("z", zero) if self._ned else zero
        translation = np.column_stack([x, y, z])
        # rotation Rz(psi) Ry(theta) Rx(phi) (planar runs: psi about +z) as (x, y, z, w)
        hp = 0.5 * cols["psi"] if "psi" in cols else zero
        ht = 0.5 * cols["theta"] if self._ned and "theta" in cols else zero
        hr = 0.5 * cols["phi"] if self._ned and "phi" in cols else zero
        cr, sr, cp, sp = np.cos(hr), np.sin(hr), np.cos(ht), np.sin(ht)
        cy, sy = np.cos(hp), np.sin(hp)
        quaternion = np.column_stack([
            sr * cp * cy - cr * sp * sy,
            cr * sp * cy + sr * cp * sy,
            cr * cp * sy - sr * sp * cy,
            cr * cp * cy + sr * sp * sy,
        ])  # fmt: skip
        self._rec.send_columns(
            self._path("world/auv"),
            indexes=times,
            columns=rr.Transform3D.columns(translation=translation, quaternion=quaternion),
        )

    def _log_path(
        self, name: str, t: np.ndarray, x: np.ndarray, y: np.ndarray, depth=None
    ) -> None:
        """Grow path ``name``: one row per ``PATH_SAMPLES_PER_ROW`` samples.

        Each row is a strip from the previous row's last point (previous block too) through
        its samples, logged at the time of its last sample; a short last row repeats its final
        point. Sends hold at most ``PATH_ROWS_PER_CHUNK`` rows (see that constant).
        """
        k = PATH_SAMPLES_PER_ROW
        # the reference point path runs 0.35 m from the actual one: lift it 5 cm so the two
        # lines do not fight for the same pixels
        lift = _REFERENCE_LIFT if name == "reference" else 0.0
        z = np.full_like(x, lift) if depth is None else depth - lift  # NED: up is -z
        points = np.column_stack([x, y, z])
        last = self._last_point.get(name)
        if last is None:  # the run's first strip starts at its first sample
            last = points[0]
        self._last_point[name] = points[-1].copy()
        self._bounds.add(x, y)
        n = points.shape[0]
        rows = -(-n // k)
        padded = np.vstack([points, np.repeat(points[-1:], rows * k - n, axis=0)])
        starts = np.vstack([last[None, :], padded[k - 1 : -1 : k]])  # previous row's end
        strips = np.concatenate([starts[:, None, :], padded.reshape(rows, k, 3)], axis=1)
        t_rows = t[np.minimum(np.arange(1, rows + 1) * k, n) - 1]
        for lo in range(0, rows, PATH_ROWS_PER_CHUNK):
            hi = lo + PATH_ROWS_PER_CHUNK
            self._rec.send_columns(
                self._path(f"world/{name}"),
                indexes=[_sim_time(t_rows[lo:hi])],
                columns=rr.LineStrips3D.columns(strips=strips[lo:hi]),
            )

    def finish(self, metrics: Mapping[str, object] | None, status: str = "ok") -> None:
        """Log the metrics and the status, the whole desired path; flush and close.

        Metrics go to ``text/metrics`` (markdown table) and to the recording property
        ``metrics`` (``<vehicle>_metrics`` when shared). Closing writes the file's footer;
        a shared stream is flushed, not closed. Calling it again does nothing.
        """
        if self._finished:
            return
        self._finished = True
        rec = self._rec
        self._log_current_field()
        if self._desired:
            strip = np.vstack(self._desired)
            rec.log(
                self._path("world/desired_path"),
                rr.LineStrips3D([strip], colors=[_GREY], radii=[_DESIRED_PATH_RADIUS]),
                static=True,
            )
        rows = dict(metrics or {})
        rec.log(
            self._path("text/metrics"),
            rr.TextDocument(
                _markdown_table(f"Metrics: {self._label}", rows), media_type="text/markdown"
            ),
            static=True,
        )
        if rows:
            name = "metrics" if self._owner else f"{self._prefix.strip('/')}_metrics"
            rec.send_property(name, _property_values(rows))
        self._log_status(status)
        if self._owner:
            eye = _top_view(self._bounds.box())
            if eye is not None:  # the same layout, now looking down on the whole run
                rec.send_blueprint(
                    _blueprint([""], panels=self._schema.panels, eye=eye),
                    make_active=True,
                    make_default=True,
                )
            self._flush()
            rec.disconnect()  # closes the file and writes its footer
        else:
            self._flush()

    def _log_current_field(self) -> None:
        """A spatial current's arrows on a grid over the paths (static)."""
        cur, box = self._current, self._bounds.box()
        if (
            cur is None
            or not cur.get("spatial")
            or box is None
            or not callable(cur.get("velocity"))
        ):
            return
        (x0, y0), (x1, y1) = box
        pad = 0.05 * max(x1 - x0, y1 - y0, 1.0)
        px, py = np.meshgrid(
            np.linspace(x0 - pad, x1 + pad, CURRENT_GRID),
            np.linspace(y0 - pad, y1 + pad, CURRENT_GRID),
        )
        vx, vy = (np.asarray(a, float).ravel() for a in cur["velocity"](0.0, px, py))
        k = CURRENT_ARROW_SECONDS
        origins = np.column_stack([px.ravel(), py.ravel(), np.zeros(px.size)])
        vectors = np.column_stack([k * vx, k * vy, np.zeros(px.size)])
        color = _CURRENT_COLOR if self._color is None else _shade(self._color, 1)
        self._rec.log(
            self._path("world/current_field"),
            rr.Arrows3D(origins=origins, vectors=vectors, colors=[color], radii=[0.05]),
            static=True,
        )

    def bounds(self) -> np.ndarray | None:
        """[[x_min, y_min], [x_max, y_max]] of the paths logged so far (m), or None."""
        return self._bounds.box()

    def __enter__(self) -> RunRecorder:
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        if exc_type is None:
            self.finish(None)
        else:
            self.finish(None, status=f"error: {exc_type.__name__}: {exc}")


# ----------------------------------------------------------------------------- comparison


def _blocks(samples: Mapping[str, np.ndarray], size: int) -> Iterator[dict[str, np.ndarray]]:
    n = int(np.asarray(samples["t"]).shape[0])
    for start in range(0, n, size):
        yield {k: np.asarray(v)[start : start + size] for k, v in samples.items()}


def _comparison_table(labels: Sequence[str], metrics: Sequence[Mapping]) -> str:
    flat = [flatten(m) for m in metrics]
    keys = list(dict.fromkeys(k for m in flat for k in m))
    lines = ["# Comparison", ""]
    if not keys:
        return "\n".join([*lines, "(no metrics)"]) + "\n"
    lines += ["| metric | " + " | ".join(labels) + " |", "|---" * (len(labels) + 1) + "|"]
    for key in keys:
        cells = [_format_value(m[key]) if key in m else "" for m in flat]
        lines.append(f"| {key} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def write_comparison(
    path: Path,
    runs: Sequence[tuple[Mapping[str, np.ndarray], Mapping[str, object]]],
    metrics: Sequence[Mapping] | None = None,
) -> None:
    """Write finished runs (samples, info) into one recording, one vehicle per run.

    Each run is logged under ``/<vehicle>/`` (its label, sanitised and made unique), in its
    own colour of ``PALETTE``; the plots are shared (one view shows every run's series).
    An ``info["scenario"]`` TOML text becomes that vehicle's scenario document.
    ``metrics`` (one mapping per run) go to each vehicle's text and to ``/comparison/metrics``.
    """
    runs = list(runs)
    if not runs:
        raise ValueError("write_comparison needs at least one run")
    if metrics is not None and len(metrics) != len(runs):
        raise ValueError(f"{len(metrics)} metrics for {len(runs)} runs")
    labels = [str(info.get("label", f"run {i + 1}")) for i, (_, info) in enumerate(runs)]
    names: list[str] = []
    for label in labels:
        name = base = _entity_name(label)
        k = 2
        while name in names or name == "comparison":
            name, k = f"{base}_{k}", k + 1
        names.append(name)

    bounds = _Bounds()
    for samples, _ in runs:
        for _, kx, ky, _, _ in _PATHS:
            if kx in samples and ky in samples:
                bounds.add(np.asarray(samples[kx], float), np.asarray(samples[ky], float))
    panels: dict[str, Panel] = {}  # every run's panels, first-seen order
    for _, info in runs:
        schema = info.get("schema")
        for p in (schema if isinstance(schema, Schema) else Schema.of()).panels:
            panels.setdefault(p.key, p)

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    rec = rr.RecordingStream(APPLICATION_ID)
    rec.save(path)
    rec.send_recording_name("Comparison: " + ", ".join(labels))
    rec.send_blueprint(
        _blueprint(
            [f"/{n}" for n in names],
            panels=list(panels.values()),
            eye=_top_view(bounds.box()),
            comparison=True,
        ),
        make_active=True,
        make_default=True,
    )
    for i, ((samples, info), name) in enumerate(zip(runs, names, strict=True)):
        recorder = RunRecorder(
            path, info, vehicle=name, color=PALETTE[i % len(PALETTE)], recording=rec
        )
        for block in _blocks(samples, COMPARISON_BLOCK):
            recorder.log_block(block)
        recorder.finish(metrics[i] if metrics is not None else None)
    table = _comparison_table(labels, metrics if metrics is not None else [{} for _ in runs])
    rec.log("comparison/metrics", rr.TextDocument(table, media_type="text/markdown"), static=True)
    _flush(rec)
    rec.disconnect()


# ----------------------------------------------------------------------------- read back


def summarize(path: Path) -> dict:
    """What a ``.rrd`` file holds, read with ``rerun.chunk.RrdReader`` (no viewer).

    Returns a dict with ``path``; ``application_id`` and ``recording_id`` (of the first
    recording store); ``recordings`` and ``blueprints`` (store counts); ``footer`` (False
    for a file whose writer was killed before closing it: readable, but ``rerun rrd verify``
    then needs ``--check-footers false``); ``entities``: ``{entity path: {"rows", "static_rows",
    "components"}}`` (temporal rows, static rows, sorted component names); ``time_range``:
    (first, last) ``sim_time`` in s, or None; ``rows``: total temporal rows.
    """
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        reader = RrdReader(path)
    footer = not any("footer" in str(w.message).lower() for w in caught)
    recordings = reader.recordings()
    entities: dict[str, dict] = {}
    t_lo, t_hi = math.inf, -math.inf
    total = 0
    if recordings:
        for chunk in reader.stream(store=recordings[0]).to_chunks():
            entry = entities.setdefault(
                chunk.entity_path, {"rows": 0, "static_rows": 0, "components": set()}
            )
            batch = chunk.to_record_batch()
            for field in batch.schema:
                meta = field.metadata or {}
                if meta.get(b"rerun:kind") == b"data":
                    entry["components"].add(field.name)
            if chunk.is_static:
                entry["static_rows"] += chunk.num_rows
                continue
            entry["rows"] += chunk.num_rows
            total += chunk.num_rows
            if TIMELINE in chunk.timeline_names and chunk.num_rows:
                ns = pc.min_max(batch.column(TIMELINE).cast(pa.int64()))
                t_lo = min(t_lo, ns["min"].as_py() * 1e-9)
                t_hi = max(t_hi, ns["max"].as_py() * 1e-9)
    for entry in entities.values():
        entry["components"] = sorted(entry["components"])
    first = recordings[0] if recordings else None
    return {
        "path": str(path),
        "application_id": first.application_id if first else None,
        "recording_id": first.recording_id if first else None,
        "recordings": len(recordings),
        "blueprints": len(reader.blueprints()),
        "footer": footer,
        "entities": dict(sorted(entities.items())),
        "time_range": (t_lo, t_hi) if t_lo <= t_hi else None,
        "rows": total,
    }
