"""The Gymnasium env (auv_mj.envs): API conformance, seeding, options, vector envs, and the
registered CT controller as a policy reproducing the closed loop's Case 1 exactly."""

from __future__ import annotations

import math
import os
import subprocess
import sys
import warnings

import numpy as np
import pytest

gym = pytest.importorskip("gymnasium")

from gymnasium.utils.env_checker import check_env  # noqa: E402
from helpers import ROOT, builtin  # noqa: E402

import auv_mj.envs as envs  # noqa: E402
from auv_mj import outputs  # noqa: E402
from auv_mj.envs import ControllerPolicy, TrackingEnv  # noqa: E402
from auv_mj.simulation import run  # noqa: E402

# the observation is unbounded (errors in m, velocities): check_env says so, as it does for
# Gymnasium's own MuJoCo envs
UNBOUNDED = "ignore:.*Box observation space m.*infinity.*:UserWarning"
NO_SPEC = "ignore:.*Not able to test alternative render modes.*:UserWarning"

# the tracking metrics the env computes from its own log, as auv_mj.outputs.metrics does for
# a run (the run's wall time and the controller's own estimation metrics are not the env's)
TRACKING_METRICS = (
    "status", "steps", "sim_time", "window", "eta_e1", "eta_e2", "abs_psi_e",
    "eta_e2_settling_time", "eta_e1_settling_time", "tau_u_max", "tau_r_max",
    "max_abs_tau_u", "max_abs_tau_r", "time_above_limit_u", "time_above_limit_r",
    "total_variation_per_s_u", "total_variation_per_s_r",
)  # fmt: skip


def episode(env, policy=None, seed=0, options=None, max_steps=None):
    """(observations, rewards, last info, terminated, truncated) of one episode; ``policy``
    (obs, info) -> action, default a seeded random action."""
    obs, info = env.reset(seed=seed, options=options)
    env.action_space.seed(seed)
    if isinstance(policy, ControllerPolicy):
        policy.reset()
    observations, rewards = [obs], []
    n = 0
    while True:
        action = env.action_space.sample() if policy is None else policy(obs, info)
        obs, reward, terminated, truncated, info = env.step(action)
        observations.append(obs)
        rewards.append(reward)
        n += 1
        if terminated or truncated or (max_steps is not None and n >= max_steps):
            return np.array(observations), np.array(rewards), info, terminated, truncated


@pytest.mark.filterwarnings(UNBOUNDED, NO_SPEC)
def test_check_env_passes() -> None:
    check_env(TrackingEnv(t_end=1.0))
    check_env(TrackingEnv(t_end=1.0, random_start=True, action_repeat=4, metrics=True))
    made = gym.make(envs.TRACKING_ID, t_end=1.0)
    assert made.spec.id == "auv_mj/Tracking-v0"
    # render modes are checked below, where an OpenGL context may be missing
    check_env(made.unwrapped, skip_render_check=True)


def test_registered_by_import_and_by_module_prefix() -> None:
    assert envs.TRACKING_ID in gym.registry
    assert gym.registry[envs.TRACKING_ID].entry_point == "auv_mj.envs.tracking:TrackingEnv"
    env = gym.make("auv_mj.envs:auv_mj/Tracking-v0", scenario="case3", t_end=1.0)
    assert isinstance(env.unwrapped, TrackingEnv)
    assert env.unwrapped.scenario.name == "case3"


def test_spaces_and_the_first_observation_of_case1() -> None:
    env = TrackingEnv()
    assert env.observation_space == gym.spaces.Box(-np.inf, np.inf, (16,), np.float32)
    assert env.action_space == gym.spaces.Box(-1.0, 1.0, (2,), np.float32)
    assert len(env.observation_names) == 16
    assert env.control_period == 0.005 and env.metadata["render_fps"] == 200.0
    obs, info = env.reset(seed=0)
    assert obs.dtype == np.float32 and obs in env.observation_space
    named = dict(zip(env.observation_names, obs.tolist(), strict=True))
    # Case 1 starts at (0, -2), heading 0, u = 0.2 m/s; eta_d(0) = (0, 20), eta_d' = (0.5, 0)
    assert named["ex_b"] == 0.0 and named["ey_b"] == pytest.approx(22.0)
    assert (named["sin_psi_e"], named["cos_psi_e"]) == (0.0, 1.0)
    assert named["eu"] == pytest.approx(0.3) and named["ev"] == 0.0
    assert named["er"] == pytest.approx(-20 * 0.02**2 / 0.5)  # r_d = x' y'' / x'^2
    assert (named["u"], named["v"], named["r"]) == pytest.approx((0.2, 0.0, 0.0))
    assert named["px_b(2s)"] == pytest.approx(1.0)
    assert named["py_b(10s)"] == pytest.approx(20 * math.cos(0.2) + 2, rel=1e-6)
    assert info["state"] == (0.0, -2.0, 0.0, 0.2, 0.0, 0.0) and info["t"] == 0.0
    assert info["reference"][:2] == (0.0, 20.0) and info["status"] == "running"
    assert type(info["state"]) is tuple and type(info["reference"]) is tuple  # cheap copies


def test_action_is_scaled_by_the_actuator_limits_and_clipped() -> None:
    env = TrackingEnv(overrides={"actuators.tau_r_max": 20.0})
    env.reset(seed=0)
    _, reward, *_, info = env.step(np.array([0.5, -3.0]))
    assert info["tau"] == (15.0, -20.0)  # 0.5 x 30 N; -3 clipped to -1 x 20 N m
    # reward: exp(-eta_e1 / 1 m) - 0.1 (a_u^2 + a_r^2) / 2, the clipped action
    x, y = info["state"][:2]
    x_d, y_d = info["reference"][:2]
    eta = math.hypot(x - x_d, y - y_d)
    assert reward == pytest.approx(math.exp(-eta) - 0.05 * (0.25 + 1.0))
    with pytest.raises(ValueError, match="finite"):
        env.step(np.array([np.nan, 0.0]))


def test_same_seed_same_episode_and_the_seed_reaches_noise_and_start() -> None:
    def make():
        return TrackingEnv(t_end=2.0, random_start=True, action_repeat=2)

    a, b = make(), make()
    obs_a, rew_a, info_a, *_ = episode(a, seed=7)
    obs_b, rew_b, info_b, *_ = episode(b, seed=7)
    assert np.array_equal(obs_a, obs_b) and np.array_equal(rew_a, rew_b)
    assert info_a["state"] == info_b["state"]
    assert a.noise_seed == b.noise_seed and a.initial == b.initial
    obs_c, *_ = episode(b, seed=8)
    assert b.noise_seed != a.noise_seed and b.initial != a.initial
    assert not np.array_equal(obs_a[-1], obs_c[-1])
    # the noise seed: "scenario" is the scenario's disturbance.seed, an integer is itself
    env = TrackingEnv(noise_seed="scenario")
    env.reset(seed=3)
    assert env.noise_seed == 1 and env.initial == ((0.0, -2.0, 0.0), (0.2, 0.0, 0.0))
    env.reset(seed=3, options={"noise_seed": 42})
    assert env.noise_seed == 42


def test_options_pick_trajectory_disturbance_vehicle_and_current_for_one_episode() -> None:
    env = TrackingEnv()
    env.reset(seed=0)
    assert env.scenario.table["trajectory"] == "trajectory1" and env.plant.current == (0, 0, 0)
    options = {
        "trajectory": "trajectory2",
        "disturbance": "none",
        "vehicle": {"Y_vdot": -30.0},
        "current": (0.1, -0.2, 0.0),
        "overrides": {"initial.pose": [1.0, 2.0, 0.5]},
        "t_end": 3.0,
    }
    _, info = env.reset(seed=0, options=options)
    assert env.scenario.table["trajectory"] == "trajectory2"
    assert info["reference"][1] == 20.0  # trajectory 2's line y_d = 20
    assert env.disturbance(1.0, (1.0, 0.1, 0.1)) == (0.0, 0.0, 0.0)
    assert env.plant.params.Y_vdot == -30.0 and env.plant.current == (0.1, -0.2, 0.0)
    assert info["state"][:3] == pytest.approx((1.0, 2.0, 0.5))
    assert env.n_steps == 600
    # the next reset without options is the constructor's configuration again
    env.reset(seed=0)
    assert env.scenario.table["trajectory"] == "trajectory1"
    assert env.plant.params.Y_vdot == -35.5 and env.plant.current == (0.0, 0.0, 0.0)
    # constant current, no disturbance: water at 0.3 m/s along the body pushes the hull
    env = TrackingEnv(disturbance="none", current=(0.3, 0.0, 0.0), t_end=5.0)
    env.reset(seed=0)
    for _ in range(1000):
        *_, info = env.step(np.zeros(2))
    assert info["state"][3] > 0.25  # u: dragged towards the water's speed, from 0.2
    with pytest.raises(ValueError, match="did you mean 'trajectory'"):
        env.reset(options={"trajectroy": "trajectory2"})
    with pytest.raises(ValueError, match="disturbance must be one of"):
        env.reset(options={"disturbance": "calm"})
    with pytest.raises(ValueError, match="unknown scenario key"):
        env.reset(options={"overrides": {"controller.K9": 1.0}})


def test_truncated_at_t_end_terminated_on_divergence_or_lost_track() -> None:
    env = TrackingEnv(t_end=0.05, metrics=True)
    _, rewards, info, terminated, truncated = episode(env)
    assert truncated and not terminated and len(rewards) == 10 and info["status"] == "ok"
    assert info["metrics"]["steps"] == 10 and info["metrics"]["status"] == "ok"
    with pytest.raises(RuntimeError, match="call reset"):
        env.step(np.zeros(2))
    # a run-away state (60 m/s) ends the episode at once, as the closed loop's check does
    _, _, info, terminated, truncated = episode(
        env, options={"overrides": {"initial.velocity": [60.0, 0.0, 0.0]}}
    )
    assert terminated and not truncated and info["status"] == "diverged"
    # losing the path: Case 1 starts 22 m off it
    env = TrackingEnv(max_error=21.0)
    _, _, info, terminated, _ = episode(env, policy=lambda o, i: np.array([-1.0, 0.0]))
    assert terminated and info["status"] == "lost"


def test_action_repeat_holds_the_action_over_physics_steps() -> None:
    one, ten = TrackingEnv(t_end=1.0), TrackingEnv(t_end=1.0, action_repeat=10)
    assert ten.control_period == pytest.approx(0.05)
    _, r_one, info_one, *_ = episode(one, policy=lambda o, i: np.array([0.3, 0.1]))
    _, r_ten, info_ten, *_ = episode(ten, policy=lambda o, i: np.array([0.3, 0.1]))
    assert len(r_one) == 200 and len(r_ten) == 20
    assert one.k == ten.k == 200  # the same physics, the same held inputs
    assert info_one["state"] == info_ten["state"]


def _tracking(metrics: dict) -> dict:
    return {k: metrics[k] for k in TRACKING_METRICS}


def test_ct_as_a_policy_reproduces_the_closed_loop_run() -> None:
    """The same plant, disturbance noise, controller and sampling: the same numbers, every
    metric equal, not merely close (30 s of Case 1 here; the whole case below)."""
    overrides = [("t_end", 30.0)]
    reference = outputs.metrics(run(builtin("case1", *overrides)))
    env = gym.make(envs.TRACKING_ID, scenario="case1", t_end=30.0, noise_seed="scenario",
                   metrics=True)  # fmt: skip
    policy = ControllerPolicy(env)
    assert policy.kind == "ct" and policy.dt == 0.005
    *_, info, terminated, truncated = episode(env, policy)
    assert truncated and not terminated
    assert _tracking(info["metrics"]) == _tracking(reference)


@pytest.mark.slow
def test_ct_as_a_policy_reproduces_case1_metrics() -> None:
    """Case 1 whole (628 s, 125 664 steps): every tracking metric identical to the run's."""
    from helpers import case

    _, reference = case("case1")
    env = TrackingEnv("case1", noise_seed="scenario", metrics=True)
    *_, info, _, truncated = episode(env, ControllerPolicy(env))
    assert truncated and info["metrics"]["steps"] == 125_664
    assert _tracking(info["metrics"]) == _tracking(reference)
    assert env.episode_metrics() is info["metrics"]


SCHEDULE = '''
from dataclasses import dataclass

from auv_mj.controllers import Controller

FRACTIONS = ((0.5, 0.25), (1.5, -0.125), (-0.75, 1.0), (1.0, -1.5), (0.0, 0.375))
"""(a_u, a_r), each held for HOLD steps: dyadic, so a * 30 and (a * 30) / 30 are exact; 1.5 is
beyond the limits (the env clips it, the run's clamp cuts it to the same 30)"""
HOLD = 40


@dataclass(frozen=True)
class P:
    pass


class Schedule(Controller):
    kind = "schedule"
    Params = P
    signals = ()

    def initial_state(self, params):
        return 0

    def step(self, meas, ref, state, params, dt):
        return self.command(state), state + 1, None

    def log(self, info, params, ctx):
        return []

    @staticmethod
    def command(k):
        a_u, a_r = FRACTIONS[(k // HOLD) % len(FRACTIONS)]
        return a_u * 30.0, a_r * 30.0
'''


@pytest.mark.parametrize("repeat", [1, 40])
def test_the_env_steps_as_the_closed_loop_does_for_the_same_commands(tmp_path, repeat) -> None:
    """A scenario whose controller plays a schedule of commands, run by the closed loop and
    played into the env as actions (one per physics step, or each held for the schedule's
    40 steps by ``action_repeat``): the per-step metrics (time above the limits, total
    variation) and the metrics of the logged rows are the loop's, every one equal, through
    commands at and beyond the limits."""
    from auv_mj.scenario import load

    (tmp_path / "schedule.py").write_text(SCHEDULE)
    path = tmp_path / "schedule.toml"
    path.write_text(
        'name = "schedule"\nt_end = 3.0\n[controller]\nkind = "schedule.py:Schedule"\n'
        '[actuators]\nclamp = true\n[simulation]\nengine = "python"\n'
    )
    scenario = load(path)
    assert scenario.tau_max == (30.0, 30.0)
    result = run(scenario)
    command = scenario.controller().command
    env = TrackingEnv(scenario, noise_seed="scenario", metrics=True, action_repeat=repeat)
    env.reset(seed=0)
    truncated = False
    while not truncated:
        tau_u, tau_r = command(env.k)
        *_, terminated, truncated, info = env.step(np.array([tau_u / 30.0, tau_r / 30.0]))
        assert not terminated
    assert env.k == result.steps == 600
    assert result.total_variation[0] > 0 and result.total_variation[1] > 0
    assert _tracking(info["metrics"]) == _tracking(outputs.metrics(result))


@pytest.mark.filterwarnings("ignore:MuJoCo warning:RuntimeWarning")  # the reset's, expected
def test_mujocos_reset_ends_the_episode_at_the_step_it_ends_the_run() -> None:
    """A huge constant disturbance: MuJoCo resets the state in the first physics step (a
    warning, no error). The closed loop's check before step 1 and the env's after its first
    step both find it (the RESET code): the same step, the same status, the same metrics."""
    overrides = [("t_end", 2.0), ("disturbance.constant", [1e13, 0.0, 0.0])]
    result = run(builtin("case1", *overrides))
    assert result.status == "diverged" and "MuJoCo found" in result.message
    env = TrackingEnv("case1", dict(overrides), noise_seed="scenario", metrics=True)
    *_, info, terminated, _ = episode(env, ControllerPolicy(env))
    assert terminated and info["status"] == "diverged" and env.k == result.steps == 1
    assert "(MuJoCo reset an unstable state)" in info["metrics"]["message"]
    assert _tracking(info["metrics"]) == _tracking(outputs.metrics(result))


def test_another_controller_as_a_policy_is_clipped_to_the_limits() -> None:
    env = TrackingEnv("case1", t_end=5.0)
    policy = ControllerPolicy(env, "smc")
    assert policy.kind == "smc"
    *_, info, _, truncated = episode(env, policy)
    assert truncated and max(abs(info["tau"][0]), abs(info["tau"][1])) <= 30.0


@pytest.mark.parametrize("mode", ["sync", "async"])
def test_vector_envs(mode: str) -> None:
    """Two envs stepped together, episodes of 0.1 s autoresetting; the vector env steps
    each copy as the single env would."""
    cls = gym.vector.SyncVectorEnv if mode == "sync" else gym.vector.AsyncVectorEnv
    fns = [lambda: gym.make(envs.TRACKING_ID, t_end=0.1, random_start=True)] * 2
    venv = cls(fns)
    try:
        obs, info = venv.reset(seed=[3, 4])
        assert obs.shape == (2, 16) and obs.dtype == np.float32
        assert info["_state"].all() and len(info["state"]) == 2  # batched per key
        actions = np.array([[0.2, -0.1], [0.5, 0.3]], dtype=np.float32)
        steps = []
        for _ in range(25):  # crosses the end of the first episode (20 steps)
            obs, reward, _, truncated, _ = venv.step(actions)
            steps.append((obs, reward, truncated))
        assert any(s[2].all() for s in steps)
    finally:
        venv.close()
    single = TrackingEnv(t_end=0.1, random_start=True)
    o, _ = single.reset(seed=4)
    for k in range(20):
        o, r, _, trunc, _ = single.step(actions[1])
        assert np.array_equal(o, steps[k][0][1]) and r == steps[k][1][1]
    assert trunc


def test_an_episode_is_recorded_to_rrd(tmp_path) -> None:
    from auv_mj.viz.recording import summarize

    env = TrackingEnv(t_end=2.0)
    path = tmp_path / "episode{episode}.rrd"
    *_, truncated = episode(env, options={"record": str(path)})
    assert truncated
    summary = summarize(tmp_path / "episode0.rrd")
    assert summary["footer"]  # finished and closed at the episode's end
    assert summary["time_range"] == pytest.approx((0.0, 1.95))  # every 0.05 s (log_interval)
    assert summary["entities"]["/plots/errors/position/eta_e1"]["rows"] == 40
    assert "/world/auv" in summary["entities"] and "/world/desired" in summary["entities"]


def _pixels(frame: np.ndarray) -> dict[str, int]:
    """How many pixels of a frame have the colour of each drawn thing."""
    r, g, b = (frame[..., i].astype(int) for i in range(3))
    return {
        "path": int((frame.max(axis=-1) < 70).sum()),  # the desired path: dark
        "desired": int(((g > r + 60) & (g > b + 60)).sum()),  # the desired point: green
        "error": int(((r > g + 80) & (r > b + 80)).sum()),  # vehicle to desired point: red
        "vehicle": int(((r > 150) & (g > 120) & (b < 90)).sum()),  # its heading arrow: yellow
        "trail": int(((b > r + 90) & (b > g + 20)).sum()),  # the vehicle's past path: blue
    }


@pytest.mark.filterwarnings("ignore:auv_mj.envs. no display")
def test_render_shows_path_desired_point_trail_and_vehicle_headless() -> None:
    """In this process MuJoCo was imported before auv_mj.envs, with no MUJOCO_GL: on a
    machine without a display the env still renders offscreen (the headless backend's context
    handed to the renderer), and the frame shows every element, in view, after 20 s."""
    from auv_mj.envs import gl_backend

    env = TrackingEnv(render_mode="rgb_array", t_end=30.0)
    policy = ControllerPolicy(env)
    obs, info = env.reset(seed=0)
    try:
        for _ in range(round(20.0 / env.control_period)):
            obs, *_, info = env.step(policy(obs, info))
        frame = env.render()
    except RuntimeError as exc:
        if gl_backend.has_display() or gl_backend.headless_backend() is not None:
            raise
        pytest.skip(f"neither a display nor EGL/OSMesa here: {exc}")
    finally:
        env.close()
    assert frame.shape == (360, 480, 3) and frame.dtype == np.uint8
    seen = _pixels(frame)
    assert min(seen.values()) >= 50, seen
    with warnings.catch_warnings(record=True):
        assert TrackingEnv().render() is None  # no render_mode


@pytest.mark.slow
def test_check_env_renders_with_no_environment_variable_set() -> None:
    """A fresh interpreter with neither DISPLAY nor MUJOCO_GL: importing auv_mj.envs picks
    the headless backend, says so once, and check_env passes with its render check."""
    code = (
        "import os, warnings, gymnasium as gym\n"
        "import auv_mj.envs as envs\n"
        "from gymnasium.utils.env_checker import check_env\n"
        "print('GL', os.environ.get('MUJOCO_GL'))\n"
        "env = gym.make(envs.TRACKING_ID, t_end=1.0, render_mode='rgb_array')\n"
        "env.reset(seed=0)\n"
        "with warnings.catch_warnings(record=True) as said:\n"
        "    warnings.simplefilter('always')\n"
        "    frame = env.render()\n"
        "    env.render()\n"
        "print('SAID', sum('offscreen' in str(w.message) for w in said))\n"
        "warnings.simplefilter('ignore')\n"
        "check_env(env.unwrapped)\n"
        "print('FRAME', frame.shape, frame.dtype, int(frame.std() > 5))\n"
    )
    env = {
        k: v
        for k, v in os.environ.items()
        if k not in ("DISPLAY", "WAYLAND_DISPLAY", "MUJOCO_GL", "PYOPENGL_PLATFORM")
    }
    from auv_mj.envs import gl_backend

    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT, env=env,
        timeout=120, check=False,
    )  # fmt: skip
    if gl_backend.headless_backend() is None:
        pytest.skip("neither EGL nor OSMesa installed (.ci/run installs them)")
    assert out.returncode == 0, out.stderr
    assert f"GL {gl_backend.headless_backend()}" in out.stdout
    assert "SAID 1" in out.stdout  # once, on the first frame
    assert "FRAME (360, 480, 3) uint8 1" in out.stdout
