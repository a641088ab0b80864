"""Static figures of viz.figures on synthetic runs shaped like the paper's Case 1 / Case 2.

The series follow the runner's contract (60k samples over 200 pi s, SI units, radians): a CT run
with saturated inputs, the unsaturated tau_c, DO estimate and true Delta; an SMC run whose
inputs chatter (sign() switching) with a large initial peak. The 60k-sample runs are drawn
once per module; the key-tolerance tests use short series to stay fast.
"""

from __future__ import annotations

import ast
import itertools
from pathlib import Path

import auv_mj.viz.figures as figures
import matplotlib.image as mpimg
import matplotlib.pyplot as plt
import numpy as np
import pytest
from auv_mj.viz.figures import MAX_POINTS, compare_figures, minmax_indices, run_figures

from auv_mj import controllers

N = 60_000
T_END = 200.0 * np.pi  # s, Case 1 / Case 2
L_OFFSET = 0.35  # m, Table 1
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"

RUN_FILES = {"trajectory.png", "errors.png", "inputs.png", "velocities.png"}
COMPARE_FILES = {"compare_trajectory.png", "compare_errors.png", "compare_inputs.png"}


def make_run(controller: str, n: int = N, seed: int = 0) -> tuple[dict, dict]:
    """A synthetic (series, info) pair on the sinusoid of Trajectory 1."""
    rng = np.random.default_rng(seed)
    t = np.linspace(0.0, T_END, n)
    x_d, y_d = 0.5 * t, 20.0 * np.cos(0.02 * t)
    psi_d = np.arctan2(-0.4 * np.sin(0.02 * t), 0.5)
    decay = np.exp(-t / 40.0)
    psi = psi_d + 0.3 * decay * np.sin(0.1 * t)
    ct = controller == "ct"
    offset = L_OFFSET if ct else 0.0
    x = x_d - offset * np.cos(psi_d)
    y = y_d - 2.0 * decay - offset * np.sin(psi_d)
    x_r, y_r = x + L_OFFSET * np.cos(psi), y + L_OFFSET * np.sin(psi)
    s = {
        "t": t,
        "x": x,
        "y": y,
        "psi": psi,
        "u": 0.5 + 0.1 * decay,
        "v": 0.02 * np.sin(0.02 * t),
        "r": -0.008 * np.cos(0.02 * t),
        "x_d": x_d,
        "y_d": y_d,
        "psi_d": psi_d,
        "x_r": x_r,
        "y_r": y_r,
        "eta_e1": np.hypot(x - x_d, y - y_d),
        "eta_e2": np.hypot(x_r - x_d, y_r - y_d),
        # one full turn added: the figures must wrap psi_e to (-pi, pi]
        "psi_e": psi - psi_d + 2.0 * np.pi,
        "tau_d1": -3.0 + 2.0 * np.sin(0.2 * t),
        "tau_d2": 5.0 + 0.2 * np.sin(0.2 * t),
        "tau_d3": 2.0 + np.sin(0.1 * t),
    }
    info: dict[str, object] = {
        "tau_u_max": 30.0,
        "tau_r_max": 30.0,
        "schema": controllers.get(controller).schema(),
    }
    if ct:
        s["tau_cu"] = 60.0 * decay + 15.0 + 3.0 * np.sin(0.2 * t)
        s["tau_cr"] = -40.0 * decay * np.cos(0.3 * t) + 2.0 * np.sin(0.1 * t)
        s["tau_u"] = 30.0 * np.tanh(s["tau_cu"] / 30.0)  # eq. (26)
        s["tau_r"] = 30.0 * np.tanh(s["tau_cr"] / 30.0)
        s["delta_x"] = 0.05 * np.sin(0.2 * t) - 0.1 + 0.05 * rng.standard_normal(n)
        s["delta_y"] = 0.15 + 0.02 * np.sin(0.1 * t) + 0.05 * rng.standard_normal(n)
        s["dhat_x"] = 0.05 * np.sin(0.2 * t) - 0.1 - 0.1 * decay
        s["dhat_y"] = 0.15 + 0.02 * np.sin(0.1 * t) + 0.1 * decay
        info |= {"label": "Case 1 (CT)", "controller": "ct", "l": L_OFFSET}
    else:
        switch = np.sign(np.sin(2.0 * np.pi * 7.3 * t))  # chattering of sign(S)
        s["tau_u"] = 200.0 * np.exp(-t / 2.0) + 15.0 + 3.0 * switch
        s["tau_r"] = -120.0 * np.exp(-t / 3.0) + 2.0 * np.sin(0.1 * t) + 4.0 * switch
        s["s1"] = 0.1 * switch * decay
        s["s2"] = 0.1 * switch
        info |= {"label": "Case 2 (SMC)", "controller": "smc"}
    return s, info


def assert_png(path: Path) -> None:
    """A real PNG of figure size (~8x5 in at ~120 dpi) with something drawn on it."""
    assert path.is_file(), path
    assert path.read_bytes()[:8] == PNG_MAGIC, path
    img = mpimg.imread(path)
    h, w = img.shape[:2]
    assert 400 <= h <= 1200 and 800 <= w <= 1400, (path.name, img.shape)
    gray = img[..., :3].mean(axis=2)
    assert gray.std() > 0.05, (path.name, gray.std())  # not blank
    assert (gray < 0.5).mean() > 0.005, path.name  # some ink: lines, text


@pytest.fixture(scope="module")
def runs() -> dict[str, tuple[dict, dict]]:
    return {"ct": make_run("ct"), "smc": make_run("smc", seed=1)}


@pytest.fixture(scope="module")
def drawn(runs, tmp_path_factory) -> dict[str, object]:
    """Figures of both 60k-sample runs and of their comparison."""
    root = tmp_path_factory.mktemp("figures")
    out: dict[str, object] = {}
    for name, (series, info) in runs.items():
        out[name] = run_figures(series, info, root / name)
    out["compare"] = compare_figures([runs["ct"], runs["smc"]], root / "compare" / "nested")
    return out


# --- run_figures ------------------------------------------------------------------------------


def test_ct_run_writes_all_figures(drawn):
    paths = drawn["ct"]
    assert {p.name for p in paths} == RUN_FILES | {"disturbance.png"}
    assert len(paths) == len(set(paths))
    for p in paths:
        assert_png(p)


def test_smc_run_has_no_disturbance_figure_and_its_surfaces_in_controller_png(drawn):
    paths = drawn["smc"]
    assert {p.name for p in paths} == RUN_FILES | {"controller.png"}
    assert not (paths[0].parent / "disturbance.png").exists()
    for p in paths:
        assert_png(p)


def test_figures_are_closed_after_saving(drawn):
    assert plt.get_fignums() == []


# --- compare_figures --------------------------------------------------------------------------


def test_compare_writes_overlays_and_disturbance_for_a_ct_run(drawn):
    paths = drawn["compare"]
    assert {p.name for p in paths} == COMPARE_FILES | {"compare_disturbance.png"}
    assert paths[0].parent.name == "nested"  # outdir created, parents included
    for p in paths:
        assert_png(p)


def test_compare_of_nothing_writes_nothing(tmp_path):
    assert compare_figures([], tmp_path / "empty") == []


# --- tolerance of the input contract ---------------------------------------------------------


def test_missing_optional_keys_are_tolerated(tmp_path):
    ct, ct_info = make_run("ct", n=3000)
    optional = ("tau_cu", "tau_cr", "x_r", "y_r", "eta_e2", "tau_d1", "tau_d2", "tau_d3")
    for key in (*optional, "dhat_x", "dhat_y", "delta_x", "delta_y"):
        del ct[key]
    del ct_info["l"]
    ct["tau_u"][-100:] = np.inf  # and a diverged tail: the figures must still be drawn
    ct["x"][-50:] = np.nan
    # a CT run without any observer signal: the DO figure is skipped, with a warning
    with pytest.warns(RuntimeWarning, match="disturbance.png"):
        paths = run_figures(ct, ct_info, tmp_path / "ct")
    assert {p.name for p in paths} == RUN_FILES

    # ... and no compare_disturbance.png either when no CT run has DO signals; the SMC run has
    # no s1, s2, v nor tau_u limit, and a tau_r limit unlike the CT run's (one pair per run)
    smc, smc_info = make_run("smc", n=2000, seed=2)
    del smc["s1"], smc["s2"], smc["v"], smc_info["tau_u_max"]
    smc_info |= {"label": "Case 4 (SMC)", "tau_r_max": 25.0}
    paths = compare_figures([(ct, ct_info), (smc, smc_info)], tmp_path / "cmp")
    assert {p.name for p in paths} == COMPARE_FILES
    for p in paths:
        assert_png(p)
    assert plt.get_fignums() == []


def test_only_time_is_mandatory(tmp_path):
    with pytest.raises(KeyError, match="'t'"):
        run_figures({"x": np.zeros(3)}, {"label": "bad"}, tmp_path)
    with pytest.warns(RuntimeWarning):
        assert run_figures({"t": np.arange(5.0)}, {}, tmp_path) == []


def test_unequal_lengths_are_rejected(tmp_path):
    s, info = make_run("smc", n=500)
    s["u"] = s["u"][:-1]
    with pytest.raises(ValueError, match="'u'"):
        run_figures(s, info, tmp_path)


# --- min/max-preserving decimation ------------------------------------------------------------


def test_decimation_keeps_the_envelope_of_a_chattering_signal():
    rng = np.random.default_rng(3)
    t = np.linspace(0.0, T_END, N)
    chatter = 10.0 * np.exp(-t / 50.0) * np.sign(np.sin(2.0 * np.pi * 13.7 * t))
    y = chatter + 0.3 * rng.standard_normal(N)
    y[12_345] = 80.0  # a one-sample spike, dropped by any stride
    idx = minmax_indices(y)

    assert idx.size <= MAX_POINTS + 2
    assert np.all(np.diff(idx) > 0)  # time order, no duplicates
    assert idx[0] == 0 and idx[-1] == N - 1
    assert y[idx].max() == y.max() == 80.0
    assert y[idx].min() == y.min()
    # the envelope holds bin by bin, not only globally: compare on 500 coarse windows
    edges = np.linspace(0, N, 501).astype(int)
    kept = np.zeros(N, dtype=bool)
    kept[idx] = True
    for a, b in itertools.pairwise(edges):
        w = y[a:b][kept[a:b]]
        assert w.max() == y[a:b].max() and w.min() == y[a:b].min()
    # a plain stride of the same length would have lost the spike
    assert 80.0 not in y[:: N // idx.size]


def test_decimation_leaves_short_series_whole_and_ignores_nan():
    y = np.sin(np.linspace(0.0, 10.0, 1000))
    assert np.array_equal(minmax_indices(y), np.arange(1000))
    z = np.cos(np.linspace(0.0, 50.0, 10_000))
    z[::7] = np.nan
    idx = minmax_indices(z, max_points=200)
    assert idx.size <= 202
    assert np.nanmax(z[idx]) == np.nanmax(z) and np.nanmin(z[idx]) == np.nanmin(z)


# --- layering ---------------------------------------------------------------------------------


def test_viz_reads_results_only():
    """No MuJoCo, no physics or controller import: the figures read recorded series and the
    signal schema that describes them."""
    tree = ast.parse(Path(figures.__file__).read_text())
    modules = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            modules |= {a.name for a in node.names}
        elif isinstance(node, ast.ImportFrom) and node.module:
            modules.add(node.module)
    roots = {m.split(".")[0] for m in modules}
    project = {m for m in modules if m.split(".")[0] == "auv_mj"}
    assert not roots & {"mujoco", "controllers"}, roots
    assert project <= {"auv_mj.signals"}, project  # the schema, plain data


def test_legends_write_every_symbol_as_mathtext():
    """The inputs legend reads $\\tau_u$ (applied) beside $\\tau_{cu}$ (before saturation), not
    a LaTeX symbol beside plain ``tau_cu``: signal legends are turned into mathtext alike."""
    import re

    from auv_mj.viz.figures import _tex

    assert _tex("tau_cu (before saturation)") == r"$\tau_{cu}$ (before saturation)"
    assert _tex("Delta_x (true, eq. 11)") == r"$\Delta_{x}$ (true, eq. 11)"
    assert _tex("S1 (eq. 36)") == "S1 (eq. 36)"
    assert _tex(r"$\tau_u$ (applied)") == r"$\tau_u$ (applied)"
    for kind in controllers.kinds():
        for sig in controllers.get(kind).schema().signals:
            plain = re.sub(r"\$[^$]*\$", "", _tex(sig.label))
            assert not re.search(r"\b(tau|Delta|eta|psi)_\w", plain), (kind, sig.label)


# --- the figures drawn alongside the run, in a child process ----------------------------------


def test_the_child_process_draws_the_bytes_this_process_draws_and_passes_its_warnings(tmp_path):
    from auv_mj.viz.figure_process import FigureProcess

    s, info = make_run("ct", n=6000)
    del s["u"], s["v"], s["r"]  # velocities.png skipped: its warning must reach this process
    with pytest.warns(RuntimeWarning, match="velocities.png"):
        here = run_figures(s, info, tmp_path / "here")
    child = FigureProcess()
    child.start(s, info, tmp_path / "child")
    with pytest.warns(RuntimeWarning, match="velocities.png"):
        paths = child.finish()
    assert child.drawn_by == "child"  # not the fallback: the child really drew them
    assert [p.name for p in paths] == [p.name for p in here]
    assert {p.name for p in here} == RUN_FILES - {"velocities.png"} | {"disturbance.png"}
    for a, b in zip(here, paths, strict=True):
        assert a.read_bytes() == b.read_bytes(), a.name


def test_the_messages_carry_the_exact_doubles_and_schema_and_every_key_the_figures_read(
    tmp_path,
):
    from auv_mj.viz.figure_process import (
        FIGURE_INFO,
        decode_info,
        decode_series,
        encode_info,
        encode_series,
    )

    s, info = make_run("smc", n=50)
    s["x"][3] = np.nan
    s["tau_u"][7] = np.inf
    series, folder = decode_series(*encode_series(s, Path("somewhere")))
    assert folder == Path("somewhere") and list(series) == list(s)
    for key, value in s.items():
        assert series[key].tobytes() == value.tobytes(), key
    back = decode_info(encode_info({**info, "other": object()}))
    assert back == {k: v for k, v in info.items() if k in FIGURE_INFO}
    assert back["schema"] == info["schema"]
    # what run_figures reads of info is what the message carries
    read = set()

    class Watched(dict):
        def get(self, key, default=None):
            read.add(key)
            return super().get(key, default)

        def __getitem__(self, key):
            read.add(key)
            return super().__getitem__(key)

    ct, ct_info = make_run("ct", n=50)
    run_figures(ct, Watched(ct_info), tmp_path)
    assert read <= set(FIGURE_INFO), read - set(FIGURE_INFO)
    # a current's velocity function cannot travel (the figures are then drawn here)
    assert encode_info({**info, "current": {"velocity": len}}) is None


def test_a_failure_in_the_child_is_the_failure_of_drawing_here(tmp_path):
    from auv_mj.viz.figure_process import FigureProcess

    child = FigureProcess()
    child.start({"x": np.zeros(3)}, {"label": "bad"}, tmp_path)  # no 't': run_figures raises
    with pytest.raises(KeyError, match="'t'"):
        child.finish()
    assert child.drawn_by == "here"
    # what the child cannot be given is drawn here, and the child is ended unused
    s, info = make_run("ct", n=500)
    child = FigureProcess()
    current = {"label": "uniform", "spatial": False,
               "velocity": lambda t, x, y: (np.full_like(x, 0.1), np.zeros_like(y))}  # fmt: skip
    child.start(s, {**info, "current": current}, tmp_path / "current")
    assert child.finish() and child.drawn_by == "here"
