"""Static PNG figures of one run and of a comparison of runs, after the paper's Figures 3-10.

The viz layer reads results only: no MuJoCo, no controller. Input is what the simulation
runner records, described by the run's signal schema (:mod:`auv_mj.signals`):

``series`` : ``Mapping[str, np.ndarray]``
    Equal-length 1-D float arrays in SI units and radians: the loop's columns
    (:data:`auv_mj.signals.LOOP_SIGNALS`: ``t, x, y, psi, u, v, r, x_d, y_d, psi_d, x_r, y_r,
    tau_u, tau_r, eta_e1, eta_e2, psi_e, tau_d1, tau_d2, tau_d3``) and the controller's.
    Only ``t`` is mandatory here: every other curve is drawn if its key is present, and a
    figure with nothing to draw is skipped with a warning instead of failing.
``info`` : ``Mapping[str, object]``
    ``label`` (legend / title text, e.g. ``"Case 1 (CT)"``), ``tau_u_max`` [N] and
    ``tau_r_max`` [N m] (the actuator limitation, drawn dashed on the input plots for every
    run, as in the paper's Figures 6 and 10, also for the unsaturated SMC), ``l`` [m] when the
    controller steers the reference point of eq. (6) onto the path (its path and eta_e2 are
    drawn, and eta_e1 settles near l, see Figure 4a, so l is drawn as a faint line), and
    ``schema`` (an :class:`auv_mj.signals.Schema`; default: the loop's signals only), and for
    a run in an ocean current (not the paper) ``current``: a mapping with ``label`` (str),
    ``spatial`` (bool) and ``velocity`` (a function (t, x array, y array) -> (V_x, V_y)
    arrays, m/s, earth frame), drawn in the trajectory figures as arrows (a uniform current,
    at points along the path, from the logged u_c, v_c where present) or as a field (a spatial
    one, on a grid over the plot).

Figures
-------
:func:`run_figures` writes ``trajectory.png`` (Figures 3/7), ``errors.png`` (4/8),
``inputs.png`` (6/10, with every controller signal declared as an overlay of tau_u or tau_r,
e.g. CT's unsaturated tau_c, drawn faint), ``velocities.png``, one PNG per ``figure`` the
controller's panels name (CT: ``disturbance.png``, Figures 5/9), and ``controller.png`` for
the controller signals drawn nowhere else (SMC: S1, S2). :func:`compare_figures` overlays
runs, each in its own colour: ``compare_trajectory.png``, ``compare_errors.png``,
``compare_inputs.png`` and ``compare_<figure>.png`` for each such figure any run has. Angles
are plotted in rad; ``psi_e`` is wrapped to (-pi, pi] (:func:`auv_mj.signals.wrap_angles`).

Decimation
----------
A run has 12,566 samples at the default 20 Hz over 200 pi s (125,664 if logged every 5 ms step);
drawing every one is slow and pointless at ~900 px of plot width. Each curve is drawn through
:func:`minmax_indices`: the series is cut into ``max_points // 2`` consecutive bins and, in
every bin, the samples holding the bin's minimum and maximum are kept (in time order, plus the
first and last sample). The envelope of the signal is therefore exact to the bin width (< 1 px):
the sign() chattering of the SMC inputs stays a solid band of the right height, and a one-sample
spike is never dropped, which plain striding (``y[::k]``) cannot promise. NaN samples are
ignored when picking extremes.
"""

from __future__ import annotations

import math
import re
import warnings
from collections.abc import Iterator, Mapping, Sequence
from contextlib import contextmanager
from pathlib import Path

import numpy as np
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from auv_mj.signals import Panel, Schema, Signal, wrap_angles

__all__ = ["MAX_POINTS", "compare_figures", "minmax_indices", "run_figures"]

DPI = 120
FIGSIZE = (8.0, 5.0)  # in
MAX_POINTS = 4000  # upper bound on drawn vertices per curve (2000 bins of min + max)

DESIRED_STYLE = {"color": "k", "linestyle": "--", "linewidth": 1.2}
LIMIT_STYLE = {"color": "k", "linestyle": "--", "linewidth": 1.0, "alpha": 0.7, "zorder": 3}
L_LINE_STYLE = {"linestyle": ":", "linewidth": 1.2, "alpha": 0.6}
LOOP_ONLY = Schema.of()  # the schema of a series given without one
Series = Mapping[str, np.ndarray]  # a run's samples by column name (see the module docstring)

# --------------------------------------------------------------------------------------------
# decimation


def minmax_indices(y: np.ndarray, max_points: int = MAX_POINTS) -> np.ndarray:
    """Sorted sample indices that keep the min and max of ``y`` in each of ``max_points // 2``
    consecutive bins, plus the first and last sample; at most ``max_points + 2`` indices.

    A series no longer than ``max_points`` is returned whole (``arange(len(y))``).
    """
    y = np.asarray(y, dtype=float).ravel()
    n = y.size
    if n <= max_points:
        return np.arange(n)
    n_bins = max(max_points // 2, 1)
    chunk = -(-n // n_bins)  # ceil
    n_bins = -(-n // chunk)
    # pad with the last sample: it is already in the series, so no bin gains a new extreme
    yp = np.pad(y, (0, n_bins * chunk - n), mode="edge").reshape(n_bins, chunk)
    nan = np.isnan(yp)
    lo = np.where(nan, np.inf, yp).argmin(axis=1)
    hi = np.where(nan, -np.inf, yp).argmax(axis=1)
    base = np.arange(n_bins) * chunk
    idx = np.concatenate(([0, n - 1], base + lo, base + hi))
    return np.unique(np.minimum(idx, n - 1))


def _decimate(*arrays: np.ndarray, max_points: int = MAX_POINTS) -> tuple[np.ndarray, ...]:
    """``arrays`` sampled at the union of the min/max indices of every array but the first
    (the abscissa, e.g. ``t``); with one array, of that array itself."""
    keys = arrays[1:] or arrays
    if arrays[0].size <= max_points:
        return arrays
    idx = np.unique(np.concatenate([minmax_indices(a, max_points) for a in keys]))
    return tuple(a[idx] for a in arrays)


# --------------------------------------------------------------------------------------------
# input handling


def _series(series: Mapping[str, np.ndarray]) -> dict[str, np.ndarray]:
    """The entries as 1-D float arrays (no copy if already float), checked against ``t``."""
    if "t" not in series:
        raise KeyError("series has no 't' (time, s)")
    out: dict[str, np.ndarray] = {}
    n = np.asarray(series["t"]).size
    for key, value in series.items():
        a = np.asarray(value, dtype=float)
        if a.ndim != 1 or a.size != n:
            raise ValueError(f"series[{key!r}] has shape {a.shape}, expected ({n},) like 't'")
        out[key] = a
    return out


def _has(s: Mapping[str, np.ndarray], *keys: str) -> bool:
    return all(k in s and np.isfinite(s[k]).any() for k in keys)


def _has_any(s: Mapping[str, np.ndarray], *groups: tuple[str, ...]) -> bool:
    """True if ``s`` has every key of one of ``groups``."""
    return any(_has(s, *keys) for keys in groups)


def _label(info: Mapping[str, object]) -> str:
    return str(info.get("label", "run"))


def _schema(info: Mapping[str, object]) -> Schema:
    schema = info.get("schema")
    return schema if isinstance(schema, Schema) else LOOP_ONLY


def _offset(info: Mapping[str, object]) -> float | None:
    """The reference-point offset l of eq. (6), None when the run tracks the vehicle itself."""
    return _float(info, "l")


def _overlays(info: Mapping[str, object], target: str) -> list[Signal]:
    """The controller signals drawn faint over ``target``'s plot (e.g. tau_c over tau)."""
    return [s for s in _schema(info).extra if s.overlay == target]


def _controller_figures(info: Mapping[str, object]) -> dict[str, list[tuple[Panel, list[Signal]]]]:
    """``{figure name: [(panel, its signals), ...]}`` for the controller's signals: the
    figures its panels name, and ``controller`` for signals drawn in no figure otherwise
    (one subplot each)."""
    schema = _schema(info)
    out: dict[str, list[tuple[Panel, list[Signal]]]] = {}
    for sig in (*schema.extra, *schema.environment_signals):
        panel = schema.panel(sig.panel)
        if panel is not None and panel.figure:
            subplots = out.setdefault(panel.figure, [])
            for p, signals in subplots:
                if p.key == panel.key:
                    signals.append(sig)
                    break
            else:
                subplots.append((panel, [sig]))
        elif not sig.overlay:
            title = f"{sig.label} [{sig.unit}]" if sig.unit else sig.label
            out.setdefault("controller", []).append(
                (Panel(sig.panel, title, figure_title="controller signals"), [sig])
            )
    return out


def _float(info: Mapping[str, object], key: str) -> float | None:
    value = info.get(key)
    if value is None:
        return None
    try:
        value = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        return None
    return value if math.isfinite(value) else None


def _style(sig: Signal, k: int, color: str | None = None) -> dict[str, object]:
    """Line style of the ``k``-th signal of a panel (a run's ``color`` in a comparison): a
    true value thin, an estimate or other signal bold."""
    if sig.style == "truth":
        return {"color": color or "C0", "linewidth": 0.8, **({"alpha": 0.45} if color else {})}
    return {"color": color or f"C{k + 1}", "linewidth": 1.4}


def _truth_first(signals: Sequence[Signal]) -> list[Signal]:
    """Draw true values first, so the estimates lie on top."""
    return sorted(signals, key=lambda g: g.style != "truth")


def _ylabel(panel: Panel, signals: Sequence[Signal]) -> str:
    units = sorted({g.unit for g in signals if g.unit})
    return f"[{', '.join(units)}]" if units else ""


def _skip(name: str, why: str) -> None:
    warnings.warn(f"viz.figures: {name} not written: {why}", RuntimeWarning, stacklevel=3)


# --------------------------------------------------------------------------------------------
# drawing helpers


# Margins in inches, fixed: matplotlib's constrained layout would draw every figure twice
# (once to measure, once to save), which was half of a run's figure time (docs/performance.md)
MARGIN_LEFT, MARGIN_RIGHT, MARGIN_BOTTOM, MARGIN_TOP = 0.85, 0.2, 0.5, 0.35
SUPTITLE_SPACE = 0.3  # in, above the axes' titles when the figure has a suptitle
ROW_GAP = 0.55  # in, between stacked axes (an axes title and the tick labels above it)
PNG_OPTIONS = {"compress_level": 1}  # zlib: quicker than PIL's default 6; files ~12 % larger


@contextmanager
def _figure(nrows: int = 1, height: float = FIGSIZE[1]) -> Iterator[tuple[Figure, list[Axes]]]:
    """A figure with ``nrows`` stacked axes (shared t axis) on an Agg canvas of its own (no
    pyplot, no display, nothing kept after the block)."""
    fig = Figure(figsize=(FIGSIZE[0], height))
    FigureCanvasAgg(fig)
    axes = fig.subplots(nrows, 1, sharex=True, squeeze=False)
    yield fig, list(axes[:, 0])


def _layout(fig: Figure) -> None:
    """Fixed margins (:data:`MARGIN_LEFT` ...), room for the suptitle when there is one."""
    width, height = fig.get_size_inches()
    top = MARGIN_TOP + (SUPTITLE_SPACE if fig._suptitle is not None else 0.0)
    nrows = len(fig.axes) - sum(1 for ax in fig.axes if ax.get_label() == "<colorbar>")
    fig.subplots_adjust(
        left=MARGIN_LEFT / width,
        right=1.0 - MARGIN_RIGHT / width,
        bottom=MARGIN_BOTTOM / height,
        top=1.0 - top / height,
        hspace=ROW_GAP / max((height - MARGIN_BOTTOM - top - ROW_GAP * (nrows - 1)) / nrows, 0.1),
    )


def _save(fig: Figure, path: Path, written: list[Path]) -> None:
    _layout(fig)
    fig.savefig(path, dpi=DPI, pil_kwargs=PNG_OPTIONS)
    written.append(path)


_GREEK = "alpha|beta|gamma|delta|Delta|eta|theta|lambda|mu|nu|xi|pi|rho|sigma|tau|phi|psi|omega"
_SYMBOL = re.compile(rf"\b({_GREEK})_([A-Za-z0-9]+)\b|\b({_GREEK})\b")


def _tex(label: str) -> str:
    """A signal's plain-text legend with its symbols as mathtext, so every legend entry of a
    figure reads alike: ``tau_cu (before saturation)`` -> ``$\\tau_{cu}$ (before saturation)``,
    ``Delta_x estimate (DO)`` -> ``$\\Delta_{x}$ estimate (DO)``. Text already holding ``$`` is
    left as it is."""
    if "$" in label:
        return label

    def symbol(m: re.Match) -> str:
        if m.group(3):
            return rf"$\{m.group(3)}$"
        return rf"$\{m.group(1)}_{{{m.group(2)}}}$"

    return _SYMBOL.sub(symbol, label)


def _plot_t(ax: Axes, t: np.ndarray, y: np.ndarray, **kw: object) -> None:
    """``y(t)`` with min/max-preserving decimation."""
    td, yd = _decimate(t, y)
    ax.plot(td, yd, **kw)


def _plot_xy(ax: Axes, x: np.ndarray, y: np.ndarray, **kw: object) -> None:
    """A planar path, decimated at the union of x's and y's extrema."""
    if x.size > MAX_POINTS:
        idx = np.unique(np.concatenate([minmax_indices(x), minmax_indices(y)]))
        x, y = x[idx], y[idx]
    ax.plot(x, y, **kw)


def _finish_time_axes(axes: list[Axes], t: np.ndarray) -> None:
    for ax in axes:
        ax.grid(True, alpha=0.35)
        if ax.get_legend_handles_labels()[0]:
            ax.legend(loc="best", fontsize="small", framealpha=0.85)
    if t.size > 1 and t[-1] > t[0]:
        axes[-1].set_xlim(t[0], t[-1])
    axes[-1].set_xlabel("t [s]")


def _limit_lines(
    ax: Axes, limit: float | None, unit: str, label: str = "limit", **kw: object
) -> None:
    """Dashed lines at +-limit (the actuator limitation)."""
    if limit is None:
        return
    style = {**LIMIT_STYLE, **kw}
    ax.axhline(limit, label=f"{label} ±{limit:g} {unit}", **style)
    ax.axhline(-limit, **style)


def _ylim_around(
    ax: Axes, primary: list[np.ndarray], limit: float | None, secondary: list[np.ndarray]
) -> None:
    """Y range set by the applied inputs and the limit; the faint unsaturated tau_c may widen it
    by at most half the primary range each way, so a wound-up tau_c cannot flatten tau."""
    finite = [a[np.isfinite(a)] for a in primary]  # a diverged run may end in inf / NaN
    lo_hi = [(float(a.min()), float(a.max())) for a in finite if a.size]
    if limit is not None:
        lo_hi.append((-limit, limit))
    if not lo_hi:
        return
    lo, hi = min(p[0] for p in lo_hi), max(p[1] for p in lo_hi)
    span = max(hi - lo, 1e-9)
    for a in (a[np.isfinite(a)] for a in secondary):
        if a.size:
            lo = min(lo, max(float(a.min()), lo - 0.5 * span))
            hi = max(hi, min(float(a.max()), hi + 0.5 * span))
    pad = 0.05 * max(hi - lo, 1e-9)
    ax.set_ylim(lo - pad, hi + pad)


CURRENT_COLOR = "tab:cyan"
CURRENT_ARROWS = 14  # arrows along the path (uniform current) or per side (a field)


def _current(info: Mapping[str, object]) -> Mapping[str, object] | None:
    cur = info.get("current")
    if isinstance(cur, Mapping) and callable(cur.get("velocity")):
        return cur
    return None


def _box(series: Sequence[Mapping[str, np.ndarray]]) -> tuple[float, float, float, float] | None:
    """(x0, x1, y0, y1) of every finite path point of the series."""
    xs, ys = [], []
    for s in series:
        for kx, ky in (("x", "y"), ("x_d", "y_d")):
            if kx in s and ky in s:
                ok = np.isfinite(s[kx]) & np.isfinite(s[ky])
                xs.append(s[kx][ok])
                ys.append(s[ky][ok])
    if not xs or not sum(a.size for a in xs):
        return None
    x, y = np.concatenate(xs), np.concatenate(ys)
    return float(x.min()), float(x.max()), float(y.min()), float(y.max())


def _current_arrows(ax: Axes, s: Mapping[str, np.ndarray], info: Mapping[str, object],
                    box_of: Sequence[Mapping[str, np.ndarray]] | None = None) -> None:  # fmt: skip
    """The ocean current of ``info`` over the trajectory plot: a field on a grid for a spatial
    current, else arrows at points along the actual path (the water's velocity there and
    then), scaled so the fastest arrow is 1/10 of the plot; a key gives the scale."""
    cur = _current(info)
    box = _box(box_of or [s])
    if cur is None or box is None:
        return
    x0, x1, y0, y1 = box
    extent = max(x1 - x0, y1 - y0, 1.0)
    t = s["t"]
    if cur.get("spatial"):
        pad = 0.05 * extent
        gx = np.linspace(x0 - pad, x1 + pad, CURRENT_ARROWS + 4)
        gy = np.linspace(y0 - pad, y1 + pad, max(4, round(CURRENT_ARROWS * (y1 - y0) / extent) + 4))
        px, py = np.meshgrid(gx, gy)
        vx, vy = cur["velocity"](float(t[0]) if t.size else 0.0, px, py)
    elif _has(s, "x", "y"):
        idx = np.unique(np.linspace(0, t.size - 1, CURRENT_ARROWS).round().astype(int))
        px, py = s["x"][idx], s["y"][idx]
        if _has(s, "u_c", "v_c", "psi"):  # the logged body-frame current, back to earth
            c, sn = np.cos(s["psi"][idx]), np.sin(s["psi"][idx])
            uc, vc = s["u_c"][idx], s["v_c"][idx]
            vx, vy = c * uc - sn * vc, sn * uc + c * vc
        else:
            vx, vy = (np.asarray(a, float) for a in cur["velocity"](float(t[0]), px, py))
            if vx.shape != px.shape:  # a field evaluated at one time: resample per arrow
                vx, vy = np.broadcast_to(vx, px.shape), np.broadcast_to(vy, px.shape)
    else:
        return
    vx, vy = np.asarray(vx, float), np.asarray(vy, float)
    speed = np.hypot(vx, vy)
    top = float(np.nanmax(speed)) if np.isfinite(speed).any() else 0.0
    if top <= 0.0:
        return
    scale = top / (0.1 * extent)  # data units of velocity per metre of plot
    q = ax.quiver(px, py, vx, vy, angles="xy", scale_units="xy", scale=scale,
                  color=CURRENT_COLOR, alpha=0.8, width=0.004, zorder=1.5)  # fmt: skip
    ax.quiverkey(q, 0.95, 0.04, top, f"current {top:.2g} m/s", labelpos="W",
                 coordinates="axes", fontproperties={"size": "small"})  # fmt: skip
    ax.plot([], [], color=CURRENT_COLOR, label=f"current: {cur.get('label', '')}")


def _equal_axes(ax: Axes) -> None:
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.grid(True, alpha=0.35)
    if ax.get_legend_handles_labels()[0]:
        ax.legend(loc="best", fontsize="small", framealpha=0.85)


# --------------------------------------------------------------------------------------------
# one run


def run_figures(
    series: Mapping[str, np.ndarray], info: Mapping[str, object], outdir: Path
) -> list[Path]:
    """Write the figures of one run into ``outdir`` (created) and return the paths written.

    ``trajectory.png``: desired path, actual path, CT reference point (x_r, y_r) path, start
    marked, equal axes. ``errors.png``: (a) eta_e1 and, for CT, eta_e2 [m] with the line
    eta_e1 = l; (b) psi_e [rad]. ``inputs.png``: tau_u [N] and tau_r [N m] with the actuator
    limits dashed and, for CT, the unsaturated tau_cu, tau_cr faint. ``disturbance.png`` (CT
    only): DO estimate against the true Delta of eq. (13), x and y [m/s^2]. ``velocities.png``:
    u, v [m/s] and r [rad/s]. See the module docstring for the input contract and decimation.
    """
    s = _series(series)
    outdir = Path(outdir)
    outdir.mkdir(parents=True, exist_ok=True)
    written: list[Path] = []
    if _has_any(s, ("x", "y"), ("x_d", "y_d")):
        _trajectory_figure(s, info, outdir, written)
    else:
        _skip("trajectory.png", "no x, y nor x_d, y_d")
    if _has_any(s, ("eta_e1",), ("eta_e2",), ("psi_e",)):
        _errors_figure(s, info, outdir, written)
    else:
        _skip("errors.png", "no eta_e1, eta_e2 nor psi_e")
    if _has_any(s, ("tau_u",), ("tau_r",)):
        _inputs_figure(s, info, outdir, written)
    else:
        _skip("inputs.png", "no tau_u nor tau_r")
    _controller_run_figures(s, info, outdir, written)
    if _has_any(s, ("u",), ("v",), ("r",)):
        _velocities_figure(s, info, outdir, written)
    else:
        _skip("velocities.png", "no u, v nor r")
    return written


def _trajectory_figure(s: Series, info: Mapping[str, object], outdir: Path, written: list[Path]):
    """``trajectory.png`` (Figures 3 / 7): the desired, reference-point and actual paths."""
    with _figure() as (fig, (ax,)):
        if _has(s, "x_d", "y_d"):
            _plot_xy(ax, s["x_d"], s["y_d"], label="desired $(x_d, y_d)$", **DESIRED_STYLE)
        if _offset(info) is not None and _has(s, "x_r", "y_r"):
            _plot_xy(ax, s["x_r"], s["y_r"], color="C2", linewidth=1.0, alpha=0.9,
                     label="reference point $(x_r, y_r)$")  # fmt: skip
        if _has(s, "x", "y"):
            _plot_xy(ax, s["x"], s["y"], color="C0", linewidth=1.5, label="actual $(x, y)$")
            ax.plot(s["x"][0], s["y"][0], "o", color="C0", markersize=7, markeredgecolor="k",
                    label="start", zorder=4)  # fmt: skip
        if _has(s, "x_d", "y_d"):
            ax.plot(s["x_d"][0], s["y_d"][0], "x", color="k", markersize=7,
                    label="desired start", zorder=4)  # fmt: skip
        _current_arrows(ax, s, info)
        ax.set_title(f"{_label(info)}: trajectory")
        _equal_axes(ax)
        _save(fig, outdir / "trajectory.png", written)


def _errors_figure(s: Series, info: Mapping[str, object], outdir: Path, written: list[Path]):
    """``errors.png`` (Figures 4 / 8): (a) eta_e1, eta_e2 and l; (b) psi_e."""
    t, tracks_point = s["t"], _offset(info) is not None
    with _figure(2) as (fig, (ax1, ax2)):
        if _has(s, "eta_e1"):
            _plot_t(ax1, t, s["eta_e1"], color="C0", label=r"$\eta_{e1} = |\eta - \eta_d|$")
        if tracks_point and _has(s, "eta_e2"):
            _plot_t(ax1, t, s["eta_e2"], color="C1", label=r"$\eta_{e2} = |\eta_r - \eta_d|$")
        l_off = _offset(info)
        if l_off is not None:
            ax1.axhline(l_off, color="0.3", label=f"$l$ = {l_off:g} m", **L_LINE_STYLE)
        ax1.set_ylabel("position error [m]")
        ax1.set_title("(a) position error")
        if _has(s, "psi_e"):
            _plot_t(ax2, t, wrap_angles(s["psi_e"]), color="C0", label=r"$\psi_e = \psi - \psi_d$")
        ax2.set_ylabel(r"$\psi_e$ [rad]")
        ax2.set_title("(b) heading error")
        fig.suptitle(f"{_label(info)}: tracking errors")
        _finish_time_axes([ax1, ax2], t)
        _save(fig, outdir / "errors.png", written)


INPUT_AXES = (("u", "N", "(a) surge force"), ("r", "N m", "(b) yaw moment"))
"""The two input plots of Figures 6 / 10: (tau's suffix, unit, title)."""


def _inputs_figure(s: Series, info: Mapping[str, object], outdir: Path, written: list[Path]):
    """``inputs.png`` (Figures 6 / 10): tau_u, tau_r with the limits and their overlays."""
    t = s["t"]
    with _figure(2) as (fig, axes):
        for ax, (sym, unit, title) in zip(axes, INPUT_AXES, strict=True):
            key = f"tau_{sym}"
            primary, secondary = [], []
            if _has(s, key):
                _plot_t(ax, t, s[key], color="C0", linewidth=1.0, label=rf"$\tau_{sym}$ (applied)")
                primary.append(s[key])
            for k, sig in enumerate(_overlays(info, key)):
                if _has(s, sig.name):
                    _plot_t(ax, t, s[sig.name], color=f"C{k + 1}", linewidth=1.0, alpha=0.4,
                            label=_tex(sig.label))  # fmt: skip
                    secondary.append(s[sig.name])
            limit = _float(info, f"{key}_max")
            _limit_lines(ax, limit, unit)
            _ylim_around(ax, primary, limit, secondary)
            ax.set_ylabel(rf"$\tau_{sym}$ [{unit}]")
            ax.set_title(title)
        fig.suptitle(f"{_label(info)}: control inputs")
        _finish_time_axes(axes, t)
        _save(fig, outdir / "inputs.png", written)


def _controller_run_figures(
    s: Series, info: Mapping[str, object], outdir: Path, written: list[Path]
) -> None:
    """The controller's own figures (CT: the disturbance observer, Figures 5 / 9)."""
    t = s["t"]
    for figure, subplots in _controller_figures(info).items():
        drawn = [(p, [g for g in sigs if _has(s, g.name)]) for p, sigs in subplots]
        drawn = [(p, sigs) for p, sigs in drawn if sigs]
        if not drawn:
            _skip(f"{figure}.png", "none of its signals in the series")
            continue
        with _figure(len(drawn), height=max(FIGSIZE[1], 2.2 * len(drawn))) as (fig, axes):
            for ax, (panel, sigs) in zip(axes, drawn, strict=True):
                for k, sig in enumerate(_truth_first(sigs)):
                    y = wrap_angles(s[sig.name]) if sig.angle else s[sig.name]
                    _plot_t(ax, t, y, label=_tex(sig.label), **_style(sig, k))
                ax.set_ylabel(_ylabel(panel, sigs))
                ax.set_title(panel.title)
            fig.suptitle(f"{_label(info)}: {drawn[0][0].figure_title or figure}")
            _finish_time_axes(axes, t)
            _save(fig, outdir / f"{figure}.png", written)


def _velocities_figure(s: Series, info: Mapping[str, object], outdir: Path, written: list[Path]):
    """``velocities.png``: the body velocities u, v, r."""
    t = s["t"]
    with _figure(3, height=6.0) as (fig, axes):
        for ax, key, name, unit in zip(
            axes, "uvr", ("surge", "sway", "yaw rate"), ("m/s", "m/s", "rad/s"), strict=True
        ):
            if _has(s, key):
                _plot_t(ax, t, s[key], color="C0", linewidth=1.0)
            ax.set_ylabel(f"{name} ${key}$ [{unit}]")
        fig.suptitle(f"{_label(info)}: body velocities")
        _finish_time_axes(axes, t)
        _save(fig, outdir / "velocities.png", written)


# --------------------------------------------------------------------------------------------
# comparison


def _same_path(a: dict[str, np.ndarray], b: dict[str, np.ndarray]) -> bool:
    if not (_has(a, "x_d", "y_d") and _has(b, "x_d", "y_d")):
        return True  # nothing to draw for one of them anyway
    if a["x_d"].shape != b["x_d"].shape:
        return False
    return bool(
        np.allclose(a["x_d"], b["x_d"], atol=1e-6, equal_nan=True)
        and np.allclose(a["y_d"], b["y_d"], atol=1e-6, equal_nan=True)
    )


def compare_figures(
    runs: Sequence[tuple[Mapping[str, np.ndarray], Mapping[str, object]]], outdir: Path
) -> list[Path]:
    """Overlay ``runs`` (``(series, info)`` pairs) in ``outdir`` (created); return paths written.

    Run ``i`` is drawn in colour ``C{i}`` with its ``label``; earlier runs are drawn on top so a
    smooth CT input is not buried under an SMC chattering band listed after it.
    ``compare_trajectory.png``: the desired path once (again, in the run's colour, for a run
    whose desired path differs), each actual path and, dotted, each CT reference point path.
    ``compare_errors.png``: (a) eta_e1 per run, eta_e2 dashed and the line l for CT runs;
    (b) psi_e. ``compare_inputs.png``: tau_u, tau_r per run with the limit lines.
    ``compare_disturbance.png`` if any CT run has DO signals: true Delta (thin) and DO estimate
    per CT run.
    """
    outdir = Path(outdir)
    outdir.mkdir(parents=True, exist_ok=True)
    data = [(_series(s), info, f"C{i % 10}") for i, (s, info) in enumerate(runs)]
    written: list[Path] = []
    if not data:
        return written
    t_span = np.array(
        [
            min((float(s["t"][0]) for s, _, _ in data if s["t"].size), default=0.0),
            max((float(s["t"][-1]) for s, _, _ in data if s["t"].size), default=0.0),
        ]
    )
    _compare_trajectory(data, outdir, written)
    _compare_errors(data, t_span, outdir, written)
    _compare_inputs(data, t_span, outdir, written)
    _compare_controller_figures(data, t_span, outdir, written)
    return written


Runs = Sequence[tuple[dict[str, np.ndarray], Mapping[str, object], str]]
"""The runs of a comparison as (series, info, colour) triples."""


def _z(i: int, n: int) -> float:
    """The z-order of run ``i`` of ``n``: earlier runs on top, all between the default line
    (2) and the limits (3)."""
    return 2.0 + (n - i) / (n + 1)


def _compare_trajectory(data: Runs, outdir: Path, written: list[Path]) -> None:
    """``compare_trajectory.png`` (Figures 3 / 7)."""
    n = len(data)
    with _figure() as (fig, (ax,)):
        first = next((s for s, _, _ in data if _has(s, "x_d", "y_d")), None)
        if first is not None:
            _plot_xy(ax, first["x_d"], first["y_d"], label="desired $(x_d, y_d)$", **DESIRED_STYLE)
        for i, (s, info, c) in enumerate(data):
            label = _label(info)
            if first is not None and s is not first and not _same_path(first, s):
                _plot_xy(ax, s["x_d"], s["y_d"], color=c, linestyle="--", linewidth=1.0,
                         label=f"{label} desired")  # fmt: skip
            if _offset(info) is not None and _has(s, "x_r", "y_r"):
                _plot_xy(ax, s["x_r"], s["y_r"], color=c, linestyle=":", linewidth=1.2,
                         zorder=_z(i, n), label=f"{label} reference $(x_r, y_r)$")  # fmt: skip
            if _has(s, "x", "y"):
                _plot_xy(ax, s["x"], s["y"], color=c, linewidth=1.5, zorder=_z(i, n), label=label)
        starts = [(s, c) for s, _, c in data if _has(s, "x", "y")]
        for k, (s, c) in enumerate(starts):  # after the paths, so "start" is last in the legend
            ax.plot(s["x"][0], s["y"][0], "o", color=c, markersize=7, markeredgecolor="k",
                    zorder=4, label="start" if k == 0 else None)  # fmt: skip
        with_current = [(s, info) for s, info, _ in data if _current(info) is not None]
        if with_current:  # the first run's current (one set of arrows per figure)
            _current_arrows(ax, *with_current[0], box_of=[s for s, _, _ in data])
        ax.set_title("Trajectories: " + " vs ".join(_label(info) for _, info, _ in data))
        _equal_axes(ax)
        _save(fig, outdir / "compare_trajectory.png", written)


def _compare_errors(data: Runs, t_span: np.ndarray, outdir: Path, written: list[Path]) -> None:
    """``compare_errors.png`` (Figures 4 / 8)."""
    n = len(data)
    with _figure(2) as (fig, (ax1, ax2)):
        for i, (s, info, c) in enumerate(data):
            label, l_off, z = _label(info), _offset(info), _z(i, n)
            if _has(s, "eta_e1"):
                _plot_t(
                    ax1, s["t"], s["eta_e1"], color=c, zorder=z, label=rf"{label} $\eta_{{e1}}$"
                )
            if l_off is not None and _has(s, "eta_e2"):
                _plot_t(ax1, s["t"], s["eta_e2"], color=c, linestyle="--", zorder=z,
                        label=rf"{label} $\eta_{{e2}}$")  # fmt: skip
            if l_off is not None:
                ax1.axhline(l_off, color=c, label=f"{label} $l$ = {l_off:g} m", **L_LINE_STYLE)
            if _has(s, "psi_e"):
                _plot_t(ax2, s["t"], wrap_angles(s["psi_e"]), color=c, zorder=z, label=label)
        ax1.set_ylabel("position error [m]")
        ax1.set_title(r"(a) position error ($\eta_{e1}$ solid, $\eta_{e2}$ dashed)")
        ax2.set_ylabel(r"$\psi_e$ [rad]")
        ax2.set_title(r"(b) heading error $\psi_e = \psi - \psi_d$")
        fig.suptitle("Tracking errors")
        _finish_time_axes([ax1, ax2], t_span)
        _save(fig, outdir / "compare_errors.png", written)


def _compare_inputs(data: Runs, t_span: np.ndarray, outdir: Path, written: list[Path]) -> None:
    """``compare_inputs.png`` (Figures 6 / 10): one pair of limit lines, or one per run when
    the runs' limits differ."""
    n = len(data)
    with _figure(2) as (fig, axes):
        for ax, (sym, unit, title) in zip(axes, INPUT_AXES, strict=True):
            key = f"tau_{sym}"
            for i, (s, info, c) in enumerate(data):
                if _has(s, key):
                    _plot_t(ax, s["t"], s[key], color=c, linewidth=1.0, zorder=_z(i, n),
                            label=_label(info))  # fmt: skip
            limits = [_float(info, f"{key}_max") for _, info, _ in data]
            distinct = sorted({lim for lim in limits if lim is not None})
            if len(distinct) == 1:
                _limit_lines(ax, distinct[0], unit)
            else:  # different limits: one pair per run, in its colour
                for (_, info, c), lim in zip(data, limits, strict=True):
                    _limit_lines(ax, lim, unit, label=f"{_label(info)} limit", color=c)
            primary = [s[key] for s, _, _ in data if _has(s, key)]
            _ylim_around(ax, primary, max(distinct, default=None), [])
            ax.set_ylabel(rf"$\tau_{sym}$ [{unit}]")
            ax.set_title(title)
        fig.suptitle("Control inputs")
        _finish_time_axes(axes, t_span)
        _save(fig, outdir / "compare_inputs.png", written)


def _compared_panels(data: Runs) -> tuple[dict[str, list[str]], dict[str, str]]:
    """({figure: its panel keys, in first-seen order}, {figure: its title}) of the panels of
    the runs' controllers that some run has signals for."""
    figures: dict[str, list[str]] = {}
    titles: dict[str, str] = {}
    for s, info, _ in data:
        schema = _schema(info)
        own = (*schema.extra, *schema.environment_signals)
        for p in schema.panels:
            if p.figure and any(g.panel == p.key and _has(s, g.name) for g in own):
                keys = figures.setdefault(p.figure, [])
                if p.key not in keys:
                    keys.append(p.key)
                titles.setdefault(p.figure, p.figure_title or p.figure)
    return figures, titles


def _compare_controller_figures(
    data: Runs, t_span: np.ndarray, outdir: Path, written: list[Path]
) -> None:
    """The controllers' own figures (CT: the disturbance observer, Figures 5 / 9); the
    catch-all controller.png of each run is not overlaid (its signals differ by controller)."""
    figures, titles = _compared_panels(data)
    for figure, keys in figures.items():
        with _figure(len(keys), height=max(FIGSIZE[1], 2.2 * len(keys))) as (fig, axes):
            for ax, key in zip(axes, keys, strict=True):
                _compare_panel(ax, data, key)
            fig.suptitle(titles[figure][:1].upper() + titles[figure][1:])
            _finish_time_axes(axes, t_span)
            _save(fig, outdir / f"compare_{figure}.png", written)


def _compare_panel(ax: Axes, data: Runs, key: str) -> None:
    """Panel ``key`` of every run that has it, each in its colour (true values thin)."""
    title, units, n = key, set(), len(data)
    for i, (s, info, c) in enumerate(data):
        schema = _schema(info)
        panel = schema.panel(key)
        own = (*schema.extra, *schema.environment_signals)
        sigs = [g for g in own if g.panel == key and _has(s, g.name)]
        if panel is None or not sigs:
            continue
        title = panel.title
        units |= {g.unit for g in sigs if g.unit}
        for k, sig in enumerate(_truth_first(sigs)):
            y = wrap_angles(s[sig.name]) if sig.angle else s[sig.name]
            style = _style(sig, k, color=c)
            zorder = _z(i, n) + (0.0 if sig.style == "truth" else 0.5 / (n + 1))
            name = f"{_label(info)} {_tex(sig.label)}"
            _plot_t(ax, s["t"], y, zorder=zorder, label=name, **style)
    ax.set_ylabel(f"[{', '.join(sorted(units))}]" if units else "")
    ax.set_title(title)
