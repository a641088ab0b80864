"""What a run writes: timeseries.csv, metrics.json, scenario.toml, safely.

Every file is written to a temporary name in the same folder and renamed into place when
complete, so a crash never leaves a half-written file under a final name. The CSV is streamed
block by block as the run produces samples (memory stays bounded on long runs).
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np

from auv_mj.simulation import UNITS, RunResult

METRICS_WINDOW = 100.0  # s: the "last 100 s" over which steady-state errors are averaged
SETTLED_BELOW = 0.1  # m: eta_e2 settling threshold


def write_atomic(path: Path, text: str) -> None:
    tmp = path.with_name(path.name + ".partial")
    tmp.write_text(text)
    os.replace(tmp, path)


class CsvStream:
    """A CSV sink for :func:`auv_mj.simulation.run`: header, then rows as blocks arrive.

    Values are written with Python's shortest round-trip repr, so the file holds exactly the
    simulated doubles and the same run writes the same bytes.
    """

    def __init__(self, path: Path, names: Sequence[str]):
        self.path = path
        self.names = tuple(names)
        self._tmp = path.with_name(path.name + ".partial")
        self._file = self._tmp.open("w", newline="\n")
        self._file.write(",".join(self.names) + "\n")

    def __call__(self, block: Mapping[str, np.ndarray]) -> None:
        table = np.column_stack([block[n] for n in self.names]).tolist()
        self._file.write("".join(",".join(map(repr, row)) + "\n" for row in table))

    def close(self) -> None:
        """Finish and rename into place (also after an interrupted or diverged run)."""
        if not self._file.closed:
            self._file.close()
            os.replace(self._tmp, self.path)


def read_csv(path: Path) -> dict[str, np.ndarray]:
    """Columns of a timeseries.csv, by name."""
    with path.open() as f:
        names = f.readline().strip().split(",")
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


def metrics(result: RunResult) -> dict:
    """The numbers a reader needs to judge the run (see docs/scenarios.md for each)."""
    c = result.columns
    sc = result.scenario
    t = c["t"]
    sim_time = result.sim_time
    last = t >= (t[-1] - METRICS_WINDOW) if t.size else t.astype(bool)
    u_max, r_max = sc.tau_max
    out: dict = {
        "status": result.status,
        "message": result.message,
        "scenario": sc.name,
        "controller": sc.kind,
        "steps": result.steps,
        "sim_time": sim_time,
        "wall_time": result.wall_time,
        "realtime_factor": sim_time / result.wall_time if result.wall_time > 0 else None,
        "window": [float(t[last][0]), float(t[-1])] if t.size else None,
        "eta_e1": _stats(c["eta_e1"][last]),
        "eta_e2": _stats(c["eta_e2"][last]),
        "abs_psi_e": _stats(np.abs(c["psi_e"][last])),
        "eta_e2_settling_time": settling_time(t, c["eta_e2"], SETTLED_BELOW),
        "eta_e1_settling_time": settling_time(t, c["eta_e1"], SETTLED_BELOW),
        "tau_u_max": u_max,
        "tau_r_max": r_max,
        "max_abs_tau_u": float(np.max(np.abs(c["tau_u"]))) if t.size else None,
        "max_abs_tau_r": float(np.max(np.abs(c["tau_r"]))) if t.size else None,
        "time_above_limit_u": result.limit_time[0],
        "time_above_limit_r": result.limit_time[1],
        "total_variation_per_s_u": result.total_variation[0] / sim_time if sim_time else None,
        "total_variation_per_s_r": result.total_variation[1] / sim_time if sim_time else None,
    }
    if sc.kind == "ct" and t.size:
        ex, ey = c["dhat_x"] - c["delta_x"], c["dhat_y"] - c["delta_y"]
        out["do_rms_error"] = {
            "x": float(np.sqrt(np.mean(ex**2))),
            "y": float(np.sqrt(np.mean(ey**2))),
            "x_last": float(np.sqrt(np.mean(ex[last] ** 2))),
            "y_last": float(np.sqrt(np.mean(ey[last] ** 2))),
        }
    return out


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


def csv_header_doc() -> str:
    """Column names with units, for docs and --help."""
    return ", ".join(f"{k} [{u}]" for k, u in UNITS.items())
