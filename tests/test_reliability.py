"""Reliability (issue 7): what a user relies on when a run goes wrong, each behaviour tested so
that removing it fails a test.

1. bad input: one line naming the field and what is allowed, exit 2, nothing written
   (property-based too: random and mutated scenario tables never give a traceback);
2. outputs are never lost: --force replaces stale outputs only; a failure mid-run leaves
   ``*.partial`` files, never a half-written file under a final name;
3. divergence: stops at once, keeps what was simulated, status "diverged", exit 3;
4. interruption: SIGINT / SIGTERM finish every file, status "interrupted", exit 130 / 143, and the
   recording verifies (``rerun rrd verify``, run with its config and data folders in a
   temporary folder, so it reads no user settings and records no usage data);
5. callbacks: an exception inside the MuJoCo callback is one clear line naming the callback
   and the time, no callback stays installed, and the next simulation runs normally;
6. determinism: byte-identical CSV and identical metrics across runs and processes;
7. bounded memory: nothing keeps every sample of a streamed run;
8. no network, pickle, eval or exec in the package (its source: ruff, run by
   tests/test_layering.py; a run and a replay: no network socket, traced with strace).

The soak measurement (peak RSS of Case 1 at 1x and 10x its length, outputs streamed) is a
script, not a timed test:  ``python tests/test_reliability.py soak``.
"""

from __future__ import annotations

import copy
import datetime
import json
import math
import os
import re
import select
import shutil
import signal
import subprocess
import sys
import time
import tomllib
from pathlib import Path

import mujoco
import numpy as np
import pytest
from helpers import COMPILE_NOTICE, builtin, run_cli, verify
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

from auv_mj import callbacks, outdir, outputs, simulation
from auv_mj.scenario import DEFAULTS, ScenarioError, load_table, resolve

QUIET = ["--quiet", "--no-record"]
DT = DEFAULTS["simulation"]["timestep"]  # the default step; counts below follow from it


def steps_to(t: float) -> int:
    """Whole default steps completed before the evaluation at time ``t`` (a step's start)."""
    return math.floor(t / DT + 1e-9)


CASE1_10X = 10 * 200.0 * math.pi  # s: ten times Case 1


def one_line(text: str) -> str:
    text = "\n".join(line for line in text.splitlines() if line != COMPILE_NOTICE).strip()
    assert "\n" not in text and "Traceback" not in text, text
    return text


def metrics_of(folder: Path) -> dict:
    return json.loads((folder / "metrics.json").read_text())


# ----------------------------------------------------------------------------- 1. validation

BAD_SETS = [
    (["controller.muu=0.1"], ["'controller.muu'", "did you mean 'mu'", "allowed here"]),
    (["t_ned=5"], ["'t_ned'", "did you mean 't_end'"]),
    (['controller.mu="abc"'], ["'controller.mu'", "must be a number"]),
    (["actuators.clamp=1"], ["'actuators.clamp'", "true or false"]),
    (["disturbance.seed=1.5"], ["'disturbance.seed'", "integer"]),
    (["disturbance.seed=-1"], ["'disturbance.seed'", ">= 0"]),
    (["initial.pose=[1.0, 2.0]"], ["'initial.pose'", "list of 3 numbers"]),
    (["controller=5"], ["'controller'", "table"]),
    (["controller.mu=0"], ["'controller.mu'", "> 0"]),
    (["controller.mu=-0.01"], ["'controller.mu'", "> 0"]),
    (["controller.l=0"], ["'controller.l'", "> 0"]),
    (["controller.l=-0.35"], ["'controller.l'", "> 0"]),
    # case1's file holds CT gains: switching the kind alone names the first stray key
    (["controller.kind=smc", "controller.k1=0"], ["'controller.l'", "kind ct", "'smc'"]),
    (["controller.k1=0"], ["'controller.k1'", "kind smc", "'ct'"]),  # not silently dropped
    (["actuators.tau_u_max=0"], ["'actuators.tau_u_max'", "> 0"]),
    (["actuators.tau_r_max=-30"], ["'actuators.tau_r_max'", "> 0"]),
    (["simulation.timestep=0"], ["'simulation.timestep'", "> 0"]),
    (["simulation.timestep=-0.01"], ["'simulation.timestep'", "> 0"]),
    (["simulation.timestep=1e-12"], ["'simulation.timestep'", "steps", "at most"]),
    (["controller.mu=nan"], ["'controller.mu'", "finite"]),
    (["t_end=inf"], ["'t_end'", "finite"]),
    (["vehicle.m=-inf"], ["'vehicle.m'", "finite"]),
    (["initial.pose=[0.0, nan, 0.0]"], ["'initial.pose[1]'", "finite"]),
    (["t_end=" + "9" * 400], ["--set t_end", "more than 30 digits"]),  # as in a file
    (["initial.pose=[1e300, 0.0, 0.0]"], ["'initial.pose'", "within"]),
    (["t_end=0"], ["'t_end'", "> 0", "starts at 0"]),
    (["t_end=-5"], ["'t_end'", "> 0", "starts at 0"]),
    ([f'name="{os.pardir}/elsewhere"'], ["'name'", "letters, digits"]),  # a path outside
    (["controller.mu"], ["KEY=VALUE"]),
]


@pytest.mark.parametrize("sets, expected", BAD_SETS, ids=[" ".join(s) for s, _ in BAD_SETS])
def test_bad_set_is_one_line_naming_the_field_exit_2_and_writes_nothing(tmp_path, sets, expected):
    out = tmp_path / "never"
    args = ["run", "case1", "--out", str(out)]
    for s in sets:
        args += ["--set", s]
    status, stdout, stderr = run_cli(args)
    assert status == 2
    line = one_line(stderr)
    for text in expected:
        assert text in line, line
    assert stdout == ""
    assert not out.exists()


BAD_FILES = {
    "malformed TOML": (b'name = "x"\nt_end = = 3\n', ["malformed TOML", "line 2"]),
    "nan in TOML": (b"[controller]\nmu = nan\n", ["'controller.mu'", "finite"]),
    "inf in TOML": (b"t_end = inf\n", ["'t_end'", "finite"]),
    "unknown section": (b"[controler]\nmu = 0.1\n", ["did you mean 'controller'"]),
    "unknown key": (b"[controller]\nK4 = 0.1\n", ["'controller.K4'", "allowed here"]),
    "string for a number": (b't_end = "long"\n', ["'t_end'", "must be a number"]),
    "date for a number": (b"t_end = 1979-05-27\n", ["'t_end'", "must be a number"]),
    "end before start": (b"t_end = -1.0\n", ["'t_end'", "> 0"]),
    "timestep beyond the end": (b"t_end = 0.5\n[simulation]\ntimestep = 1.0\n", ["exceed"]),
    "not UTF-8": (b'name = "\xff\xfe"\n', ["not UTF-8"]),
}


@pytest.mark.parametrize("content, expected", BAD_FILES.values(), ids=BAD_FILES.keys())
def test_bad_scenario_file_is_one_line_exit_2_and_writes_nothing(tmp_path, content, expected):
    path = tmp_path / "bad.toml"
    path.write_bytes(content)
    out = tmp_path / "never"
    status, _, stderr = run_cli(["run", str(path), "--out", str(out)])
    assert status == 2
    line = one_line(stderr)
    for text in expected:
        assert text in line, line
    assert not out.exists()


def test_a_folder_or_an_unreadable_file_as_scenario_is_exit_2(tmp_path, monkeypatch):
    out = tmp_path / "never"
    status, _, stderr = run_cli(["run", str(tmp_path), "--out", str(out)])
    assert status == 2 and "is a folder, not a TOML file" in one_line(stderr)
    # a run folder: the message says which file reproduces it
    run_folder = tmp_path / "old_run"
    run_folder.mkdir()
    (run_folder / "scenario.toml").write_text('name = "x"\n')
    status, _, stderr = run_cli(["run", str(run_folder), "--out", str(out)])
    assert status == 2 and str(run_folder / "scenario.toml") in one_line(stderr)
    # unreadable (simulated: the tests may run as root, which chmod does not stop)
    locked = tmp_path / "locked.toml"
    locked.write_text('name = "x"\n')
    real_open = os.open

    def guarded_open(path, *args, **kwargs):
        if Path(path) == locked:
            raise PermissionError(13, "Permission denied", str(path))
        return real_open(path, *args, **kwargs)

    monkeypatch.setattr(os, "open", guarded_open)
    status, _, stderr = run_cli(["run", str(locked), "--out", str(out)])
    assert status == 2 and "cannot read" in one_line(stderr)
    assert "Permission denied" in stderr
    assert not out.exists()


def test_bad_input_creates_not_even_the_default_output_folder(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    status, _, _ = run_cli(["run", "case1", "--set", "controller.mu=0"])
    assert status == 2
    assert list(tmp_path.iterdir()) == []  # no runs/, no runs/case1/


@pytest.mark.slow
def test_bad_input_through_the_real_entry_point_has_no_traceback(tmp_path):
    path = tmp_path / "bad.toml"
    path.write_text("[controller]\nmu = nan\n")
    proc = subprocess.run(
        [sys.executable, "-m", "auv_mj", "run", str(path), "--out", str(tmp_path / "o")],
        capture_output=True,
        text=True,
        timeout=120,
        check=False,
    )
    assert proc.returncode == 2
    assert "'controller.mu' must be a finite number" in one_line(proc.stderr)
    assert not (tmp_path / "o").exists()


# --- property-based: random and mutated tables


def _full_case1() -> dict:
    """The real Case 1 table with every key (the resolved scenario.toml's content)."""
    return tomllib.loads(builtin("case1").to_toml())


CASE1 = _full_case1()
LOG_EVERY = resolve(CASE1).log_every  # steps between logged rows at the default
LEAVES = [(k,) for k, v in CASE1.items() if not isinstance(v, dict)] + [
    (section, k) for section, v in CASE1.items() if isinstance(v, dict) for k in v
]
SECTIONS = [(k,) for k, v in CASE1.items() if isinstance(v, dict)]
ALL_KEYS = sorted(
    {k for k in DEFAULTS} | {k for v in DEFAULTS.values() if isinstance(v, dict) for k in v}
)

EDGE_FLOATS = [0.0, -0.0, -1.0, 1.0, math.nan, math.inf, -math.inf, 1e300, -1e300, 1e-300]
EDGE_INTS = [0, -1, 1, 7, 2**63 - 1, -(2**63)]
EDGE_STRINGS = ["", "ct", "smc", "rk4", "euler", "trajectory2", "a/b", "..", "x" * 300, "\x00\r"]
FACTORS = [0.1, 0.5, 2.0, 10.0, -1.0]

toml_scalars = st.one_of(
    st.booleans(),
    st.integers(),
    st.floats(),
    st.text(max_size=12),
    st.dates(),
    st.datetimes(),
    st.times(),
)
toml_values = st.recursive(
    toml_scalars,
    lambda inner: (
        st.lists(inner, max_size=4) | st.dictionaries(st.text(max_size=8), inner, max_size=4)
    ),
    max_leaves=8,
)
# values the CLI test may run with: curated, so that no valid draw makes a long run
curated_values = st.one_of(
    st.sampled_from(EDGE_FLOATS + EDGE_INTS + EDGE_STRINGS + [True, False]),
    st.sampled_from([[], [1.0], [1.0, 2.0, 3.0], [math.nan, 0.0, 0.0], {}, {"a": 1}]),
    st.just(datetime.date(2020, 1, 1)),
)


def _like(draw, value, values):
    """A value of the same kind as ``value``, at an edge, scaled, or of another type."""
    if isinstance(value, bool):
        return draw(st.sampled_from([not value, 0, 1, "true"]))
    if isinstance(value, float):
        return draw(st.sampled_from(EDGE_FLOATS + [value * f for f in FACTORS]))
    if isinstance(value, int):
        return draw(st.sampled_from([*EDGE_INTS, value * 3, 1.5]))
    if isinstance(value, str):
        return draw(st.sampled_from(EDGE_STRINGS))
    if isinstance(value, list):
        n = draw(st.sampled_from([len(value), len(value) - 1, len(value) + 1]))
        return [draw(st.sampled_from(EDGE_FLOATS + value)) for _ in range(max(n, 0))]
    return draw(values)


def _typo(draw, key: str) -> str:
    i = draw(st.integers(0, max(len(key) - 1, 0)))
    kind = draw(st.sampled_from(["drop", "double", "case", "swap"]))
    if kind == "drop" and len(key) > 1:
        return key[:i] + key[i + 1 :]
    if kind == "double":
        return key[:i] + key[i : i + 1] * 2 + key[i + 1 :]
    if kind == "case":
        return key.swapcase()
    return key[::-1] if len(key) > 1 else key + "_"


@st.composite
def mutated_case1(draw, values=toml_values):
    """The full Case 1 table with one to three mutations of keys, values and types."""
    table = copy.deepcopy(CASE1)
    for _ in range(draw(st.integers(1, 3))):
        op = draw(st.sampled_from(["delete", "rename", "retype", "revalue", "add", "section"]))
        path = draw(st.sampled_from(SECTIONS if op == "section" else LEAVES))
        parent = table if len(path) == 1 else table.get(path[0])
        if not isinstance(parent, dict) or path[-1] not in parent:
            continue
        key = path[-1]
        if op == "delete":
            del parent[key]
        elif op == "rename":
            parent[_typo(draw, key)] = parent.pop(key)
        elif op == "retype":
            parent[key] = draw(values)
        elif op == "revalue":
            parent[key] = _like(draw, parent[key], values)
        elif op == "add":
            parent[draw(st.sampled_from(ALL_KEYS) | st.text(max_size=8))] = draw(values)
        else:  # a whole section replaced by a scalar or another table
            parent[key] = draw(values)
    return table


def _toml(value) -> str:
    """Any value the strategies draw as a TOML literal (inline tables for nested dicts)."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int | float):
        return repr(value)  # nan, inf, -inf are TOML too
    if isinstance(value, str):
        return json.dumps(value)  # a JSON string is a TOML basic string
    if isinstance(value, datetime.date | datetime.time):
        return value.isoformat()
    if isinstance(value, list):
        return "[" + ", ".join(_toml(v) for v in value) + "]"
    return "{" + ", ".join(f"{json.dumps(k)} = {_toml(v)}" for k, v in value.items()) + "}"


def _toml_table(table: dict) -> str:
    lines = [f"{json.dumps(k)} = {_toml(v)}" for k, v in table.items() if not isinstance(v, dict)]
    for key, value in table.items():
        if isinstance(value, dict):
            lines.append(f"[{json.dumps(key)}]")
            lines += [f"{json.dumps(k)} = {_toml(v)}" for k, v in value.items()]
    return "\n".join(lines) + "\n"


random_tables = st.dictionaries(
    st.sampled_from(ALL_KEYS) | st.text(max_size=10), toml_values, max_size=6
)


def _case1_with(*changes) -> dict:
    """CASE1 with ``(section, key), value`` pairs set."""
    table = copy.deepcopy(CASE1)
    for (section, key), value in zip(changes[::2], changes[1::2], strict=True):
        table[section][key] = value
    return table


def _resolve_or_scenario_error(table: dict):
    try:
        scenario = resolve(table)
    except ScenarioError as exc:
        assert str(exc) and "\n" not in str(exc), repr(str(exc))
        return None
    # a valid table gives a usable scenario whose scenario.toml reproduces it exactly
    scenario.vehicle, scenario.disturbance, scenario.controller_params()
    assert scenario.log_every >= 1
    assert resolve(tomllib.loads(scenario.to_toml())).table == scenario.table
    return scenario


@settings(max_examples=300, deadline=None)
@given(table=st.one_of(random_tables, mutated_case1()))
def test_resolve_never_raises_anything_but_scenario_error(table):
    _resolve_or_scenario_error(table)


@settings(max_examples=150, deadline=None)
@given(text=st.text(max_size=80))
def test_any_text_as_a_scenario_file_is_a_scenario_or_a_scenario_error(text, tmp_path_factory):
    path = tmp_path_factory.mktemp("text") / "s.toml"
    path.write_text(text, encoding="utf-8", errors="surrogatepass")
    try:
        table, _ = load_table(str(path))
    except ScenarioError:
        return
    _resolve_or_scenario_error(table)


@pytest.mark.slow  # 24 whole `auv-mj run`s, each writing figures
@settings(
    max_examples=24,
    deadline=None,
    suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow],
)
@given(table=mutated_case1(values=curated_values))
# found by this test (exit 1: the compiled loop's "Int value is too large"), now refused
@example(table=_case1_with(("simulation", "log_interval"), 1e300))
@example(
    table=_case1_with(("simulation", "log_interval"), 1e300, ("simulation", "timestep"), 1e-300)
)
def test_cli_run_of_a_mutated_case1_is_a_run_or_exit_2_never_a_traceback(table, tmp_path):
    # a short run: a valid end time is capped at 0.05 s (5 steps at the default timestep)
    end = table.get("t_end")
    if isinstance(end, int | float) and not isinstance(end, bool) and end > 0.05:
        table["t_end"] = 0.05
    elif "t_end" not in table:
        table["t_end"] = 0.05
    folder = tmp_path / f"ex{time.monotonic_ns()}"
    folder.mkdir()
    path = folder / "s.toml"
    path.write_text(_toml_table(table))
    out = folder / "out"
    status, _, stderr = run_cli(["run", str(path), "--out", str(out), *QUIET])
    assert "Traceback" not in stderr
    if status == 2:
        one_line(stderr)
        assert not out.exists()
        return
    assert status in (0, 3), stderr
    m = metrics_of(out)
    assert m["status"] == ("ok" if status == 0 else "diverged")
    assert {p.name for p in out.iterdir()} - set(outdir.OWN) == {
        "scenario.toml",
        "timeseries.csv",
        "metrics.json",
        "figures",
    }
    # the written scenario reproduces the table the run used
    assert resolve(tomllib.loads((out / "scenario.toml").read_text())).table == resolve(table).table


# ----------------------------------------------------------------------------- 2. outputs kept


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


@pytest.mark.slow
def test_a_killed_run_leaves_no_complete_looking_file(signalled_runs):
    # SIGKILL cannot be caught: whatever was being written keeps its temporary name
    out, returncode, _, _ = signalled_runs["SIGKILL"]
    assert returncode == -signal.SIGKILL
    names = {p.name for p in out.iterdir()} - set(outdir.OWN)
    assert names == {"scenario.toml", "timeseries.csv.partial", "recording.rrd.partial"}


# ----------------------------------------------------------------------------- 3. divergence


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
    cmd = [sys.executable, "-m", "auv_mj", "run", "case1", "--out", str(out), *QUIET]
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
    monkeypatch.setattr(simulation, "Disturbance", _fake_disturbance(math.nan))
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
    monkeypatch.setattr(simulation, "Disturbance", _fake_disturbance(1e13))
    scenario = builtin("case1", ("t_end", 5.0), ("simulation.integrator", "euler"))
    result = simulation.run(scenario)
    assert result.status == "diverged" and "MuJoCo found" in result.message
    assert "reset it" in result.message
    assert result.steps == steps_to(0.5) + 2  # huge at the step after 0.5 s, reset in the next


def test_stop_is_polled_often_whatever_the_length_of_the_run():
    calls = []

    def stop() -> bool:
        calls.append(1)
        return len(calls) > 1

    times = []
    scenario = builtin("case1", ("t_end", CASE1_10X))
    result = simulation.run(scenario, stop=stop, progress=times.append, sink=lambda b: None)
    assert result.status == "interrupted" and result.steps == simulation.POLL_STEPS
    assert times == [0.0]
    # and progress is reported every 2 % of the run, whatever the polling
    times.clear()
    scenario = builtin("case1", ("t_end", 20.0))
    assert simulation.run(scenario, progress=times.append).status == "ok"
    assert times == pytest.approx(np.arange(50) * 0.4)


def test_an_initial_state_beyond_the_limit_is_diverged_at_t0_with_that_cause(tmp_path):
    out = tmp_path / "fast"
    args = ["run", "case1", "--out", str(out), *QUIET, "--set", "initial.velocity=[60.0, 0.0, 0.0]"]
    status, _, stderr = run_cli(args)
    assert status == 3 and "initial.velocity" in stderr
    assert metrics_of(out)["steps"] == 0


# ----------------------------------------------------------------------------- 4. interruption


def _start_long_run(out: Path, *, record: bool) -> subprocess.Popen:
    args = [sys.executable, "-m", "auv_mj", "run", "case1", "--out", str(out)]
    args += ["--set", f"t_end={CASE1_10X!r}"] + ([] if record else ["--no-record"])
    return subprocess.Popen(args, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def _wait_until_simulating(proc: subprocess.Popen, timeout: float = 60.0) -> None:
    """Read the run's stderr until its first progress line ("  0%  t = ...")."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        ready, _, _ = select.select([proc.stderr], [], [], 0.5)
        if ready:
            line = proc.stderr.readline()
            if not line:
                break
            if "%  t =" in line:
                return
    raise AssertionError(f"no progress line; exit status {proc.poll()}")


SIGNALS = {"SIGINT": signal.SIGINT, "SIGTERM": signal.SIGTERM, "SIGKILL": signal.SIGKILL}


@pytest.fixture(scope="module")
def signalled_runs(tmp_path_factory):
    """Three long runs (10x Case 1, recorded) started at once, each sent one signal about a
    second after its first progress line: {name: (folder, exit status, stdout, stderr)}."""
    root = tmp_path_factory.mktemp("signals")
    procs = {name: _start_long_run(root / name, record=True) for name in SIGNALS}
    results = {}
    try:
        for proc in procs.values():
            _wait_until_simulating(proc)
        time.sleep(1.0)  # a few blocks into the runs
        for name, proc in procs.items():
            proc.send_signal(SIGNALS[name])
        for name, proc in procs.items():
            stdout, stderr = proc.communicate(timeout=120)
            results[name] = (root / name, proc.returncode, stdout, stderr)
    finally:
        for proc in procs.values():
            proc.kill()
            proc.communicate()
    return results


@pytest.mark.slow
@pytest.mark.parametrize("name", ["SIGINT", "SIGTERM"])
def test_a_signal_finishes_every_file_with_status_interrupted(signalled_runs, name, tmp_path):
    out, returncode, stdout, stderr = signalled_runs[name]
    assert returncode == 128 + int(SIGNALS[name]), stderr  # 130 for SIGINT, 143 for SIGTERM
    assert "interrupted" in stdout and "Traceback" not in stderr
    assert not list(out.glob("*.partial")) and not (out / "figures.partial").exists()
    m = metrics_of(out)
    assert m["status"] == "interrupted" and m["message"].startswith("interrupted at t = ")
    assert 0.0 < m["sim_time"] < CASE1_10X
    series = outputs.read_csv(out / "timeseries.csv")  # whole rows, up to the stop
    assert series["t"].size == m["steps"] // LOG_EVERY + 1 and series["t"][-1] == m["sim_time"]
    assert (out / "figures" / "trajectory.png").is_file()
    proc = verify(out / "recording.rrd", tmp_path)
    assert proc.returncode == 0, proc.stderr
    from auv_mj.viz.recording import summarize

    summary = summarize(out / "recording.rrd")
    assert summary["footer"] and summary["time_range"][1] == pytest.approx(m["sim_time"])


# ----------------------------------------------------------------------------- 5. callbacks


def _fake_disturbance(value: float, after: float = 0.5):
    """A Disturbance stand-in: zero, then ``value`` (or raises if value is None) at the RK4
    stages after ``after`` s (never at a step's start, where the logger also calls it)."""

    class Fake:
        def __init__(self, params, vehicle, t_end):
            self.vehicle = vehicle

        def hold(self, t):
            pass

        def __call__(self, t, nu):
            if t > after + 1e-9:
                if value is None:
                    raise ZeroDivisionError("test disturbance")
                return (value, 0.0, 0.0)
            return (0.0, 0.0, 0.0)

    return Fake


def test_an_exception_in_the_callback_is_one_line_keeps_the_run_and_the_next_run_works(
    tmp_path, monkeypatch
):
    monkeypatch.setattr(simulation, "Disturbance", _fake_disturbance(None))
    out = tmp_path / "broken"
    status, _, stderr = run_cli(["run", "case1", "--out", str(out), "--quiet", "--set", "t_end=5"])
    assert status == 1
    line = one_line(stderr)
    assert "hydrodynamics callback (mjcb_control) failed at t = 0.505 s" in line
    assert "ZeroDivisionError: test disturbance" in line and "kept in" in line
    assert mujoco.get_mjcb_control() is None and not callbacks.installed()
    # what was simulated is kept, every file finished, status "error"
    m = metrics_of(out)
    assert (
        m["status"] == "error" and m["steps"] == steps_to(0.505) and "mjcb_control" in m["message"]
    )
    assert outputs.read_csv(out / "timeseries.csv")["t"][-1] == 0.5
    assert (out / "recording.rrd").is_file() and not list(out.glob("*.partial"))

    monkeypatch.undo()
    again = tmp_path / "again"
    status, _, _ = run_cli(["run", "case1", "--out", str(again), *QUIET, "--set", "t_end=5"])
    assert status == 0 and metrics_of(again)["steps"] == round(5.0 / DT)
    reference = simulation.run(builtin("case1", ("t_end", 5.0)))
    assert (
        outputs.read_csv(again / "timeseries.csv")["x"].tolist() == reference.columns["x"].tolist()
    )


def test_simulation_run_raises_simulation_error_with_the_partial_result(monkeypatch):
    monkeypatch.setattr(simulation, "Disturbance", _fake_disturbance(None, after=0.2))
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


# ----------------------------------------------------------------------------- 6. determinism


def _comparable(m: dict) -> dict:
    return {k: v for k, v in m.items() if k not in ("wall_time", "realtime_factor")}


@pytest.mark.slow
def test_same_scenario_and_seed_give_identical_outputs_across_runs_and_processes(tmp_path):
    args = ["run", "case1", *QUIET, "--set", "t_end=30", "--set", "disturbance.seed=7"]
    procs = [
        subprocess.Popen(
            [sys.executable, "-m", "auv_mj", *args, "--out", str(tmp_path / f"p{i}")],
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


# ----------------------------------------------------------------------------- 7. memory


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


# ----------------------------------------------------------------------------- 8. no network


# No network, pickle, eval or exec in the package's source: ruff's banned-api (TID251),
# S102, S301, S307 (pyproject.toml), run by tests/test_layering.py. Below: what a run and a
# replay do at run time.


@pytest.mark.slow
@pytest.mark.skipif(shutil.which("strace") is None, reason="needs strace")
def test_run_and_replay_open_no_network_socket(tmp_path):
    trace = tmp_path / "trace"
    out = tmp_path / "run"
    py = sys.executable
    script = (
        f"{py} -m auv_mj run case1 --out {out} --quiet --set t_end=1 && {py} -m auv_mj replay {out}"
    )
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
    strace = ["strace", "-f", "--seccomp-bpf", "-qq", "-e", "trace=%network", "-e", "signal=none"]
    proc = subprocess.run(
        [*strace, "-o", str(trace), "sh", "-c", script],
        capture_output=True,
        text=True,
        env=env,
        timeout=180,
        check=False,
    )
    if proc.returncode != 0 and (not trace.exists() or "strace:" in proc.stderr):
        pytest.skip(f"strace cannot trace here: {proc.stderr.strip()[:200]}")
    assert proc.returncode == 0, proc.stderr
    # local AF_UNIX socket pairs (threads talking inside a process) are no network
    inet = [line for line in trace.read_text().splitlines() if "AF_INET" in line]
    assert not inet, inet[:5]


# ----------------------------------------------------------------------------- soak (script)


def soak() -> None:
    """Peak RSS of ``auv-mj run case1`` at 1x and 10x its length, each in a fresh process."""
    import tempfile

    code = (
        "import resource, sys\n"
        "from auv_mj.cli import main\n"
        "status = main(sys.argv[1:])\n"
        "print('PEAK_KB', resource.getrusage(resource.RUSAGE_SELF).ru_maxrss)\n"
        "sys.exit(0 if status == 0 else status)\n"
    )
    with tempfile.TemporaryDirectory() as tmp:
        for factor in (1, 10):
            for record in (False, True):
                out = Path(tmp) / f"{factor}x_{record}"
                args = ["run", "case1", "--out", str(out), "--quiet"]
                args += ["--set", f"t_end={factor * 200.0 * math.pi!r}"]
                args += [] if record else ["--no-record"]
                t0 = time.perf_counter()
                proc = subprocess.run(
                    [sys.executable, "-c", code, *args], capture_output=True, text=True, check=True
                )
                wall = time.perf_counter() - t0
                peak = int(proc.stdout.split("PEAK_KB")[-1].split()[0]) / 1024
                rows = outputs.read_csv(out / "timeseries.csv")["t"].size
                print(
                    f"{factor:2d}x Case 1 ({factor * 200 * math.pi:7.1f} s, {rows} rows), "
                    f"{'with' if record else 'without'} recording: peak RSS {peak:6.1f} MB, "
                    f"wall {wall:5.1f} s"
                )


if __name__ == "__main__":
    if sys.argv[1:] == ["soak"]:
        soak()
    else:
        print(__doc__)
