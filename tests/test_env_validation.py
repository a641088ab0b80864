"""The Gymnasium env validates like the CLI: every argument range-checked at construction,
every action of the wrong shape, type or finiteness one ``ValueError``, a refused
``reset(options=...)`` leaving the env as it was, and nothing a caller passes allocating
without bound, hanging a step or reaching a native library that would abort."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("gymnasium")

from auv_mj.envs.tracking import MAX_PIXELS, TrackingEnv

SHORT = {"t_end": 5.0}


@pytest.mark.parametrize(
    ("kwargs", "words"),
    [
        ({"preview": (1e9,)}, "at most 100000 are allowed"),
        ({"preview": tuple(range(65))}, "at most 64 are allowed"),
        ({"preview": "abc"}, "preview must be a sequence"),
        ({"preview": [1j]}, "finite numbers >= 0"),
        ({"preview": [-1.0]}, "finite numbers >= 0"),
        ({"action_repeat": 10**9}, "at most the episode's 1000 physics steps"),
        ({"action_repeat": 0}, "integer >= 1"),
        ({"action_repeat": 2.0}, "integer >= 1"),
        ({"width": -5, "render_mode": "rgb_array"}, f"integer from 1 to {MAX_PIXELS}"),
        ({"height": 10**6, "render_mode": "rgb_array"}, "height must be an integer"),
        ({"height": True}, "height must be an integer"),
        ({"max_error": "5"}, "max_error must be > 0 m"),
        ({"current": (1j, 0, 0)}, "current must be 3 finite numbers"),
        ({"current": "abc"}, "current must be 3 finite numbers"),
        ({"current": (0.1, 0.0)}, "current must be 3 finite numbers"),
    ],
    ids=lambda v: str(v)[:40],
)
def test_an_argument_out_of_range_is_refused_at_construction(kwargs, words):
    with pytest.raises(ValueError) as info:
        TrackingEnv(**SHORT, **kwargs)
    assert words in str(info.value)


BAD_ACTIONS = [
    np.zeros(3), [0.1], 0.5, None, {"a": 1}, 1 + 2j, ["0.1", "0.2"], [True, False],
    np.array([[0.1, 0.2]]), np.array([True, False]), [np.nan, 0.0], (np.inf, 0.0),
    (1 + 0j, 0.0), np.array(["a", "b"]),
]  # fmt: skip


@pytest.fixture(scope="module")
def env():
    e = TrackingEnv(**SHORT)
    e.reset(seed=0)
    yield e
    e.close()


@pytest.mark.parametrize("action", BAD_ACTIONS, ids=lambda a: repr(a)[:30])
def test_an_action_of_the_wrong_shape_type_or_finiteness_is_one_value_error(env, action):
    t = env.t
    with pytest.raises(ValueError, match=r"action must be 2 finite numbers .* got "):
        env.step(action)
    assert env.t == t and env.status == "running"  # nothing was stepped


@pytest.mark.parametrize(
    "action",
    [[0.1, -0.2], (0, 1), np.array([0.1, 0.2], np.float32), [np.float32(0.5), np.int64(0)]],
    ids=repr,
)
def test_a_well_formed_action_steps(env, action):
    t = env.t
    env.step(action)
    assert env.t > t


@pytest.mark.parametrize(
    "options",
    [
        {"scenario": "case1_6dof"},  # three actuators: refused after the plant was built
        {"vehicle": "nope"},
        {"current": "x"},
        {"overrides": {"simulation.timestep": 1e-9}},
        {"bogus": 1},
        {"t_end": 0.001},  # shorter than one physics step
    ],
    ids=repr,
)
def test_a_refused_reset_leaves_the_env_as_it_was(options):
    env = TrackingEnv(**SHORT, action_repeat=2)
    env.reset(seed=1)
    env.step([0.1, 0.1])
    before = (env.t, env.status, env.episode, env.config, env.plant)
    try:
        env.reset(options=options)
    except ValueError:
        assert (env.t, env.status, env.episode, env.config, env.plant) == before
        env.step([0.1, 0.1])  # the episode goes on
        assert env.t > before[0]
    env.reset()  # and the env resets as before
    assert env.status == "running" and env.t == 0.0
    env.close()


def test_a_command_beyond_the_input_limit_is_refused_before_it_is_applied():
    """Actuator limits so large that a full action exceeds the loop's input limit
    (:data:`auv_mj.limits.INPUT_LIMIT`, which MuJoCo's actuation cannot take): the step that
    would apply it is one ValueError naming the keys, nothing is stepped, and smaller
    actions still step."""
    from auv_mj.limits import INPUT_LIMIT

    big = {"actuators.tau_u_max": 2 * INPUT_LIMIT, "actuators.tau_r_max": 30.0}
    env = TrackingEnv(**SHORT, overrides=big)
    env.reset(seed=0)
    with pytest.raises(ValueError, match=r"beyond the plant.s input limit .*actuators\.tau_u_max"):
        env.step([1.0, 0.0])
    assert env.t == 0.0 and env.status == "running"
    env.step([1e-12, 0.0])
    assert env.t > 0.0
    env.close()
