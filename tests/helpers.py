"""Plain helpers shared by several test modules: ``from helpers import ...``.

pytest puts this folder on ``sys.path`` (it has no ``__init__.py``: the default "prepend"
import mode), so test modules import this file instead of importing each other. Fixtures
live in ``conftest.py``. Imports of MuJoCo, Rerun and pyarrow stay inside the functions that
need them, so that importing this module costs nothing.
"""

from __future__ import annotations

import contextlib
import functools
import json
import math
import os
import shutil
import signal
import subprocess
import sys
from pathlib import Path

import numpy as np

from auv_mj.native.ffi import COMPILE_NOTICE
from auv_mj.scenario import DEFAULTS

ROOT = Path(__file__).resolve().parents[1]  # the repository's root

FREE_HULL = """
<mujoco>
  <compiler angle="radian"/>
  <option timestep="0.01" integrator="RK4" gravity="0 0 0"><flag contact="disable"/></option>
  <worldbody>
    <body name="hull" pos="{x} {y} 0" euler="0 0 {psi}">
      <freejoint/>
      <inertial pos="0 0 0" mass="30.58" diaginertia="0.177 3.45 3.45"/>
      <site name="thrust"/>
    </body>
  </worldbody>
  <actuator>
    <motor name="surge" site="thrust" gear="1 0 0 0 0 0"/>
    <motor name="yaw" site="thrust" gear="0 0 0 0 0 1"/>
  </actuator>
</mujoco>
"""
"""The REMUS 100's rigid body on a free joint at (x, y, psi), no hydrodynamics: the plant
tests' general (6-DOF) path, `.format(x=..., y=..., psi=...)`."""


# ----------------------------------------------------------------------------- the CLI

AUV = [sys.executable, "-m", "auv_mj"]
"""``auv-mj`` as a real process (a fresh interpreter): for what only a process shows (exit
statuses, signals, what reaches the file descriptors)."""
QUIET = ["--quiet", "--no-record"]
"""No progress lines, no recording."""
SHORT = [*QUIET, "--set", "t_end=20"]
"""A 20 s run, quiet, without a recording."""
DT = DEFAULTS["simulation"]["timestep"]
"""The default step; step counts in the tests follow from it."""
CASE1_10X = 10 * 200.0 * math.pi
"""Ten times Case 1's length, s: a run long enough to be stopped while it simulates."""


def steps_to(t: float) -> int:
    """Whole default steps completed before the evaluation at time ``t`` (a step's start)."""
    return math.floor(t / DT + 1e-9)


def metrics_of(folder: Path) -> dict:
    """A run folder's ``metrics.json``."""
    return json.loads((folder / "metrics.json").read_text())


def listing(folder: Path) -> set[str]:
    """Every path under ``folder``, relative to it."""
    return {str(p.relative_to(folder)) for p in folder.rglob("*")}


def tiny_spec(folder: Path, name: str = "tiny") -> Path:
    """A sweep spec of two 2 s runs of Case 1 (two values of ``controller.l``), in ``folder``."""
    spec = folder / f"{name}.toml"
    spec.write_text(
        f'name = "{name}"\nbase = "case1"\n[set]\nt_end = 2.0\n'
        '[[axes]]\nkey = "controller.l"\nvalues = [0.3, 0.4]\n'
    )
    return spec


@contextlib.contextmanager
def within(seconds: float):
    """Fail instead of hanging: after ``seconds`` s, SIGALRM raises ``AssertionError`` in the
    block (it also ends a blocking system call, e.g. opening a FIFO no writer opens). The
    commands' own signal handling (:func:`auv_mj.errors.signal_flag`) keeps and restores
    this handler and clears the timer when a command ends, so use one block per command."""

    def expire(signum, frame):
        raise AssertionError(f"still running after {seconds} s")

    previous = signal.signal(signal.SIGALRM, expire)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, previous)


def run_cli(args: list[str]) -> tuple[int, str, str]:
    """``auv-mj ARGS`` in this process: (exit status, stdout, stderr)."""
    import contextlib
    import io

    from auv_mj.cli import main

    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        status = main(args)
    return status, out.getvalue(), err.getvalue()


def one_line(text: str) -> str:
    """The one non-empty line of ``text`` (a command's stderr), asserting there is one and no
    traceback; the notice that compiled code is being built (a first run) is not counted."""
    lines = [line for line in text.splitlines() if line.strip() and line != COMPILE_NOTICE]
    assert len(lines) == 1 and "Traceback" not in text, text
    return lines[0]


# ----------------------------------------------------------------------------- scenarios


def fake_disturbance(value: float | None, after: float = 0.5):
    """A Disturbance stand-in (to monkeypatch ``simulation.Disturbance``): zero, then ``value``
    (or raises ZeroDivisionError if value is None) at the RK4 stages after ``after`` s (never
    at a step's start, where the logger also calls it)."""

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


def builtin(name: str, *overrides: tuple[str, object]):
    """The built-in scenario ``name`` resolved with ``--set``-like ``(key, value)`` overrides."""
    from auv_mj.scenario import load_table, resolve

    return resolve(load_table(name)[0], list(overrides))


LOG_EVERY = builtin("case1").log_every
"""Steps between logged rows at the default settings."""


@functools.cache
def case(name: str, *overrides: tuple[str, object]):
    """``(result, metrics)`` of the built-in scenario ``name`` with ``overrides``, simulated
    once per test session (the same arguments in any module reuse the run); it must be ok."""
    from auv_mj import outputs
    from auv_mj.simulation import run

    result = run(builtin(name, *overrides))
    assert result.status == "ok", result.message
    return result, outputs.metrics(result)


# ----------------------------------------------------------------------------- rerun CLI


def rerun_cli() -> list[str]:
    """The ``rerun`` command of the installed wheel."""
    exe = shutil.which("rerun")
    return [exe] if exe else [sys.executable, "-m", "rerun"]


def rerun_env(home: Path) -> dict[str, str]:
    """This process's environment with the rerun CLI's config and data folders under ``home``:
    the CLI then reads no user settings (analytics among them) and, as a first session, sends
    no usage data."""
    return os.environ | {
        "XDG_CONFIG_HOME": str(home / "config"),
        "XDG_DATA_HOME": str(home / "data"),
    }


def verify(path: Path, tmp_path: Path, *, check_footers: bool = True):
    """``rerun rrd verify PATH`` with its folders under ``tmp_path``; the CompletedProcess."""
    cmd = [*rerun_cli(), "rrd", "verify"]
    if not check_footers:
        cmd += ["--check-footers", "false"]
    return subprocess.run(
        [*cmd, str(path)],
        capture_output=True,
        text=True,
        env=rerun_env(tmp_path / "rerun_cli_home"),
        timeout=60,
        check=False,
    )


# ----------------------------------------------------------------------------- recordings


def read_chunks(path: Path):
    """``(reader, chunks)`` of an ``.rrd`` file, read with ``rerun.chunk.RrdReader``."""
    from rerun.chunk import RrdReader

    reader = RrdReader(path)
    return reader, reader.stream().to_chunks()


def read_series(chunks, entity: str) -> tuple[np.ndarray, np.ndarray]:
    """(sim_time in ns, values) of a Scalars entity, sorted by time."""
    import pyarrow as pa

    times, values = [], []
    for chunk in chunks:
        if chunk.entity_path == entity and not chunk.is_static:
            batch = chunk.to_record_batch()
            times.append(batch.column("sim_time").cast(pa.int64()).to_numpy())
            values.append(batch.column("Scalars:scalars").flatten().to_numpy())
    t, v = np.concatenate(times), np.concatenate(values)
    order = np.argsort(t, kind="stable")
    return t[order], v[order]


def ns(t: np.ndarray) -> np.ndarray:
    """Times in s as the recordings' integer nanoseconds."""
    return np.rint(t * 1e9).astype(np.int64)


def run_plant6(plant, x0: dict, schedule, dt: float, t_end: float, disturbance=None):
    """Step ``plant`` from ``x0`` (the arguments of reset6) through ``schedule`` (as
    :func:`auv_mj.dynamics6.open_loop6` takes it); returns (t, states (n + 1, 15)) in the
    analytic model's state layout: position, quaternion, nu, fin angles."""
    from auv_mj import dynamics6 as d6

    plant.model.opt.timestep = dt
    plant.reset6(**x0)
    plant.set_disturbance(disturbance)
    n = round(t_end / dt)
    switch = {round(entry[0] / dt): entry for entry in schedule}
    states = np.empty((n + 1, d6.STATE_SIZE))
    fins = [
        int(plant.model.actuator_actadr[plant.model.actuator(a).id]) for a in ("rudder", "stern")
    ]

    def record(k):
        qpos, nu = plant.state
        states[k, :7], states[k, d6.NU], states[k, d6.FINS] = qpos, nu, plant.data.act[fins]

    record(0)
    with plant:
        for k in range(n):
            if k in switch:
                entry = switch[k]
                plant.set_input(*entry[1:4])
                plant.set_ideal(entry[4] if len(entry) > 4 else None)
            plant.step()
            record(k + 1)
    return np.arange(n + 1) * dt, states
