"""An output folder has one writer and a manifest (auv_mj.outdir): rerunning a command
replaces the previous run's outputs and keeps other files, a folder no run wrote needs
``--force`` and keeps its files, writers started together leave one consistent run, a second
writer is refused at once, a stale lock is named, ``--force`` deletes only what the manifest
lists, and a sweep refuses a folder holding a user's files of its names.
"""

from __future__ import annotations

import json
import subprocess
import sys
import time

import pytest
from helpers import (
    AUV,
    DT,
    QUIET,
    ROOT,
    SHORT,
    listing,
    metrics_of,
    one_line,
    run_cli,
    tiny_spec,
)

from auv_mj import outdir
from auv_mj.cli import main
from auv_mj.simulation import columns_for


@pytest.mark.parametrize("force", [False, True])
def test_a_rerun_replaces_the_previous_runs_outputs_but_keeps_other_files(tmp_path, force):
    out = tmp_path / "run"
    assert run_cli(["run", "case1", "--out", str(out), "--quiet", "--set", "t_end=1.0"])[0] == 0
    assert (out / "recording.rrd").is_file()
    (out / "notes.txt").write_text("my notes")
    (out / "figures" / "my_sketch.svg").write_text("<svg/>")
    (out / "timeseries.csv.partial").write_text("t,x\n0.0,")  # a killed run's leftover

    # a rerun with --no-record: no stale recording.rrd is left to contradict the new run;
    # --force changes nothing for a folder the previous `auv-mj run` wrote
    status, _, _ = run_cli(
        ["run", "case1", "--out", str(out), *QUIET, "--set", "t_end=0.5", *(["--force"] * force)]
    )
    assert status == 0
    assert not (out / "recording.rrd").exists()
    assert not list(out.glob("*.partial"))
    assert (out / "notes.txt").read_text() == "my notes"
    assert (out / "figures" / "my_sketch.svg").is_file()
    assert (out / "figures" / "trajectory.png").is_file()
    assert metrics_of(out)["steps"] == round(0.5 / DT)
    assert "t_end = 0.5" in (out / "scenario.toml").read_text()


def test_a_folder_no_run_wrote_needs_force_and_force_keeps_its_files(tmp_path):
    out = tmp_path / "mine"
    out.mkdir()
    (out / "notes.txt").write_text("my notes")
    before = {p.name: p.stat().st_mtime_ns for p in out.iterdir()}
    status, _, stderr = run_cli(["run", "case1", "--out", str(out), *QUIET])
    assert status == 2 and "--force" in one_line(stderr)
    assert {p.name: p.stat().st_mtime_ns for p in out.iterdir()} == before
    assert run_cli(["run", "case1", "--out", str(out), *QUIET, "--force"])[0] == 0
    assert (out / "notes.txt").read_text() == "my notes"
    assert (out / "metrics.json").is_file()


@pytest.mark.slow
def test_writers_started_together_into_one_folder_leave_one_consistent_run(tmp_path):
    out = tmp_path / "shared"
    cases = ["case1", "case2", "case1", "case2"]
    procs = [
        subprocess.Popen(
            [*AUV, "run", case, "--out", str(out), *SHORT],
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
            cwd=ROOT,
        )
        for case in cases
    ]
    results = [(p.wait(timeout=120), p.stderr.read()) for p in procs]
    codes = sorted(code for code, _ in results)
    assert codes == [0, 2, 2, 2], results
    for code, err in results:
        if code == 2:
            line = one_line(err)
            assert "being written by another auv-mj" in line or "already holds files" in line
    metrics = json.loads((out / "metrics.json").read_text())
    kind = metrics["controller"]
    assert f'kind = "{kind}"' in (out / "scenario.toml").read_text()
    lines = (out / "timeseries.csv").read_text().splitlines()
    assert tuple(lines[0].split(",")) == columns_for(kind)
    width = len(columns_for(kind))
    assert all(len(line.split(",")) == width for line in lines[1:])
    assert len(lines) - 1 == 400  # 20 s at 20 Hz: one whole run, not two interleaved
    assert not (out / outdir.LOCK).exists()


def test_a_second_writer_is_refused_at_once_and_changes_nothing(tmp_path):
    out = tmp_path / "busy"
    with outdir.owned(out, "run", force=False):
        (out / "timeseries.csv").write_text("theirs")
        before = listing(out)
        t0 = time.perf_counter()
        assert main(["run", "case1", "--out", str(out), *SHORT, "--force"]) == 2
        assert time.perf_counter() - t0 < 5.0
        assert listing(out) == before
        assert (out / "timeseries.csv").read_text() == "theirs"


def test_a_stale_lock_is_named_not_taken_over_silently(tmp_path, capsys):
    out = tmp_path / "stale"
    out.mkdir()
    dead = subprocess.Popen([sys.executable, "-c", "pass"])
    dead.wait()
    lock = {"pid": dead.pid, "start": "0", "command": "run", "time": "yesterday"}
    (out / outdir.LOCK).write_text(json.dumps(lock))
    assert main(["run", "case1", "--out", str(out), *SHORT]) == 2
    line = one_line(capsys.readouterr().err)
    assert "stale lock" in line and str(dead.pid) in line and "--force" in line
    assert main(["run", "case1", "--out", str(out), *SHORT, "--force"]) == 0
    assert json.loads((out / "metrics.json").read_text())["status"] == "ok"
    assert not (out / outdir.LOCK).exists()


def test_force_deletes_only_what_the_manifest_lists(tmp_path):
    out = tmp_path / "mine"
    assert main(["run", "case2", "--out", str(out), "--quiet", "--set", "t_end=5"]) == 0
    assert (out / "recording.rrd").is_file()
    (out / "figures" / "my_plot.png").write_bytes(b"\x89PNG mine")
    (out / "notes.txt").write_text("mine")
    assert main(["run", "case2", "--out", str(out), *SHORT, "--force"]) == 0
    assert not (out / "recording.rrd").exists()  # listed by the previous write: deleted
    assert (out / "figures" / "my_plot.png").read_bytes() == b"\x89PNG mine"
    assert (out / "notes.txt").read_text() == "mine"
    manifest = json.loads((out / outdir.MANIFEST).read_text())["files"]
    assert "notes.txt" not in manifest and "figures/my_plot.png" not in manifest
    assert "metrics.json" in manifest


def test_a_sweep_refuses_a_folder_holding_a_users_files_of_its_names(tmp_path):
    out = tmp_path / "sweep"
    out.mkdir()
    (out / "results.csv").write_text("my own table")
    (out / "summary.md").write_text("my notes")
    args = ["sweep", str(tiny_spec(tmp_path)), "--out", str(out), "--workers", "0", "--quiet"]
    status, _, stderr = run_cli([*args, "--no-figures"])
    assert status == 2
    line = one_line(stderr)
    assert "results.csv" in line and "summary.md" in line and "--force" in line
    assert (out / "results.csv").read_text() == "my own table"
    assert listing(out) == {"results.csv", "summary.md"}
    assert run_cli([*args, "--no-figures", "--force"])[0] == 0
    assert (out / "results.csv").read_text().startswith("group,") or "run_id" in (
        out / "results.csv"
    ).read_text()
    # and a resumed sweep is not foreign to itself
    assert run_cli(args)[0] == 0
    assert (out / "figures").is_dir()
