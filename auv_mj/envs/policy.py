"""A registered controller (:mod:`auv_mj.controllers`) as a policy of the tracking env.

The env's observation is what a learnt policy sees; a model-based controller needs the full
measured state and the desired trajectory's derivatives, which the env hands out in ``info``
(``state``, ``reference``). :class:`ControllerPolicy` calls the controller's ``step`` with
those, at the env's control period, and scales its command to the action space::

    env = TrackingEnv("case1", noise_seed="scenario")
    policy = ControllerPolicy(env)                  # the scenario's controller (CT for case1)
    obs, info = env.reset(seed=0)
    done = False
    while not done:
        obs, reward, terminated, truncated, info = env.step(policy(obs, info))
        done = terminated or truncated

Call :meth:`ControllerPolicy.reset` at the start of every episode (its own state, e.g. CT's
observer and tau_c, starts from ``initial_state``). The gains, limits and period are taken
from the env's scenario when the policy is made: after ``reset(options=...)`` changes the
scenario's controller, limits or timestep, make a new one.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np

from auv_mj import controllers
from auv_mj.controllers.base import ControlContext, Controller
from auv_mj.params import REMUS100
from auv_mj.plant import PlantState
from auv_mj.trajectories import Reference

_state, _reference = PlantState._make, Reference._make  # info holds plain tuples


class ControllerPolicy:
    """``policy(obs, info) -> action`` from a registered controller.

    env: the env (any wrapper of a :class:`auv_mj.envs.TrackingEnv`). kind: a registered
    controller kind (default: the env scenario's ``controller.kind``, with its
    ``[controller]`` gains); another kind takes its own defaults (its ``Params`` defaults,
    e.g. SMC's Case 2 gains) unless ``params`` is given. The controller's nominal model is
    the REMUS 100's, as in :meth:`auv_mj.scenario.Scenario.controller_params`.
    """

    def __init__(self, env: gym.Env, kind: str | None = None, params: Any = None):
        base = env.unwrapped
        scenario = base.scenario
        u_max, r_max = scenario.tau_max
        if kind is None or kind == scenario.kind:
            cls: type[Controller] = scenario.controller_class
            if params is None:
                params = scenario.controller_params()
        else:
            cls = controllers.get(kind)
            if params is None:
                params = cls.make_params(cls.keys(), ControlContext(u_max, r_max, REMUS100))
        self.kind = cls.kind
        self.controller = cls()
        self.params = params
        self.dt = base.control_period
        """The controller's sampling period: the env's control period (s)."""
        self.scale = (u_max, r_max)
        self.last_command: tuple[float, float] = (0.0, 0.0)
        """The controller's last command (tau_u N, tau_r N m), before the env clips it."""
        self.reset()

    def reset(self) -> None:
        """The controller's own state back to ``initial_state`` (a new episode)."""
        self.state = self.controller.initial_state(self.params)

    def __call__(self, obs: Any, info: dict[str, Any]) -> np.ndarray:
        del obs  # a model-based controller uses the measured state, info["state"]
        command, self.state, _ = self.controller.step(
            _state(info["state"]), _reference(info["reference"]), self.state, self.params, self.dt
        )
        self.last_command = (float(command[0]), float(command[1]))
        return np.array((command[0] / self.scale[0], command[1] / self.scale[1]))
