"""What one source per equation costs and buys: the compiled loop's speed for the
components it compiles as written, as ratios measured in one run.

    python bench/one_source.py [--reps N] [--quick]

Rows, each the best of N repetitions, interleaved (this machine is shared: read the ratios,
which come from the same moments, rather than the absolute times):

- ``floor``: bare ``mj_step`` in MuJoCo's own loop (``nstep``), Case 1's model and step;
- ``case1``: Case 1's closed loop (CT), no sinks, compiled (``RunResult.wall_time``);
- ``case1_sinks``: the same with every sink ``auv-mj run`` streams to (``runner.simulate_into``:
  the CSV, the recording, the metrics and the figures' series; what ``metrics.json``'s
  ``wall_time`` measures; the figures are drawn after it, here);
- ``los_pid``: ``examples/los_pid.toml`` (a user's controller, outside the package), no sinks;
- ``current``: ``case1_current`` (an ocean current, compiled as every kind is), no sinks;
- ``floor6``, ``six``: bare ``mj_step`` RK4 at 10 ms on ``remus100_6dof`` and the compiled
  closed loop ``case1_6dof`` (60 s);
- compile costs, each a fresh interpreter running 1 s: Case 1 on an empty numba cache (a
  fresh installation: the callback and CT's driver compile), then ``los_pid`` (a new
  controller: its driver compiles), then both again from the cache, so the difference is
  what a user's cached controller adds to a process.

No test reads these numbers.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import mujoco

from auv_mj import runner, scenario, simulation
from auv_mj.plant import Plant

ROOT = Path(__file__).resolve().parents[1]
LOS_PID = ROOT / "examples" / "los_pid.toml"


def floor(sc, n: int) -> float:
    plant = Plant.load(sc.vehicle, vehicle=sc.vehicle_model, timestep=sc.timestep,
                       integrator=sc.integrator)  # fmt: skip
    if sc.six_dof is not None:
        plant.reset6((0.0, 0.0, 10.0), (0.0, 0.0, 0.0), (1.0, 0.0, 0.0, 0.0, 0.0, 0.0))
    t0 = time.perf_counter()
    mujoco.mj_step(plant.model, plant.data, nstep=n)
    return (time.perf_counter() - t0) / n


def closed(sc, sinks: bool = False) -> float:
    """Seconds per step of ``sc``'s closed loop (its own wall_time)."""
    if sinks:  # what `auv-mj run` writes, its figures drawn here (not in wall_time)
        with tempfile.TemporaryDirectory(prefix="auv_mj_bench_") as tmp:
            values = runner.simulate_into(sc, Path(tmp), record=True, quiet=True, alongside=False)
        if values["status"] != "ok":
            raise RuntimeError(f"{sc.name}: {values['status']} {values['message']}")
        return values["wall_time"] / values["steps"]
    result = simulation.run(sc, keep_columns=False)
    if result.status != "ok":
        raise RuntimeError(f"{sc.name}: {result.status} {result.message}")
    return result.wall_time / result.steps


def fresh(path: str, cache: str) -> float:
    """A fresh interpreter running 1 s of the scenario ``path`` with ``cache`` as numba's
    cache folder (wall s, imports included)."""
    code = (
        "from auv_mj import scenario, simulation;"
        f"r = simulation.run(scenario.load({path!r}, [('t_end', 1.0)]));"
        "assert r.engine[0] == 'native', r.engine_reason"
    )
    env = {**os.environ, "NUMBA_CACHE_DIR": cache}
    t0 = time.perf_counter()
    subprocess.run([sys.executable, "-c", code], env=env, check=True, cwd=cache)
    return time.perf_counter() - t0


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--reps", type=int, default=3)
    ap.add_argument("--quick", action="store_true", help="60 s runs instead of the whole case")
    args = ap.parse_args(argv)
    cut = [("t_end", 60.0)] if args.quick else []
    case1 = scenario.load("case1", cut)
    los = scenario.load(LOS_PID, cut)
    current = scenario.load("case1_current", cut)
    six = scenario.load("case1_6dof", [("t_end", 60.0)])
    n = round(case1.t_end / case1.timestep)
    rows = {
        "floor": lambda: floor(case1, n),
        "case1": lambda: closed(case1),
        "case1_sinks": lambda: closed(case1, sinks=True),
        "los_pid": lambda: closed(los),
        "current": lambda: closed(current),
        "floor6": lambda: floor(six, 6000),
        "six": lambda: closed(six),
    }
    for f in rows.values():  # compile or load everything first
        f()
    best = {name: float("inf") for name in rows}
    for _ in range(args.reps):
        for name, f in rows.items():
            best[name] = min(best[name], f())
    with tempfile.TemporaryDirectory(prefix="auv_mj_cache_") as cache:
        install = fresh("case1", cache)
        first = fresh(str(LOS_PID), cache)
        cached = min(fresh(str(LOS_PID), cache) for _ in range(args.reps))
        cached_ct = min(fresh("case1", cache) for _ in range(args.reps))
    us = {k: v * 1e6 for k, v in best.items()}
    print(f"load average {' / '.join(f'{x:.1f}' for x in os.getloadavg())}")
    print(f"{'row':<10} {'us/step':>9}")
    for name, value in us.items():
        print(f"{name:<10} {value:9.3f}")
    print()
    ratios = (
        ("los_pid / ct (per step, compiled)", us["los_pid"] / us["case1"], 1.5),
        ("case1_current / case1", us["current"] / us["case1"], 1.5),
        ("case1 with sinks / floor", us["case1_sinks"] / us["floor"], 1.5),
        ("case1 without sinks / floor", us["case1"] / us["floor"], 1.3),
        ("case1_6dof / floor RK4", us["six"] / us["floor6"], 1.5),
    )
    for label, value, target in ratios:
        print(f"{label:<40} {value:.2f}  (target <= {target})")
    print(f"first run, empty cache (case1)          {install:.1f} s")
    print(
        f"a new controller's first run (los_pid)  {first:.1f} s, {first - cached:.1f} s of it "
        "compiling (target <= 10)"
    )
    print(f"cached los_pid - cached case1, a process {cached - cached_ct:+.2f} s (target <= 0.5)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
