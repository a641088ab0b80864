"""Where a step of the 6-DOF closed loop goes: the compiled hydrodynamics callback piece by
piece, against bare ``mj_step`` with RK4 (issue 24's speed item; not a test).

    python bench/six_dof_callback.py [--reps N]

CPU time of this thread (``time.thread_time``), not wall time: the machine is shared, and
CPU time is what a step costs whatever else runs. Rows, each the best of N interleaved
repetitions, microseconds per physics step (RK4: four evaluations of the callback):

- ``floor``: bare ``mj_step`` on ``remus100_6dof`` (RK4, 10 ms, no callback), MuJoCo's own
  loop (``nstep``);
- ``plant``: the same with the compiled callback (``auv_mj.native.hydro``), constant inputs;
- ``closed``: ``case1_6dof``'s compiled closed loop (eq. (40) on), 60 s, per step: the run's
  own loop timer (``RunResult.wall_time``, from after the set-up to the end), read as this
  thread's CPU time for the run;
- one line per piece of the callback's general handler, called from compiled code at a
  cruising state (1.5 m/s, turning, pitching) as often as RK4 calls it in a step (4 x):
  MuJoCo's ``mj_jacBody``, ``mj_jacDot``, ``mj_fullM``, ``mj_fwdActuation``, then
  ``added_mass.body_kinematics``, the 6-DOF forces (``native.hydro.six_dof_forces``:
  ``hydro6.body_wrench``, buoyancy, the servo), ``added_mass.general_passive`` (J^T M_A, the
  6 x 6 system, its solve, the wrench back), and the whole handler (``native.hydro.general``).

The pieces are the functions the callback calls, timed alone (warm caches); their sum is
below the whole handler's by what the handler does itself (its views of the context and of
MuJoCo's arrays, F_o, the sums into ``qfrc_passive``: about 1 us a step measured).
docs/6dof.md ("Where a step goes") shows one run.
"""

from __future__ import annotations

import argparse
import time
import types

import mujoco
import numba
import numpy as np

from auv_mj import added_mass, scenario, simulation
from auv_mj.native import hydro as native_hydro
from auv_mj.native import pure
from auv_mj.native.compile import (
    as_pointer,
    mj_fullM,
    mj_fwdActuation,
    mj_jacBody,
    mj_jacDot,
    mj_step,
)
from auv_mj.plant import Plant

SCENARIO = "case1_6dof"
STEPS = 6000  # plant and floor rows: 60 s at 10 ms
CALLS = 20000  # piece rows: RK4 stages timed per piece

for _f in (added_mass.body_kinematics, added_mass.general_passive):
    pure.compilable(_f)


def _plant(engine: str) -> Plant:
    sc = scenario.load(SCENARIO)
    plant = Plant.load(
        sc.vehicle,
        vehicle=sc.vehicle_model,
        timestep=sc.timestep,
        integrator=sc.integrator,
        engine=engine,
    )
    plant.reset6((0.0, 0.0, 10.0), (0.0, 0.0, 0.0), (1.5, 0.05, 0.02, 0.01, 0.02, 0.1))
    plant.set_input(1200.0, 0.05, -0.02)
    return plant


@numba.njit(nogil=True)
def _steps(m, d, n):
    for _ in range(n):
        mj_step(as_pointer(m), as_pointer(d))


def stepped(plant: Plant, n: int = STEPS) -> float:
    """CPU s per step of ``n`` compiled ``mj_step`` calls (the callback installed or not)."""
    plant.reset6((0.0, 0.0, 10.0), (0.0, 0.0, 0.0), (1.5, 0.0, 0.0, 0.0, 0.0, 0.0))
    t0 = time.thread_time()
    _steps(plant.model._address, plant.data._address, n)
    return (time.thread_time() - t0) / n


def closed() -> float:
    """CPU s per step of the compiled closed loop (60 s): ``simulation.run`` times its loop
    with ``time.perf_counter``; for this row its module's clock is this thread's CPU clock."""
    sc = scenario.load(SCENARIO, [("t_end", 60.0)])
    clock = simulation.time
    simulation.time = types.SimpleNamespace(perf_counter=time.thread_time)
    try:
        result = simulation.run(sc, keep_columns=False)
    finally:
        simulation.time = clock
    if result.status != "ok" or result.engine != ("native", "native"):
        raise RuntimeError(f"{sc.name}: {result.status} on {result.engine}")
    return result.wall_time / result.steps


JAC_BODY, JAC_DOT = 0, 1


@numba.njit(nogil=True)
def _jacobian(which, m, d, n, work, point, body):
    """``mj_jacBody`` (``which`` = JAC_BODY) or ``mj_jacDot`` n times, into ``work``."""
    mp, dp = as_pointer(m), as_pointer(d)
    jacp, jacr = as_pointer(work.ctypes.data), as_pointer(work.ctypes.data + 144)
    for _ in range(n):
        if which == JAC_BODY:
            mj_jacBody(mp, dp, jacp, jacr, body)
        else:
            mj_jacDot(mp, dp, jacp, jacr, as_pointer(point.ctypes.data), body)


@numba.njit(nogil=True)
def _full_m(m, d, n, work):
    for _ in range(n):
        mj_fullM(as_pointer(m), as_pointer(d), as_pointer(work.ctypes.data))


@numba.njit(nogil=True)
def _actuation(m, d, n):
    for _ in range(n):
        mj_fwdActuation(as_pointer(m), as_pointer(d))


_AT = tuple(int(x) for x in np.cumsum((0, *added_mass.workspace_sizes(6))))


@numba.njit(nogil=True)
def _workspace(work):
    """An :class:`added_mass.Workspace` for nv = 6, carved out of ``work``."""
    at = _AT
    return added_mass.Workspace(
        work[at[0] : at[1]],
        work[at[1] : at[2]],
        work[at[2] : at[3]],
        work[at[3] : at[4]],
        work[at[4] : at[5]],
        work[at[5] : at[6]],
        work[at[6] : at[7]],
        work[at[7] : at[8]],
        work[at[8] : at[9]],
        work[at[9] : at[10]],
    )


@numba.njit(nogil=True)
def _kinematics(n, rot, jacp, jacr, jacp_dot, jacr_dot, qvel, work):
    ws = _workspace(work)
    for _ in range(n):
        added_mass.body_kinematics(6, rot, jacp, jacr, jacp_dot, jacr_dot, qvel, ws)


@numba.njit(nogil=True)
def _passive(n, rot, jacp, jacr, jacp_dot, jacr_dot, qvel, wrench, mass, forces, added, work):
    ws = _workspace(work)
    added_mass.body_kinematics(6, rot, jacp, jacr, jacp_dot, jacr_dot, qvel, ws)
    for _ in range(n):
        added_mass.general_passive(6, wrench, mass, forces, added, ws)


@numba.njit(nogil=True)
def _forces(n, ctx, rot, nu, out):
    for _ in range(n):
        native_hydro.six_dof_forces(ctx, rot, (nu[0], nu[1], nu[2], nu[3], nu[4], nu[5]), out)


@numba.njit(nogil=True)
def _general(m, d, n, ctx):
    for _ in range(n):
        native_hydro.general(as_pointer(m), as_pointer(d), ctx)


def pieces(plant: Plant) -> dict[str, object]:
    """Each piece's row: a function of no arguments running it :data:`CALLS` times."""
    m, d = plant.model, plant.data
    with plant:
        mujoco.mj_step(m, d, nstep=50)
    mujoco.mj_forward(m, d)
    mp, dp, body = m._address, d._address, plant.hydro.body
    ctx = plant.hydro.native.array
    jacs = [np.zeros((3, 6)) for _ in range(4)]
    mujoco.mj_jacBody(m, d, jacs[0], jacs[1], body)
    mujoco.mj_jacDot(m, d, jacs[2], jacs[3], d.xpos[body], body)
    jacp, jacr, jacp_dot, jacr_dot = (j.ravel().copy() for j in jacs)
    mass = np.zeros((6, 6))
    mujoco.mj_fullM(m, d, mass)
    mass = mass.ravel().copy()
    rot, qvel, point = d.xmat[body].copy(), d.qvel.copy(), d.xpos[body].copy()
    added = np.asarray(plant.hydrodynamics.added_mass, dtype=float).ravel().copy()
    forces = (d.qfrc_passive + d.qfrc_actuator - d.qfrc_bias).copy()
    wrench, nu = np.zeros(6), np.array([1.5, 0.05, 0.02, 0.01, 0.02, 0.1])
    _forces(1, ctx, rot.reshape(3, 3), nu, wrench)
    work, scratch = np.zeros(150), np.zeros(36)
    n = CALLS
    return {
        "mj_jacBody": lambda: _jacobian(JAC_BODY, mp, dp, n, scratch, point, body),
        "mj_jacDot": lambda: _jacobian(JAC_DOT, mp, dp, n, scratch, point, body),
        "mj_fullM": lambda: _full_m(mp, dp, n, scratch),
        "mj_fwdActuation": lambda: _actuation(mp, dp, n),
        "body_kinematics": lambda: _kinematics(n, rot, jacp, jacr, jacp_dot, jacr_dot, qvel, work),
        "six_dof_forces": lambda: _forces(n, ctx, rot.reshape(3, 3), nu, wrench.copy()),
        "general_passive": lambda: _passive(
            n, rot, jacp, jacr, jacp_dot, jacr_dot, qvel, wrench, mass, forces, added, work
        ),
        "general (all)": lambda: _general(mp, dp, n, ctx),
    }


def timed(f) -> float:
    t0 = time.thread_time()
    f()
    return time.thread_time() - t0


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--reps", type=int, default=5)
    args = ap.parse_args(argv)
    bare, native = _plant("python"), _plant("native")

    def plant_row() -> float:
        with native:
            return stepped(native)

    rows = {"floor": lambda: stepped(bare), "plant": plant_row, "closed": closed}
    calls = pieces(native)
    for f in (*rows.values(), *calls.values()):  # compile, load, warm up
        f()
    best = dict.fromkeys((*rows, *calls), float("inf"))
    for _ in range(args.reps):
        for name, f in rows.items():
            best[name] = min(best[name], f())
        for name, f in calls.items():
            best[name] = min(best[name], timed(f) / CALLS * 4)  # RK4: 4 calls a step
    floor = best["floor"]
    print(f"{'row':<18} {'us/step':>8} {'x floor':>8}")
    for name, value in best.items():
        if name == "mj_jacBody":
            print("callback pieces (4 calls a step):")
        print(f"{name:<18} {value * 1e6:8.3f} {value / floor:8.3f}")
    print(f"\ncallback (plant - floor)   {(best['plant'] - floor) * 1e6:.3f} us/step")
    print(f"loop (closed - plant)      {(best['closed'] - best['plant']) * 1e6:.3f} us/step")
    print(f"closed / floor             {best['closed'] / floor:.3f}  (target <= 1.5)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
