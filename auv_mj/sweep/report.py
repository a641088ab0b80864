"""What a sweep writes beside its tables: ``summary.md``, ``layout.json`` and the figures.

:func:`summary_markdown` aggregates the rows per group, :func:`figure_layout` describes the
axes for :mod:`auv_mj.viz.sweep_figures`, :func:`write_report` writes both and draws.
"""

from __future__ import annotations

import json
import math
import shutil
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np

from auv_mj.sweep.planning import nominal, override_text
from auv_mj.sweep.spec import KNOWN_METRICS, OUTCOMES, Spec
from auv_mj.textio import fresh_dir, write_atomic


def _fmt(v: float | None) -> str:
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "n/a"
    return f"{v:.4g}"


def _numbers(rows: Sequence[Mapping], key: str) -> np.ndarray:
    vals = [r.get(key) for r in rows]
    return np.array(
        [v for v in vals if isinstance(v, int | float) and not isinstance(v, bool)], dtype=float
    )


def summary_markdown(rows: Sequence[Mapping], spec: Spec) -> str:
    """Per group: parameter groups as one line per parameter value (mean +- std over seeds of
    the figure metrics, outcome counts); seed-only groups as mean / std / quantiles of every
    numeric metric; maps as outcome counts per facet."""
    lines = [f"# Sweep {spec.name}", ""]
    if spec.description:
        lines += [spec.description, ""]
    for group in spec.groups:
        grows = [r for r in rows if r["group"] == group.name]
        params = [a for a in group.axes if not a.spread]
        lines += [f"## {group.name} (base {group.base}, {len(grows)} runs)", ""]
        fixed = ", ".join(f"{k}={override_text(v)}" for k, v in group.fixed)
        if fixed:
            lines += [f"Fixed: {fixed}", ""]
        if not params:
            lines += _mc_table(grows)
            continue
        keys = [a.key for a in params]
        head = [*keys, "runs", *OUTCOMES, *(f"{m} mean +- std" for m in spec.metrics)]
        lines += ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
        combos: dict[tuple, list] = {}
        for r in grows:
            combos.setdefault(tuple(r.get(k) for k in keys), []).append(r)
        for combo, rs in combos.items():
            ok = [r for r in rs if r["status"] == "ok"]
            cells = [override_text(v) if isinstance(v, list) else _fmt(v) for v in combo]
            cells.append(str(len(rs)))
            cells += [str(sum(r["outcome"] == o for r in rs)) for o in OUTCOMES]
            for m in spec.metrics:
                x = _numbers(ok, m)
                cells.append("n/a" if x.size == 0 else f"{_fmt(x.mean())} +- {_fmt(x.std(ddof=0))}")
            lines.append("| " + " | ".join(cells) + " |")
        lines.append("")
    return "\n".join(lines) + "\n"


def _mc_table(rows: Sequence[Mapping]) -> list[str]:
    ok = [r for r in rows if r["status"] == "ok"]
    counts = ", ".join(f"{o} {sum(r['outcome'] == o for r in rows)}" for o in OUTCOMES)
    lines = [f"Outcomes: {counts}.", ""]
    lines += ["| metric | n | mean | std | min | p5 | median | p95 | max |"]
    lines += ["|---|---|---|---|---|---|---|---|---|"]
    for m in KNOWN_METRICS:
        x = _numbers(ok, m)
        if x.size == 0:
            continue
        q = np.quantile(x, [0.05, 0.5, 0.95])
        cells = [m, str(x.size), _fmt(x.mean()), _fmt(x.std(ddof=1) if x.size > 1 else 0.0)]
        cells += [_fmt(x.min()), *map(_fmt, q), _fmt(x.max())]
        lines.append("| " + " | ".join(cells) + " |")
    n_null = sum(r.get("settling_time") is None for r in ok)
    if n_null:
        lines.append(
            f"\n{n_null} ok runs have no settling time (the tracked point, eta_e2 for CT and "
            "eta_e1 for SMC, never below 0.1 m for good)."
        )
    return [*lines, ""]


def figure_layout(spec: Spec) -> dict:
    """What :mod:`viz.sweep_figures` needs to know about the axes (plain data)."""
    return {
        "name": spec.name,
        "metrics": list(spec.metrics),
        "map": spec.map,
        "outcomes": list(OUTCOMES),
        "groups": [
            {
                "name": g.name,
                "axes": [
                    {
                        "key": a.key,
                        "label": a.label or a.key,
                        "scale": a.scale,
                        "kind": a.kind,
                        "spread": a.spread,
                        "nominal": None if a.spread else nominal(g, a),
                    }
                    for a in g.axes
                ],
            }
            for g in spec.groups
        ],
    }


def write_report(rows: Sequence[Mapping], spec: Spec, out: Path, *, figures: bool) -> list[Path]:
    """``out/summary.md``, ``out/layout.json`` and (``figures``, and rows to draw) the
    figures in ``out/figures/``, drawn into ``figures.partial/`` and moved there when all
    are done. Returns the files written."""
    write_atomic(out / "summary.md", summary_markdown(rows, spec))
    layout = figure_layout(spec)
    write_atomic(out / "layout.json", json.dumps(layout, indent=1) + "\n")
    written = [out / "summary.md", out / "layout.json"]
    if figures and rows:
        from auv_mj.runner import publish_dir
        from auv_mj.viz.sweep_figures import sweep_figures

        tmp = fresh_dir(out / "figures.partial")
        if tmp.exists():
            shutil.rmtree(tmp)
        sweep_figures(rows, layout, tmp)
        written += publish_dir(tmp, out / "figures")
    return written
