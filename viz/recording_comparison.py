"""Several finished runs in one Rerun recording (``auv-mj compare``): :func:`write_comparison`
logs each run under ``/<vehicle>/`` in its own colour, sharing the plots, and a table of their
metrics at ``/comparison/metrics``."""

from __future__ import annotations

from collections.abc import Iterator, Mapping, Sequence
from pathlib import Path

import numpy as np
import rerun as rr
from auv_mj.viz.recording_layout import (
    APPLICATION_ID,
    PALETTE,
    PATHS,
    Bounds,
    blueprint,
    entity_name,
    top_view,
)  # fmt: skip
from auv_mj.viz.recording_writer import RunRecorder, flush_within, format_value

from auv_mj.signals import Panel, Schema
from auv_mj.textio import flatten

COMPARISON_BLOCK = 10_000  # samples per send_columns call when writing a comparison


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
        cells = [format_value(m[key]) if key in m else "" for m in flat]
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
        name = base = entity_name(label)
        k = 2
        while name in names or name == "comparison":
            name, k = f"{base}_{k}", k + 1
        names.append(name)

    bounds = Bounds()
    for samples, _ in runs:
        for _, kx, ky, _, _ in PATHS:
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
        blueprint(
            [f"/{n}" for n in names],
            panels=list(panels.values()),
            eye=top_view(bounds.box()),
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
    flush_within(rec)
    rec.disconnect()
