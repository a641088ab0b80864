"""What a run writes: timeseries.csv, metrics.json, scenario.toml, safely, in bounded memory.

Every file is written to a temporary name (``<name>.partial``) in the same folder and renamed
into place when complete, so a crash never leaves a half-written file under a final name.

The samples of a run stream through sinks, block by block, and nothing keeps them all:

- :class:`CsvStream` writes them to ``timeseries.csv`` as they come;
- :class:`MetricsAccumulator` keeps what :func:`metrics` needs: the last
  :data:`METRICS_WINDOW` seconds of the error columns and running reductions (maxima,
  settling times, sums of squares), so the metrics of a run of any length come from a
  bounded reduction;
- :class:`FigureSeries` keeps what the figures draw: every row of a run of up to
  :data:`FIGURE_FULL_ROWS` rows (Case 1 has 12 566), beyond that, in each of
  :data:`FIGURE_BINS` consecutive bins, the rows holding every column's minimum and maximum
  and the bin's first and last rows (the same min/max envelope ``viz.figures`` draws).
"""

from __future__ import annotations

import json
import math
import os
from collections import deque
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from auv_mj.textio import create_exclusive, write_atomic

if TYPE_CHECKING:
    from auv_mj.results import RunResult

TIMING = ("wall_time", "realtime_factor")
"""The metrics that say how long a run took, not what it computed: they differ between two
runs of the same scenario; everything else in metrics.json is equal."""


def without_timing(values: Mapping) -> dict:
    """``values`` (metrics) without :data:`TIMING`: what a recording holds of them, so the
    same scenario records the same contents."""
    return {k: v for k, v in values.items() if k not in TIMING}


METRICS_WINDOW = 100.0  # s: the "last 100 s" over which steady-state errors are averaged
SETTLED_BELOW = 0.1  # m: eta_e2 settling threshold
TRACKING_LOST_ABOVE = 5.0
"""m: a run whose vehicle is on average farther than this from its desired position over the
last :data:`METRICS_WINDOW` (eta_e1 mean) has lost its path (``tracking: lost``; about four
hull lengths, fifty times the settling threshold; docs/scenarios.md). Judged only on a run
of at least two windows, whose last window is past the convergence from its initial pose."""
FIGURE_FULL_ROWS = 32_768  # rows kept whole for the figures (2.6 x Case 1 at 20 Hz, ~7 MB)
FIGURE_BINS = 1000  # bins of a longer run's figure series (~1 px each at 960 px)


class CsvStream:
    """A CSV sink for :func:`auv_mj.simulation.run`: header, then rows as blocks arrive.

    Values are written with Python's shortest round-trip repr, so the file holds exactly the
    simulated doubles and the same run writes the same bytes.
    """

    def __init__(self, path: Path, names: Sequence[str]):
        self.path = path
        self.names = tuple(names)
        self._tmp = path.with_name(path.name + ".partial")
        self._file = create_exclusive(self._tmp, "w", newline="\n")
        self._file.write(",".join(self.names) + "\n")

    def __call__(self, block: Mapping[str, np.ndarray]) -> None:
        table = np.column_stack([block[n] for n in self.names]).tolist()
        self._file.write("".join(",".join(map(repr, row)) + "\n" for row in table))

    def close(self) -> None:
        """Finish and rename into place (also after an interrupted or diverged run)."""
        if not self._file.closed:
            self._file.flush()
            os.fsync(self._file.fileno())  # the policy of textio.write_atomic
            self._file.close()
            os.replace(self._tmp, self.path)

    def abort(self) -> None:
        """Close without renaming: the file stays ``timeseries.csv.partial`` (after a failure
        that may have left it incomplete)."""
        if not self._file.closed:
            self._file.close()


def read_csv(path: Path) -> dict[str, np.ndarray]:
    """Columns of a timeseries.csv, by name."""
    with path.open() as f:
        names = f.readline().strip().split(",")
        rows = f.readline() != ""
    if not rows:  # a run that stopped before its first sample
        return {n: np.empty(0) for n in names}
    data = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    return {n: data[:, i] for i, n in enumerate(names)}


def _stats(values: np.ndarray) -> dict[str, float | None]:
    if values.size == 0:
        return {"mean": None, "max": None}
    return {"mean": float(np.mean(values)), "max": float(np.max(values))}


def settling_time(t: np.ndarray, err: np.ndarray, threshold: float) -> float | None:
    """The time after which ``err`` stays below ``threshold``; None if it never does."""
    above = np.nonzero(~(err < threshold))[0]
    if above.size == 0:
        return float(t[0]) if t.size else None
    if above[-1] + 1 >= t.size:
        return None
    return float(t[above[-1] + 1])


MODE_BAND = (5.0, 15.0)  # rad/s: where Case 1's lightly damped ~9.3 rad/s closed-loop mode lies


def mode_amplitude(t: np.ndarray, y: np.ndarray, window: float = 100.0) -> float:
    """Largest amplitude of ``y`` (cubic trend removed, Hann window) in :data:`MODE_BAND` over
    the last ``window`` s of uniformly sampled ``(t, y)``: the sustained part of the closed
    loop's lightly damped fast mode (``docs/performance.md``). Calm runs give < 1e-4 N m for
    tau_r, a sustained limit cycle > 0.01 N m."""
    last = t >= t[-1] - window
    tt, yy = t[last], y[last]
    yy = yy - np.polyval(np.polyfit(tt, yy, 3), tt)
    spectrum = np.abs(np.fft.rfft(yy * np.hanning(yy.size))) * 4.0 / yy.size
    omega = 2.0 * np.pi * np.fft.rfftfreq(yy.size, tt[1] - tt[0])
    band = (omega > MODE_BAND[0]) & (omega < MODE_BAND[1])
    return float(np.max(spectrum[band])) if band.any() else math.nan


class _Settling:
    """:func:`settling_time` of a series that arrives in blocks, in O(1) memory."""

    def __init__(self, threshold: float):
        self.threshold = threshold
        self.t_first: float | None = None
        self.ever_above = False
        self.after_above: float | None = None  # t of the sample after the last one above
        self.pending = False  # the last sample seen is above: the next one settles it

    def add(self, t: np.ndarray, err: np.ndarray) -> None:
        if t.size == 0:
            return
        if self.t_first is None:
            self.t_first = float(t[0])
        if self.pending:
            self.after_above, self.pending = float(t[0]), False
        above = np.nonzero(~(err < self.threshold))[0]
        if above.size:
            self.ever_above = True
            j = int(above[-1])
            if j + 1 < t.size:
                self.after_above = float(t[j + 1])
            else:
                self.after_above, self.pending = None, True

    def value(self) -> float | None:
        if not self.ever_above:
            return self.t_first
        return None if self.pending else self.after_above


_TAIL_KEYS = ("t", "eta_e1", "eta_e2", "psi_e")

Estimates = Mapping[str, Mapping[str, tuple[str, str]]]
"""A controller's estimation metrics: ``{metric: {axis: (estimate column, true column)}}``
(:attr:`auv_mj.controllers.Controller.estimates`)."""


class MetricsAccumulator:
    """A sink reducing a run's logged samples to what :func:`metrics` needs, in memory
    bounded by the window (about ``METRICS_WINDOW / log_interval`` rows plus one block).

    It keeps the last ``window`` seconds of ``t``, ``eta_e1``, ``eta_e2``, ``psi_e`` (and the
    columns of the controller's ``estimates``, e.g. the DO's of a CT run), the running maxima
    of |tau_u| and |tau_r|, the settling state of eta_e1 and eta_e2, and the estimates' sums
    of squared errors. Every metric then equals the in-memory formula on the whole series
    exactly, but the whole-run RMS estimation errors, whose sums are accumulated block by
    block (equal to rounding, ~1e-15 relative).
    """

    def __init__(self, estimates: Estimates = {}, window: float = METRICS_WINDOW):  # noqa: B006
        self.estimates = {m: dict(axes) for m, axes in estimates.items()}
        self.window = window
        self.rows = 0
        pairs = [pair for axes in self.estimates.values() for pair in axes.values()]
        self._keys = _TAIL_KEYS + tuple(k for pair in pairs for k in pair)
        self._tail: deque[dict[str, np.ndarray]] = deque()
        self._max_abs: dict[str, float | None] = {"tau_u": None, "tau_r": None}
        self._six_dof: dict[str, float] | None = None  # a 6-DOF run's maxima (it logs z)
        self._settling = {k: _Settling(SETTLED_BELOW) for k in ("eta_e1", "eta_e2")}
        # sum over every sample of (estimate - truth)^2, per metric and axis
        self._sq = {m: dict.fromkeys(axes, 0.0) for m, axes in self.estimates.items()}

    def __call__(self, block: Mapping[str, np.ndarray]) -> None:
        with np.errstate(all="ignore"):  # a diverged run's samples may overflow: inf is fine
            self._add(block)

    def _add(self, block: Mapping[str, np.ndarray]) -> None:
        t = np.asarray(block["t"], dtype=float)
        if t.size == 0:
            return
        self.rows += t.size
        for key in self._max_abs:
            m = float(np.max(np.abs(block[key])))
            prev = self._max_abs[key]
            self._max_abs[key] = m if prev is None else float(np.max([prev, m]))  # NaN wins
        for key, settling in self._settling.items():
            settling.add(t, np.asarray(block[key], dtype=float))
        if "z" in block:
            seen = {
                "max_abs_depth_error": np.abs(np.asarray(block["z"]) - np.asarray(block["z_d"])),
                "max_abs_roll": np.abs(block["phi"]),
                "max_abs_pitch": np.abs(block["theta"]),
                "max_abs_delta_r": np.abs(block["delta_r"]),
                "max_abs_delta_s": np.abs(block["delta_s"]),
            }
            prev = self._six_dof or {}
            self._six_dof = {
                k: float(np.max([np.max(v), prev.get(k, 0.0)])) for k, v in seen.items()
            }
        for metric, axes in self.estimates.items():
            for axis, (estimate, truth) in axes.items():
                e = np.asarray(block[estimate]) - np.asarray(block[truth])
                self._sq[metric][axis] += float(np.sum(e**2))
        self._tail.append({k: np.array(block[k], dtype=float) for k in self._keys})
        # a block wholly earlier than (latest t - window) can never be in the final window
        t_latest = float(t[-1])
        while len(self._tail) > 1 and self._tail[0]["t"][-1] < t_latest - self.window:
            self._tail.popleft()

    def tail(self) -> dict[str, np.ndarray]:
        """The kept end of the series (at least the last ``window`` seconds), by key."""
        if not self._tail:
            return {k: np.empty(0) for k in self._keys}
        return {k: np.concatenate([b[k] for b in self._tail]) for k in self._keys}

    def values(self) -> dict:
        """The sample-based metrics of :func:`metrics`."""
        with np.errstate(all="ignore"):
            return self._values()

    def _values(self) -> dict:
        c = self.tail()
        t = c["t"]
        last = t >= (t[-1] - self.window) if t.size else t.astype(bool)
        out: dict = {
            "window": [float(t[last][0]), float(t[-1])] if t.size else None,
            "eta_e1": _stats(c["eta_e1"][last]),
            "eta_e2": _stats(c["eta_e2"][last]),
            "abs_psi_e": _stats(np.abs(c["psi_e"][last])),
            "eta_e2_settling_time": self._settling["eta_e2"].value(),
            "eta_e1_settling_time": self._settling["eta_e1"].value(),
            "max_abs_tau_u": self._max_abs["tau_u"],
            "max_abs_tau_r": self._max_abs["tau_r"],
        }
        if self._six_dof is not None:  # whole-run maxima of the 6-DOF vehicle's motion
            out["six_dof"] = dict(self._six_dof)
        if t.size:
            for metric, axes in self.estimates.items():
                rms = {axis: math.sqrt(self._sq[metric][axis] / self.rows) for axis in axes}
                for axis, (estimate, truth) in axes.items():
                    e = c[estimate] - c[truth]
                    rms[f"{axis}_last"] = float(np.sqrt(np.mean(e[last] ** 2)))
                out[metric] = rms
        return out


def tracking(eta_e1_mean: float | None, sim_time: float) -> str | None:
    """``"lost"`` if the last window's mean position error exceeds :data:`TRACKING_LOST_ABOVE`,
    ``"tracking"`` if not; None for a run shorter than two windows (``sim_time``, s), with no
    window or a NaN error: not judged."""
    too_short = sim_time < 2 * METRICS_WINDOW
    if too_short or eta_e1_mean is None or not math.isfinite(eta_e1_mean):
        return None
    return "lost" if eta_e1_mean > TRACKING_LOST_ABOVE else "tracking"


def metrics(result: RunResult) -> dict:
    """The numbers a reader needs to judge the run (see docs/scenarios.md for each).

    Sample-based metrics come from ``result.summary`` (a :class:`MetricsAccumulator` fed
    while the run streamed), or, for a result without one, from ``result.columns``.
    """
    sc = result.scenario
    summary = result.summary
    if summary is None:
        summary = MetricsAccumulator(sc.controller_class.estimates)
        summary(result.columns)
    sample = summary.values()
    sim_time = result.sim_time
    u_max, r_max = sc.tau_max
    out: dict = {
        "status": result.status,
        "message": result.message,
        "scenario": sc.name,
        "controller": sc.controller_name,
        "steps": result.steps,
        "sim_time": sim_time,
        "wall_time": result.wall_time,
        "realtime_factor": sim_time / result.wall_time if result.wall_time > 0 else None,
        # how it ran, not what: both engines give the same numbers (tests/test_native.py)
        "engine": {
            "loop": result.engine[0],
            "hydrodynamics": result.engine[1],
            "why_python": result.engine_reason or None,  # why the native engine's loop did not run
        },
        "window": sample["window"],
        "tracking": tracking(sample["eta_e1"]["mean"], sim_time),
        "tracking_lost_above": TRACKING_LOST_ABOVE,
        "eta_e1": sample["eta_e1"],
        "eta_e2": sample["eta_e2"],
        "abs_psi_e": sample["abs_psi_e"],
        "eta_e2_settling_time": sample["eta_e2_settling_time"],
        "eta_e1_settling_time": sample["eta_e1_settling_time"],
        "tau_u_max": u_max,
        "tau_r_max": r_max,
        "max_abs_tau_u": sample["max_abs_tau_u"],
        "max_abs_tau_r": sample["max_abs_tau_r"],
        "time_above_limit_u": result.limit_time[0],
        "time_above_limit_r": result.limit_time[1],
        "total_variation_per_s_u": result.total_variation[0] / sim_time if sim_time else None,
        "total_variation_per_s_r": result.total_variation[1] / sim_time if sim_time else None,
    }
    if "six_dof" in sample:
        out["six_dof"] = sample["six_dof"]
    for metric in summary.estimates:
        if metric in sample:
            out[metric] = sample[metric]
    return out


class FigureSeries:
    """A sink keeping, in bounded memory, the rows ``viz.figures.run_figures`` draws.

    A run expected to log at most :data:`FIGURE_FULL_ROWS` rows is kept whole (its figures
    are those of the full series). A longer one is cut into :data:`FIGURE_BINS` bins of
    ``ceil(expected_rows / FIGURE_BINS)`` consecutive rows, and of each bin only the rows
    holding some column's minimum or maximum (NaN ignored) and the bin's first and last rows
    are kept: every curve keeps its envelope at the bin's resolution (a spike is never
    dropped) and the start and end points stay exact, in at most ``2 (columns + 1)`` rows a
    bin, whatever ``t_end``.
    """

    def __init__(self, names: Sequence[str], expected_rows: int):
        self.names = tuple(names)
        self.full = expected_rows <= FIGURE_FULL_ROWS
        self.bin_rows = 1 if self.full else -(-expected_rows // FIGURE_BINS)
        self._kept: list[np.ndarray] = []
        self._pending = np.empty((0, len(self.names)))

    @property
    def rows(self) -> int:
        """Rows held now (kept and pending)."""
        return sum(a.shape[0] for a in self._kept) + self._pending.shape[0]

    def __call__(self, block: Mapping[str, np.ndarray]) -> None:
        rows = np.column_stack([np.asarray(block[n], dtype=float) for n in self.names])
        if self.full:
            self._kept.append(rows)
            return
        if self._pending.shape[0]:
            rows = np.vstack([self._pending, rows])
        n_bins = rows.shape[0] // self.bin_rows
        whole = n_bins * self.bin_rows
        if n_bins:
            self._kept.append(self._reduce(rows[:whole].reshape(n_bins, self.bin_rows, -1)))
        self._pending = rows[whole:].copy()

    @staticmethod
    def _reduce(bins: np.ndarray) -> np.ndarray:
        """The extreme, first and last rows of each of ``bins`` (n_bins x rows x columns)."""
        n_bins, size, _ = bins.shape
        nan = np.isnan(bins)
        lo = np.where(nan, np.inf, bins).argmin(axis=1)  # n_bins x columns
        hi = np.where(nan, -np.inf, bins).argmax(axis=1)
        ends = np.broadcast_to([0, size - 1], (n_bins, 2))
        idx = np.concatenate([lo, hi, ends], axis=1) + (np.arange(n_bins) * size)[:, None]
        return bins.reshape(n_bins * size, -1)[np.unique(idx)]

    def series(self) -> dict[str, np.ndarray]:
        """The kept rows as columns by name, in time order."""
        parts = list(self._kept)
        if self._pending.shape[0]:
            parts.append(self._reduce(self._pending[None, :, :]))
        table = np.concatenate(parts) if parts else np.empty((0, len(self.names)))
        return {name: table[:, i] for i, name in enumerate(self.names)}


def write_metrics(path: Path, values: Mapping) -> None:
    write_atomic(path, json.dumps(_finite(values), indent=2) + "\n")


def _finite(value):
    """JSON has no NaN/inf: write them as null."""
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, Mapping):
        return {k: _finite(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_finite(v) for v in value]
    return value
