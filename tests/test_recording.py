"""Tests of viz.recording: Rerun recordings written headlessly and read back.

Synthetic CT and SMC runs (20k samples at 0.01 s, in blocks of 1000) are recorded, read back
with ``rerun.chunk.RrdReader`` and compared with the input arrays; the files are checked
with the ``rerun rrd verify`` CLI of the wheel. The CLI runs with its config and data
directories in a temporary folder: it never reads the user's analytics settings, and as a
"first session" it sends no usage data.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pyarrow as pa
import pytest
from auv_mj.viz.recording import (
    PALETTE,
    PATH_ROWS_PER_CHUNK,
    PATH_SAMPLES_PER_ROW,
    RunRecorder,
    summarize,
    write_comparison,
)
from helpers import ns, read_chunks, read_series, verify
from rerun.chunk import RrdReader

from auv_mj import controllers

N = 20_000
BLOCK = 1000
DT = 0.01  # s
INFO_CT = {
    "label": "Case 1 (CT)",
    "controller": "ct",
    "tau_u_max": 30.0,
    "tau_r_max": 30.0,
    "l": 0.35,
    "schema": controllers.get("ct").schema(),
}
INFO_SMC = {
    "label": "Case 2 (SMC)",
    "controller": "smc",
    "tau_u_max": 30.0,
    "tau_r_max": 30.0,
    "schema": controllers.get("smc").schema(),
}
SCENARIO = '[case]\nname = "Case 1"\ncontroller = "ct"\n[ct]\nl = 0.35\n'

# where every sample key is plotted (single run)
SCALAR_ENTITY = {
    "eta_e1": "/plots/errors/position/eta_e1",
    "eta_e2": "/plots/errors/position/eta_e2",
    "psi_e": "/plots/errors/heading/psi_e",
    "tau_u": "/plots/inputs/surge/tau_u",
    "tau_r": "/plots/inputs/yaw/tau_r",
    "dhat_x": "/plots/observer/x/dhat_x",
    "dhat_y": "/plots/observer/y/dhat_y",
    "delta_x": "/plots/observer/x/delta_x",
    "delta_y": "/plots/observer/y/delta_y",
    "u": "/plots/velocities/u",
    "v": "/plots/velocities/v",
    "r": "/plots/velocities/r",
    "tau_d1": "/plots/disturbances/tau_d1",
    "tau_d2": "/plots/disturbances/tau_d2",
    "tau_d3": "/plots/disturbances/tau_d3",
    "tau_cu": "/plots/controller/tau_cu",
    "tau_cr": "/plots/controller/tau_cr",
    "s1": "/plots/controller/s1",
    "s2": "/plots/controller/s2",
    "x": "/plots/pose/x/x",
    "x_d": "/plots/pose/x/x_d",
    "x_r": "/plots/pose/x/x_r",
    "y": "/plots/pose/y/y",
    "y_d": "/plots/pose/y/y_d",
    "y_r": "/plots/pose/y/y_r",
    "psi": "/plots/pose/heading/psi",
    "psi_d": "/plots/pose/heading/psi_d",
}
WORLD = [
    "/world",
    "/world/auv",
    "/world/auv/hull",
    "/world/desired",
    "/world/actual",
    "/world/reference",
    "/world/desired_path",
]
TEXTS = ["/text/info", "/text/scenario", "/text/metrics", "/text/status"]


def synthetic_run(controller: str, n: int = N, seed: int = 0) -> dict[str, np.ndarray]:
    """Samples shaped like a trajectory-1 run (not physics: only the recording is tested)."""
    rng = np.random.default_rng(seed)
    t = np.arange(n) * DT
    x_d, y_d = 0.5 * t, 20.0 * np.cos(0.02 * t)
    psi_d = np.arctan2(-0.4 * np.sin(0.02 * t), 0.5)
    decay = np.exp(-t / 50.0)
    x, y = x_d - 0.3 * decay, y_d - 2.0 * decay
    psi = psi_d + 0.2 * decay
    offset = 0.35  # l of eq. (6), m
    run = {
        "t": t,
        "x": x,
        "y": y,
        "psi": psi,
        "u": 0.5 + 0.01 * rng.standard_normal(n),
        "v": 0.02 * np.sin(0.1 * t),
        "r": 0.001 * np.cos(0.02 * t),
        "x_d": x_d,
        "y_d": y_d,
        "psi_d": psi_d,
        "x_r": x + offset * np.cos(psi),
        "y_r": y + offset * np.sin(psi),
        "tau_u": 30.0 * np.tanh(np.sin(0.05 * t)),
        "tau_r": 30.0 * np.tanh(0.1 * np.cos(t)),
        "eta_e1": np.hypot(x - x_d, y - y_d),
        "eta_e2": decay,
        "psi_e": psi - psi_d,
        "tau_d1": -3 + 2 * np.sin(0.2 * t) + rng.standard_normal(n),
        "tau_d2": 5 + 0.2 * np.sin(0.2 * t) + rng.standard_normal(n),
        "tau_d3": 2 + np.sin(0.1 * t) + rng.standard_normal(n),
    }
    if controller == "ct":
        delta_x = 0.1 * np.sin(0.2 * t)
        delta_y = 0.15 + 0.02 * np.cos(0.1 * t)
        run |= {
            "tau_cu": 1.3 * run["tau_u"],
            "tau_cr": 1.1 * run["tau_r"],
            "delta_x": delta_x,
            "delta_y": delta_y,
            "dhat_x": delta_x * (1 - decay),
            "dhat_y": delta_y * (1 - decay),
        }
    else:
        run |= {"s1": decay * np.sin(t), "s2": decay * np.cos(t)}
    return run


def blocks(run: dict[str, np.ndarray], size: int = BLOCK):
    for start in range(0, run["t"].shape[0], size):
        yield {k: v[start : start + size] for k, v in run.items()}


def record(path: Path, run, info, metrics=None, scenario: str | None = SCENARIO) -> Path:
    recorder = RunRecorder(path, info)
    if scenario is not None:
        recorder.set_scenario(scenario)
    for block in blocks(run):
        recorder.log_block(block)
    recorder.finish(metrics)
    return path


def static_value(chunks, entity: str, component: str):
    """The last static value of ``component`` on ``entity`` (Python objects)."""
    found = None
    for chunk in chunks:
        if chunk.entity_path == entity and chunk.is_static:
            batch = chunk.to_record_batch()
            if component in batch.schema.names:
                found = batch.column(component).to_pylist()[-1]
    assert found is not None, f"no static {component} on {entity}"
    return found


def text_of(chunks, entity: str) -> str:
    return static_value(chunks, entity, "TextDocument:text")[0]


@pytest.fixture(scope="module")
def ct_run():
    return synthetic_run("ct")


@pytest.fixture(scope="module")
def smc_run():
    return synthetic_run("smc", seed=1)


@pytest.fixture(scope="module")
def ct_file(tmp_path_factory, ct_run):
    path = tmp_path_factory.mktemp("ct") / "case1.rrd"
    return record(path, ct_run, INFO_CT, metrics={"rms_eta_e1": 0.351, "settled": True})


@pytest.fixture(scope="module")
def ct_chunks(ct_file):
    return read_chunks(ct_file)


# ----------------------------------------------------------------------------- single run


def test_scalars_round_trip_exactly(ct_run, ct_chunks):
    _, chunks = ct_chunks
    for key, entity in SCALAR_ENTITY.items():
        if key not in ct_run:
            continue
        t, v = read_series(chunks, entity)
        np.testing.assert_array_equal(t, ns(ct_run["t"]), err_msg=key)
        np.testing.assert_allclose(v, ct_run[key], rtol=0, atol=1e-9, err_msg=key)


def test_limits_and_l_are_constant_series_over_the_run(ct_run, ct_chunks):
    _, chunks = ct_chunks
    for entity, value in [
        ("/plots/inputs/surge/tau_u_max", 30.0),
        ("/plots/inputs/surge/tau_u_min", -30.0),
        ("/plots/inputs/yaw/tau_r_max", 30.0),
        ("/plots/inputs/yaw/tau_r_min", -30.0),
        ("/plots/errors/position/l", 0.35),
    ]:
        t, v = read_series(chunks, entity)
        assert t[0] == 0 and t[-1] == ns(ct_run["t"][-1:])[0], entity
        np.testing.assert_array_equal(v, value)


def test_series_are_styled_once(ct_chunks):
    _, chunks = ct_chunks
    name = static_value(chunks, "/plots/errors/position/eta_e1", "SeriesLines:names")
    assert name[0].startswith("eta_e1")
    colors = {
        static_value(chunks, SCALAR_ENTITY[k], "SeriesLines:colors")[0]
        for k in ("eta_e1", "eta_e2", "psi_e")
    }
    assert len(colors) == 3
    styled = [c for c in chunks if c.entity_path == "/plots/errors/position/eta_e1" and c.is_static]
    assert len(styled) == 1


def test_pose_follows_every_sample(ct_run, ct_chunks):
    _, chunks = ct_chunks
    times, trans, quat = [], [], []
    for chunk in chunks:
        if chunk.entity_path == "/world/auv":
            batch = chunk.to_record_batch()
            times.append(batch.column("sim_time").cast(pa.int64()).to_numpy())
            trans.append(np.array(batch.column("Transform3D:translation").to_pylist())[:, 0])
            quat.append(np.array(batch.column("Transform3D:quaternion").to_pylist())[:, 0])
    t, p, q = np.concatenate(times), np.concatenate(trans), np.concatenate(quat)
    np.testing.assert_array_equal(t, ns(ct_run["t"]))
    # positions are float32 in Rerun: 1e-5 relative at 300 m
    np.testing.assert_allclose(p[:, 0], ct_run["x"], atol=1e-4)
    np.testing.assert_allclose(p[:, 1], ct_run["y"], atol=1e-4)
    np.testing.assert_array_equal(p[:, 2], 0.0)
    psi = 2.0 * np.arctan2(q[:, 2], q[:, 3])
    np.testing.assert_allclose(np.angle(np.exp(1j * (psi - ct_run["psi"]))), 0.0, atol=1e-6)
    np.testing.assert_array_equal(q[:, :2], 0.0)


def test_paths_grow_in_short_strips_that_join_up(ct_run, ct_chunks):
    _, chunks = ct_chunks
    k = PATH_SAMPLES_PER_ROW
    rows_per_block = -(-BLOCK // k)
    for entity, kx, ky in [
        ("/world/actual", "x", "y"),
        ("/world/reference", "x_r", "y_r"),
        ("/world/desired", "x_d", "y_d"),
    ]:
        rows = [c for c in chunks if c.entity_path == entity and not c.is_static]
        assert sum(c.num_rows for c in rows) == rows_per_block * (N // BLOCK)
        assert max(c.num_rows for c in rows) <= PATH_ROWS_PER_CHUNK
        times = np.concatenate(
            [c.to_record_batch().column("sim_time").cast(pa.int64()).to_numpy() for c in rows]
        )
        strips = np.concatenate(
            [
                np.array(c.to_record_batch().column("LineStrips3D:strips").to_pylist())[:, 0]
                for c in rows
            ]
        )
        assert strips.shape == (times.shape[0], k + 1, 3)
        assert np.all(np.diff(times) > 0)
        # each strip starts where the previous one ended, across blocks: one unbroken path
        np.testing.assert_array_equal(strips[1:, 0], strips[:-1, -1])
        # and the path visits every sample, in order, each by the time it was logged
        xy = np.column_stack([ct_run[kx], ct_run[ky]])
        path = np.concatenate([strips[:1, 0], *strips[:, 1:]])[:, :2]
        moved = np.r_[True, np.any(np.diff(path, axis=0) != 0, axis=1)]  # drop repeats
        np.testing.assert_allclose(path[moved], xy, atol=1e-4)
        t_last_sample = ns(ct_run["t"])[np.minimum(np.arange(1, rows_per_block + 1) * k, BLOCK) - 1]
        np.testing.assert_array_equal(times[:rows_per_block], t_last_sample)


def test_static_scene_and_text(ct_run, ct_chunks):
    _, chunks = ct_chunks
    hull = [c for c in chunks if c.entity_path == "/world/auv/hull"]
    assert len(hull) == 1 and hull[0].is_static  # logged once
    batch = hull[0].to_record_batch()
    vertices = np.array(batch.column("Mesh3D:vertex_positions").to_pylist()[0])
    assert vertices.shape[0] > 1000
    assert 1.2 < np.ptp(vertices[:, 0]) < 1.45  # REMUS 100: about 1.33 m long, x forward
    assert np.ptp(vertices[:, 1]) == pytest.approx(0.191, abs=0.005)
    assert static_value(chunks, "/world", "ViewCoordinates:xyz") is not None
    strip = np.array(static_value(chunks, "/world/desired_path", "LineStrips3D:strips")[0])
    assert strip.shape == (N, 3)
    assert "l = 0.35" in text_of(chunks, "/text/scenario")
    assert "rms_eta_e1 | 0.351" in text_of(chunks, "/text/metrics")
    assert "**ok**" in text_of(chunks, "/text/status")
    assert "Case 1 (CT)" in text_of(chunks, "/text/info")


def test_blueprint_lays_out_the_paper_figures(ct_chunks):
    reader, _ = ct_chunks
    blueprints = reader.blueprints()
    assert blueprints
    views: dict[str, str] = {}
    queries: set[str] = set()
    time_ranges = []
    for chunk in reader.stream(store=blueprints[-1]).to_chunks():
        batch = chunk.to_record_batch()
        names = batch.schema.names
        if "ViewBlueprint:display_name" in names:
            name = batch.column("ViewBlueprint:display_name").to_pylist()[-1][0]
            views[name] = batch.column("ViewBlueprint:class_identifier").to_pylist()[-1][0]
        if "ViewContents:query" in names:
            queries.update(batch.column("ViewContents:query").to_pylist()[-1])
        if "VisibleTimeRanges:ranges" in names:
            time_ranges += batch.column("VisibleTimeRanges:ranges").to_pylist()[-1]
    kinds = list(views.values())
    assert kinds.count("3D") == 1 and kinds.count("TimeSeries") >= 8
    assert kinds.count("TextDocument") == 4
    assert any("Fig. 3" in n for n in views) and any("Fig. 5" in n for n in views)
    for group in (
        "errors/position",
        "errors/heading",
        "inputs/surge",
        "inputs/yaw",
        "observer/x",
        "observer/y",
        "velocities",
    ):
        assert f"/plots/{group}/**" in queries
    assert "/world/**" in queries
    # the paths and every plot accumulate up to the cursor: (-inf, cursor + 0]
    assert time_ranges and all(
        r == {"timeline": "sim_time", "range": {"start": None, "end": 0}} for r in time_ranges
    )
    assert len(time_ranges) == 1 + sum(k == "TimeSeries" for k in kinds)


def test_summarize(ct_file, ct_run):
    summary = summarize(ct_file)
    assert summary["footer"] and summary["recordings"] == 1 and summary["blueprints"] >= 1
    assert summary["application_id"] == "auv_mj"
    assert summary["time_range"] == pytest.approx((0.0, ct_run["t"][-1]))
    entities = summary["entities"]
    for entity in [*WORLD, *TEXTS]:
        assert entity in entities, entity
    for key, entity in SCALAR_ENTITY.items():
        assert (entity in entities) == (key in ct_run), entity
        if key in ct_run:
            assert entities[entity]["rows"] == N
            assert "Scalars:scalars" in entities[entity]["components"]
    assert entities["/world/auv"]["rows"] == N
    assert entities["/world/actual"]["rows"] == N // PATH_SAMPLES_PER_ROW
    assert "Mesh3D:vertex_positions" in entities["/world/auv/hull"]["components"]
    assert entities["/world/auv/hull"]["static_rows"] == 1


@pytest.mark.slow
def test_smc_run_logs_only_its_keys(tmp_path, smc_run):
    path = record(tmp_path / "case2.rrd", smc_run, INFO_SMC, scenario=None)
    entities = summarize(path)["entities"]
    assert "/plots/controller/s1" in entities and "/plots/controller/s2" in entities
    assert not any(e.startswith("/plots/observer") for e in entities)
    assert "/plots/errors/position/l" not in entities  # l only for CT
    _, chunks = read_chunks(path)
    for key in ("eta_e1", "tau_u", "s1"):
        t, v = read_series(chunks, SCALAR_ENTITY[key])
        np.testing.assert_array_equal(t, ns(smc_run["t"]))
        np.testing.assert_allclose(v, smc_run[key], rtol=0, atol=1e-9)
    assert verify(path, tmp_path).returncode == 0


@pytest.mark.slow
def test_rrd_verify_passes_for_a_run(ct_file, tmp_path):
    result = verify(ct_file, tmp_path)
    assert result.returncode == 0, result.stdout + result.stderr


def test_finish_is_idempotent_and_ends_logging(tmp_path):
    run = synthetic_run("ct", n=2000)
    recorder = RunRecorder(tmp_path / "r.rrd", INFO_CT)
    recorder.log_block(run)
    recorder.finish({"a": 1.0})
    recorder.finish({"a": 2.0}, status="again")
    with pytest.raises(RuntimeError):
        recorder.log_block(run)
    _, chunks = read_chunks(tmp_path / "r.rrd")
    assert "**ok**" in text_of(chunks, "/text/status")
    assert "| a | 1 |" in text_of(chunks, "/text/metrics")


def test_context_manager_records_the_error(tmp_path):
    run = synthetic_run("smc", n=1500)
    with pytest.raises(ZeroDivisionError), RunRecorder(tmp_path / "e.rrd", INFO_SMC) as rec:
        rec.log_block(run)
        _ = 1 / 0
    _, chunks = read_chunks(tmp_path / "e.rrd")
    assert "error: ZeroDivisionError" in text_of(chunks, "/text/status")


def test_bad_blocks_are_rejected(tmp_path):
    recorder = RunRecorder(tmp_path / "bad.rrd", INFO_CT)
    with pytest.raises(ValueError, match="'t'"):
        recorder.log_block({"x": np.zeros(3)})
    with pytest.raises(ValueError, match="samples"):
        recorder.log_block({"t": np.zeros(3), "x": np.zeros(4)})
    with pytest.raises(ValueError, match="1-D"):
        recorder.log_block({"t": np.zeros(3), "x": np.zeros((3, 2))})
    recorder.log_block({"t": np.zeros(0)})  # an empty block is a no-op
    recorder.finish(None)
    assert summarize(tmp_path / "bad.rrd")["rows"] == 0


# ----------------------------------------------------------------------------- comparison


@pytest.mark.slow
def test_comparison(tmp_path, tmp_path_factory, ct_run, smc_run):
    path = tmp_path / "cmp.rrd"
    runs = [(ct_run, INFO_CT | {"scenario": SCENARIO}), (smc_run, INFO_SMC | {"scenario": "x = 1"})]
    write_comparison(path, runs, metrics=[{"rms_eta_e1": 0.35}, {"rms_eta_e1": 0.01}])
    assert verify(path, tmp_path).returncode == 0
    summary = summarize(path)
    entities = summary["entities"]
    for vehicle in ("/case_1_ct", "/case_2_smc"):
        for entity in [*WORLD, *TEXTS]:
            assert vehicle + entity in entities, vehicle + entity
    assert "/case_1_ct/plots/observer/x/dhat_x" in entities
    assert "/case_2_smc/plots/controller/s1" in entities
    assert "/comparison/metrics" in entities
    _, chunks = read_chunks(path)
    for vehicle, run in (("/case_1_ct", ct_run), ("/case_2_smc", smc_run)):
        t, v = read_series(chunks, vehicle + "/plots/errors/position/eta_e1")
        np.testing.assert_array_equal(t, ns(run["t"]))
        np.testing.assert_allclose(v, run["eta_e1"], rtol=0, atol=1e-9)
    # each vehicle in its own colour; its series named after its label
    hull = [
        tuple(static_value(chunks, f"{v}/world/auv/hull", "Mesh3D:albedo_factor"))
        for v in ("/case_1_ct", "/case_2_smc")
    ]
    assert hull[0] != hull[1]
    assert static_value(chunks, "/case_2_smc/plots/inputs/surge/tau_u", "SeriesLines:names")[
        0
    ].startswith("Case 2 (SMC): tau_u")
    rgba = static_value(chunks, "/case_1_ct/plots/inputs/surge/tau_u", "SeriesLines:colors")
    assert rgba[0] >> 8 == (PALETTE[0][0] << 16) | (PALETTE[0][1] << 8) | PALETTE[0][2]
    table = text_of(chunks, "/comparison/metrics")
    assert "Case 1 (CT) | Case 2 (SMC)" in table and "| rms_eta_e1 | 0.35 | 0.01 |" in table
    # shared plots: one view holds both vehicles' series
    reader = RrdReader(path)
    queries = []
    for chunk in reader.stream(store=reader.blueprints()[-1]).to_chunks():
        batch = chunk.to_record_batch()
        if "ViewContents:query" in batch.schema.names:
            queries.append(batch.column("ViewContents:query").to_pylist()[-1])
    assert [
        "/case_1_ct/plots/errors/position/**",
        "/case_2_smc/plots/errors/position/**",
    ] in queries


# ----------------------------------------------------------------------------- interruption

_WRITER = textwrap.dedent(
    """
    import sys, time
    import numpy as np
    from pathlib import Path
    from auv_mj.viz.recording import RunRecorder

    path, blocks, mode = Path(sys.argv[1]), int(sys.argv[2]), sys.argv[3]
    recorder = RunRecorder(path, {{"label": "killed", "controller": "ct", "tau_u_max": 30.0,
                                   "tau_r_max": 30.0, "l": 0.35}})
    for k in range(blocks):
        t = (np.arange({block}) + k * {block}) * 0.01
        recorder.log_block({{"t": t, "x": 0.5 * t, "y": np.sin(t), "psi": 0 * t,
                             "eta_e1": np.cos(t), "tau_u": np.tanh(t), "dhat_x": t}})
    print("logged", recorder.samples, flush=True)
    if mode == "hang":
        time.sleep(60)  # killed by the test with SIGKILL before this returns
    # mode "exit": the interpreter exits without finish()
    """
).format(block=BLOCK)


def _start_writer(tmp_path: Path, blocks: int, mode: str) -> tuple[subprocess.Popen, Path]:
    script = tmp_path / "writer.py"
    script.write_text(_WRITER)
    path = tmp_path / f"{mode}.rrd"
    proc = subprocess.Popen(
        [sys.executable, str(script), str(path), str(blocks), mode],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    return proc, path


def _check_partial(path: Path, samples: int) -> None:
    _, chunks = read_chunks(path)
    t, v = read_series(chunks, "/plots/errors/position/eta_e1")
    expected_t = np.arange(samples) * 0.01
    np.testing.assert_array_equal(t, ns(expected_t))
    np.testing.assert_allclose(v, np.cos(expected_t), rtol=0, atol=1e-9)
    assert "**running**" in text_of(chunks, "/text/status")  # never finished
    assert summarize(path)["entities"]["/world/auv/hull"]["static_rows"] == 1


@pytest.mark.slow
@pytest.mark.filterwarnings("ignore:RRD file has no footer")
def test_sigkilled_writer_leaves_a_valid_file(tmp_path):
    proc, path = _start_writer(tmp_path, blocks=5, mode="hang")
    try:
        line = proc.stdout.readline()
        assert line.strip() == f"logged {5 * BLOCK}", proc.stderr.read()
        os.kill(proc.pid, signal.SIGKILL)
    finally:
        proc.kill()
        proc.wait(timeout=30)
    assert proc.returncode == -signal.SIGKILL
    # no footer (the writer never closed the file): the rest verifies and reads back
    assert not summarize(path)["footer"]
    result = verify(path, tmp_path, check_footers=False)
    assert result.returncode == 0, result.stdout + result.stderr
    _check_partial(path, 5 * BLOCK)


@pytest.mark.slow
def test_unfinished_writer_exiting_normally_leaves_a_complete_file(tmp_path):
    proc, path = _start_writer(tmp_path, blocks=3, mode="exit")
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 0, err
    assert summarize(path)["footer"]  # Rerun closes the file at interpreter exit
    result = verify(path, tmp_path)
    assert result.returncode == 0, result.stdout + result.stderr
    _check_partial(path, 3 * BLOCK)


# ----------------------------------------------------------------------------- cost


@pytest.mark.slow
def test_60k_samples_in_blocks_are_all_in_the_file(tmp_path):
    """60k samples logged in blocks of 1000 are all read back (the cost of logging is a
    benchmark's business: bench/measure.py's outputs breakdown, not a test's)."""
    run = synthetic_run("ct", n=60_000, seed=2)
    recorder = RunRecorder(tmp_path / "cost.rrd", INFO_CT)
    for block in blocks(run):
        recorder.log_block(block)
    recorder.finish(None)
    assert (
        summarize(tmp_path / "cost.rrd")["entities"]["/plots/inputs/surge/tau_u"]["rows"] == 60_000
    )


def test_the_hull_obj_reader_equals_trimesh(tmp_path):
    import trimesh
    from auv_mj.viz.recording import read_obj

    from auv_mj import hull

    vertices, faces, normals = read_obj(hull.ASSET_PATH)
    mesh = trimesh.load(hull.ASSET_PATH, force="mesh")
    assert np.array_equal(vertices, mesh.vertices) and np.array_equal(faces, mesh.faces)
    # smooth-shading normals: unit length, within a few degrees of trimesh's angle-weighted ones
    assert np.allclose(np.linalg.norm(normals, axis=1), 1.0)
    assert np.min(np.sum(normals * mesh.vertex_normals, axis=1)) > 0.97
    # a quad and negative indices are triangulated as trimesh does
    quad = tmp_path / "quad.obj"
    quad.write_text("v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf 1 2 3 4\nf -4 -3 -2\n")
    _, f, n = read_obj(quad)
    assert f.tolist() == [[0, 1, 2], [0, 2, 3], [0, 1, 2]] and np.allclose(n, [0, 0, 1])
    bad = tmp_path / "bad.obj"
    bad.write_text("v 0 0 0\nf 1 2 3\n")
    with pytest.raises(ValueError, match="refers to a vertex"):
        read_obj(bad)


# ------------------------------------------------------------------------ a 6-DOF run


def test_six_dof_run_is_recorded_in_3d_with_depth(tmp_path):
    """A 6-DOF vehicle's run (it logs z): a NED world (z down), the hull at (x, y, z) with its
    roll, pitch and yaw, the paths at their depth, and the depth and fin panels."""
    from auv_mj import scenario, simulation
    from auv_mj.signals import SIX_DOF_SIGNALS

    sc = scenario.load("case1_6dof", [("t_end", 4.0)])
    run = simulation.run(sc).columns
    info = {"label": "case1_6dof", "schema": simulation.schema_for(sc)}
    path = record(tmp_path / "six.rrd", run, info, scenario=None)
    _, chunks = read_chunks(path)
    coords = static_value(chunks, "/world", "ViewCoordinates:xyz")
    assert list(coords[0]) == [5, 3, 2]  # Forward (x), Right (y), Down (z): NED
    trans, quat = [], []
    for chunk in chunks:
        if chunk.entity_path == "/world/auv":
            batch = chunk.to_record_batch()
            trans.append(np.array(batch.column("Transform3D:translation").to_pylist())[:, 0])
            quat.append(np.array(batch.column("Transform3D:quaternion").to_pylist())[:, 0])
    p, q = np.concatenate(trans), np.concatenate(quat)  # q as (x, y, z, w)
    np.testing.assert_allclose(p, np.column_stack([run["x"], run["y"], run["z"]]), atol=1e-4)
    assert np.ptp(run["z"]) > 1e-3 and np.ptp(run["phi"]) > 1e-3  # it does move out of plane
    # the quaternion is the ZYX attitude: its rotation's Euler angles are the logged ones
    x, y, z, w = q.T
    phi = np.arctan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
    theta = np.arcsin(np.clip(2 * (w * y - z * x), -1, 1))
    psi = np.arctan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
    np.testing.assert_allclose(phi, run["phi"], atol=1e-6)
    np.testing.assert_allclose(theta, run["theta"], atol=1e-6)
    np.testing.assert_allclose(np.angle(np.exp(1j * (psi - run["psi"]))), 0.0, atol=1e-6)
    points = [
        np.array(strip)
        for c in chunks
        if c.entity_path == "/world/actual" and not c.is_static
        for row in c.to_record_batch().column("LineStrips3D:strips").to_pylist()
        for strip in row
    ]
    depths = np.concatenate([s[:, 2] for s in points])
    assert depths.min() >= run["z"].min() - 1e-4 and depths.max() <= run["z"].max() + 1e-4
    for s in SIX_DOF_SIGNALS:  # every 6-DOF column is a scalar series
        _, v = read_series(chunks, f"/plots/{s.panel}/{s.name}")
        np.testing.assert_allclose(v, run[s.name], atol=1e-9)
