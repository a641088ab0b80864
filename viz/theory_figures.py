"""Figures and a recording of the theory analysis of one CT run (:mod:`auv_mj.analysis`).

Input: ``series``, equal-length 1-D float arrays keyed by the analysis' signal names (``t``,
``e1_norm``, ``bound_17``, ``rate_u``, ``rate_r``, ``sigma_d_u``, ``sigma_d_r``,
``tau_c_ratio_u``, ``tau_c_ratio_r``, ``tau_e_norm``, ``bound_31``, ``S_norm``,
``bound_35``, ``bound_35_31``; NaN where a quantity does not exist), and ``report``, the
analysis' report (``analysis.json``). Nothing else of the project is read.

:func:`analysis_figures` writes ``analysis_bounds.png`` (the three bounds (17), (31), (35)
against the measured norms, log scale, intervals without a quasi-steady state shaded) and
``analysis_fast.png`` (the fast subsystem's rates against K2 and K3, sigma(tau_d) of (23)
against the limits, |tau_c| / tau_max against the windup threshold). :func:`analysis_recording`
writes every series as a scalar of a Rerun recording (file only, no viewer, no network).
:func:`separation_figure` draws a (mu, K3) sweep's table with the separation ratio.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

import matplotlib
import numpy as np

matplotlib.use("Agg")  # files only, never a display
import matplotlib.pyplot as plt
from auv_mj.viz.figures import DPI, minmax_indices

__all__ = ["analysis_figures", "analysis_recording", "separation_figure"]

WITHOUT_STYLE = {"color": "0.85", "zorder": 0, "linewidth": 0}


def _line(ax, t, y, **kw) -> None:
    y = np.asarray(y, float)
    if not np.isfinite(y).any():
        return
    idx = minmax_indices(np.where(np.isfinite(y), y, np.nan))
    ax.plot(t[idx], y[idx], **kw)


def _shade_without(ax, report: Mapping, label: bool = True) -> None:
    spans = report.get("quasi_steady_23", {}).get("intervals_without", [])
    for i, (a, b) in enumerate(spans):
        ax.axvspan(a, b, label="no $\\tau_d$ (23)" if label and i == 0 else None, **WITHOUT_STYLE)


def _positive(y) -> np.ndarray:
    y = np.asarray(y, float)
    return np.where(y > 0, y, np.nan)


def _title(report: Mapping) -> str:
    return f"{report.get('scenario', '')} ({str(report.get('controller', '')).upper()})"


def analysis_figures(series: Mapping[str, np.ndarray], report: Mapping, outdir: Path) -> list[Path]:
    """Write ``analysis_bounds.png`` (:func:`bounds_figure`) and ``analysis_fast.png``
    (:func:`fast_figure`) into ``outdir`` (created)."""
    outdir = Path(outdir)
    outdir.mkdir(parents=True, exist_ok=True)
    written = []
    for name, draw in (("analysis_bounds.png", bounds_figure), ("analysis_fast.png", fast_figure)):
        fig = draw(series, report)
        path = outdir / name
        fig.savefig(path, dpi=DPI)
        plt.close(fig)
        written.append(path)
    return written


_BOUND_PANELS = (
    ("e1_norm", "bound_17", None, "$\\|e_1\\|$ [m/s$^2$]", "do_bound_17", "(17)"),
    ("tau_e_norm", "bound_31", None, "$\\|\\tau_e\\|$ [N, N m]", "tau_e_bound_31", "(31)"),
    ("S_norm", "bound_35", "bound_35_31", "$\\|S\\|$ [m/s]", "S_bound_35", "(35)"),
)
"""The bounds figure's panels: (measured series, its bound, a second bound or None, y label,
the report's entry, the equation)."""


def bounds_figure(series: Mapping[str, np.ndarray], report: Mapping):
    """The measured ||e1||, ||tau_e||, ||S|| against their bounds (17), (31), (35), each
    panel titled with the bound's status."""
    t = np.asarray(series["t"], float)
    fig, axes = plt.subplots(3, 1, figsize=(8.0, 8.5), sharex=True)
    for ax, (val, bound, extra, ylabel, key, eq) in zip(axes, _BOUND_PANELS, strict=True):
        _shade_without(ax, report, label=ax is axes[0])
        _line(ax, t, _positive(series[val]), color="C0", linewidth=1.0, label="measured")
        _line(ax, t, _positive(series[bound]), color="C3", linewidth=1.2, label=f"bound {eq}")
        if extra:
            _line(ax, t, _positive(series[extra]), color="C1", linewidth=1.0,
                  linestyle="--", label="(35) with (31)")  # fmt: skip
        ax.set_yscale("log")
        ax.set_ylabel(ylabel)
        entry = report.get(key, {})
        status = entry.get("status", "")
        when = entry.get("t")
        text = status.replace("_", " ") + ("" if when is None else f" at t = {when:.2f} s")
        ax.set_title(f"{eq}: {text}", fontsize=10)
        ax.legend(fontsize=8, loc="upper right")
        ax.grid(True, alpha=0.3)
    axes[-1].set_xlabel("t [s]")
    fig.suptitle(f"Bounds of the paper against the run: {_title(report)}")
    fig.tight_layout()
    return fig


def fast_figure(series: Mapping[str, np.ndarray], report: Mapping):
    """Time scales and windup: the fast rates of (22) against K3 and K2, the quasi-steady
    demand of (23) against the limits, and |tau_c| against the windup threshold."""
    t = np.asarray(series["t"], float)
    fig, axes = plt.subplots(3, 1, figsize=(8.0, 8.5), sharex=True)
    _rates_panel(axes[0], t, series, report)
    _demand_panel(axes[1], t, series, report)
    _windup_panel(axes[2], t, series, report)
    fig.suptitle(f"Time scales and windup: {_title(report)}")
    fig.tight_layout()
    return fig


def _rates_panel(ax, t: np.ndarray, series: Mapping[str, np.ndarray], report: Mapping) -> None:
    """(22): the fast subsystem's rates, surge and yaw, with the slow rates K3 and K2."""
    p = report.get("parameters", {})
    _line(ax, t, _positive(series["rate_u"]), color="C0", linewidth=1.0,
          label="surge $\\sigma'_u/(\\mu m_{11}^2)$")  # fmt: skip
    _line(ax, t, _positive(series["rate_r"]), color="C1", linewidth=1.0,
          label="yaw $l^2\\sigma'_r/(\\mu m_{33}^2)$")  # fmt: skip
    for name, style in (("K3", "-"), ("K2", ":")):
        if name in p:
            ax.axhline(p[name], color="k", linestyle=style, linewidth=1.0, label=f"{name} (slow)")
    ax.set_yscale("log")
    ax.set_ylabel("rate [1/s]")
    ax.set_title("(22): fast-subsystem contraction rate against the slow rates", fontsize=10)
    ax.legend(fontsize=8, loc="lower right")
    ax.grid(True, alpha=0.3)


def _demand_panel(ax, t: np.ndarray, series: Mapping[str, np.ndarray], report: Mapping) -> None:
    """(23): sigma(tau_d) over the limits (clipped at 5), shaded where tau_d does not exist."""
    p = report.get("parameters", {})
    _shade_without(ax, report)
    for name, limit, color, label in (("sigma_d_u", "tau_u_max", "C0", "surge"),
                                      ("sigma_d_r", "tau_r_max", "C1", "yaw")):  # fmt: skip
        ratio = np.clip(np.asarray(series[name], float) / p.get(limit, 1.0), -5.0, 5.0)
        _line(ax, t, ratio, color=color, linewidth=1.0, label=f"{label} $\\sigma(\\tau_d)$ / limit")
    for y in (-1.0, 1.0):
        ax.axhline(y, color="k", linestyle="--", linewidth=1.0)
    ax.set_ylim(-5.2, 5.2)
    ax.set_ylabel("demand / limit (clipped at 5)")
    ax.set_title("(23): quasi-steady input, exists only inside the limits", fontsize=10)
    ax.legend(fontsize=8, loc="upper right")
    ax.grid(True, alpha=0.3)


def _windup_panel(ax, t: np.ndarray, series: Mapping[str, np.ndarray], report: Mapping) -> None:
    """|tau_c| over the limits, surge and yaw, with the windup threshold."""
    for name, color, label in (("tau_c_ratio_u", "C0", "surge"), ("tau_c_ratio_r", "C1", "yaw")):
        _line(ax, t, _positive(np.abs(series[name])), color=color, linewidth=1.0,
              label=f"{label} $|\\tau_c|$ / limit")  # fmt: skip
    w = report.get("settings", {}).get("windup")
    if w:
        ax.axhline(w, color="k", linestyle="--", linewidth=1.0, label=f"windup ({w:g})")
    ax.set_yscale("log")
    ax.set_ylabel("$|\\tau_c|$ / limit")
    ax.set_xlabel("t [s]")
    ax.legend(fontsize=8, loc="upper right")
    ax.grid(True, alpha=0.3)


def analysis_recording(
    path: Path, series: Mapping[str, np.ndarray], report: Mapping, block: int = 10_000
) -> None:
    """Every series of the analysis as a scalar entity ``analysis/<name>`` on the
    ``sim_time`` timeline, and the report's summary as a text document, in a Rerun file."""
    import rerun as rr
    from auv_mj.viz.recording import APPLICATION_ID, TIMELINE

    rec = rr.RecordingStream(APPLICATION_ID)
    rec.save(str(path))  # the only sink: no viewer, no network
    rec.send_recording_name(f"analysis: {_title(report)}")
    text = "\n".join(f"- {line}" for line in report.get("summary", []))
    rec.log("analysis/summary", rr.TextDocument(text, media_type="text/markdown"), static=True)
    t = np.asarray(series["t"], float)
    ns = np.rint(t * 1e9).astype(np.int64).astype("timedelta64[ns]")
    for name, values in series.items():
        if name == "t":
            continue
        values = np.asarray(values, float)
        for lo in range(0, t.size, block):
            hi = min(lo + block, t.size)
            rec.send_columns(
                f"analysis/{name}",
                indexes=[rr.TimeColumn(TIMELINE, duration=ns[lo:hi])],
                columns=rr.Scalars.columns(scalars=values[lo:hi]),
            )
    rec.flush()
    rec.disconnect()


def separation_figure(
    rows: Sequence[Mapping[str, object]],
    path: Path,
    *,
    x: str,
    y: str,
    metrics: Sequence[tuple[str, str]],
    ratio: Mapping[tuple[float, float], float],
    title: str,
) -> Path:
    """Heatmaps of ``metrics`` ((column, label)) of a sweep's rows over axes ``x``, ``y``
    (log scale), each with the separation ratio (fast rate / K3 at sigma' = 1, ``ratio`` by
    (x, y)) written in the cells."""
    xs = sorted({float(r[x]) for r in rows})
    ys = sorted({float(r[y]) for r in rows})
    fig, axes = plt.subplots(1, len(metrics), figsize=(5.0 * len(metrics), 4.4))
    axes = np.atleast_1d(axes)
    for ax, (col, label) in zip(axes, metrics, strict=True):
        grid = np.full((len(ys), len(xs)), np.nan)
        for r in rows:
            v = r.get(col)
            try:
                v = float(v)
            except (TypeError, ValueError):
                continue
            grid[ys.index(float(r[y])), xs.index(float(r[x]))] = v
        with np.errstate(divide="ignore", invalid="ignore"):
            shown = np.log10(grid)
        im = ax.imshow(shown, origin="lower", aspect="auto", cmap="viridis")
        fig.colorbar(im, ax=ax, label=f"log10 {label}")
        for i, yv in enumerate(ys):
            for j, xv in enumerate(xs):
                q = ratio.get((xv, yv))
                cell = "n/a" if not np.isfinite(grid[i, j]) else f"{grid[i, j]:.3g}"
                if q is not None:
                    cell += f"\n{q:.1e}"
                ax.text(j, i, cell, ha="center", va="center", fontsize=6.5, color="w")
        ax.set_xticks(range(len(xs)), [f"{v:g}" for v in xs])
        ax.set_yticks(range(len(ys)), [f"{v:g}" for v in ys])
        ax.set_xlabel(x)
        ax.set_ylabel(y)
        ax.set_title(label, fontsize=10)
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=DPI)
    plt.close(fig)
    return Path(path)
