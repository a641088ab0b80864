"""The timed rows of docs/performance.md, and the numbers the page takes from them.

Every row runs Case 1 (628.3 s simulated) at the default step and integrator, read from
``auv_mj.scenario.DEFAULTS["simulation"]`` (MuJoCo Euler at 5 ms, 125,664 steps, since commit
79f39fe; RK4 at 10 ms before), so the rows follow whatever the default is:

- floor: bare ``mj_step`` on the same model for the same steps, no callback, with the default
  integrator (every "x floor" ratio refers to it) and, for context, the other one;
- floor + empty callback: the same with a do-nothing Python ``mjcb_control`` and the default
  integrator, the cost of MuJoCo's Python callback itself (called once per evaluation of the
  model: once per Euler step, four times per RK4 step);
- plant: the hydrodynamics callback, constant input, no controller; without and with the
  eq. (40) disturbance (its noise latched every step, as the runner does);
- closed loop: ``auv_mj.simulation.run`` with no sink (CT controller, state, trajectory,
  per-step metrics, logging into memory);
- full run: ``auv_mj.cli.main(["run", "case1", ...])`` in-process: outputs, figures and the
  Rerun recording included;
- startup: a fresh interpreter importing what ``auv-mj run`` loads, in a subprocess;
- shell: the ``auv-mj run case1`` console script in a subprocess, everything a user waits for
  (start-up, the run, its outputs, the interpreter's exit);
- reference: the same closed loop as one continuous-time ODE integrated by SciPy
  (``auv_mj.reference.closed_loop_ct``) at its cheapest tolerance, which is still far more
  accurate than the default MuJoCo run (the study shows by how much);
- the closed loop and the reference again with the noise off, where SciPy need not restart
  at every noise sample.

The 6-DOF vehicle has rows of its own (:func:`measure_six_dof`, RK4 at 10 ms as its
scenarios step, and the default): its open-loop plant on the python and native engines against
bare ``mj_step`` of the same model, in a Python loop and in MuJoCo's own (``nstep``), and its
closed loop (``case1_6dof``, eq. (40) on) on the compiled loop (the native engine), on the
Python loop with the compiled hydrodynamics, and on the python engine (Python loop and
hydrodynamics), each timed by the run itself (``RunResult.wall_time``: the loop, not the
plant's set-up).

The rows are interleaved repetition by repetition in a fresh shuffled order, so a burst of
load elsewhere on the machine hits every row alike; ratios and differences are taken within
each repetition and their median reported. :func:`outputs_breakdown` times the parts of one
``auv_mj.runner.simulate_into`` run (the pipeline behind ``auv-mj run``) by wrapping the calls
it makes to each output.
"""

from __future__ import annotations

import contextlib
import functools
import gc
import io
import math
import os
import random
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import mujoco
import numpy as np

from auv_mj import callbacks, cli, outputs, runner
from auv_mj.disturbances import Disturbance
from auv_mj.plant import Plant
from auv_mj.reference import closed_loop_ct
from auv_mj.scenario import DEFAULTS, Scenario, load_table, resolve
from auv_mj.simulation import run

ROOT = Path(__file__).resolve().parents[1]

# The default step, from which every row and every statement about "the default" follows.
DEFAULT_SIM = DEFAULTS["simulation"]
DEFAULT = (DEFAULT_SIM["integrator"], DEFAULT_SIM["timestep"])
FORMER_DEFAULT = ("rk4", 0.01)  # the default until commit 79f39fe
NOISE_TS = DEFAULTS["disturbance"]["noise_sample_time"]  # s: the held noise's sample time
NAMES = {"euler": "Euler", "rk4": "RK4"}
EVALUATIONS = {"euler": 1, "rk4": 4}  # evaluations of the model (mjcb_control calls) per mj_step
SCIPY_TOL = 1e-3  # the reference's tolerance in the table: its cheapest (see the study)

# Targets of issue 5, as ratios measured in one run.
PLANT_TARGET = 2.5  # plant step / floor step
FULL_TARGET = 4.0  # full run / floor time for the same steps
RTF_TARGET = 300.0  # full run real-time factor
REF_TARGET = 5.0  # reference time / full run time

# Fossen's Python Vehicle Simulator (github.com/cybergalactic/PythonVehicleSimulator):
# `sampleTime = 0.02` in src/python_vehicle_simulator/main.py, forward Euler in each vehicle's
# dynamics(); run side by side from its own checkout (`bench/run.py --pvs PATH`).
PVS_DT = 0.02


def case1(*overrides: tuple[str, object]) -> Scenario:
    sc = resolve(load_table("case1")[0], list(overrides))
    if sc.table["simulation"] != DEFAULT_SIM:
        raise RuntimeError("case1 sets its own [simulation]; this page measures the default")
    return sc


def setting(integrator: str, dt: float) -> str:
    """'Euler at 5 ms'."""
    return f"{NAMES.get(integrator, integrator)} at {dt * 1e3:g} ms"


# --- the rows ---------------------------------------------------------------------------------


def _bare_loop(model: mujoco.MjModel, data: mujoco.MjData, n: int) -> float:
    step = mujoco.mj_step
    t0 = time.perf_counter()
    for _ in range(n):
        step(model, data)
    return time.perf_counter() - t0


def time_floor(sc: Scenario, n: int, integrator: str, empty_callback: bool = False) -> float:
    """Bare mj_step on the REMUS model, Case 1's start, n steps; optionally with a do-nothing
    Python control callback installed (guarded like the plant's, so it costs the same call)."""
    plant = Plant.load(timestep=sc.timestep, integrator=integrator)
    plant.reset(sc.table["initial"]["pose"], sc.table["initial"]["velocity"])
    model, data = plant.model, plant.data
    if callbacks.installed() or mujoco.get_mjcb_control() is not None:
        raise RuntimeError("a control callback is installed: the floor would not be bare")
    if not empty_callback:
        return _bare_loop(model, data, n)

    def empty(m: mujoco.MjModel, d: mujoco.MjData) -> None:
        if d is not data:
            return

    mujoco.set_mjcb_control(empty)
    try:
        return _bare_loop(model, data, n)
    finally:
        mujoco.set_mjcb_control(None)


def time_plant(sc: Scenario, n: int, disturbed: bool) -> float:
    """The plant alone under a constant input (10 N, 0.5 N m), optionally with eq. (40)."""
    plant = Plant.load(sc.vehicle, timestep=sc.timestep, integrator=sc.integrator)
    plant.reset(sc.table["initial"]["pose"], sc.table["initial"]["velocity"])
    plant.set_input(10.0, 0.5)
    model, data, step, dt = plant.model, plant.data, mujoco.mj_step, sc.timestep
    if not disturbed:
        with plant:
            return _bare_loop(model, data, n)
    disturbance = Disturbance(sc.disturbance, plant.params, n * dt)
    plant.set_disturbance(disturbance)
    hold = disturbance.hold
    with plant:
        t0 = time.perf_counter()
        for k in range(n):
            hold(k * dt)
            step(model, data)
        return time.perf_counter() - t0


def time_closed_loop(sc: Scenario) -> float:
    t0 = time.perf_counter()
    result = run(sc)
    wall = time.perf_counter() - t0
    if result.status != "ok":
        raise RuntimeError(f"closed loop: {result.status} {result.message}")
    return wall


def with_engine(sc: Scenario, engine: str) -> Scenario:
    return resolve(sc.table, [("simulation.engine", engine)])


def time_floor_native(sc: Scenario, n: int) -> float:
    """Bare ``mj_step`` with MuJoCo's own loop (``nstep=n``, no Python between steps): the
    floor the compiled loop is held to."""
    plant = Plant.load(timestep=sc.timestep, integrator=sc.integrator)
    plant.reset(sc.table["initial"]["pose"], sc.table["initial"]["velocity"])
    t0 = time.perf_counter()
    mujoco.mj_step(plant.model, plant.data, nstep=n)
    return time.perf_counter() - t0


def time_plant_native(sc: Scenario, n: int, disturbed: bool) -> float:
    """The plant with the compiled hydrodynamics (``engine="native"``), MuJoCo's own loop;
    with eq. (40) the noise is latched at each sample time (it is constant in between)."""
    plant = Plant.load(sc.vehicle, timestep=sc.timestep, integrator=sc.integrator, engine="native")
    plant.reset(sc.table["initial"]["pose"], sc.table["initial"]["velocity"])
    plant.set_input(10.0, 0.5)
    model, data, step, dt = plant.model, plant.data, mujoco.mj_step, sc.timestep
    chunk = n
    if disturbed:
        disturbance = Disturbance(sc.disturbance, plant.params, n * dt)
        plant.set_disturbance(disturbance)
        chunk = round(sc.disturbance.noise_sample_time / dt)
    if plant.hydro_engine != "native":
        raise RuntimeError("the plant did not get the compiled hydrodynamics")
    with plant:
        t0 = time.perf_counter()
        for k in range(0, n, chunk):
            if disturbed:
                disturbance.hold(k * dt)
            step(model, data, nstep=min(chunk, n - k))
        return time.perf_counter() - t0


SWEEP_RUNS, SWEEP_T_END = 12, 200.0  # issue 12: 12 runs of 200 s


def sweep_spec(quick: bool = False):
    """12 Case 1 runs of 200 s (``quick``: 4 of 20 s, to check the script only)."""
    from auv_mj.sweep.spec import parse_spec

    runs, t_end = (4, 20.0) if quick else (SWEEP_RUNS, SWEEP_T_END)
    table = {
        "name": "bench_threads",
        "base": "case1",
        "set": {"t_end": t_end},
        "axes": [{"seeds": runs}],
    }
    return parse_spec(table, name="bench_threads")


def time_sweep(workers: int, pool: str, quick: bool = False) -> float:
    """``auv-mj sweep`` of :func:`sweep_spec` in this process (no figures), wall s."""
    from auv_mj.sweep.execution import sweep

    spec = sweep_spec(quick)
    with tempfile.TemporaryDirectory(prefix="auv_mj_bench_") as tmp:
        t0 = time.perf_counter()
        status = sweep(spec, Path(tmp) / "out", workers=workers, pool=pool, quiet=True,
                       figures=False)  # fmt: skip
        wall = time.perf_counter() - t0
    if status != 0:
        raise RuntimeError(f"sweep exited {status}")
    return wall


PVS_SCRIPT = """
import sys, time
from python_vehicle_simulator.vehicles import remus100
from python_vehicle_simulator.lib import simulate
n = int(sys.argv[1])
vehicle = remus100('depthHeadingAutopilot', 30, 50, 1525, 0.5, 170)
t0 = time.perf_counter()
simulate(n, {dt}, vehicle)
print(time.perf_counter() - t0)
"""


def time_pvs(checkout: Path, sim_time: float) -> tuple[float, int]:
    """Fossen's Python Vehicle Simulator (a checkout or a bare git directory of
    github.com/cybergalactic/PythonVehicleSimulator, run from its own source, never copied
    here): its REMUS 100 with its depth and heading autopilot, its 50 Hz Euler step, for
    ``sim_time`` s. Returns (wall s of its ``simulate`` loop, steps)."""
    n = round(sim_time / PVS_DT)
    with tempfile.TemporaryDirectory(prefix="auv_mj_pvs_") as tmp:
        src = checkout / "src"
        if not src.is_dir():  # a bare repository: export its tree
            archive = subprocess.run(
                ["git", f"--git-dir={checkout}", "archive", "HEAD"],
                capture_output=True, check=True,
            ).stdout  # fmt: skip
            subprocess.run(["tar", "-x", "-C", tmp], input=archive, check=True)
            src = Path(tmp) / "src"
        env = {**os.environ, "PYTHONPATH": str(src), "MPLBACKEND": "Agg"}
        done = subprocess.run(
            [sys.executable, "-c", PVS_SCRIPT.format(dt=PVS_DT), str(n)],
            capture_output=True, text=True, env=env, cwd=tmp, check=True,
        )  # fmt: skip
    return float(done.stdout.strip().splitlines()[-1]), n


COMPILE_CODE = (
    "import time; t0 = time.perf_counter();"
    "from auv_mj import scenario, simulation;"
    "r = simulation.run(scenario.load('case1', [('t_end', 0.05)]));"
    "assert r.engine == ('native', 'native'), r.engine;"
    "print(time.perf_counter() - t0)"
)


def compile_costs() -> tuple[float, float]:
    """(first run, a later run) of a 0.05 s Case 1 in a fresh interpreter with an empty numba
    cache, then with the cache it wrote: what a fresh installation pays once, and what every
    later run pays to load the compiled code (imports included in both)."""
    with tempfile.TemporaryDirectory(prefix="auv_mj_cache_") as tmp:
        env = {**os.environ, "NUMBA_CACHE_DIR": tmp}
        walls = []
        for _ in range(2):
            out = subprocess.run(
                [sys.executable, "-c", COMPILE_CODE],
                env=env, cwd=tmp, capture_output=True, text=True, check=True,
            )  # fmt: skip
            walls.append(float(out.stdout.strip()))
    return walls[0], walls[1]


def time_full_run(args: Sequence[str]) -> float:
    """``auv-mj run case1`` in this process, through ``auv_mj.cli.main`` (wall, s)."""
    with tempfile.TemporaryDirectory(prefix="auv_mj_bench_") as tmp:
        argv = ["run", "case1", "--out", str(Path(tmp) / "out"), "--quiet", *args]
        out = io.StringIO()
        t0 = time.perf_counter()
        with contextlib.redirect_stdout(out):
            status = cli.main(argv)
        wall = time.perf_counter() - t0
    if status != 0:
        raise RuntimeError(f"auv-mj {' '.join(argv)} exited {status}: {out.getvalue()}")
    return wall


def console_script() -> list[str]:
    """The ``auv-mj`` console script of this interpreter's environment (the one a shell runs
    when that environment is active), or ``python -m auv_mj`` if it has none."""
    script = Path(sys.executable).with_name("auv-mj")
    return [str(script)] if script.is_file() else [sys.executable, "-m", "auv_mj"]


def time_shell_run(args: Sequence[str], env: dict[str, str] | None = None) -> float:
    """``auv-mj run case1 --out DIR --quiet [args]`` in a subprocess: the whole command as a
    user waits for it, start-up and exit included (wall, s). Another checkout (``env`` sets
    its PYTHONPATH) runs as ``python -m auv_mj``: its console-script entry may differ."""
    with tempfile.TemporaryDirectory(prefix="auv_mj_bench_") as tmp:
        program = [sys.executable, "-m", "auv_mj"] if env is not None else console_script()
        cmd = [*program, "run", "case1", "--out", str(Path(tmp) / "out"), "--quiet"]
        t0 = time.perf_counter()
        done = subprocess.run([*cmd, *args], cwd=tmp, env=env, capture_output=True, text=True)
        wall = time.perf_counter() - t0
    if done.returncode != 0:
        raise RuntimeError(f"{' '.join(cmd)} exited {done.returncode}: {done.stderr[-2000:]}")
    return wall


STARTUP_CODE = (
    "import auv_mj.cli, auv_mj.runner, auv_mj.scenario, auv_mj.simulation, auv_mj.outputs, "
    "auv_mj.viz.figures, auv_mj.viz.recording"
)


def time_startup() -> float:
    """A fresh interpreter importing every module ``auv-mj run`` loads (wall, s)."""
    with tempfile.TemporaryDirectory(prefix="auv_mj_bench_") as tmp:
        t0 = time.perf_counter()
        subprocess.run([sys.executable, "-c", STARTUP_CODE], check=True, cwd=tmp)
        return time.perf_counter() - t0


def log_times(sc: Scenario, interval: float) -> np.ndarray:
    n = round(sc.t_end / sc.timestep)
    every = round(interval / sc.timestep)
    return np.arange(0, n, every) * sc.timestep


def time_reference(sc: Scenario, tol: float, keep: dict | None = None) -> float:
    t_eval = log_times(sc, sc.table["simulation"]["log_interval"])
    t0 = time.perf_counter()
    states = closed_loop_ct(sc, t_eval, rtol=tol, atol=tol)
    wall = time.perf_counter() - t0
    if keep is not None:
        keep.setdefault("t", t_eval)
        keep.setdefault("states", states)
    return wall


# --- the outputs of one simulate_into run -------------------------------------------------------


@contextlib.contextmanager
def _stopwatches(parts: Sequence[tuple[str, object, str]]) -> Iterator[dict[str, float]]:
    """Wrap each ``(label, owner, attribute)`` so that the time spent in its calls adds to
    ``spent[label]``; the originals are put back on exit."""
    spent = {label: 0.0 for label, _, _ in parts}
    saved = [(owner, name, vars(owner).get(name)) for _, owner, name in parts]

    def timed(label: str, f: Callable) -> Callable:
        @functools.wraps(f)
        def wrapper(*args, **kwargs):
            t0 = time.perf_counter()
            try:
                return f(*args, **kwargs)
            finally:
                spent[label] += time.perf_counter() - t0

        return wrapper

    try:
        for label, owner, name in parts:
            setattr(owner, name, timed(label, getattr(owner, name)))
        yield spent
    finally:
        for owner, name, original in saved:
            if original is None:
                delattr(owner, name)
            else:
                setattr(owner, name, original)


OUTPUT_PARTS = {
    "csv": "timeseries.csv (streamed on the writing thread, then renamed)",
    "decimation": "decimation for the figures (streamed)",
    "recording": "recording.rrd (Rerun, streamed on the writing thread)",
    "metrics": "metrics.json",
    "figures": "figures (5 PNG, matplotlib, drawn in this process)",
    "loop": "the rest on the run's thread: set-up, the closed loop, waiting for the writing thread",
    "total": "simulate_into, whole",
}


def outputs_breakdown(sc: Scenario) -> dict[str, float]:
    """One ``auv_mj.runner.simulate_into`` run, its figures drawn in this process
    (``alongside=False``), with a stopwatch around each output's calls (s, keyed as
    :data:`OUTPUT_PARTS`; "total" the whole call). The CSV and the recording are written on
    the run's writing thread (``runner.RunSinks``) while the loop steps, so their times
    overlap the loop's: "loop" is the total less the parts on the run's own thread."""
    from auv_mj.viz import figures
    from auv_mj.viz.recording import RunRecorder

    csv, series = outputs.CsvStream, outputs.FigureSeries
    parts = [
        *(("csv", csv, name) for name in ("__init__", "__call__", "close")),
        ("decimation", series, "__call__"),
        *(("recording", RunRecorder, n) for n in ("__init__", "set_scenario", "log_block")),
        ("recording", RunRecorder, "finish"),
        ("metrics", outputs, "metrics"),
        ("metrics", outputs, "write_metrics"),
        ("figures", series, "series"),
        ("figures", figures, "run_figures"),
    ]
    with tempfile.TemporaryDirectory(prefix="auv_mj_bench_") as tmp, _stopwatches(parts) as spent:
        out = Path(tmp) / "out"
        out.mkdir()
        t0 = time.perf_counter()
        values = runner.simulate_into(sc, out, record=True, quiet=True, alongside=False)
        total = time.perf_counter() - t0
    if values.get("status") != "ok":
        raise RuntimeError(f"simulate_into: {values.get('status')}")
    own = sum(spent[k] for k in ("decimation", "metrics", "figures"))
    return {**spent, "loop": total - own, "total": total}


# --- the table --------------------------------------------------------------------------------


def settle() -> None:
    """Let the previous row's leftovers finish (garbage, a recorder's background flush, a
    subprocess's exit) before the next row is timed."""
    gc.collect()
    time.sleep(0.2)


@dataclass
class Row:
    key: str
    label: str
    measure: Callable[[], float]
    steps: int | None  # None: not a stepping row (startup)
    walls: list[float] = field(default_factory=list)
    ratios: list[float] = field(default_factory=list)  # to the floor of the same rep

    @property
    def wall(self) -> float:
        return statistics.median(self.walls)

    @property
    def ratio(self) -> float:
        return statistics.median(self.ratios) if self.ratios else math.nan

    def us_per_step(self, wall: float) -> float:
        return wall / self.steps * 1e6 if self.steps else math.nan


def floor_rows(sc: Scenario, n: int) -> list[Row]:
    """The floor with the default integrator (key "floor": every ratio refers to it), the other
    integrators' floors for context, and the default's floor with an empty callback."""
    default = sc.integrator
    calls = EVALUATIONS[default]
    rows = [
        Row(
            "floor",
            f"floor: bare `mj_step`, {NAMES[default]} (default)",
            lambda: time_floor(sc, n, default),
            n,
        )
    ]
    for other in sorted(set(EVALUATIONS) - {default}):
        rows.append(
            Row(
                f"floor_{other}",
                f"floor: bare `mj_step`, {NAMES[other]}",
                lambda other=other: time_floor(sc, n, other),
                n,
            )
        )
    rows.append(
        Row(
            "empty_cb",
            f"floor + empty Python callback, {NAMES[default]} "
            f"({calls} call{'s' if calls > 1 else ''} per step)",
            lambda: time_floor(sc, n, default, empty_callback=True),
            n,
        )
    )
    return rows


def builtin_case(name: str, quick: bool) -> Scenario:
    sc = resolve(load_table(name)[0], [("t_end", 20.0)] if quick else [])
    if sc.table["simulation"] != DEFAULT_SIM:
        raise RuntimeError(f"{name} sets its own [simulation]; this page measures the default")
    return sc


CASES = ("case2", "case3", "case4")  # closed-loop rows beside Case 1's, native engine


def measure_table(sc: Scenario, reps: int, quick: bool, refs: dict) -> list[Row]:
    n = round(sc.t_end / sc.timestep)
    no_noise = resolve(sc.table, [("disturbance.noise", False)])
    run_args = ["--set", f"t_end={sc.t_end!r}"] if quick else []
    name = NAMES[sc.integrator]
    python, python_quiet = with_engine(sc, "python"), with_engine(no_noise, "python")
    cases = {c: builtin_case(c, quick) for c in CASES}
    rows = [
        *floor_rows(sc, n),
        Row(
            "floor_native",
            f"floor: bare `mj_step`, {name}, MuJoCo's own loop (`nstep`)",
            lambda: time_floor_native(sc, n),
            n,
        ),
        Row(
            "plant",
            f"plant, python engine: hydrodynamics callback, {name}",
            lambda: time_plant(sc, n, False),
            n,
        ),
        Row(
            "plant_d",
            f"plant, python engine, + eq. (40) disturbance, {name}",
            lambda: time_plant(sc, n, True),
            n,
        ),
        Row(
            "plant_native",
            f"plant, native engine: compiled callback, {name}",
            lambda: time_plant_native(sc, n, False),
            n,
        ),
        Row(
            "plant_d_native",
            f"plant, native engine, + eq. (40) disturbance, {name}",
            lambda: time_plant_native(sc, n, True),
            n,
        ),
        Row(
            "closed",
            "closed loop: `simulation.run`, no sink, native engine (default)",
            lambda: time_closed_loop(sc),
            n,
        ),
        Row(
            "closed_python",
            "closed loop, python engine",
            lambda: time_closed_loop(python),
            n,
        ),
        *(
            Row(
                f"closed_{c}",
                f"closed loop, native engine, {c}",
                lambda c=c: time_closed_loop(cases[c]),
                round(cases[c].t_end / cases[c].timestep),
            )
            for c in CASES
        ),
        Row("full", "full run: `auv-mj run case1` in-process", lambda: time_full_run(run_args), n),
        Row("startup", "startup: fresh interpreter + imports", time_startup, None),
        Row(
            "shell",
            "shell: `auv-mj run case1` in a subprocess",
            lambda: time_shell_run(run_args),
            n,
        ),
        Row(
            "reference",
            f"reference: SciPy `closed_loop_ct`, rtol = atol = {SCIPY_TOL:g}",
            lambda: time_reference(sc, SCIPY_TOL, refs.setdefault("noise", {})),
            n,
        ),
        Row("closed_quiet", "closed loop, noise off", lambda: time_closed_loop(no_noise), n),
        Row(
            "closed_quiet_python",
            "closed loop, noise off, python engine",
            lambda: time_closed_loop(python_quiet),
            n,
        ),
        *(
            Row(
                f"sweep_{pool}_{w}",
                f"sweep: {SWEEP_RUNS} Case 1 runs of {SWEEP_T_END:g} s, {label}",
                lambda w=w, pool=pool: time_sweep(w, pool, quick),
                None,
            )
            for w, pool, label in (
                (0, "threads", "one at a time in this process"),
                (2, "threads", "2 threads"),
                (2, "processes", "2 processes"),
            )
        ),
        Row(
            "reference_quiet",
            f"reference, noise off, rtol = atol = {SCIPY_TOL:g}",
            lambda: time_reference(no_noise, SCIPY_TOL, refs.setdefault("quiet", {})),
            n,
        ),
    ]
    # warm-up: first figure, first recording, first SciPy call, lazily imported modules, and
    # the files a fresh process reads
    time_full_run(["--set", "t_end=1.0"])
    time_shell_run(["--set", "t_end=1.0"])
    time_reference(resolve(sc.table, [("t_end", 1.0)]), SCIPY_TOL)
    time_closed_loop(resolve(sc.table, [("t_end", 1.0)]))  # the compiled code's cache
    order = random.Random(5)
    for rep in range(reps):
        walls: dict[str, float] = {}
        shuffled = rows[:]
        order.shuffle(shuffled)  # a fresh order every repetition, the floor included
        for row in shuffled:
            settle()
            walls[row.key] = row.measure()
            row.walls.append(walls[row.key])
        floor_step = walls["floor"] / n
        for row in rows:
            if row.steps:  # per step: Cases 3 and 4 are shorter than the floor's Case 1
                row.ratios.append(walls[row.key] / row.steps / floor_step)
        print(f"  rep {rep + 1}/{reps}: " + ", ".join(f"{k} {w:.2f}s" for k, w in walls.items()))
    return rows


def per_rep_ratio(a: Row, b: Row) -> float:
    """Median over repetitions of a's wall time over b's in the same repetition."""
    return statistics.median(x / y for x, y in zip(a.walls, b.walls, strict=True))


def diff_s(a: Row, *others: Row, scale: float = 1.0) -> float:
    """Median over repetitions of a - scale (sum of others), s: a difference taken within each
    repetition, which load drifting between repetitions does not bias."""
    walls = zip(a.walls, *(o.walls for o in others), strict=True)
    return statistics.median(w[0] - scale * sum(w[1:]) for w in walls)


def per_step_ratio(a: Row, b: Row) -> float:
    """Median over repetitions of a's time per step over b's in the same repetition."""
    return statistics.median(
        (x / a.steps) / (y / b.steps) for x, y in zip(a.walls, b.walls, strict=True)
    )


# Targets of issue 12 (the native engine), as ratios measured in one run.
NATIVE_CLOSED_TARGET = 1.5  # closed loop per step / bare mj_step floor per step
NATIVE_PLANT_TARGET = 1.2  # plant (hydrodynamics + eq. (40)) / floor
NATIVE_SHELL_TARGET = 10.0  # whole `auv-mj run case1` / floor time for the same steps
THREADS_TARGET = 1.9  # 2 threads against one run at a time
NATIVE_REF_TARGET = 5.0  # SciPy reference / native closed loop, noise on


def native_values(rows: list[Row], pvs: tuple[float, int] | None, sim_time: float) -> dict:
    """The numbers of the native engine's targets, against MuJoCo's own loop (``nstep``)."""
    r = {row.key: row for row in rows}
    floor = r["floor_native"]
    values = {
        "floor_native_us": floor.us_per_step(floor.wall),
        "floor_python_loop_x": per_step_ratio(r["floor"], floor),
        "native_plant_x": per_step_ratio(r["plant_native"], floor),
        "native_plant_d_x": per_step_ratio(r["plant_d_native"], floor),
        "python_plant_d_x": per_step_ratio(r["plant_d"], floor),
        "native_closed_x": per_step_ratio(r["closed"], floor),
        "native_closed_us": r["closed"].us_per_step(r["closed"].wall),
        "native_closed_rtf": sim_time / r["closed"].wall,
        "python_closed_x": per_step_ratio(r["closed_python"], floor),
        "python_over_native": per_rep_ratio(r["closed_python"], r["closed"]),
        "native_full_x": per_step_ratio(r["full"], floor),
        "native_shell_x": per_step_ratio(r["shell"], floor),
        "ref_over_native": per_rep_ratio(r["reference"], r["closed"]),
        "ref_over_native_quiet": per_rep_ratio(r["reference_quiet"], r["closed_quiet"]),
        "ref_over_python_quiet": per_rep_ratio(r["reference_quiet"], r["closed_quiet_python"]),
        "threads_speedup": per_rep_ratio(r["sweep_threads_0"], r["sweep_threads_2"]),
        "processes_speedup": per_rep_ratio(r["sweep_threads_0"], r["sweep_processes_2"]),
        "threads_over_processes": per_rep_ratio(r["sweep_processes_2"], r["sweep_threads_2"]),
    }
    for c in CASES:
        values[f"native_closed_{c}_x"] = per_step_ratio(r[f"closed_{c}"], floor)
    wall, n = pvs if pvs is not None else (math.nan, 1)  # nan: not run (no --pvs)
    values["pvs_us"] = wall / n * 1e6
    values["pvs_rtf"] = n * PVS_DT / wall
    values["native_vs_pvs"] = (sim_time / r["closed"].wall) / values["pvs_rtf"]
    values["shell_vs_pvs"] = (sim_time / r["shell"].wall) / values["pvs_rtf"]
    return values


def table_values(rows: list[Row], breakdown: dict[str, float], sim_time: float) -> dict:
    """The numbers the page's prose takes from the table and the outputs' breakdown."""
    r = {row.key: row for row in rows}
    integrator, dt = DEFAULT
    evaluations = EVALUATIONS[integrator]
    floor, empty, plant, closed = r["floor"], r["empty_cb"], r["plant"], r["closed"]
    restarts = round(sim_time / NOISE_TS)
    per_call = 1e6 / floor.steps / evaluations  # s per run -> us per callback call
    return {
        "default": setting(*DEFAULT),
        "sim_time_s": sim_time,
        "steps": floor.steps,
        "step_hz": 1 / dt,
        "log_hz": 1 / DEFAULT_SIM["log_interval"],
        "log_every": round(DEFAULT_SIM["log_interval"] / dt),
        "floor_us": floor.us_per_step(floor.wall),
        "empty_cb_x": empty.ratio,
        "callback_us": diff_s(empty, floor) * per_call,
        "body_us": diff_s(plant, empty) * per_call,
        "budget_us": -diff_s(empty, floor, scale=PLANT_TARGET) * per_call,
        # the Python engine's loop on top of its plant (the section on the Python engine)
        "loop_us": diff_s(r["closed_python"], r["plant_d"]) / floor.steps * 1e6,
        "closed_us": r["closed_python"].us_per_step(r["closed_python"].wall),
        "closed_rtf": sim_time / closed.wall,
        "full_rtf": sim_time / r["full"].wall,
        "shell_s": r["shell"].wall,
        "shell_rtf": sim_time / r["shell"].wall,
        "shell_extra_s": diff_s(r["shell"], r["full"], r["startup"]),
        "outputs_s": diff_s(r["full"], closed),
        "figures_s": breakdown["figures"],
        "noise_restarts": restarts,
        "reference_ms_per_restart": r["reference"].wall / restarts * 1e3,
        "ref_over_closed_quiet": per_rep_ratio(r["reference_quiet"], r["closed_quiet_python"]),
        "evaluations_per_pvs_step": evaluations * PVS_DT / dt,
    }


# --- auv-mj run case1 from a shell, this tree against others ------------------------------------


def _tree_env(tree: Path | None) -> tuple[dict[str, str] | None, str]:
    """The environment that makes ``auv-mj`` import ``tree``'s auv_mj (None: this tree's), and
    the auv_mj it then imports (checked in a subprocess)."""
    env = None
    if tree is not None:
        env = {**os.environ, "PYTHONPATH": str(tree.resolve())}
    with tempfile.TemporaryDirectory(prefix="auv_mj_bench_") as tmp:
        where = subprocess.run(
            [sys.executable, "-c", "import auv_mj; print(auv_mj.__file__)"],
            cwd=tmp,
            env=env,
            capture_output=True,
            text=True,
            check=True,
        ).stdout.strip()
    if tree is not None and not Path(where).resolve().is_relative_to(tree.resolve()):
        raise RuntimeError(f"PYTHONPATH={tree} still imports auv_mj from {where}")
    return env, where


def compare_shell(reps: int, args: Sequence[str], against: Sequence[Path]) -> int:
    """Time ``auv-mj run case1 --out DIR --quiet [args]`` in a subprocess ``reps`` times for
    this tree and for each tree of ``against`` (alternated, after one warm-up run each) and
    print the median and min-max of each; returns 0."""
    trees = [(None, *_tree_env(None))] + [(t, *_tree_env(t)) for t in against]
    load0 = " / ".join(f"{x:.2f}" for x in os.getloadavg())
    cmd = " ".join(["auv-mj run case1 --out DIR --quiet", *args])
    print(f"{cmd}: {reps} repetitions per tree, load average {load0} at the start")
    for _, env, _ in trees:
        time_shell_run(["--set", "t_end=1.0"], env)
    walls: list[list[float]] = [[] for _ in trees]
    for rep in range(reps):
        for i, (_, env, _) in enumerate(trees):
            settle()
            walls[i].append(time_shell_run(args, env))
        print(f"  rep {rep + 1}/{reps}: " + ", ".join(f"{w[-1]:.2f} s" for w in walls))
    base = statistics.median(walls[0])
    for (_, _, where), w in zip(trees, walls, strict=True):
        med = statistics.median(w)
        print(
            f"{Path(where).parent.parent}: median {med:.2f} s (min-max {min(w):.2f}-{max(w):.2f})"
            + ("" if w is walls[0] else f", {med / base:.2f}x this tree's")
        )
    print("load average at the end: " + " / ".join(f"{x:.2f}" for x in os.getloadavg()))
    return 0


# --- the 6-DOF vehicle ----------------------------------------------------------------------------

SIX_DOF_VEHICLE = "remus100_6dof"
SIX_DOF_SCENARIO = "case1_6dof"  # its [simulation]: RK4 at 10 ms
SIX_DOF_SECONDS = 60.0  # simulated per 6-DOF row (the python engine's plant, the closed loop)
SIX_DOF_LONGER = 10  # the rows without Python hydrodynamics simulate this many times longer
SIX_DOF_SETTINGS = (("rk4", 0.01), DEFAULT)  # the 6-DOF scenarios' step, and the default
SIX_DOF_CLOSED_TARGET = 500.0  # real-time factor of the 6-DOF closed loop, native engine
SIX_DOF_PLANT_ROWS = {
    "floor": "floor: bare `mj_step`, same model, no callback",
    "floor_nstep": "floor, MuJoCo's own loop (`nstep`)",
    "python": "plant, python engine (hydro6 callback)",
    "native": "plant, native engine (compiled callback)",
    "native_nstep": "plant, native engine, MuJoCo's own loop (`nstep`)",
}
SIX_DOF_CLOSED_ROWS = {
    "closed": f"closed loop `{SIX_DOF_SCENARIO}`, native engine (compiled loop)",
    "closed_python_loop": f"closed loop `{SIX_DOF_SCENARIO}`, Python loop, compiled hydrodynamics",
    "closed_python": f"closed loop `{SIX_DOF_SCENARIO}`, python engine",
}
SIX_DOF_CLOSED_ENGINES = {  # (loop, hydrodynamics) each row must run on
    "closed": ("native", "native"),
    "closed_python_loop": ("python", "native"),
    "closed_python": ("python", "python"),
}
SIX_DOF_CLOSED_LONGER = {"closed": SIX_DOF_LONGER}  # the compiled loop simulates longer


def time_six_dof_plant(kind: str, integrator: str, dt: float, n: int) -> float:
    """The 6-DOF vehicle open loop for ``n`` steps (wall s): cruising at 10 m depth, constant
    rpm and fin commands, still water, no disturbance. ``kind``: a key of
    :data:`SIX_DOF_PLANT_ROWS` (the floors step the same model with no callback)."""
    engine = "native" if kind.startswith("native") else "python"
    plant = Plant.load(vehicle=SIX_DOF_VEHICLE, timestep=dt, integrator=integrator, engine=engine)
    plant.reset6(position=(0.0, 0.0, 10.0), velocity=(1.5, 0.0, 0.0, 0.0, 0.0, 0.0))
    plant.set_input(1200.0, 0.05, -0.02)
    model, data, step = plant.model, plant.data, mujoco.mj_step
    if kind.startswith("floor"):
        if callbacks.installed() or mujoco.get_mjcb_control() is not None:
            raise RuntimeError("a control callback is installed: the floor would not be bare")
        if kind == "floor":
            return _bare_loop(model, data, n)
        t0 = time.perf_counter()
        step(model, data, nstep=n)
        return time.perf_counter() - t0
    if plant.hydro_engine != engine:
        raise RuntimeError(f"the 6-DOF plant steps on {plant.hydro_engine}, not {engine}")
    with plant:
        if kind.endswith("nstep"):
            t0 = time.perf_counter()
            step(model, data, nstep=n)
            return time.perf_counter() - t0
        return _bare_loop(model, data, n)


def six_dof_scenario(seconds: float = SIX_DOF_SECONDS) -> Scenario:
    return resolve(load_table(SIX_DOF_SCENARIO)[0], [("t_end", seconds)])


def time_six_dof_closed(sc: Scenario, kind: str) -> tuple[float, str]:
    """``simulation.run`` of the 6-DOF scenario: (the loop's wall s as the run measures it,
    "<loop> loop, <hydrodynamics> hydrodynamics", checked against
    :data:`SIX_DOF_CLOSED_ENGINES`). ``kind``: a key of :data:`SIX_DOF_CLOSED_ROWS`;
    ``closed_python_loop`` flies a view whose ``state`` property is its own (the same code),
    which the compiled loop does not take over, so the Python loop steps the compiled
    hydrodynamics."""
    from auv_mj.horizontal6 import HorizontalView
    from auv_mj.simulation import hydro_engine

    plant = None
    if kind == "closed_python":
        sc = with_engine(sc, "python")
    elif kind == "closed_python_loop":

        class PythonLoop(HorizontalView):
            state = property(HorizontalView.state.fget)

        six = Plant.load(sc.vehicle, vehicle=sc.vehicle_model, timestep=sc.timestep,
                         integrator=sc.integrator, engine=hydro_engine(sc))  # fmt: skip
        plant = PythonLoop(six, *sc.six_dof, sc.timestep)
    result = run(sc, plant=plant)
    if result.status != "ok":
        raise RuntimeError(f"6-DOF closed loop: {result.status} {result.message}")
    if result.engine != SIX_DOF_CLOSED_ENGINES[kind]:
        raise RuntimeError(f"6-DOF closed loop {kind} ran on {result.engine}")
    loop, hydrodynamics = result.engine
    return result.wall_time, f"{loop} loop, {hydrodynamics} hydrodynamics"


@dataclass
class SixDofRow:
    key: str
    label: str
    integrator: str
    dt: float
    steps: int
    walls: list[float] = field(default_factory=list)
    engine: str = ""  # the closed loop's engines, as the run reported them

    @property
    def setting(self) -> str:
        return setting(self.integrator, self.dt)

    @property
    def wall(self) -> float:
        return statistics.median(self.walls)

    @property
    def us_per_step(self) -> float:
        return self.wall / self.steps * 1e6

    @property
    def rtf(self) -> float:
        """Real-time factor: simulated s per wall s."""
        return self.steps * self.dt / self.wall


def measure_six_dof(reps: int = 3, seconds: float = SIX_DOF_SECONDS) -> list[SixDofRow]:
    """The 6-DOF rows: the open-loop plant on both engines against bare ``mj_step`` of the
    same model at each of :data:`SIX_DOF_SETTINGS` (``seconds`` simulated on the python
    engine, :data:`SIX_DOF_LONGER` times that on the others, so that no row is timed over a
    few ms only), and the 6-DOF closed loop (its own step, ``seconds``; the compiled loop
    :data:`SIX_DOF_CLOSED_LONGER` times that), ``reps`` interleaved repetitions in a fresh
    shuffled order each, medians reported."""
    rows: list[tuple[SixDofRow, Callable[[], float]]] = []
    for integrator, dt in SIX_DOF_SETTINGS:
        for key, label in SIX_DOF_PLANT_ROWS.items():
            n = round(seconds / dt) * (1 if key == "python" else SIX_DOF_LONGER)
            row = SixDofRow(key, label, integrator, dt, n)
            rows.append(
                (row, lambda k=key, i=integrator, dt=dt, n=n: time_six_dof_plant(k, i, dt, n))
            )
    for key, label in SIX_DOF_CLOSED_ROWS.items():
        sc = six_dof_scenario(seconds * SIX_DOF_CLOSED_LONGER.get(key, 1))
        n = round(sc.t_end / sc.timestep)
        row = SixDofRow(key, label, sc.integrator, sc.timestep, n)

        def closed(row=row, sc=sc, kind=key) -> float:
            wall, row.engine = time_six_dof_closed(sc, kind)
            return wall

        rows.append((row, closed))
    for _, measure in rows:  # warm-up: compiled code's cache, lazily imported modules
        settle()
        measure()
    order = random.Random(6)
    for _ in range(reps):
        shuffled = rows[:]
        order.shuffle(shuffled)
        for row, measure in shuffled:
            settle()
            row.walls.append(measure())
    return [row for row, _ in rows]


def six_dof_values(rows: list[SixDofRow]) -> dict:
    """The 6-DOF numbers: per step (us) and real-time factor of the RK4 10 ms plant on both
    engines and its floor, of the closed loop on the compiled loop, on the Python loop and on
    the python engine, and what the loops cost per step beyond the compiled plant (the
    median of the per-repetition differences)."""
    first = SIX_DOF_SETTINGS[0]
    r = {row.key: row for row in rows if (row.integrator, row.dt) == first or row.key in
         SIX_DOF_CLOSED_ROWS}  # fmt: skip
    closed, closed_python = r["closed"].us_per_step, r["closed_python"].us_per_step
    return {
        "six_floor_us": r["floor"].us_per_step,
        "six_floor_nstep_us": r["floor_nstep"].us_per_step,
        "six_python_us": r["python"].us_per_step,
        "six_native_us": r["native"].us_per_step,
        "six_native_nstep_us": r["native_nstep"].us_per_step,
        "six_native_rtf": r["native_nstep"].rtf,
        "six_python_rtf": r["python"].rtf,
        "six_native_x": r["native_nstep"].us_per_step / r["floor_nstep"].us_per_step,
        "six_python_over_native": r["python"].us_per_step / r["native"].us_per_step,
        "six_closed_us": closed,
        "six_closed_rtf": r["closed"].rtf,
        "six_closed_x": closed / r["floor_nstep"].us_per_step,
        "six_closed_python_loop_us": r["closed_python_loop"].us_per_step,
        "six_closed_python_loop_rtf": r["closed_python_loop"].rtf,
        "six_closed_python_us": closed_python,
        "six_closed_python_rtf": r["closed_python"].rtf,
        "six_closed_python_over_native": closed_python / closed,
        "six_loop_us": _per_rep_diff_us(r["closed"], r["native_nstep"]),
        "six_python_loop_us": _per_rep_diff_us(r["closed_python_loop"], r["native"]),
    }


def _per_rep_diff_us(a: SixDofRow, b: SixDofRow) -> float:
    """The median over repetitions of a's us/step minus b's in the same repetition."""
    return statistics.median(
        (wa / a.steps - wb / b.steps) * 1e6 for wa, wb in zip(a.walls, b.walls, strict=True)
    )
