"""The recordings `auv-mj run` and `compare` write: equal to the CSV, complete, verifiable,
and the same contents for the same scenario (``rerun rrd compare`` finds two equal; their
bytes differ only by Rerun's own row ids)."""

from __future__ import annotations

import subprocess
from pathlib import Path

import numpy as np
import pytest
from auv_mj.viz.recording import SIGNALS
from helpers import ns, read_chunks, read_series, run_cli, verify

from auv_mj import outputs
from auv_mj.cli import main

QUIET = ["--quiet", "--force"]


@pytest.fixture(scope="module")
def case_runs(case_run):
    """The four cases, full length, at the defaults, with their recordings (``case_run`` of
    conftest.py: run once per session)."""
    for name in ("case1", "case2", "case3", "case4"):
        root = case_run(name).parent
    return root


@pytest.mark.slow
def test_recorded_scalars_equal_the_csv_at_the_same_times(case_runs):
    for name in ("case1", "case2"):
        series = outputs.read_csv(case_runs / name / "timeseries.csv")
        _, chunks = read_chunks(case_runs / name / "recording.rrd")
        for key, signal in SIGNALS.items():
            if key not in series:
                continue
            t, v = read_series(chunks, f"/plots/{signal.group}/{key}")
            np.testing.assert_array_equal(t, ns(series["t"]), err_msg=f"{name} {key}")
            np.testing.assert_allclose(v, series[key], rtol=0, atol=1e-9, err_msg=key)


@pytest.mark.slow
def test_recording_holds_mesh_blueprint_scene_and_text(case_runs):
    _, chunks = read_chunks(case_runs / "case1" / "recording.rrd")
    entities = {c.entity_path for c in chunks}
    for entity in (
        "/world/auv",
        "/world/auv/hull",
        "/world/actual",
        "/world/reference",
        "/world/desired",
        "/world/desired_path",
        "/text/scenario",
        "/text/metrics",
        "/text/status",
    ):
        assert entity in entities, entity
    hull = [c for c in chunks if c.entity_path == "/world/auv/hull"]
    names = set().union(*(c.to_record_batch().schema.names for c in hull))
    assert "Mesh3D:vertex_positions" in names
    from auv_mj.viz.recording import summarize

    summary = summarize(case_runs / "case1" / "recording.rrd")
    assert summary["blueprints"] >= 1 and summary["footer"]


@pytest.mark.slow
@pytest.mark.parametrize("name", ["case1", "case2", "case3", "case4"])
def test_rrd_verify_passes_for_every_case(case_runs, tmp_path, name):
    proc = verify(case_runs / name / "recording.rrd", tmp_path)
    assert proc.returncode == 0, proc.stderr


@pytest.mark.slow
def test_rrd_verify_passes_for_a_comparison(case_runs, tmp_path):
    out = tmp_path / "cmp"
    assert (
        main(
            [
                "compare",
                str(case_runs / "case1"),
                str(case_runs / "case2"),
                "--out",
                str(out),
                *QUIET,
            ]
        )
        == 0
    )
    proc = verify(out / "recording.rrd", tmp_path)
    assert proc.returncode == 0, proc.stderr
    _, chunks = read_chunks(out / "recording.rrd")
    vehicles = {c.entity_path.split("/")[1] for c in chunks if "/world/auv/hull" in c.entity_path}
    assert len(vehicles) == 2


def test_no_record_writes_no_recording(tmp_path):
    out = tmp_path / "nr"
    assert main(["run", "--out", str(out), "--set", "t_end=5.0", "--no-record", *QUIET]) == 0
    assert not (out / "recording.rrd").exists()


def _recorded_twice(tmp_path) -> list[Path]:
    args = ["run", "case1", "--quiet", "--set", "t_end=5", "--set", "disturbance.seed=7"]
    paths = []
    for i in range(2):
        assert run_cli([*args, "--out", str(tmp_path / f"r{i}")])[0] == 0
        paths.append(tmp_path / f"r{i}" / "recording.rrd")
    return paths


def _contents(path: Path) -> list:
    """Every chunk's entity, kind and columns, without Rerun's own row ids (TUIDs), as
    sorted text."""
    from helpers import read_chunks

    _, chunks = read_chunks(path)
    out = []
    for chunk in chunks:
        batch = chunk.to_record_batch()
        columns = {n: batch.column(n).to_pylist() for n in batch.schema.names if "RowId" not in n}
        out.append(repr((chunk.entity_path, chunk.is_static, sorted(columns.items()))))
    return sorted(out)  # Rerun's batcher flushes from a thread: chunks may come in any order


def test_the_same_scenario_records_the_same_contents(tmp_path):
    from auv_mj.viz.recording import summarize

    paths = _recorded_twice(tmp_path)
    ids = {summarize(p)["recording_id"] for p in paths}
    assert len(ids) == 1 and None not in ids
    first, second = (_contents(p) for p in paths)
    assert len(first) > 20 and first == second
    text = "".join(first)
    assert "wall_time" not in text and "RecordingInfo:start_time" not in text


@pytest.mark.slow  # the rerun CLI, a subprocess
def test_rerun_rrd_compare_finds_two_recordings_of_the_same_scenario_equal(tmp_path):
    from helpers import rerun_cli, rerun_env

    paths = _recorded_twice(tmp_path)
    done = subprocess.run(
        [*rerun_cli(), "rrd", "compare", "--unordered", *map(str, paths)],
        capture_output=True, text=True, env=rerun_env(tmp_path / "home"), timeout=120,
    )  # fmt: skip
    assert done.returncode == 0, done.stderr[-2000:]
    # the bytes differ: Rerun gives every chunk and row a time-based id (docs/performance.md)
    assert paths[0].read_bytes() != paths[1].read_bytes()
