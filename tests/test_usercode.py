"""User code (auv_mj.usercode) as a hostile user writes it: controllers that break their
declaration, raise ``SystemExit`` or ``KeyboardInterrupt``, end the program at import, sleep
or loop forever while a signal arrives, and plug-ins that fail to load. Everything runs in
this process through ``auv_mj.cli.main`` (signals are sent to this process by a timer thread;
their handlers run on the main thread, where the controller sleeps), so the cases are cheap.
"""

from __future__ import annotations

import json
import os
import signal
import textwrap
import threading
import time
from importlib import metadata
from pathlib import Path

import pytest
from helpers import one_line, run_cli

from auv_mj import controllers, trajectories
from auv_mj.scenario import load
from auv_mj.simulation import SimulationError, run

CONTROLLERS = '''
import sys
import time
from dataclasses import dataclass

import numpy as np

from auv_mj.controllers import Controller
from auv_mj.signals import Signal


@dataclass(frozen=True)
class P:
    pass


class Good(Controller):
    kind = "good_{tag}"
    Params = P
    signals = (Signal("a", "m", "first"), Signal("b", "m", "second"))

    def initial_state(self, params):
        return 0

    def step(self, meas, ref, state, params, dt):
        return (1.0, 0.0), state + 1, state

    def log(self, info, params, ctx):
        return [1.0, 2.0]


class Float32(Good):
    def step(self, meas, ref, state, params, dt):
        return (np.float32(1.0), np.float32(0.0)), state, None


class OneValue(Good):
    def step(self, meas, ref, state, params, dt):
        return (1.0,), state, None


class NoTuple(Good):
    def step(self, meas, ref, state, params, dt):
        return 1.0


class ArrayCommand(Good):
    def step(self, meas, ref, state, params, dt):
        return np.array([1.0, 0.0]), state, None


class LogShort(Good):
    def log(self, info, params, ctx):
        return [1.0]


class LogScalar(Good):
    def log(self, info, params, ctx):
        return 1.0


class LogText(Good):
    def log(self, info, params, ctx):
        return [1.0, "two"]


class ExitAtOnce(Good):
    def step(self, meas, ref, state, params, dt):
        sys.exit(0)


class InterruptAtOnce(Good):
    def step(self, meas, ref, state, params, dt):
        raise KeyboardInterrupt


class Later(Good):
    """Raises {exc} at its 101st step (t = 0.5 s at 5 ms)."""

    def step(self, meas, ref, state, params, dt):
        if state == 100:
            raise {exc}
        return super().step(meas, ref, state, params, dt)


class Sleeps(Good):
    def step(self, meas, ref, state, params, dt):
        if state == 20:
            time.sleep(60)
        return super().step(meas, ref, state, params, dt)


class Spins(Good):
    def step(self, meas, ref, state, params, dt):
        while state == 20:
            pass
        return super().step(meas, ref, state, params, dt)
'''


def write_case(tmp_path: Path, cls: str, exc: str = "SystemExit(0)", t_end: float = 2.0) -> Path:
    """A scenario file naming ``ctl.py:<cls>`` beside it; ``exc``: what ``Later`` raises."""
    tag = f"{abs(hash((str(tmp_path), exc))):x}"
    (tmp_path / "ctl.py").write_text(CONTROLLERS.replace("{tag}", tag).replace("{exc}", exc))
    path = tmp_path / f"{cls}.toml"
    path.write_text(f'name = "{cls}"\nt_end = {t_end}\n[controller]\nkind = "ctl.py:{cls}"\n')
    return path


QUIET = ["--quiet", "--no-record"]


# ------------------------------------------------------------- the declared contract, probed

BROKEN = [
    ("Float32", "Float32.step", ["(tau_u, tau_r), two floats", "float32"]),
    ("OneValue", "OneValue.step", ["two floats", "a tuple of 1"]),
    ("NoTuple", "NoTuple.step", ["(command, new_state, info)", "float"]),
    ("ArrayCommand", "ArrayCommand.step", ["two floats", "shape (2,)"]),
    ("LogShort", "LogShort.log", ["2 floats", "(a, b)", "a list of 1"]),
    ("LogScalar", "LogScalar.log", ["list or tuple of 2 floats", "float"]),
    ("LogText", "LogText.log", ["2 floats", "(float, str)"]),
    ("ExitAtOnce", "ExitAtOnce.step", ["raised SystemExit: 0", "before the run"]),
    ("InterruptAtOnce", "InterruptAtOnce.step", ["raised KeyboardInterrupt"]),
]


@pytest.mark.parametrize(("cls", "method", "words"), BROKEN)
def test_a_controller_that_breaks_its_declaration_is_one_line_exit_2_nothing_written(
    tmp_path, cls, method, words
):
    out = tmp_path / "out"
    status, _, stderr = run_cli(["run", str(write_case(tmp_path, cls)), "--out", str(out), *QUIET])
    line = one_line(stderr)
    assert status == 2, stderr
    assert method in line and all(w in line for w in words), line
    assert not out.exists()


def test_compare_probes_every_scenario_it_runs(tmp_path):
    good, bad = write_case(tmp_path, "Good"), write_case(tmp_path, "LogShort")
    out = tmp_path / "cmp"
    status, _, stderr = run_cli(["compare", str(good), str(bad), "--out", str(out), *QUIET])
    assert status == 2 and "LogShort.log" in one_line(stderr)
    assert not out.exists()


def test_a_controller_keeping_its_declaration_runs_and_logs_its_signals(tmp_path):
    out = tmp_path / "out"
    path = write_case(tmp_path, "Good")
    status, _, stderr = run_cli(["run", str(path), "--out", str(out), *QUIET])
    assert status == 0, stderr
    header = (out / "timeseries.csv").read_text().splitlines()[0].split(",")
    assert header[-2:] == ["a", "b"]


# ----------------------------------------------------------------- raised during the run


@pytest.mark.parametrize(
    "exc", ["SystemExit(0)", "SystemExit(7)", "KeyboardInterrupt()", "ValueError('bad gain')"]
)
def test_anything_a_controller_raises_mid_run_is_status_error_naming_it(tmp_path, exc):
    out = tmp_path / "out"
    path = write_case(tmp_path, "Later", exc)
    status, _, stderr = run_cli(["run", str(path), "--out", str(out), *QUIET])
    assert status == 1, stderr
    assert f"Later.step raised {exc.split('(')[0]}" in one_line(stderr)
    values = json.loads((out / "metrics.json").read_text())
    assert values["status"] == "error" and "Later.step raised" in values["message"]
    assert values["steps"] == 100  # what was simulated before it raised is kept
    assert not list(out.glob("*.partial"))


def test_the_api_names_user_code_and_lets_a_real_ctrl_c_through(tmp_path):
    (tmp_path / "a").mkdir(), (tmp_path / "b").mkdir()  # a module is imported once per path
    scenario = load(write_case(tmp_path / "a", "Later", "SystemExit(3)"))
    with pytest.raises(SimulationError, match=r"Later\.step raised SystemExit: 3") as info:
        run(scenario, stop=lambda: False)
    assert info.value.result.status == "error" and info.value.result.steps == 100
    # no stop() given: a KeyboardInterrupt is the user's Ctrl-C, and it propagates
    scenario = load(write_case(tmp_path / "b", "Later", "KeyboardInterrupt()"))
    with pytest.raises(KeyboardInterrupt):
        run(scenario)
    with pytest.raises(SimulationError, match=r"Later\.step raised KeyboardInterrupt"):
        run(scenario, stop=lambda: False)  # stop() false: no signal asked for it


def test_a_module_ending_the_program_at_import_is_exit_2_naming_it(tmp_path):
    (tmp_path / "quits.py").write_text("import sys\nsys.exit(7)\n")
    path = tmp_path / "q.toml"
    path.write_text('name = "q"\n[controller]\nkind = "quits.py:X"\n')
    status, _, stderr = run_cli(["run", str(path), "--out", str(tmp_path / "out"), *QUIET])
    assert status == 2
    assert "quits.py failed: SystemExit: 7" in one_line(stderr)
    assert not (tmp_path / "out").exists()


def test_a_broken_entry_point_is_named_and_the_rest_still_listed(monkeypatch):
    broken = metadata.EntryPoint("broken", "no_such_module_26:Nothing", "auv_mj.controllers")
    real = controllers.registry._entry_points
    monkeypatch.setattr(
        controllers.registry, "_entry_points", lambda: {**real(), "broken": broken}
    )
    status, stdout, stderr = run_cli(["controllers"])
    assert status == 0
    assert "broken: cannot be used" in stdout and "\nct: " in stdout and "\nsmc: " in stdout
    line = one_line(stderr)
    assert "warning" in line and "no_such_module_26:Nothing" in line


# ------------------------------------------------------- interrupts, whatever user code does


@pytest.mark.slow  # signals
@pytest.mark.parametrize(
    ("cls", "sig", "status"),
    [
        ("Sleeps", signal.SIGINT, 130),
        ("Sleeps", signal.SIGTERM, 143),
        ("Spins", signal.SIGINT, 130),
        ("Spins", signal.SIGTERM, 143),
    ],
)
def test_a_signal_ends_a_run_whose_controller_never_returns(tmp_path, cls, sig, status):
    """The controller sleeps 60 s (or spins forever) at its 20th step; one signal ends the
    run (the GRACE timer interrupts it), every file is written, status interrupted."""
    out = tmp_path / "out"
    path = write_case(tmp_path, cls, t_end=5.0)
    sent = []

    def send() -> None:  # once the run is stuck in the controller
        sent.append(time.monotonic())
        os.kill(os.getpid(), sig)

    timer = threading.Timer(3.0, send)
    timer.start()
    try:
        code, _, stderr = run_cli(["run", str(path), "--out", str(out), *QUIET])
    finally:
        timer.cancel()
    took = time.monotonic() - sent[0]
    assert code == status, stderr
    assert took < 30.0, took  # obeyed: the controller alone would hold it 60 s or forever
    values = json.loads((out / "metrics.json").read_text())
    assert values["status"] == "interrupted" and values["steps"] == 20
    assert (out / "figures").is_dir() and not list(out.glob("*.partial"))


@pytest.mark.slow  # a signal, a worker pool
def test_a_sweep_of_a_sleeping_controller_is_ended_by_one_sigterm(tmp_path):
    path = write_case(tmp_path, "Sleeps", t_end=5.0)
    spec = tmp_path / "s.toml"
    spec.write_text(
        textwrap.dedent(f'''\
        name = "s"
        base = "{path}"
        [[axes]]
        key = "controller.kind"
        values = ["{path.parent / "ctl.py"}:Sleeps", "{path.parent / "ctl.py"}:Spins"]
        ''')
    )
    timer = threading.Timer(6.0, lambda: os.kill(os.getpid(), signal.SIGTERM))
    timer.start()
    t0 = time.monotonic()
    try:
        code, _, stderr = run_cli(
            ["sweep", str(spec), "--out", str(tmp_path / "sw"), "--workers", "2", "--quiet"]
        )
    finally:
        timer.cancel()
    assert code == 143, stderr
    assert time.monotonic() - t0 < 40.0


# ------------------------------------------------------- a trajectory of the user's, probed


class _BadTrajectory(trajectories.Trajectory):
    """sample() returns a plain 3-tuple instead of a Reference."""

    def sample(self, t: float):
        return (t, 0.0, 0.0)


class _RaisingTrajectory(trajectories.Trajectory):
    def sample(self, t: float):
        raise SystemExit(4)


@pytest.mark.parametrize(
    ("trajectory", "words"),
    [
        (_BadTrajectory(), "_BadTrajectory.sample must return an auv_mj.trajectories.Reference"),
        (_RaisingTrajectory(), "_RaisingTrajectory.sample raised SystemExit: 4"),
    ],
    ids=["wrong type", "SystemExit"],
)
def test_a_trajectory_that_breaks_its_contract_is_exit_2_naming_it(
    tmp_path, monkeypatch, trajectory, words
):
    monkeypatch.setitem(trajectories.TRAJECTORIES, "hostile", trajectory)
    out = tmp_path / "out"
    status, _, stderr = run_cli(["run", "case1", "--set", "trajectory=hostile", "--out", str(out)])
    assert status == 2 and words in one_line(stderr)
    assert not out.exists()


# ------------------------------------------- analyze and manoeuvre: a status file when stopped


def test_an_interrupted_analyze_writes_analysis_json_saying_so_and_exits_130(
    tmp_path, monkeypatch
):
    import auv_mj.cli as cli

    out = tmp_path / "run"
    args = ["run", "case1", "--quiet", "--no-record", "--set", "t_end=5", "--out", str(out)]
    assert run_cli(args)[0] == 0
    monkeypatch.setattr(cli, "stopped", lambda: True)  # as a signal during the resimulation
    status, stdout, stderr = run_cli(["analyze", str(out)])
    assert status == 130, stderr
    report = json.loads((out / "analysis.json").read_text())
    assert report["analysis"] == "interrupted" and report["status"] == "ok"
    assert not (out / "analysis").exists() and "interrupted" in stdout


def test_an_interrupted_manoeuvre_writes_its_files_with_status_interrupted(tmp_path, monkeypatch):
    import auv_mj.manoeuvre_cli as manoeuvre_cli

    polls = iter(range(10**6))
    monkeypatch.setattr(manoeuvre_cli, "stopped", lambda: next(polls) > 100)  # in the approach
    out = tmp_path / "m"
    status, _, stderr = run_cli(["manoeuvre", "turning_circle", "--out", str(out)])
    assert status == 130, stderr
    values = json.loads((out / "metrics.json").read_text())
    assert values["status"] == "interrupted" and values["metrics"] == {}
    assert (out / "turning_circle.png").is_file() and (out / "turning_circle.csv").is_file()
