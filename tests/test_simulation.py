"""The closed loop (auv_mj.simulation) when a run goes wrong: divergence stops at once, keeps
what was simulated and exits 3 (a runaway state, a controller whose states blow up, a
non-finite state, MuJoCo's silent reset, an initial state beyond the limit); a failing
callback raises SimulationError with the partial result; the stop flag is polled often
whatever the run's length; a streamed run's peak memory does not grow with ``t_end``.
"""

from __future__ import annotations

import math
import re
import subprocess
import sys

import mujoco
import numpy as np
import pytest
from helpers import (
    AUV,
    CASE1_10X,
    DT,
    LOG_EVERY,
    QUIET,
    builtin,
    fake_disturbance,
    metrics_of,
    one_line,
    run_cli,
    steps_to,
    verify,
)

from auv_mj import callbacks, outputs, simulation


@pytest.mark.slow
def test_a_diverging_run_stops_at_once_keeps_its_outputs_and_exits_3(tmp_path):
    # positive linear surge damping: the surge speed grows like exp(500 / 31 t)
    out = tmp_path / "runaway"
    args = [
        "run",
        "case1",
        "--out",
        str(out),
        "--quiet",
        "--set",
        "vehicle.X_u=500",
        "--set",
        "t_end=600",
    ]
    status, stdout, stderr = run_cli(args)
    assert status == 3
    line = one_line(stderr)
    assert "diverged" in line and "state ran away" in line and "likely cause" in line
    m = metrics_of(out)
    assert m["status"] == "diverged" and "t = " in m["message"]
    assert 0.1 < m["sim_time"] < 1.0  # stopped at once, not at t_end
    series = outputs.read_csv(out / "timeseries.csv")
    assert series["t"][-1] <= m["sim_time"] and series["t"].size == m["steps"] // LOG_EVERY + 1
    assert np.all(np.isfinite(series["u"])) and series["u"][-1] > 10.0
    assert (out / "figures" / "velocities.png").is_file()
    proc = verify(out / "recording.rrd", tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert "diverged" in stdout


@pytest.mark.slow
def test_a_controller_whose_states_blow_up_is_diverged_not_a_hang(tmp_path):
    # K1 dt = 1e4: the DO's forward-Euler state explodes to inf, then nan. MuJoCo 4.0 hangs
    # when handed such a control inside the callback, so the run must stop before: in a
    # subprocess, so that a regression fails on the timeout instead of hanging the tests.
    out = tmp_path / "do"
    cmd = [*AUV, "run", "case1", "--out", str(out), *QUIET]
    proc = subprocess.run(
        [*cmd, "--set", "controller.K1=1e6"],
        capture_output=True,
        text=True,
        timeout=60,
        check=False,
    )
    assert proc.returncode == 3, proc.stderr
    assert "command ran away" in proc.stderr and "forward Euler" in proc.stderr
    m = metrics_of(out)
    assert m["status"] == "diverged" and m["sim_time"] < 2.0


def test_a_non_finite_state_is_diverged_and_keeps_the_finite_part(tmp_path, monkeypatch):
    # RK4 at 10 ms, pinned: the nan enters at a mid-step stage (0.505 s) and MuJoCo's RK4 hands
    # back a non-finite state at the step's end (its Euler step resets instead: next test)
    monkeypatch.setattr(simulation, "Disturbance", fake_disturbance(math.nan))
    out = tmp_path / "nan"
    args = ["run", "case1", "--out", str(out), *QUIET, "--set", "t_end=5"]
    args += ["--set", "simulation.integrator=rk4", "--set", "simulation.timestep=0.01"]
    status, _, stderr = run_cli(args)
    assert status == 3 and "the state became non-finite at t = 0.510 s" in one_line(stderr)
    m = metrics_of(out)
    assert m["status"] == "diverged" and m["steps"] == 51  # nan entered at 0.505 s, step 50
    series = outputs.read_csv(out / "timeseries.csv")
    assert series["t"][-1] == 0.5 and all(np.all(np.isfinite(c)) for c in series.values())


def test_mujocos_silent_reset_after_an_unstable_acceleration_is_diverged(monkeypatch):
    # MuJoCo's Euler step resets the state to zero (finite, at rest) on a huge acceleration
    monkeypatch.setattr(simulation, "Disturbance", fake_disturbance(1e13))
    scenario = builtin("case1", ("t_end", 5.0), ("simulation.integrator", "euler"))
    result = simulation.run(scenario)
    assert result.status == "diverged" and "MuJoCo found" in result.message
    assert "reset it" in result.message
    assert result.steps == steps_to(0.5) + 2  # huge at the step after 0.5 s, reset in the next


@pytest.mark.parametrize("engine", ["python", "native"])
def test_stop_is_polled_often_whatever_the_length_of_the_run(engine):
    calls = []

    def stop() -> bool:
        calls.append(1)
        return len(calls) > 1

    times = []
    scenario = builtin("case1", ("t_end", CASE1_10X), ("simulation.engine", engine))
    result = simulation.run(scenario, stop=stop, progress=times.append, sink=lambda b: None)
    assert result.engine[0] == engine and result.status == "interrupted"
    every = {"python": simulation.POLL_STEPS, "native": simulation.NATIVE_POLL_STEPS}[engine]
    assert result.steps == every  # the second poll: at most a few ms of wall time apart
    assert times == [0.0]
    # and progress is reported every 2 % of the run, whatever the polling
    times.clear()
    scenario = builtin("case1", ("t_end", 20.0))
    assert simulation.run(scenario, progress=times.append).status == "ok"
    assert times == pytest.approx(np.arange(50) * 0.4)


def test_the_compiled_loop_reports_progress_at_each_2_percent_mark():
    # Case 1: a mark every 2513 steps, a return from compiled code every 2000
    times = []
    scenario = builtin("case1")
    assert simulation.run(scenario, progress=times.append, keep_columns=False).status == "ok"
    every = round(scenario.t_end / scenario.timestep) // 50
    marks = np.arange(50) * every * scenario.timestep
    late = simulation.NATIVE_POLL_STEPS * scenario.timestep
    assert len(times) == 50
    assert np.all(marks - 1e-9 <= times) and np.all(times < marks + late)


def test_an_initial_state_beyond_the_limit_is_diverged_at_t0_with_that_cause(tmp_path):
    out = tmp_path / "fast"
    args = ["run", "case1", "--out", str(out), *QUIET, "--set", "initial.velocity=[60.0, 0.0, 0.0]"]
    status, _, stderr = run_cli(args)
    assert status == 3 and "initial.velocity" in stderr
    assert metrics_of(out)["steps"] == 0


def test_simulation_run_raises_simulation_error_with_the_partial_result(monkeypatch):
    monkeypatch.setattr(simulation, "Disturbance", fake_disturbance(None, after=0.2))
    blocks = []
    failed_step = steps_to(0.205)  # first evaluation after 0.2 s: 0.205 s (a stage or a step)
    at = re.escape(f"at t = {failed_step * DT:.3f} s") + ".*mjcb_control"
    with pytest.raises(simulation.SimulationError, match=at) as info:
        simulation.run(builtin("case1", ("t_end", 5.0)), sink=blocks.append)
    result = info.value.result
    assert result.status == "error" and result.steps == failed_step
    assert np.concatenate([b["t"] for b in blocks]) == pytest.approx([0.0, 0.05, 0.1, 0.15, 0.2])
    assert isinstance(info.value.__cause__, callbacks.CallbackError)
    assert mujoco.get_mjcb_control() is None


PEAK_RSS = """
import resource, sys
from pathlib import Path
from auv_mj import outputs, simulation
from auv_mj.scenario import load_table, resolve
t_end, folder = float(sys.argv[1]), Path(sys.argv[2])
scenario = resolve(load_table("case1")[0], [("t_end", t_end), ("simulation.log_interval", 0.01)])
csv = outputs.CsvStream(folder / "timeseries.csv", simulation.columns_for("ct"))
result = simulation.run(scenario, sink=csv)
csv.close()
assert result.columns is None and result.summary.rows == round(t_end / 0.01)
print(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss)
"""


@pytest.mark.slow
def test_a_streamed_runs_peak_memory_does_not_grow_with_t_end(tmp_path):
    # logging every step, 60 s and 600 s: keeping the samples would add 54 000 rows of 26
    # doubles (11 MB; measured +23 MB peak RSS with keep_columns=True), streaming adds ~2 MB
    # (the disturbance's noise table, drawn up front, and allocator noise)
    procs = {}
    for t_end in (60.0, 600.0):
        folder = tmp_path / str(t_end)
        folder.mkdir()
        procs[t_end] = subprocess.Popen(
            [sys.executable, "-c", PEAK_RSS, str(t_end), str(folder)],
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )
    peak_kb = {}
    for t_end, proc in procs.items():
        stdout, stderr = proc.communicate(timeout=120)
        assert proc.returncode == 0, stderr
        peak_kb[t_end] = int(stdout.split()[-1])
    assert peak_kb[600.0] - peak_kb[60.0] < 6 * 1024, peak_kb
