"""``auv_mj/Fins6-v0``: the 6-DOF REMUS 100 flown on its fins and propeller, as a Gymnasium env
(not the paper).

The plant is the 6-DOF vehicle of a scenario (default ``case1_6dof``: ``models/remus100_6dof``,
trajectory 1 at 10 m depth, RK4 at 10 ms; :class:`auv_mj.plant.SixDofPlant`, exact added
mass). There is no controller and no allocation: the action *is* the actuators, held for
``action_repeat`` physics steps (default 5: a 50 ms control period, the manoeuvres'):

    action = (rpm / rpm_max, delta_r / fin_max, delta_s / fin_max)  in [-1, 1]^3

(clipped to [-1, 1]; the fins' servo then follows the commanded angles at its rate limit).

Observation (``float32`` Box, unbounded), with R^T the rotation from the earth into the
heading frame, eta_d(t) the scenario's trajectory and psi_e = psi - psi_d:

====  =====================  ===============================================  =========
idx   name                   meaning                                          unit
====  =====================  ===============================================  =========
0, 1  ex_b, ey_b             R^T (eta_d - eta), horizontal                    m
2, 3  sin_psi_e, cos_psi_e   heading error                                    -
4-9   u, v, w, p, q, r       body velocity                                    m/s, rad/s
10    ez                     z - z_d, the depth error (z_d: ``six_dof.depth``)  m
11,12 phi, theta             roll, pitch                                      rad
13,14 delta_r, delta_s       the fins' angles / fin_max                       -
15    rpm                    propeller speed / rpm_max                        -
16..  px_b(h), py_b(h)       R^T (eta_d(t + h) - eta) for h = 2, 5, 10 s       m
====  =====================  ===============================================  =========

Reward per step: ``exp(-eta_e1 / 1 m) - depth |z - z_d| - effort |a|^2 / 3`` (defaults
depth = 0.1 1/m, effort = 0.1). ``terminated`` when the state diverges (non-finite, or
|u| + |v| + |r| above the closed loop's speed limit: ``info["status"] = "diverged"``) or the
vehicle is more than ``max_error`` (50 m) from eta_d (``"lost"``); ``truncated`` at the
scenario's ``t_end`` (``"ok"``).

``disturbance``: ``"none"`` (default, still water), ``"printed"`` (eq. (40) as printed) or
``"scaled"`` (eq. (40) scaled to the actuators, :mod:`auv_mj.disturbance_scaling`), applied in
surge, sway and yaw as the closed loop does. ``reset(seed=...)`` seeds ``np_random``, which
draws the start (the scenario's pose moved by up to ``random_start`` = (1 m, 1 m, 0.1 rad))
and the noise seed of eq. (40): the same seed gives the same episode.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from auv_mj import disturbance_scaling, simulation
from auv_mj.disturbances import NONE, Disturbance, PlanarDisturbance
from auv_mj.loop_step import state_ok
from auv_mj.plant import Plant
from auv_mj.scenario import load
from auv_mj.trajectories import get_trajectory

PREVIEW = (2.0, 5.0, 10.0)  # s
OBS_NAMES = (
    "ex_b", "ey_b", "sin_psi_e", "cos_psi_e", "u", "v", "w", "p", "q", "r", "ez", "phi",
    "theta", "delta_r", "delta_s", "rpm", *(f"p{a}_b({h:g})" for h in PREVIEW for a in "xy"),
)  # fmt: skip
DISTURBANCES = ("none", "printed", "scaled")


class FinsEnv(gym.Env):
    """The 6-DOF vehicle on its fins and propeller (see the module docstring)."""

    metadata = {"render_modes": []}  # noqa: RUF012  (Gymnasium's declaration)

    def __init__(
        self,
        scenario: str = "case1_6dof",
        *,
        action_repeat: int = 5,
        disturbance: str = "none",
        random_start: tuple[float, float, float] = (1.0, 1.0, 0.1),
        max_error: float = 50.0,
        depth_weight: float = 0.1,
        effort: float = 0.1,
    ):
        sc = load(scenario)
        if sc.hydrodynamics is None:
            raise ValueError(f"scenario {scenario!r}: FinsEnv needs a 6-DOF vehicle")
        if disturbance not in DISTURBANCES:
            raise ValueError(f"disturbance must be one of {', '.join(DISTURBANCES)}")
        if not (isinstance(action_repeat, int) and action_repeat >= 1):
            raise ValueError(f"action_repeat must be an integer >= 1, got {action_repeat!r}")
        self.scenario = sc
        self.six = sc.hydrodynamics
        self.depth = sc.six_dof[0].depth
        self.trajectory = get_trajectory(sc.table["trajectory"])
        self.action_repeat = action_repeat
        self.dt = sc.timestep
        self.max_error, self.depth_weight, self.effort = max_error, depth_weight, effort
        self.random_start = tuple(float(x) for x in random_start)
        self._disturbance = {
            "none": NONE,
            "printed": sc.disturbance,
            "scaled": disturbance_scaling.for_scenario(sc),
        }[disturbance]
        self.plant = Plant.load(
            vehicle=sc.vehicle_model, timestep=sc.timestep, integrator=sc.integrator,
            hydrodynamics=self.six, engine=simulation.hydro_engine(sc),
        )  # fmt: skip
        self.action_space = spaces.Box(-1.0, 1.0, (3,), np.float32)
        self.observation_space = spaces.Box(-np.inf, np.inf, (len(OBS_NAMES),), np.float32)
        self._noise: Disturbance | None = None
        self.t = 0.0

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        super().reset(seed=seed)
        rng = self.np_random
        sc = self.scenario
        x, y, psi = (float(a) for a in sc.table["initial"]["pose"])
        u, v, r = (float(a) for a in sc.table["initial"]["velocity"])
        dx, dy, dpsi = (float(rng.uniform(-s, s)) for s in self.random_start)
        self.plant.reset6((x + dx, y + dy, self.depth), (0.0, 0.0, psi + dpsi), (u, v, 0, 0, 0, r))
        params = dataclasses.replace(self._disturbance, seed=int(rng.integers(2**31)))
        self._noise = Disturbance(params, sc.vehicle, sc.t_end)
        self.plant.set_disturbance(PlanarDisturbance(self._noise))
        self.t = 0.0
        obs, _, _ = self._observe()
        return obs, {"t": 0.0, "status": "running"}

    def step(self, action):
        a = np.clip(np.asarray(action, dtype=np.float64), -1.0, 1.0)
        self.plant.set_input(
            float(a[0]) * self.six.rpm_max, float(a[1]) * self.six.fin_max,
            float(a[2]) * self.six.fin_max,
        )  # fmt: skip
        with self.plant:  # the callback installed once for the env step's physics steps
            for _ in range(self.action_repeat):
                self._noise.hold(self.t)
                self.plant.step(1)
                self.t = round(self.t + self.dt, 9)
        obs, error, ez = self._observe()
        s = self.plant.state6
        status = "running"
        if not (np.all(np.isfinite(obs)) and state_ok(s.u, s.v, s.r)):  # the loop's check
            status = "diverged"
            obs = np.nan_to_num(obs, nan=0.0, posinf=0.0, neginf=0.0)
        elif error > self.max_error:
            status = "lost"
        elif self.t >= self.scenario.t_end - 1e-9:
            status = "ok"
        reward = 0.0 if status == "diverged" else (
            math.exp(-error) - self.depth_weight * abs(ez) - self.effort * float(a @ a) / 3.0
        )  # fmt: skip
        terminated = status in ("diverged", "lost")
        info = {"t": self.t, "status": status, "eta_e1": error, "state": tuple(s)}
        return obs, float(reward), terminated, status == "ok", info

    def _observe(self) -> tuple[np.ndarray, float, float]:
        """(observation, eta_e1 m, depth error m) at the current state and time."""
        s = self.plant.state6
        ref = self.trajectory(self.t)
        c, sn = math.cos(s.psi), math.sin(s.psi)

        def body(px: float, py: float) -> tuple[float, float]:
            ex, ey = px - s.x, py - s.y
            return c * ex + sn * ey, -sn * ex + c * ey

        psi_e = s.psi - math.atan2(ref.y_dot, ref.x_dot)
        preview = []
        for h in PREVIEW:
            p = self.trajectory(self.t + h)
            preview += body(p.x, p.y)
        ez = s.z - self.depth
        obs = (
            *body(ref.x, ref.y), math.sin(psi_e), math.cos(psi_e), s.u, s.v, s.w, s.p, s.q,
            s.r, ez, s.phi, s.theta, s.delta_r / self.six.fin_max,
            s.delta_s / self.six.fin_max, s.rpm / self.six.rpm_max, *preview,
        )  # fmt: skip
        return np.asarray(obs, dtype=np.float32), math.hypot(ref.x - s.x, ref.y - s.y), ez
