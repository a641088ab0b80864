"""Gymnasium env speed against the bare closed loop, measured in one script run (not a test).

    python bench/env_speed.py [--t-end 60] [--repeat 3] [--envs 2]

Measures, each ``--repeat`` times (the best is reported: the least disturbed by other users
of a shared machine), on Case 1 for ``--t-end`` simulated seconds:

- the closed loop itself, :func:`auv_mj.simulation.run` (the CT controller, logging every
  10th step into the metrics), on the native engine (compiled loop and hydrodynamics: its
  cost per physics step is the reference) and on the python engine;
- the env (compiled hydrodynamics where the scenario's engine is native, the default; its
  loop is Python), single-threaded: a constant action (the env's own cost), the registered CT
  controller as the policy (:class:`auv_mj.envs.ControllerPolicy`: the same work as the
  closed loop, through the Gymnasium API), and ``action_repeat=20`` (0.1 s control period);
- ``gymnasium.vector`` Sync and Async vector envs of ``--envs`` copies, constant actions,
  with ``action_repeat`` 1 and 20.

Prints one table: env steps per second, physics steps per second, microseconds per physics
step and the ratio to the closed loop's per-step cost (the issue's target: within 2x).
The load average is printed beside, so a slow row can be told from a starved one.
"""

from __future__ import annotations

import argparse
import os
import time

import gymnasium as gym
import numpy as np

import auv_mj.envs as envs
from auv_mj.envs import ControllerPolicy, TrackingEnv
from auv_mj.scenario import load
from auv_mj.simulation import run


def closed_loop(t_end: float, engine: str = "native") -> tuple[float, int, int]:
    """(wall s, controller steps, physics steps) of simulation.run on Case 1 with
    ``simulation.engine`` = ``engine``: one controller step per physics step."""
    result = run(load("case1", [("t_end", t_end), ("simulation.engine", engine)]))
    return result.wall_time, result.steps, result.steps


def single(t_end: float, repeat: int = 1, policy: bool = False) -> tuple[float, int, int]:
    """(wall s, env steps, physics steps) of one episode of the env, single-threaded."""
    env = TrackingEnv("case1", t_end=t_end, noise_seed="scenario", action_repeat=repeat)
    ct = ControllerPolicy(env) if policy else None
    obs, info = env.reset(seed=0)
    action = np.zeros(2, dtype=np.float32)
    steps = 0
    t0 = time.perf_counter()
    while True:
        if ct is not None:
            action = ct(obs, info)
        obs, _, terminated, truncated, info = env.step(action)
        steps += 1
        if terminated or truncated:
            break
    wall = time.perf_counter() - t0
    return wall, steps, env.k


def vector(mode: str, n: int, t_end: float, repeat: int = 1) -> tuple[float, int, int]:
    """(wall s, env steps over all copies, physics steps) of ``n`` copies stepped together
    for one episode's worth of steps (constant action; Case 1 tracks loosely without
    control, it does not diverge in t_end = 60 s)."""
    cls = gym.vector.SyncVectorEnv if mode == "sync" else gym.vector.AsyncVectorEnv
    kwargs = {"t_end": t_end, "action_repeat": repeat, "noise_seed": "scenario"}
    venv = cls([lambda: gym.make(envs.TRACKING_ID, **kwargs)] * n)
    try:
        venv.reset(seed=0)
        per_env = round(t_end / (0.005 * repeat))
        actions = np.zeros((n, 2), dtype=np.float32)
        t0 = time.perf_counter()
        for _ in range(per_env):
            venv.step(actions)
        wall = time.perf_counter() - t0
    finally:
        venv.close()
    return wall, n * per_env, n * per_env * repeat


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--t-end", type=float, default=60.0, help="simulated s per measurement")
    ap.add_argument("--repeat", type=int, default=3, help="repetitions (best is reported)")
    ap.add_argument("--envs", type=int, default=2, help="copies in the vector envs")
    args = ap.parse_args(argv)
    t, n = args.t_end, args.envs

    cases = [
        ("closed loop: simulation.run, native engine", lambda: closed_loop(t)),
        ("closed loop: simulation.run, python engine", lambda: closed_loop(t, "python")),
        ("env, constant action", lambda: single(t)),
        ("env + CT as policy", lambda: single(t, policy=True)),
        ("env, action_repeat=20", lambda: single(t, repeat=20)),
        (f"SyncVectorEnv x{n}", lambda: vector("sync", n, t)),
        (f"AsyncVectorEnv x{n}", lambda: vector("async", n, t)),
        (f"SyncVectorEnv x{n}, action_repeat=20", lambda: vector("sync", n, t, 20)),
        (f"AsyncVectorEnv x{n}, action_repeat=20", lambda: vector("async", n, t, 20)),
    ]  # fmt: skip
    best: dict[str, tuple[float, int, int]] = {}
    for _ in range(args.repeat):
        for name, measure in cases:  # interleaved: a disturbance hits every row alike
            wall, env_steps, physics = measure()
            if name not in best or wall / physics < best[name][0] / best[name][2]:
                best[name] = (wall, env_steps, physics)
    base_wall, _, base_steps = best[cases[0][0]]
    base = base_wall / base_steps
    print(f"Case 1, {t:g} s simulated per row, best of {args.repeat}; "
          f"load average {os.getloadavg()[0]:.2f} on {os.cpu_count()} CPUs")  # fmt: skip
    header = ("", "(env) steps/s", "physics steps/s", "us/physics step", "x closed loop")
    print(f"| {header[0]:<44} | " + " | ".join(f"{h:>15}" for h in header[1:]) + " |")
    print(f"| {'-' * 44} | " + " | ".join("-" * 15 for _ in header[1:]) + " |")
    for name, _ in cases:
        wall, env_steps, physics = best[name]
        per = wall / physics
        cells = (
            f"{env_steps / wall:,.0f}",
            f"{physics / wall:,.0f}",
            f"{per * 1e6:.1f}",
            f"{per / base:.2f}",
        )
        print(f"| {name:<44} | " + " | ".join(f"{c:>15}" for c in cells) + " |")


if __name__ == "__main__":
    main()
