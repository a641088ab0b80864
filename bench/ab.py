"""Per-step cost of the hot path, for before/after comparisons of a change (not a test).

    python bench/ab.py [REPS]                          # this tree
    PYTHONPATH=/path/to/other/checkout python bench/ab.py [REPS]   # another tree

Times 10,000 RK4 steps of 10 ms (the MJCF's own setting, ``Plant.load()``) of: bare ``mj_step``
(floor), the plant with its hydrodynamics callback, the plant with the eq. (40) disturbance,
and the closed loop (``simulation.run``, no sink) pinned to the same RK4 at 10 ms, so every row
is per the same step (the closed-loop default is Euler at 5 ms; the
per-step cost of the default is in ``bench/run.py``). Interleaved for
REPS repetitions (default 9), in process CPU time, which a busy machine disturbs less than wall
time. Prints the median and minimum per step and the ratio to the floor. Uses only the public
API, so it runs unchanged against older trees.
"""

from __future__ import annotations

import statistics
import sys
import time

import mujoco

import auv_mj
from auv_mj.disturbances import Disturbance
from auv_mj.plant import Plant
from auv_mj.scenario import load_table, resolve
from auv_mj.simulation import run

N = 10_000


def floor(sc) -> float:
    p = Plant.load()
    p.reset((0.0, -2.0, 0.0), (0.2, 0.0, 0.0))
    m, d = p.model, p.data
    t0 = time.process_time()
    for _ in range(N):
        mujoco.mj_step(m, d)
    return time.process_time() - t0


def plant(sc, disturbed: bool) -> float:
    p = Plant.load()
    p.reset((0.0, -2.0, 0.3), (0.5, 0.1, 0.05))
    p.set_input(10.0, 0.1)
    if disturbed:
        p.set_disturbance(Disturbance(sc.disturbance, p.params, sc.t_end))
    m, d = p.model, p.data
    with p:
        t0 = time.process_time()
        for _ in range(N):
            mujoco.mj_step(m, d)
        return time.process_time() - t0


def closed(sc) -> float:
    over = [("t_end", N * 0.01), ("simulation.integrator", "rk4"), ("simulation.timestep", 0.01)]
    s = resolve(load_table("case1")[0], over)
    t0 = time.process_time()
    run(s)
    return time.process_time() - t0


def main() -> int:
    reps = int(sys.argv[1]) if len(sys.argv) > 1 else 9
    sc = resolve(load_table("case1")[0])
    rows = {
        "floor": lambda: floor(sc),
        "plant": lambda: plant(sc, False),
        "plant + eq. (40)": lambda: plant(sc, True),
        "closed loop": lambda: closed(sc),
    }
    res: dict[str, list[float]] = {k: [] for k in rows}
    for _ in range(reps):
        for k, f in rows.items():
            res[k].append(f() / N * 1e6)
    print(f"tree: {auv_mj.__file__}")
    base = statistics.median(res["floor"])
    for k, v in res.items():
        med = statistics.median(v)
        print(f"{k:18s} median {med:6.2f} us/step  min {min(v):6.2f}  x floor {med / base:.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
