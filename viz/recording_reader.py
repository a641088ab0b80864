"""Reading a Rerun recording back without a viewer (``rerun.chunk.RrdReader``): what it holds,
its time span and the run's metrics, for ``auv-mj replay`` on a machine without a display."""

from __future__ import annotations

import math
import warnings
from pathlib import Path

import pyarrow as pa
import pyarrow.compute as pc
from auv_mj.viz.recording_layout import TIMELINE
from rerun.chunk import RrdReader


def summarize(path: Path) -> dict:
    """What a ``.rrd`` file holds, read with ``rerun.chunk.RrdReader`` (no viewer).

    Returns a dict with ``path``; ``application_id`` and ``recording_id`` (of the first
    recording store); ``recordings`` and ``blueprints`` (store counts); ``footer`` (False
    for a file whose writer was killed before closing it: readable, but ``rerun rrd verify``
    then needs ``--check-footers false``); ``entities``: ``{entity path: {"rows", "static_rows",
    "components"}}`` (temporal rows, static rows, sorted component names); ``time_range``:
    (first, last) ``sim_time`` in s, or None; ``rows``: total temporal rows; ``properties``:
    ``{name: {key: value}}``, the recording properties (``info``, ``metrics``, and per vehicle
    ``<vehicle>_info``, ``<vehicle>_metrics`` in a comparison).
    """
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        reader = RrdReader(path)
    footer = not any("footer" in str(w.message).lower() for w in caught)
    recordings = reader.recordings()
    entities: dict[str, dict] = {}
    t_lo, t_hi = math.inf, -math.inf
    total = 0
    properties: dict[str, dict] = {}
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
                if chunk.entity_path.startswith(PROPERTIES) and chunk.num_rows:
                    name = chunk.entity_path.removeprefix(PROPERTIES)
                    properties.setdefault(name, {}).update(_first_values(batch))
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
        "properties": properties,
    }


PROPERTIES = "/__properties/"  # where Rerun keeps a recording's send_property values


def _first_values(batch: pa.RecordBatch) -> dict[str, object]:
    """The first row of each data column of a property chunk, one value per key."""
    values: dict[str, object] = {}
    for field in batch.schema:
        if (field.metadata or {}).get(b"rerun:kind") != b"data":
            continue
        value = batch.column(field.name)[0].as_py()
        values[field.name] = value[0] if isinstance(value, list) and len(value) == 1 else value
    return values


HEADLINE = (
    ("status", "status", "{}"),
    ("eta_e1_mean", "eta_e1 mean, last 100 s", "{:.3f} m"),
    ("eta_e2_mean", "eta_e2 mean, last 100 s", "{:.3f} m"),
    ("abs_psi_e_mean", "|psi_e| mean, last 100 s", "{:.3f} rad"),
    ("eta_e2_settling_time", "eta_e2 < 0.1 m after", "{:.1f} s"),
    ("max_abs_tau_u", "max |tau_u|", "{:.1f} N"),
    ("max_abs_tau_r", "max |tau_r|", "{:.1f} N m"),
)
"""The metrics :func:`describe` prints (recording-property names), when the file has them."""

_ROOTS = ("world", "plots", "text")


def describe(summary: dict) -> str:
    """A few lines from :func:`summarize`'s dict: what the file holds, its time span, what the
    3D scene and the plots show, and the run's headline metrics."""
    span = summary["time_range"]
    lines = [
        f"  recordings {summary['recordings']} ({summary['application_id']}), blueprints "
        f"{summary['blueprints']}, footer {'present' if summary['footer'] else 'missing'}; "
        f"{summary['rows']} temporal rows in {len(summary['entities'])} entities",
        "  sim_time: " + ("no samples" if span is None else f"{span[0]:.2f} to {span[1]:.2f} s"),
    ]
    vehicles, scene, plots = _layout(summary["entities"])
    if vehicles:
        lines.append("  runs: " + ", ".join(vehicles))
    if scene:
        lines.append("  3D scene: " + ", ".join(scene))
    for group, keys in plots.items():
        lines.append(f"  plot {group}: " + ", ".join(keys))
    for name, values in summary.get("properties", {}).items():
        if name.endswith("metrics"):
            shown = [
                f"    {label}: {'n/a' if values.get(key) is None else fmt.format(values[key])}"
                for key, label, fmt in HEADLINE
                if key in values
            ]
            lines += [f"  {name}:", *shown] if shown else [f"  {name}: {len(values)} values"]
    return "\n".join(lines)


def _layout(entities: dict) -> tuple[list[str], list[str], dict[str, list[str]]]:
    """(runs of a comparison, the 3D scene's entities, {plot group: series}) of the entity
    paths, each in first-seen order."""
    vehicles: list[str] = []
    scene: list[str] = []
    plots: dict[str, list[str]] = {}
    for path in entities:
        parts = path.strip("/").split("/")
        if parts[0] not in _ROOTS and len(parts) > 1 and not parts[0].startswith("__"):
            if parts[0] != "comparison" and parts[0] not in vehicles:
                vehicles.append(parts[0])
            parts = parts[1:]
        if parts[0] == "world" and len(parts) > 1 and "/".join(parts[1:]) not in scene:
            scene.append("/".join(parts[1:]))
        elif parts[0] == "plots" and len(parts) > 2:
            keys = plots.setdefault("/".join(parts[1:-1]), [])
            if parts[-1] not in keys:
                keys.append(parts[-1])
    return vehicles, scene, plots
