"""The streamed outputs (auv_mj.outputs) are bounded and exact: the streamed metrics equal the
whole-series formulas, the figures' series keeps every envelope within a bounded number of
rows, and the metrics' tail is bounded by its window.
"""

from __future__ import annotations

import numpy as np
import pytest
from helpers import builtin

from auv_mj import outputs, simulation


def _old_metrics(result) -> dict:
    """The in-memory formulas of the metrics on the whole series (before streaming)."""
    c = result.columns
    t = c["t"]
    last = t >= (t[-1] - outputs.METRICS_WINDOW)
    ex, ey = c["dhat_x"] - c["delta_x"], c["dhat_y"] - c["delta_y"]
    stats = lambda a: {"mean": float(np.mean(a)), "max": float(np.max(a))}  # noqa: E731
    return {
        "window": [float(t[last][0]), float(t[-1])],
        "eta_e1": stats(c["eta_e1"][last]),
        "eta_e2": stats(c["eta_e2"][last]),
        "abs_psi_e": stats(np.abs(c["psi_e"][last])),
        "eta_e2_settling_time": outputs.settling_time(t, c["eta_e2"], 0.1),
        "eta_e1_settling_time": outputs.settling_time(t, c["eta_e1"], 0.1),
        "max_abs_tau_u": float(np.max(np.abs(c["tau_u"]))),
        "max_abs_tau_r": float(np.max(np.abs(c["tau_r"]))),
        "do_rms_error": {
            "x": float(np.sqrt(np.mean(ex**2))),
            "y": float(np.sqrt(np.mean(ey**2))),
            "x_last": float(np.sqrt(np.mean(ex[last] ** 2))),
            "y_last": float(np.sqrt(np.mean(ey[last] ** 2))),
        },
    }


def test_streamed_metrics_equal_the_whole_series_formulas():
    result = simulation.run(builtin("case1", ("t_end", 250.0)))
    assert result.columns["t"].size > 2 * simulation.BLOCK_ROWS  # several blocks streamed
    got = outputs.metrics(result)
    want = _old_metrics(result)
    rms, want_rms = got.pop("do_rms_error"), want.pop("do_rms_error")
    for key, value in want.items():
        assert got[key] == value, key
    assert rms["x_last"] == want_rms["x_last"] and rms["y_last"] == want_rms["y_last"]
    assert rms["x"] == pytest.approx(want_rms["x"], rel=1e-12)
    assert rms["y"] == pytest.approx(want_rms["y"], rel=1e-12)
    # settling times crossing block boundaries, and a series that ends above the threshold
    t = np.arange(5000) * 0.05
    for err in (np.r_[np.ones(2000), np.zeros(3000)], np.r_[np.zeros(4999), 1.0], np.zeros(5000)):
        acc = outputs.MetricsAccumulator()
        for i in range(0, 5000, 1999):
            block = {"t": t[i : i + 1999], "eta_e1": err[i : i + 1999], "eta_e2": err[i : i + 1999]}
            acc({**block, "psi_e": block["t"] * 0, "tau_u": block["t"], "tau_r": block["t"]})
        assert acc.values()["eta_e1_settling_time"] == outputs.settling_time(t, err, 0.1)


def test_figure_series_is_bounded_and_keeps_every_envelope():
    rng = np.random.default_rng(0)
    names = ("t", "a", "b", "c")

    def feed(n: int):
        fs = outputs.FigureSeries(names, n)
        data = {"t": np.arange(n) * 0.05, "a": rng.standard_normal(n)}
        data["b"] = np.cumsum(rng.standard_normal(n))
        data["c"] = np.where(rng.random(n) < 1e-4, 1e3, 0.0)  # rare one-sample spikes
        data["c"][n // 3] = np.nan
        for i in range(0, n, simulation.BLOCK_ROWS):
            fs({k: v[i : i + simulation.BLOCK_ROWS] for k, v in data.items()})
        return fs, data, fs.series()

    fs, data, kept = feed(20_000)  # a normal run: kept whole
    assert fs.full and all(np.array_equal(kept[k], data[k], equal_nan=True) for k in names)
    for n in (200_000, 1_000_000):
        fs, data, kept = feed(n)
        bound = outputs.FIGURE_BINS * 2 * (len(names) + 1)
        assert not fs.full and fs.rows <= bound and kept["t"].size <= bound
        assert np.all(np.diff(kept["t"]) > 0)  # rows in time order, none repeated
        assert kept["t"][0] == data["t"][0] and kept["t"][-1] == data["t"][-1]
        for k in ("a", "b", "c"):
            assert np.nanmax(kept[k]) == np.nanmax(data[k]) and np.nanmin(kept[k]) == np.nanmin(
                data[k]
            )
        spiky_bins = np.unique(np.nonzero(data["c"] == 1e3)[0] // fs.bin_rows)
        kept_spikes = np.searchsorted(data["t"], kept["t"][kept["c"] == 1e3]) // fs.bin_rows
        assert np.array_equal(np.unique(kept_spikes), spiky_bins)  # no spike dropped
        # every bin's extremes: the envelope at bin resolution
        size = fs.bin_rows
        bins = np.minimum(np.searchsorted(data["t"], kept["t"]) // size, n // size)
        for k in ("a", "b"):
            full_max = data[k][: n // size * size].reshape(-1, size).max(axis=1)
            kept_max = np.full(full_max.size, -np.inf)
            np.maximum.at(kept_max, bins[bins < full_max.size], kept[k][bins < full_max.size])
            assert np.array_equal(kept_max, full_max)


def test_the_metrics_tail_is_bounded_by_the_window():
    acc = outputs.MetricsAccumulator()
    t = np.arange(2000) * 0.05
    for i in range(200):  # 200 blocks, 20 000 s
        block = {k: np.zeros(2000) for k in ("eta_e1", "eta_e2", "psi_e", "tau_u", "tau_r")}
        acc({**block, "t": t + i * 100.0})
    assert acc.rows == 400_000
    assert acc.tail()["t"].size <= 2000 + 2 * 2000  # the 100 s window and up to two blocks
