"""Writing one run's Rerun recording (``.rrd``) headlessly, block by block:
:class:`RunRecorder`.

A run streams blocks of samples (``Mapping[str, np.ndarray]`` of equal-length 1-D float
arrays, SI units and radians) to a :class:`RunRecorder`, which appends them to the file with
``send_columns`` (one call per signal per block, never one per sample) and flushes after every
block, so a run that dies midway leaves a readable file holding every block logged so far.
Nothing here spawns a viewer or opens a socket: the stream's only sink is the file
(``RecordingStream.save``). The entity layout is documented in :mod:`auv_mj.viz.recording`.
"""

from __future__ import annotations

import re
from collections.abc import Mapping
from pathlib import Path

import numpy as np
import rerun as rr
from auv_mj.viz.recording_layout import (
    APPLICATION_ID,
    CURRENT_ARROW_SECONDS,
    CURRENT_COLOR,
    CURRENT_GRID,
    DARK,
    DESIRED_PATH_RADIUS,
    GREY,
    HULL_YELLOW,
    PALETTE,
    PATH_RADIUS,
    PATH_ROWS_PER_CHUNK,
    PATH_SAMPLES_PER_ROW,
    PATHS,
    RED,
    REFERENCE_LIFT,
    TIMELINE,
    Bounds,
    Rgb,
    SignalStyle,
    blueprint,
    entity_name,
    signal_table,
    top_view,
)  # fmt: skip

from auv_mj.hull import ASSET_PATH
from auv_mj.signals import Schema
from auv_mj.textio import flatten

FLUSH_TIMEOUT = 10.0
"""s a flush may take before it counts as failed: Rerun 0.41's flush waits forever once its
file writer has died (e.g. on a full disk); a healthy flush of one block takes milliseconds."""


_STUCK: list[rr.RecordingStream] = []  # streams whose writer died: kept, never dropped


def flush_within(rec: rr.RecordingStream) -> None:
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


def _sim_time(t: np.ndarray) -> rr.TimeColumn:
    """The ``sim_time`` column for times ``t`` in s, rounded to the nearest ns.

    Rerun itself converts float seconds with ``(t * 1e9).astype(timedelta64[ns])``, which
    truncates (0.07 s can become 69 999 999 ns); rounding here makes read-back exact.
    """
    ns = np.rint(np.asarray(t, dtype=np.float64) * 1e9).astype(np.int64)
    return rr.TimeColumn(TIMELINE, duration=ns.astype("timedelta64[ns]"))


def format_value(value: object) -> str:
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
    lines += [f"| {k} | {format_value(v).replace('|', '/')} |" for k, v in flat.items()]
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
            values[name] = format_value(value)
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
        self._signals = signal_table(self._schema)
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
        self._bounds = Bounds()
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
                blueprint([""], panels=self._schema.panels),
                make_active=True,
                make_default=True,
            )
            self._rec.send_property("info", _property_values(self._info))
        else:
            self.path = None
            self._rec = recording
            self._prefix = f"/{entity_name(vehicle)}"
            self._rec.send_property(f"{self._prefix[1:]}_info", _property_values(self._info))
        self._log_static()
        if isinstance(scenario, str):
            self.set_scenario(scenario)
        self._flush()

    def _flush(self) -> None:
        flush_within(self._rec)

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
            signal = SignalStyle("other", key, "", PALETTE[len(self._styled) % len(PALETTE)])
            entity = self._path(f"plots/other/{entity_name(key)}")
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
        hull_color = HULL_YELLOW if self._color is None else self._color
        if self._hull is not None:  # a vehicle without a mesh is shown by its marker alone
            rec.log(self._path("world/auv/hull"), _hull_mesh(self._hull, hull_color), static=True)
        # the 1.3 m hull is sub-pixel on a 300 m path: a marker of fixed screen size shows it
        if self._current is not None:
            rec.log(
                self._path("world/auv/current"),
                rr.Arrows3D.from_fields(colors=[CURRENT_COLOR], radii=[0.06]),
                static=True,
            )
        rec.log(
            self._path("world/auv/marker"),
            rr.Points3D([[0.0, 0.0, 0.0]], radii=rr.Radius.ui_points(7.0), colors=[hull_color]),
            static=True,
        )
        for name, _, _, default, shade in PATHS:
            color = DARK if name == "desired" else self._series_color(default, shade)
            rec.log(
                self._path(f"world/{name}"),
                rr.LineStrips3D.from_fields(colors=[color], radii=[PATH_RADIUS]),
                static=True,
            )
        for entity, value in self._constant_lines():
            if entity.endswith("/l"):
                name, color = f"l = {value:g} m (eq. 6)", GREY
            else:
                sign = "+" if value >= 0 else "-"
                name, color = f"{sign}{entity.rsplit('/', 1)[-1][:-4]},max", RED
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
        for name, kx, ky, _, _ in PATHS:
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

    def _log_path(self, name: str, t: np.ndarray, x: np.ndarray, y: np.ndarray, depth=None) -> None:
        """Grow path ``name``: one row per ``PATH_SAMPLES_PER_ROW`` samples.

        Each row is a strip from the previous row's last point (previous block too) through
        its samples, logged at the time of its last sample; a short last row repeats its final
        point. Sends hold at most ``PATH_ROWS_PER_CHUNK`` rows (see that constant).
        """
        k = PATH_SAMPLES_PER_ROW
        # the reference point path runs 0.35 m from the actual one: lift it 5 cm so the two
        # lines do not fight for the same pixels
        lift = REFERENCE_LIFT if name == "reference" else 0.0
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
                rr.LineStrips3D([strip], colors=[GREY], radii=[DESIRED_PATH_RADIUS]),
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
            eye = top_view(self._bounds.box())
            if eye is not None:  # the same layout, now looking down on the whole run
                rec.send_blueprint(
                    blueprint([""], panels=self._schema.panels, eye=eye),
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
        color = CURRENT_COLOR if self._color is None else _shade(self._color, 1)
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
