"""The native engine compiles the Python engine's own functions and agrees with it: no
function of auv_mj/native restates a pure one, the views of the coefficients round-trip
through the callback's context, the compiled callback steps as the Python handler, whole runs
of every built-in scenario agree byte for byte (including how they stop: divergence, MuJoCo's
reset, stop(), a full block), with threads and next to Python-engine simulations in the same
process, and a user's controller runs compiled or says why not.

The engines round identically, the 6-DOF vehicle's included (the same functions, no
fastmath, and the two tracking-error columns filled with CPython's own hypot), so every check
here is exact: a change that breaks the order of an operation fails them.
"""

from __future__ import annotations

import dataclasses
import math
import os
import subprocess
import sys
import threading

import mujoco
import numpy as np
import pytest
from auv_mj.controllers import ct
from helpers import builtin
from hypothesis import given, settings
from hypothesis import strategies as st

from auv_mj import callbacks, currents, native, simulation
from auv_mj.disturbances import Disturbance, DisturbanceParams
from auv_mj.params import REMUS100
from auv_mj.plant import Plant
from auv_mj.scenario import ScenarioError, builtin_names, load
from auv_mj.signals import wrap_angle
from auv_mj.trajectories import TRAJECTORIES, Sinusoid

pytestmark = pytest.mark.skipif(native.problem() is not None, reason=str(native.problem()))

if native.problem() is None:
    import numba

    from auv_mj.native import loop as native_loop
    from auv_mj.native import pure as native_pure

EXAMPLES = 2000
speed = st.floats(-5.0, 5.0, allow_nan=False)
rate = st.floats(-2.0, 2.0, allow_nan=False)
angle = st.floats(-50.0, 50.0, allow_nan=False)
position = st.floats(-500.0, 500.0, allow_nan=False)
time_ = st.floats(0.0, 2000.0, allow_nan=False)
force = st.floats(-1e4, 1e4, allow_nan=False)
gain = st.floats(0.01, 100.0, allow_nan=False)
meas_ = st.tuples(position, position, angle, speed, speed, rate)
ref_ = st.tuples(*([position] * 2 + [st.floats(-3.0, 3.0, allow_nan=False)] * 6))
vehicle_ = st.builds(
    lambda k: REMUS100.replace(X_u=-k * 10, Y_v=-k * 40, N_rr=-k * 100),
    st.floats(0.1, 3.0, allow_nan=False),
)


# --- no twins: the compiled code is the pure modules' code ---------------------------------

PURE_MODULES = (
    "auv_mj.hydro", "auv_mj.hydro6", "auv_mj.dynamics", "auv_mj.disturbances",
    "auv_mj.trajectories", "auv_mj.added_mass", "auv_mj.loop_step", "auv_mj.signals",
    "auv_mj.currents", "auv_mj.controllers.ct", "auv_mj.controllers.ct_aw",
    "auv_mj.controllers.smc", "auv_mj.controllers.transform", "auv_mj.controllers.observer",
    "auv_mj.controllers.saturation", "auv_mj.controllers.depth",
)  # fmt: skip


def test_no_function_of_the_native_package_restates_a_pure_one():
    """auv_mj/native/ holds MuJoCo's C interface, the compile machinery and the drivers: no
    function there has the name of an equation of the pure modules (a twin would), and the
    kernels module of hand-written twins is gone."""
    import importlib
    import inspect
    import pkgutil

    from auv_mj import native as package

    pure_names = set()
    for name in PURE_MODULES:
        module = importlib.import_module(name)
        pure_names |= {
            n for n, f in vars(module).items()
            if inspect.isfunction(f) and f.__module__ == name and not n.startswith("__")
        }  # fmt: skip
    modules = [m.name for m in pkgutil.iter_modules(package.__path__)]
    assert "kernels" not in modules
    for name in modules:
        module = importlib.import_module(f"auv_mj.native.{name}")
        own = {
            n for n, f in vars(module).items()
            if (inspect.isfunction(f) or hasattr(f, "py_func"))
            and getattr(f, "__module__", "") == module.__name__
        }  # fmt: skip
        assert not own & pure_names, (name, sorted(own & pure_names))


six_view_ = st.builds(
    lambda k, lin: _six().replace(X_u=-lin, Y_rdot=1.93 * k, N_vdot=1.93 * k, x_b=k / 10),
    st.floats(0.0, 2.0), st.floats(0.0, 3.0),
)  # fmt: skip


@settings(max_examples=200, deadline=None)
@given(vehicle_, st.integers(0, 10**6), st.booleans(), six_view_)
def test_views_round_trip_through_the_context(p, seed, noise, six):
    """The coefficients reach the compiled handlers as views flattened into the context and
    read back by load_view: every field arrives with its value and its type."""
    from auv_mj.native import hydro as native_hydro
    from auv_mj.native.compile import load_view
    from auv_mj.native.views import flatten, view

    read = _view_reader()
    dist = DisturbanceParams(seed=seed, noise=noise, constant=(1, -2.5, 3))
    for params, ty in (
        (p, native_hydro.VEHICLE), (dist, native_hydro.DISTURBANCE), (six, native_hydro.SIX),
    ):  # fmt: skip
        v = view(params)
        got = read[ty](np.array([7.0, *flatten(v)]))
        assert got == v and type(got) is type(v)
        assert [type(x) for x in got] == [type(x) for x in v]
    del load_view


_READERS: dict = {}


def _view_reader():
    if not _READERS:
        from auv_mj.native import hydro as native_hydro
        from auv_mj.native.compile import load_view

        for ty in (native_hydro.VEHICLE, native_hydro.DISTURBANCE, native_hydro.SIX):
            _READERS[ty] = numba.njit(lambda a, ty=ty: load_view(a, 1, ty))
    return _READERS


# --- the compiled callback against the Python handler ------------------------------------------


_PLANTS: dict = {}


def _plant(integrator: str, engine: str) -> Plant:
    """One plant per (integrator, engine), reset by each example (loading costs ~10 ms)."""
    key = (integrator, engine)
    if key not in _PLANTS:
        _PLANTS[key] = Plant.load(integrator=integrator, engine=engine, timestep=0.01)
    return _PLANTS[key]


@pytest.mark.parametrize("integrator", ["euler", "rk4"])
@settings(max_examples=EXAMPLES // 2, deadline=None)
@given(
    pose=st.tuples(position, position, angle),
    velocity=st.tuples(speed, speed, rate),
    inputs=st.tuples(force, force),
    current=st.tuples(rate, rate, st.floats(-0.1, 0.1)),
    kind=st.sampled_from(["none", "constant", "eq40"]),
    seed=st.integers(0, 1000),
)
def test_compiled_callback_steps_exactly_as_the_python_handler(
    integrator, pose, velocity, inputs, current, kind, seed
):
    states = []
    for engine in ("python", "native"):
        plant = _plant(integrator, engine)
        dist = Disturbance(DisturbanceParams(seed=seed), plant.params, 10.0)
        plant.set_disturbance({"none": None, "constant": (*inputs, 1.0), "eq40": dist}[kind])
        plant.set_current(current)
        plant.reset(pose, velocity)
        plant.set_input(*inputs)
        with plant:
            for k in range(3):
                dist.hold(0.01 * k + 0.3)
                plant.step(1)
        assert plant.hydro_engine == engine
        states.append((tuple(plant.data.qpos), tuple(plant.data.qvel), tuple(plant.data.qacc)))
    assert states[0] == states[1]


def _free_hull(tmp_path, engine: str) -> Plant:
    from helpers import FREE_HULL

    path = tmp_path / "free.xml"
    path.write_text(FREE_HULL.format(x=0.0, y=-2.0, psi=0.3))
    plant = Plant.load(path=path, engine=engine)
    assert not plant.hydro.planar and plant.hydro_engine == engine
    return plant


def test_the_compiled_general_handler_equals_the_python_one(tmp_path):
    """The general handler (a free-joint hull, any orientation): both engines run the solve
    of auv_mj.added_mass, so they agree bit for bit at random states."""
    plants = {e: _free_hull(tmp_path, e) for e in ("python", "native")}
    rng = np.random.default_rng(5)
    for k in range(400):
        qpos = np.concatenate((rng.normal(size=3) * 10, rng.normal(size=4)))
        qpos[3:] /= np.linalg.norm(qpos[3:])
        qvel = rng.normal(size=6) * (1.0, 0.5, 0.3, 0.2, 0.2, 0.3)
        current = tuple(rng.normal(size=6) * 0.2) if k % 2 else None
        constant = tuple(rng.normal(size=6) * 5) if k % 3 else None
        inputs = rng.normal(size=2) * 20
        applied = rng.normal(size=6)
        out = []
        for engine, plant in plants.items():
            plant.set_current(current)
            plant.set_disturbance(constant)
            plant.data.qpos[:], plant.data.qvel[:] = qpos, qvel
            plant.set_input(*inputs)
            plant.data.qfrc_applied[:] = applied
            mujoco.mj_forward(plant.model, plant.data)
            before = plant.data.qfrc_passive.copy()
            if engine == "python":
                plant.hydro.general(plant.model, plant.data)
            else:
                from auv_mj.native.hydro import CALLBACK

                assert plant.hydro_engine == "native"
                CALLBACK(plant.model._address, plant.data._address)
            out.append(plant.data.qfrc_passive - before)
        np.testing.assert_array_equal(out[1], out[0])


def test_a_free_hull_run_agrees_on_both_engines(tmp_path):
    runs = []
    for engine in ("python", "native"):
        plant = _free_hull(tmp_path, engine)
        plant.set_disturbance((1.0, -2.0, 0.5, 0.1, -0.1, 0.3))
        plant.set_current((0.1, 0.05, 0.0, 0.0, 0.0, 0.0))
        plant.reset(velocity=(1.0, 0.1, 0.05, 0.01, -0.02, 0.05))
        plant.set_input(15.0, 2.0)
        with plant:
            plant.step(2000)  # 20 s of RK4 at 10 ms
        runs.append(np.concatenate((plant.data.qpos, plant.data.qvel)))
    np.testing.assert_array_equal(runs[1], runs[0])


def test_the_compiled_loop_refuses_a_general_plant_its_hydrodynamics_serve(tmp_path):
    plant = _free_hull(tmp_path, "native")
    assert plant.hydro.native_ready  # the compiled general handler serves it...
    controller, trajectory = ct.CT(), TRAJECTORIES["trajectory1"]
    dist = Disturbance(DisturbanceParams(), plant.params, 1.0)
    why = native_loop.missing(controller, trajectory, dist, plant)
    assert why is not None and "planar hull only" in why  # ...but the loop steers x, y, psi


def test_native_and_python_plants_step_side_by_side_in_one_process():
    """Both kinds registered at once: the dispatcher serves the Python handler and calls the
    compiled one through ctypes; each plant still steps as it does alone."""

    def make(engine):
        plant = Plant.load(engine=engine)
        plant.set_disturbance((1.0, 2.0, 0.5))
        plant.reset((0.0, 0.0, 0.3), (1.0, 0.1, 0.02))
        plant.set_input(10.0, 1.0)
        return plant

    alone = []
    for engine in ("python", "native"):
        plant = make(engine)
        plant.step(200)
        alone.append(plant.state)
    a, b = make("python"), make("native")
    with a, b:
        assert mujoco.get_mjcb_control() is callbacks._dispatch
        for _ in range(200):
            a.step(1)
            b.step(1)
    assert (a.state, b.state) == (alone[0], alone[1]) and alone[0] == alone[1]
    assert mujoco.get_mjcb_control() is None


# --- whole runs -------------------------------------------------------------------------------


def _both(name: str, *overrides, **kwargs):
    runs = []
    for engine in ("python", "native"):
        result = simulation.run(builtin(name, ("simulation.engine", engine), *overrides), **kwargs)
        runs.append(result)
    python, compiled = runs
    assert python.engine == ("python", "python")
    return python, compiled


def _assert_same(python, compiled) -> None:
    assert (compiled.status, compiled.message, compiled.steps) == (
        python.status,
        python.message,
        python.steps,
    )
    assert compiled.limit_time == python.limit_time
    assert compiled.total_variation == python.total_variation
    assert python.columns.keys() == compiled.columns.keys()
    for name, values in python.columns.items():
        assert np.array_equal(values, compiled.columns[name]), name


@pytest.mark.parametrize("name", ["case1", "case2"])
def test_a_short_run_is_identical_on_both_engines(name):
    python, compiled = _both(name, ("t_end", 30.0))
    assert compiled.engine == ("native", "native")
    _assert_same(python, compiled)


@pytest.mark.slow
@pytest.mark.parametrize("name", builtin_names())
def test_every_builtin_scenario_is_identical_on_both_engines(name):
    # the 6-DOF ones over their first 150 s: the Python engine steps them at ~0.5 ms a step
    sc = builtin(name)
    python, compiled = _both(name, *([("t_end", 150.0)] if sc.six_dof is not None else []))
    assert simulation.loop_engine(sc) == "native"  # the ocean-current scenarios too
    assert compiled.engine == ("native", "native") and compiled.engine_reason == ""
    _assert_same(python, compiled)


def test_rk4_clamped_and_noise_free_variants_are_identical():
    overrides = [
        ("simulation.integrator", "rk4"),
        ("actuators.clamp", True),
        ("disturbance.noise", False),
        ("t_end", 20.0),
    ]
    for name in ("case1", "case4"):
        _assert_same(*_both(name, *overrides))


def test_ct_aw_on_case3_as_printed_is_identical_on_both_engines():
    python, compiled = _both("case3", ("controller.kind", "ct_aw"), ("t_end", 60.0))
    assert compiled.engine == ("native", "native")
    _assert_same(python, compiled)


def test_a_divergence_stops_both_engines_at_the_same_step_with_the_same_diagnosis():
    python, compiled = _both("case1", ("vehicle.X_u", 500.0), ("t_end", 20.0))
    assert python.status == "diverged" and "state ran away" in python.message
    _assert_same(python, compiled)
    python, compiled = _both("case1", ("controller.K1", 1e6), ("t_end", 5.0))
    assert "command ran away" in python.message
    _assert_same(python, compiled)


def test_mujocos_reset_is_found_by_the_compiled_loop_too():
    # a huge constant disturbance: MuJoCo's Euler step resets the state (a warning, no error)
    python, compiled = _both("case1", ("disturbance.constant", [1e13, 0.0, 0.0]), ("t_end", 2.0))
    assert python.status == "diverged" and "MuJoCo found" in python.message
    assert "(MuJoCo: " in python.message
    _assert_same(python, compiled)


@pytest.mark.parametrize("name, log_interval", [("case1", 0.005), ("case1_6dof", 0.01)])
def test_stop_and_blocks_fall_on_the_same_steps(name, log_interval, monkeypatch):
    # the compiled loop polls less often by default (NATIVE_POLL_STEPS, about the same wall
    # time between polls): at the Python loop's interval both stop on the same step
    monkeypatch.setattr(simulation, "NATIVE_POLL_STEPS", simulation.POLL_STEPS)
    polls = []

    def stop():
        polls.append(1)
        return len(polls) in (37, 74)  # the 37th poll of each engine

    blocks = {e: [] for e in ("python", "native")}
    runs = []
    for engine, sink in blocks.items():
        scenario = builtin(
            name, ("simulation.engine", engine), ("simulation.log_interval", log_interval)
        )
        runs.append(simulation.run(scenario, stop=stop, sink=sink.append, keep_columns=True))
    python, compiled = runs
    assert compiled.engine[0] == "native"
    assert python.status == "interrupted" and python.steps == 36 * simulation.POLL_STEPS
    assert compiled.steps == python.steps
    _assert_same(python, compiled)
    sizes = [[len(b["t"]) for b in blocks[e]] for e in blocks]
    assert sizes[0] == sizes[1] and sizes[0][0] == simulation.BLOCK_ROWS


def test_a_users_controller_runs_compiled_and_writes_the_same_bytes():
    """examples/los_pid.py, a controller outside the package, registered by nothing but its
    import path, takes the compiled loop (its own functions compiled as written) and agrees
    with the Python engine bit for bit."""
    from pathlib import Path

    example = Path(__file__).parents[1] / "examples" / "los_pid.toml"
    runs = [
        simulation.run(load(example, [("simulation.engine", e), ("t_end", 30.0)]))
        for e in ("python", "native")
    ]
    assert runs[1].engine == ("native", "native") and runs[1].engine_reason == ""
    _assert_same(*runs)


class RatioStep(ct.CT):
    """CT whose step calls a float method numba does not have: outside the compiled subset."""

    kind = "ct_ratio"

    def step(self, meas, ref, state, params, dt):
        numerator, denominator = dt.as_integer_ratio()
        return ct.step(meas, ref, state, params, numerator / denominator)


def test_the_compiled_loop_runs_the_components_own_functions(monkeypatch):
    """No twin: the compiled driver of Case 1 calls ct.step, CT.log and Sinusoid.sample
    themselves (the function objects of the pure modules), and a controller whose step is
    outside the compiled subset runs the Python loop with the compiler's reason."""
    from auv_mj.controllers.ct import CT

    sc = builtin("case1", ("t_end", 1.0))
    plant = Plant.load(sc.vehicle, vehicle=sc.vehicle_model, timestep=sc.timestep, engine="native")
    dist = Disturbance(sc.disturbance, plant.params, sc.t_end)
    trajectory = TRAJECTORIES["trajectory1"]
    params = sc.controller_params()
    compiled = native_loop.compiled_run(plant, CT(), params, trajectory, dist, sc, 23)
    step, log, sample = (call.__closure__[0].cell_contents for call in compiled._components)
    assert (step, log, sample) == (ct.step, CT.log, Sinusoid.sample)
    assert step is ct.step and log is CT.log and sample is Sinusoid.sample

    from auv_mj.controllers import registry

    monkeypatch.setattr(registry, "_REGISTRY", dict(registry._REGISTRY))
    registry.register(RatioStep)
    result = simulation.run(builtin("case1", ("controller.kind", "ct_ratio"), ("t_end", 2.0)))
    assert result.engine == ("python", "native") and result.status == "ok"
    reason = result.engine_reason
    assert reason.startswith("not compiled: ") and "as_integer_ratio" in reason
    assert "\n" not in result.engine_reason


@settings(max_examples=EXAMPLES, deadline=None)
@given(st.floats(-1e6, 1e6, allow_nan=False))
def test_math_remainder_compiles_to_cs_exact_remainder(a):
    """wrap_angle (signals) compiled: math.remainder becomes C99's remainder(), the IEEE
    remainder CPython computes, so headings wrap to the same bits on both engines."""
    native_pure.compilable(wrap_angle)
    compiled = _compiled_wrap_angle()
    assert compiled(a) == wrap_angle(a)
    assert compiled(math.pi) == compiled(-math.pi) == math.pi


_WRAP: list = []


def _compiled_wrap_angle():
    if not _WRAP:
        _WRAP.append(numba.njit(lambda a: wrap_angle(a)))
    return _WRAP[0]


def _on_threads(scenarios: dict) -> dict:
    """``simulation.run`` of each scenario, all at once, one thread each."""
    threaded: dict[str, simulation.RunResult] = {}

    def work(name):
        threaded[name] = simulation.run(scenarios[name])

    threads = [threading.Thread(target=work, args=(n,)) for n in scenarios]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    return threaded


def test_runs_on_threads_agree_with_runs_one_after_another():
    names = ["case1", "case2", "case3", "case4"]
    serial = {n: simulation.run(builtin(n, ("t_end", 60.0))) for n in names}
    threaded = _on_threads({n: builtin(n, ("t_end", 60.0)) for n in names})
    for n in names:
        assert threaded[n].engine == ("native", "native")
        _assert_same(serial[n], threaded[n])


def test_engine_is_validated_and_native_can_be_switched_off():
    with pytest.raises(ScenarioError, match=r"'simulation.engine' must be one of \['python', "):
        builtin("case1", ("simulation.engine", "gpu"))
    code = (
        "from auv_mj import simulation, scenario;"
        "r = simulation.run(scenario.load('case1', [('t_end', 1.0)]));"
        "print(r.engine)"
    )
    env = {"AUV_MJ_NATIVE": "0", "PATH": "/usr/bin:/bin"}
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, env=env, check=True
    )
    assert out.stdout.strip() == "('python', 'python')"


@pytest.mark.slow
def test_processes_starting_together_on_an_empty_cache_all_run(tmp_path):
    """A sweep's worker processes on a fresh installation compile at the same moment: numba's
    cache is not safe for concurrent writers (numba #4807), so auv_mj.native serialises the
    compile with a lock file; every process must finish with the same numbers."""
    code = (
        "from auv_mj import scenario, simulation;"
        "r = simulation.run(scenario.load('case2', [('t_end', 2.0)]));"
        "assert r.engine == ('native', 'native'), r.engine;"
        "print(repr(float(r.columns['x'][-1])), r.total_variation)"
    )
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path / "cache")}
    procs = [
        subprocess.Popen(
            [sys.executable, "-c", code], env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
            text=True,
        )
        for _ in range(3)
    ]  # fmt: skip
    outs = [p.communicate(timeout=300) for p in procs]
    assert [p.returncode for p in procs] == [0, 0, 0], [err[-500:] for _, err in outs]
    assert len({out for out, _ in outs}) == 1


# --- the 6-DOF vehicle: auv_mj.hydro6 compiled ----------------------------------------------------


def _six():
    from auv_mj import vehicles

    return vehicles.get("remus100_6dof").hydrodynamics


six_ = st.builds(  # the vehicle's coefficients, and variants that switch on every other term
    lambda k, lin, xb, zb: _six().replace(
        X_u=-lin, Y_v=-2 * lin, Z_w=-2 * lin, K_p=-lin / 10, M_q=-lin, N_r=-lin,
        x_b=xb, y_b=xb / 3, z_b=zb, rudder_lift=_six().rudder_lift * k,
        Y_rdot=1.93 * k, N_vdot=1.93 * k,
    ),
    st.floats(0.5, 2.0), st.sampled_from([0.0, 1.5]), st.sampled_from([0.0, 0.02]),
    st.sampled_from([0.0, -0.01]),
)  # fmt: skip
nu6_ = st.tuples(speed, speed, speed, rate, rate, rate)
fin_ = st.floats(-1.0, 1.0, allow_nan=False)
rpm_ = st.floats(-3000.0, 3000.0, allow_nan=False)


def _six_dof(engine: str) -> Plant:
    plant = Plant.load(vehicle="remus100_6dof", timestep=0.01, integrator="rk4", engine=engine)
    assert plant.hydro_engine == engine
    return plant


def test_the_compiled_6dof_handler_equals_the_python_one():
    """Every evaluation of the 6-DOF vehicle (any attitude, fins, rpm, ideal wrench, current,
    constant disturbance): the acceleration after mj_forward and the fins' servo rates agree
    to 1e-12 relative (the Python solve calls numpy and LAPACK, the compiled one is written
    out), and the servo rates, which involve no solve, exactly."""
    plants = {e: _six_dof(e) for e in ("python", "native")}
    rng = np.random.default_rng(11)
    for k in range(400):
        qpos = np.concatenate((rng.normal(size=3) * 10, rng.normal(size=4)))
        qpos[3:] /= np.linalg.norm(qpos[3:])
        qvel = rng.normal(size=6) * (1.5, 0.3, 0.3, 0.3, 0.2, 0.3)
        fins = rng.uniform(-0.6, 0.6, size=2)  # beyond fin_max too: the actuators clamp
        inputs = (rng.uniform(-2000.0, 2000.0), *rng.uniform(-0.8, 0.8, size=2))
        ideal = tuple(rng.normal(size=6) * 10) if k % 4 else None
        current = tuple(rng.normal(size=6) * 0.2) if k % 2 else None
        constant = tuple(rng.normal(size=6) * 5) if k % 3 else None
        out = []
        for plant in plants.values():
            plant.set_current(current)
            plant.set_disturbance(constant)
            plant.reset6()
            plant.data.qpos[:], plant.data.qvel[:] = qpos, qvel
            plant.data.act[list(plant._fins)] = fins
            plant.set_input(*inputs)
            plant.set_ideal(ideal)
            with plant:
                mujoco.mj_forward(plant.model, plant.data)
            d = plant.data
            out.append((d.qacc.copy(), d.qfrc_passive.copy(), d.ctrl.copy(), d.act_dot.copy()))
        (python, native_) = out
        assert plants["native"].hydro_engine == "native"
        assert np.array_equal(native_[2], python[2]) and np.array_equal(native_[3], python[3])
        for a, b in zip(native_[:2], python[:2], strict=True):
            np.testing.assert_array_equal(a, b)


def _six_dof_run(plant: Plant, seconds: float) -> np.ndarray:
    """A fin and rpm schedule (a new command every second), an ideal wrench for a while, a
    constant disturbance and a current, then a reset6 with the fins off centre."""
    plant.set_disturbance((2.0, -1.0, 0.5, 0.05, -0.1, 0.2))
    plant.set_current((0.1, -0.05, 0.0, 0.0, 0.0, 0.0))
    plant.reset6(velocity=(1.0, 0.0, 0.0, 0.0, 0.0, 0.0))
    rng = np.random.default_rng(3)
    states = []
    with plant:
        for k in range(round(seconds)):
            plant.set_input(rng.uniform(500.0, 1600.0), *rng.uniform(-0.4, 0.4, size=2))
            plant.set_ideal((5.0, 0.0, -2.0, 0.0, 1.0, -1.0) if 10 <= k < 20 else None)
            plant.step(100)
            states.append(np.concatenate((plant.data.qpos, plant.data.qvel, plant.data.act)))
        plant.reset6(position=(1.0, 2.0, 3.0), velocity=(1.2, 0, 0, 0, 0, 0), fins=(0.2, -0.1))
        plant.step(300)  # the fins hold reset6's angles: the compiled context saw the command
        states.append(np.concatenate((plant.data.qpos, plant.data.qvel, plant.data.act)))
    return np.array(states)


def test_a_6dof_run_agrees_on_both_engines():
    runs = [_six_dof_run(_six_dof(e), 60.0) for e in ("python", "native")]
    assert np.abs(runs[0][:, 2]).max() > 1.0  # it dived or climbed: the fins did something
    np.testing.assert_array_equal(runs[0][-1, -2:], (0.2, -0.1))
    np.testing.assert_array_equal(runs[1], runs[0])


class PythonOnlyCurrent(currents.ConstantCurrent):
    """A constant current that holds its own way: no compiled form."""

    def hold(self, t):
        self.held = t


def test_a_6dof_plant_with_what_the_compiled_handler_lacks_steps_in_python():
    plant, reference = _six_dof("native"), _six_dof("python")
    for p in (plant, reference):
        p.set_disturbance(lambda t, nu: (1.0, 0.0, math.sin(t), 0.0, 0.0, 0.0))
        p.reset6(velocity=(1.0, 0.0, 0.0, 0.0, 0.0, 0.0))
        p.set_input(1200.0, 0.1, -0.1)
        p.step(200)
    assert plant.hydro_engine == "python"  # a function of (t, nu): the Python handler steps
    assert np.array_equal(plant.data.qpos, reference.data.qpos)
    plant.set_disturbance(None)
    assert plant.hydro_engine == "native"
    plant.set_current_field(currents.ConstantCurrent(0.2, 0.5))  # a kind with a compiled form
    assert plant.hydro_engine == "native"
    plant.set_current_field(PythonOnlyCurrent(0.2, 0.5))
    assert plant.hydro_engine == "python"
    assert "overrides CurrentField.hold" in plant.hydro.native_why
    plant.set_current_field(None)
    assert plant.hydro_engine == "native"


# --- the 6-DOF closed loop: auv_mj.horizontal6 compiled (loop.six_dof_driver) --------------
#
# The compiled 6-DOF loop flies the same HorizontalView with the same functions as the Python
# loop (the state read of plant.free_body_velocity, the general handler's solve of
# auv_mj.added_mass in plain loops), so whole runs agree byte for byte.


def test_the_compiled_state_read_equals_state6():
    """The 6-DOF driver's state read (loop._state6, compiled) against SixDofPlant.state6 at
    random poses: the Euler angles come from the same mju_quat2Mat and rotation_to_euler and
    agree exactly, the body velocity (R^T qvel against the Python body Jacobian) to
    rounding."""
    plant = _six_dof("python")
    rng = np.random.default_rng(17)
    work = np.zeros(native_loop.WORK_SIZE)
    native_pure.compilable(native_loop._state6)
    state6 = numba.njit(native_loop._state6)
    for k in range(500):
        qpos = np.concatenate((rng.normal(size=3) * 50, rng.normal(size=4)))
        qpos[3:] /= np.linalg.norm(qpos[3:])
        if k % 5 == 0:
            qpos[3:] *= 1.0 + 1e-12  # a quaternion not quite unit, as integration leaves it
        plant.data.qpos[:] = qpos
        plant.data.qvel[:] = rng.normal(size=6) * (2.0, 0.5, 0.5, 0.5, 0.5, 0.5)
        s = plant.state6
        got = state6(plant.data.qpos, plant.data.qvel, work)
        assert got[:6] == (s.x, s.y, s.z, s.phi, s.theta, s.psi)
        assert got[6:] == (s.u, s.v, s.w, s.p, s.q, s.r)


def test_the_compiled_6dof_handler_applies_eq40_as_the_python_one():
    """HorizontalView hands eq. (40) itself to the 6-DOF plant (horizontal6.PlanarDisturbance):
    the compiled general handler evaluates it (f of eq. (3) on the nominal planar model at
    nu's (u, v, r), the latched noise, applied as (d1, d2, 0, 0, 0, d3)) and agrees with the
    Python handler calling the wrapper to 1e-12 relative; a wrapped plain function stays in
    Python, and replacing the disturbance unlatches the noise."""
    from auv_mj.horizontal6 import PlanarDisturbance

    plants = {e: _six_dof(e) for e in ("python", "native")}
    rng = np.random.default_rng(23)
    for k in range(200):
        qpos = np.concatenate((rng.normal(size=3) * 10, rng.normal(size=4)))
        qpos[3:] /= np.linalg.norm(qpos[3:])
        qvel = rng.normal(size=6) * (1.5, 0.3, 0.3, 0.3, 0.2, 0.3)
        inputs = (rng.uniform(-2000.0, 2000.0), *rng.uniform(-0.3, 0.3, size=2))
        t = rng.uniform(0.0, 100.0)
        current = tuple(rng.normal(size=6) * 0.2) if k % 2 else None
        out = []
        for plant in plants.values():
            dist = Disturbance(DisturbanceParams(seed=k % 7), plant.params, 100.0)
            plant.set_current(current)
            plant.set_disturbance(PlanarDisturbance(dist))
            plant.reset6()
            plant.data.qpos[:], plant.data.qvel[:] = qpos, qvel
            plant.set_input(*inputs)
            dist.hold(t)
            plant.data.time = t
            with plant:
                mujoco.mj_forward(plant.model, plant.data)
            out.append((plant.data.qacc.copy(), plant.data.qfrc_passive.copy()))
        assert plants["native"].hydro_engine == "native"
        for a, b in zip(out[1], out[0], strict=True):
            np.testing.assert_array_equal(a, b)
    native_plant = plants["native"]
    dist = Disturbance(DisturbanceParams(), native_plant.params, 10.0)
    native_plant.set_disturbance(PlanarDisturbance(dist))
    assert dist._latch is not None
    native_plant.set_disturbance(PlanarDisturbance(lambda t, nu: (1.0, 0.0, 0.5)))
    assert native_plant.hydro_engine == "python" and dist._latch is None


def _six_dof_views(name: str, *overrides):
    """(scenario, view) per engine, the views built as simulation.run builds them."""
    from auv_mj.horizontal6 import HorizontalView

    out = {}
    for engine in ("python", "native"):
        sc = builtin(name, ("simulation.engine", engine), *overrides)
        engine_ = simulation.hydro_engine(sc)
        plant = Plant.load(sc.vehicle, vehicle=sc.vehicle_model, timestep=sc.timestep,
                           integrator=sc.integrator, engine=engine_)  # fmt: skip
        out[engine] = (sc, HorizontalView(plant, *sc.six_dof, sc.timestep))
    return out


@pytest.mark.parametrize(
    "name, allocation",
    [("case1_6dof", "fins"), ("case2_6dof", "fins"), ("case1_6dof", "direct")],
)
def test_a_6dof_run_on_the_compiled_loop_agrees_with_the_python_loop(name, allocation):
    """60 s of the 6-DOF scenarios on the compiled loop (and the compiled hydrodynamics with
    eq. (40)) against the Python engine: every column, the 12 horizontal6.SIGNALS included,
    within SIX_DOF_RTOL; the view's autopilot, heading and rudder command and the plant's fin
    commands and ideal wrench are left as the Python loop leaves them."""
    views = _six_dof_views(name, ("t_end", 60.0), ("six_dof.allocation", allocation))
    runs = {e: simulation.run(sc, plant=view) for e, (sc, view) in views.items()}
    python, compiled = runs["python"], runs["native"]
    assert python.engine == ("python", "python") and compiled.engine == ("native", "native")
    assert python.status == "ok"
    _assert_same(python, compiled)
    a, b = views["python"][1], views["native"][1]
    left = [
        (v._psi, v.autopilot.integral, v.autopilot.theta_d, v._rudder_cmd,
         *v.plant.hydro.fin_command, *v.plant.hydro.ideal)
        for v in (a, b)
    ]  # fmt: skip
    assert left[1] == left[0]
    assert b.state == a.state


def test_the_6dof_loop_diverges_and_fails_as_the_python_loop_does():
    """A runaway command stops both loops at the same step with the same diagnosis; an input
    the 6-DOF plant refuses (a stern-plane command beyond 1e9 rad from an absurd pitch gain)
    fails both with the plant's ValueError at the same step, what was logged kept."""
    python, compiled = _both("case1_6dof", ("controller.K1", 1e6), ("t_end", 5.0))
    assert python.status == "diverged" and "command ran away" in python.message
    assert compiled.engine == ("native", "native")
    _assert_same(python, compiled)
    errors = []
    for engine in ("python", "native"):
        sc = builtin(
            "case1_6dof", ("simulation.engine", engine), ("six_dof.k_theta", 1e15),
            ("simulation.log_interval", 0.01), ("t_end", 5.0),
        )  # fmt: skip
        with pytest.raises(simulation.SimulationError) as info:
            simulation.run(sc)
        errors.append(info.value)
    a, b = errors
    assert isinstance(a.__cause__, ValueError) and type(b.__cause__) is type(a.__cause__)
    assert a.result.status == b.result.status == "error"
    assert a.result.steps == b.result.steps and a.result.engine != b.result.engine
    head = str(a).split("delta_s = ")[0]
    assert head.startswith("simulation failed at t = ") and str(b).startswith(head)
    stern = [float(str(e).split("delta_s = ")[1]) for e in errors]
    assert stern[1] == stern[0] and abs(stern[0]) >= 1e9
    _assert_same(a.result, b.result)


def test_the_compiled_loop_refuses_what_it_cannot_fly_on_the_6dof_vehicle():
    from auv_mj.horizontal6 import HorizontalView

    class Logged(HorizontalView):
        def log_row(self):
            return super().log_row()

    sc = builtin("case1_6dof", ("t_end", 1.0))
    plant = Plant.load(sc.vehicle, vehicle=sc.vehicle_model, timestep=sc.timestep,
                       integrator=sc.integrator, engine="native")  # fmt: skip
    view = Logged(plant, *sc.six_dof, sc.timestep)
    dist = Disturbance(sc.disturbance, plant.params, sc.t_end)
    view.set_disturbance(dist)
    why = native_loop.missing(sc.controller(), TRAJECTORIES["trajectory1"], dist, view)
    assert why is not None and "overrides HorizontalView.log_row" in why
    result = simulation.run(sc, plant=view)  # the Python loop on the compiled hydrodynamics
    assert result.engine == ("python", "native") and result.status == "ok"


# --- ocean currents on the compiled engine: every kind's own sample_data, compiled ------------


def _grid(tmp_path) -> str:
    path = tmp_path / "grid.csv"
    rows = [
        (x, y, 0.2 + 0.01 * y, 0.05 * math.sin(0.1 * x))
        for y in np.linspace(-30.0, 30.0, 7)
        for x in np.linspace(-20.0, 60.0, 9)
    ]
    path.write_text("x,y,u_c,v_c\n" + "\n".join(",".join(repr(float(q)) for q in r) for r in rows))
    return str(path)


KINDS = {
    "constant": [("current.speed", 0.3), ("current.direction", 2.0)],
    "gauss_markov": [("current.sample_time", 0.3), ("current.sigma_speed", 0.05),
                     ("current.sigma_direction", 0.2), ("current.speed_max", 0.8)],
    "shear": [("current.shear", 0.02), ("current.origin", [1.0, -3.0])],
    "grid": [],
}  # fmt: skip


@pytest.mark.parametrize("vehicle", ["planar", "6dof"])
@pytest.mark.parametrize("kind", sorted(KINDS))
def test_every_current_kind_runs_compiled_and_writes_the_same_bytes(kind, vehicle, tmp_path):
    """Each kind of current, on the planar hull (Euler, and RK4 for the time-varying one) and
    on the 6-DOF vehicle (RK4): the compiled loop and callback, which call the kind's own
    sample_data through its compiled sampler, write every column (the current's included)
    bit for bit as the Python engine, and stop at the same step with the same metrics."""
    overrides = [("current.kind", kind), *KINDS[kind]]
    if kind == "grid":
        overrides.append(("current.file", _grid(tmp_path)))
    name, t_end = ("case1", 30.0) if vehicle == "planar" else ("case1_6dof", 5.0)
    integrators = ["euler", "rk4"] if vehicle == "planar" and kind == "gauss_markov" else [None]
    for integrator in integrators:
        extra = [] if integrator is None else [("simulation.integrator", integrator)]
        python, compiled = _both(name, ("t_end", t_end), *overrides, *extra)
        assert compiled.engine == ("native", "native"), compiled.engine_reason
        assert python.status == "ok" and np.abs(python.columns["v_c"]).max() > 0.05
        _assert_same(python, compiled)


def _handler_states(rng, n):
    """Random (time, state, held step start) for the handlers."""
    for _ in range(n):
        t = float(rng.uniform(0.0, 90.0))
        yield t, rng.normal(size=6) * (20, 20, 3, 1, 0.5, 0.5), math.floor(t / 0.05) * 0.05


@pytest.mark.parametrize("kind", sorted(KINDS))
def test_the_compiled_planar_handler_samples_every_kind_as_the_python_one(kind, tmp_path):
    """The planar handler at random states, times and held steps, eq. (40) on: the compiled
    callback's forces equal the Python handler's bit for bit for every kind."""
    table = {**currents.get(kind).keys, "kind": kind}
    table.update({k.split(".")[1]: v for k, v in KINDS[kind]})
    if kind == "grid":
        table["file"] = _grid(tmp_path)
    rng = np.random.default_rng(17)
    plants = {e: Plant.load(engine=e, input_limits=None) for e in ("python", "native")}
    fields = {e: currents.build(table, 100.0) for e in plants}
    for engine, plant in plants.items():
        plant.set_current_field(fields[engine])
        plant.set_disturbance(Disturbance(DisturbanceParams(seed=3), plant.params, 100.0))
    assert plants["native"].hydro_engine == "native"
    from auv_mj.native.hydro import CALLBACK

    for t, x, held in _handler_states(rng, 200):
        out = []
        for engine, plant in plants.items():
            plant.reset(x[:3], x[3:], time=t)
            fields[engine].hold(held)  # the native field's hold reaches its compiled block
            plant.hydro.disturbance.hold(held)
            plant.set_input(15.0, -2.0)
            mujoco.mj_forward(plant.model, plant.data)
            before = plant.data.qfrc_passive.copy()
            if engine == "python":
                plant.hydro.handler(plant.model, plant.data)
            else:
                CALLBACK(plant.model._address, plant.data._address)
            out.append(plant.data.qfrc_passive - before)
        assert np.abs(out[0]).max() > 0.0
        np.testing.assert_array_equal(out[1], out[0])


@dataclasses.dataclass(frozen=True)
class VortexData:
    """A test kind's numbers: a solid-body rotation of rate w about (x0, y0), growing in t."""

    w: float
    x0: float
    y0: float
    growth: float


def vortex_sample(data, held, t, x, y):
    k = 1.0 + data.growth * t
    dx, dy = x - data.x0, y - data.y0
    w = data.w * k
    return (-w * dy, w * dx, -data.w * data.growth * dy, data.w * data.growth * dx,
            0.0, -w, w, 0.0)  # fmt: skip


def lookup_sample(data, held, t, x, y):
    """Outside the compiled subset: a float method numba does not have."""
    numerator, denominator = data.w.as_integer_ratio()
    return (numerator / denominator, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)


def _register_kinds(monkeypatch):
    class Vortex(currents.CurrentField):
        kind = "test_vortex"
        spatial, steady = True, False
        sample_data = staticmethod(vortex_sample)

        def __init__(self, table):
            self.data = VortexData(float(table["w"]), 40.0, 5.0, float(table["growth"]))

    class Opaque(currents.CurrentField):  # a user's kind with no compiled form
        kind = "test_opaque"

        def __init__(self, table):
            self.speed = float(table["speed"])

        def sample(self, t, x, y):
            return (self.speed, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)

    class Lookup(Vortex):  # a sample_data outside the compiled subset
        sample_data = staticmethod(lookup_sample)

    monkeypatch.setattr(currents, "KINDS", dict(currents.KINDS))
    currents.register_current(currents.CurrentKind(
        "test_lookup", {"w": 0.1, "growth": 0.0}, "test", lambda t, b: t,
        lambda t, t_end: Lookup(t),
    ))  # fmt: skip
    currents.register_current(currents.CurrentKind(
        "test_vortex", {"w": 0.004, "growth": 0.01}, "test", lambda t, b: t,
        lambda t, t_end: Vortex(t),
    ))  # fmt: skip
    currents.register_current(currents.CurrentKind(
        "test_opaque", {"speed": 0.1}, "test", lambda t, b: t,
        lambda t, t_end: Opaque(t),
    ))  # fmt: skip


def test_a_users_current_kind_runs_compiled_or_says_why_not(monkeypatch):
    """A kind registered with register_current whose sample_data is in the compilable subset
    runs on the compiled engine and writes the Python engine's bytes; one that overrides
    sample instead, or whose sample_data does not compile, runs the Python loop, and the
    summary's reason (metrics.json's engine.why_python) says why in one line."""
    from auv_mj import outputs

    _register_kinds(monkeypatch)
    python, compiled = _both("case1", ("t_end", 20.0), ("current.kind", "test_vortex"))
    assert compiled.engine == ("native", "native") and compiled.engine_reason == ""
    assert np.abs(python.columns["u_c"]).max() > 0.05
    _assert_same(python, compiled)
    sc = builtin("case1", ("t_end", 2.0), ("current.kind", "test_opaque"))
    assert simulation.loop_engine(sc) == "python"
    result = simulation.run(sc)
    assert result.engine == ("python", "python") and result.status == "ok"
    why = outputs.metrics(result)["engine"]["why_python"]
    assert why == result.engine_reason and "\n" not in why
    assert "Opaque has no sample_data" in why
    result = simulation.run(builtin("case1", ("t_end", 2.0), ("current.kind", "test_lookup")))
    assert result.engine == ("python", "python") and result.status == "ok"
    why = result.engine_reason
    assert why.startswith("current not compiled: ") and "as_integer_ratio" in why, why
    assert "\n" not in why


def test_runs_with_different_current_kinds_on_threads_agree_with_serial_runs(tmp_path):
    """One compiled callback for every simulation: each finds its own kind's sampler through
    its context, so runs with different kinds on threads agree with runs one at a time."""
    cases = {
        kind: builtin("case1", ("t_end", 40.0), ("current.kind", kind), *KINDS[kind],
                      *([("current.file", _grid(tmp_path))] if kind == "grid" else []))
        for kind in KINDS
    }  # fmt: skip
    serial = {kind: simulation.run(sc) for kind, sc in cases.items()}
    threaded = _on_threads(cases)
    for kind in cases:
        assert threaded[kind].engine == ("native", "native")
        _assert_same(serial[kind], threaded[kind])


# --- the disk cache: a changed kernel recompiles its callers -----------------------------------

_KERNEL = """from pathlib import Path

import numba

from auv_mj.native.compile import cached_jit, tree_stamp

jit, _ = cached_jit(tree_stamp(Path(__file__).parent))


@numba.njit(cache=True)
def plain_kernel():
    return {value}


@jit
def tree_kernel():
    return {value}
"""
_CALLER = """import numba

from kern import jit, plain_kernel, tree_kernel


@numba.njit(cache=True)
def plain():
    return plain_kernel()


@jit
def tree():
    return tree_kernel()
"""


def test_a_changed_kernel_recompiles_the_cached_functions_of_other_files(tmp_path):
    """numba stamps a function's cache with its own file only, so a caller in another file
    loads from the cache with the old kernel compiled in (the control pair, numba's plain
    ``cache=True``; if numba ever tracks callees that line fails, and compile.TreeCache can
    go); the package's jit (compile.cached_jit under a stamp of the folder's sources, as
    auv_mj.native's own) recompiles it."""
    folder = tmp_path / "mod"
    folder.mkdir()
    (folder / "caller.py").write_text(_CALLER)
    env = {
        **os.environ,
        "NUMBA_CACHE_DIR": str(tmp_path / "cache"),
        "PYTHONPATH": os.pathsep.join([str(folder), os.environ.get("PYTHONPATH", "")]),
    }
    code = "import caller; print(caller.plain(), caller.tree())"
    outs = []
    for value in ("1.0", "2.0"):
        (folder / "kern.py").write_text(_KERNEL.format(value=value))
        out = subprocess.run(
            [sys.executable, "-c", code], capture_output=True, text=True, env=env, timeout=300
        )
        assert out.returncode == 0, out.stderr[-2000:]
        outs.append(out.stdout.split())
    assert outs[0] == ["1.0", "1.0"]
    assert outs[1] == ["1.0", "2.0"]  # numba's own cache: stale; the tree's: recompiled
    assert len(list((tmp_path / "cache").rglob("*.nbi"))) == 4  # overwritten, not added


def test_the_cache_stamps_cover_every_source_the_compiled_code_reaches():
    """The package stamp covers auv_mj/native/*.py, MuJoCo's version and the probed
    offsets; the callback's stamp adds every pure module its handlers call, and a driver's
    the sources of its components' call graphs."""
    from pathlib import Path

    from auv_mj.native import compile as native_compile
    from auv_mj.native import hydro as native_hydro

    folder = Path(native_compile.__file__).parent
    sources = sorted(p.name for p in folder.glob("*.py"))
    assert {"compile.py", "ffi.py", "hydro.py", "loop.py", "pure.py", "views.py"} <= set(sources)
    extra = (mujoco.__version__, sorted(native_compile.ffi.offsets().items()))
    assert native_compile.STAMP == native_compile.tree_stamp(folder, extra)
    assert native_compile.STAMP != native_compile.tree_stamp(folder, ())
    reached = {Path(f).name for f in native_hydro._SOURCES}
    assert {"hydro.py", "hydro6.py", "added_mass.py", "disturbances.py", "dynamics.py"} <= reached
    assert native_hydro.planar._cache.__class__.stamp == native_pure.source_stamp(
        native_hydro._SOURCES
    )
    files = native_pure.compilable(ct.step)
    assert {Path(f).name for f in files} >= {"ct.py", "transform.py", "observer.py", "hydro.py"}
