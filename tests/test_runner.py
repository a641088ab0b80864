"""From a scenario to a run folder (auv_mj.runner): a sink failing mid-run leaves ``*.partial``
files only, never a half-written file under a final name; the same scenario and seed give
byte-identical outputs across runs and processes.
"""

from __future__ import annotations

import os
import subprocess
import sys
import threading

import mujoco
import numpy as np
import pytest
from auv_mj.viz.recording import RunRecorder, summarize
from helpers import AUV, QUIET, metrics_of, one_line, run_cli

from auv_mj import outdir, outputs, runner
from auv_mj.scenario import load
from auv_mj.simulation import BLOCK_ROWS, schema_for


@pytest.mark.parametrize("failing", ["csv", "recording"])
def test_a_sink_failing_mid_run_leaves_partial_files_only(tmp_path, monkeypatch, failing):
    from auv_mj.viz.recording import RunRecorder

    target = (outputs.CsvStream, "__call__") if failing == "csv" else (RunRecorder, "log_block")
    real = getattr(*target)
    calls = []

    def flaky(self, block):
        calls.append(len(block["t"]))
        if len(calls) == 2:
            raise OSError(28, "No space left on device")
        return real(self, block)

    monkeypatch.setattr(*target, flaky)
    out = tmp_path / "run"
    # logging every step: a block of 2000 rows every 20 s, the second one fails
    args = ["run", "case1", "--out", str(out), "--quiet"]
    args += ["--set", "t_end=60", "--set", "simulation.log_interval=0.01"]
    status, _, stderr = run_cli(args)
    assert status == 1
    line = one_line(stderr)
    assert "No space left on device" in line and "*.partial" in line
    names = {p.name for p in out.iterdir()} - set(outdir.OWN)
    # nothing under a final name but the scenario, written whole before the run
    assert names == {"scenario.toml", "timeseries.csv.partial", "recording.rrd.partial"}
    assert mujoco.get_mjcb_control() is None


def _comparable(m: dict) -> dict:
    return {k: v for k, v in m.items() if k not in ("wall_time", "realtime_factor")}


@pytest.mark.slow
def test_same_scenario_and_seed_give_identical_outputs_across_runs_and_processes(tmp_path):
    args = ["run", "case1", *QUIET, "--set", "t_end=30", "--set", "disturbance.seed=7"]
    procs = [
        subprocess.Popen(
            [*AUV, *args, "--out", str(tmp_path / f"p{i}")],
            env=os.environ | {"PYTHONHASHSEED": str(i)},
            stdout=subprocess.DEVNULL,
            stderr=subprocess.PIPE,
        )
        for i in range(2)
    ]
    for i in range(2):
        assert run_cli([*args, "--out", str(tmp_path / f"r{i}")])[0] == 0
    for proc in procs:
        assert proc.wait(timeout=120) == 0, proc.stderr.read()
        proc.stderr.close()
    folders = [tmp_path / n for n in ("r0", "r1", "p0", "p1")]
    csv = [(f / "timeseries.csv").read_bytes() for f in folders]
    assert all(c == csv[0] for c in csv) and len(csv[0]) > 50_000
    metrics = [_comparable(metrics_of(f)) for f in folders]
    assert all(m == metrics[0] for m in metrics)
    scenario = [(f / "scenario.toml").read_bytes() for f in folders]
    assert all(s == scenario[0] for s in scenario)


@pytest.mark.parametrize("blocks", [3, runner.HELD_BLOCKS + 4])
def test_the_recording_starts_after_the_loop_or_when_its_held_blocks_are_full(
    tmp_path, monkeypatch, blocks
):
    """Rerun is imported (the recorder made) once the loop has ended, or as soon as more than
    HELD_BLOCKS blocks wait for it: memory stays bounded, and every block is recorded."""
    scenario = load("case1", [("t_end", blocks * BLOCK_ROWS * 0.05)])
    made_after = []  # the CSV's blocks written when the recorder was made
    real = runner._recorder
    monkeypatch.setattr(runner, "_recorder", lambda *a: made_after.append(written[0]) or real(*a))
    written = [0]
    write = outputs.CsvStream.__call__

    def counted(self, block):
        write(self, block)
        written[0] += 1

    monkeypatch.setattr(outputs.CsvStream, "__call__", counted)
    logged_after = []  # the CSV's blocks written at each block the recording logs
    log = RunRecorder.log_block
    monkeypatch.setattr(
        RunRecorder, "log_block", lambda self, b: logged_after.append(written[0]) or log(self, b)
    )
    sinks = runner.RunSinks(scenario, tmp_path, runner.run_info(scenario))
    names = schema_for(scenario).names
    for i in range(blocks):
        t = (i * BLOCK_ROWS + np.arange(BLOCK_ROWS)) * 0.05
        sinks({n: t if n == "t" else np.zeros(BLOCK_ROWS) for n in names})
    sinks.close()
    assert sinks.finish_recording({}, "ok")
    first = min(blocks, runner.HELD_BLOCKS + 1)
    assert made_after == [first]
    # the held blocks at once, then each block as it comes
    assert logged_after == [first] * first + list(range(first + 1, blocks + 1))
    end = summarize(tmp_path / "recording.rrd")["time_range"][1]
    assert end == pytest.approx((blocks * BLOCK_ROWS - 1) * 0.05)


def test_the_switch_interval_is_short_while_any_run_steps_and_restored_after():
    before = sys.getswitchinterval()
    inside, release = threading.Event(), threading.Event()

    def other_run():
        with runner.prompt_handover():
            inside.set()
            release.wait(10)

    with runner.prompt_handover():
        assert sys.getswitchinterval() == pytest.approx(runner.HANDOVER_INTERVAL)
        thread = threading.Thread(target=other_run)
        thread.start()
        inside.wait(10)
    assert sys.getswitchinterval() == pytest.approx(runner.HANDOVER_INTERVAL)  # still one
    release.set()
    thread.join()
    assert sys.getswitchinterval() == before
