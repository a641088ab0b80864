"""``auv_mj/Fins6-v0`` (auv_mj.envs.fins): the 6-DOF REMUS 100 with its fins and propeller as
the action, checked with Gymnasium's own checker and seeded."""

from __future__ import annotations

import math

import numpy as np
import pytest

gym = pytest.importorskip("gymnasium")

import auv_mj.envs  # noqa: E402
from auv_mj import vehicles  # noqa: E402
from auv_mj.envs.fins import OBS_NAMES, FinsEnv  # noqa: E402

SIX = vehicles.get("remus100_6dof").hydrodynamics
UNBOUNDED = "ignore:.*Box observation space m.*infinity.*:UserWarning"


@pytest.mark.filterwarnings(UNBOUNDED)
def test_check_env_passes():
    from gymnasium.utils.env_checker import check_env

    env = gym.make(auv_mj.envs.FINS6_ID)
    check_env(env.unwrapped)
    assert env.observation_space.shape == (len(OBS_NAMES),)
    assert env.action_space.shape == (3,)


def _episode(seed: int, actions, **kwargs) -> list[np.ndarray]:
    env = FinsEnv(**kwargs)
    obs, _ = env.reset(seed=seed)
    out = [obs]
    for a in actions:
        obs, *_ = env.step(a)
        out.append(obs)
    return out


def test_the_same_seed_gives_the_same_episode_and_another_another():
    actions = np.random.default_rng(0).uniform(-1, 1, (40, 3))
    a = _episode(7, actions, disturbance="printed")
    b = _episode(7, actions, disturbance="printed")
    c = _episode(8, actions, disturbance="printed")
    assert all(np.array_equal(x, y) for x, y in zip(a, b, strict=True))
    assert not np.array_equal(a[0], c[0])  # another start


def test_the_action_is_the_propeller_and_the_fins():
    env = FinsEnv(random_start=(0.0, 0.0, 0.0))
    env.reset(seed=0)
    for _ in range(60):  # 3 s: full ahead, rudder +0.5 fin_max
        obs, _, terminated, truncated, info = env.step([1.0, 0.5, 0.0])
    s = env.plant.state6
    assert s.rpm == pytest.approx(SIX.rpm_max)
    assert s.delta_r == pytest.approx(0.5 * SIX.fin_max, abs=1e-6)  # the servo got there
    assert obs[OBS_NAMES.index("delta_r")] == pytest.approx(0.5, abs=1e-5)
    assert s.r < 0  # a positive rudder turns to port (docs/6dof.md)
    assert info["t"] == pytest.approx(60 * 5 * 0.01)
    assert not terminated and not truncated


def test_far_off_the_path_the_episode_ends_lost():
    env = FinsEnv(max_error=2.5, random_start=(0.0, 0.0, 0.0))
    env.reset(seed=0)
    for _ in range(2000):
        _, _, terminated, truncated, info = env.step([-1.0, 1.0, 0.0])  # astern, hard over
        if terminated or truncated:
            break
    assert terminated and info["status"] == "lost" and info["eta_e1"] > 2.5


def test_the_disturbance_acts_and_bad_arguments_are_refused():
    actions = [[0.5, 0.0, 0.0]] * 40
    none = _episode(1, actions)[-1]
    printed = _episode(1, actions, disturbance="printed")[-1]
    scaled = _episode(1, actions, disturbance="scaled")[-1]
    i = OBS_NAMES.index("v")
    assert abs(printed[i] - none[i]) > 10 * abs(scaled[i] - none[i]) > 0
    with pytest.raises(ValueError, match="disturbance must be one of"):
        FinsEnv(disturbance="lots")
    with pytest.raises(ValueError, match="needs a 6-DOF vehicle"):
        FinsEnv("case1")
    assert math.isfinite(float(none[0]))
