"""``auv_mj/Tracking-v0``: planar trajectory tracking with the MuJoCo plant as a Gymnasium env.

One env step is one control period: the action is held (zero-order hold, as
:func:`auv_mj.simulation.run` holds a controller's command) over ``action_repeat`` physics
steps of the scenario's ``simulation.timestep`` (default 1: one env step = one controller step
of the closed loop, 5 ms for the built-in cases). The plant, its exact added mass, the
disturbance of eq. (40) and the trajectory are the closed loop's own (``auv_mj.plant``,
``auv_mj.disturbances``, ``auv_mj.trajectories``); the order of operations in a step is that
of :func:`auv_mj.simulation.run`, so a registered controller driving the env as a policy
(:class:`auv_mj.envs.ControllerPolicy`) flies the same run (``docs/envs.md``).

Observation (``float32`` Box, unbounded), at time t after the step, with (x, y, psi, u, v, r)
the plant state and eta_d(t) = (x_d, y_d) the desired trajectory, R(psi)^T the rotation from
the earth into the body frame, psi_e = psi - psi_d (psi_d = atan2(y_d', x_d')):

====  =====================  ====================================================  ======
idx   name                   meaning                                               unit
====  =====================  ====================================================  ======
0, 1  ex_b, ey_b             R^T (eta_d - eta): the desired point in the body       m
                             frame (ahead, to port)
2, 3  sin_psi_e, cos_psi_e   heading error psi - psi_d                              -
4, 5  eu, ev                 R^T eta_d' - (u, v): velocity error, body frame        m/s
6     er                     r_d - r, r_d = d psi_d / dt                            rad/s
7-9   u, v, r                body velocities                                        m/s, rad/s
10..  px_b(h), py_b(h)       R^T (eta_d(t + h) - eta(t)) for each preview time h    m
                             (default h = 2, 5, 10 s): where the path is going
====  =====================  ====================================================  ======

Action: ``Box(-1, 1, (2,), float32)``, (tau_u / tau_u_max, tau_r / tau_r_max) with the
scenario's ``actuators`` limits; clipped to [-1, 1] before it is applied (so the actuators
never exceed their limits, whatever ``actuators.clamp`` says). A scaled command beyond the
closed loop's input limit (:data:`auv_mj.limits.INPUT_LIMIT`, 1e9: only with actuator limits
that large) is refused, one ValueError, before anything is stepped.

Reward per env step, at the state after it: ``exp(-eta_e1 / error_scale) - heading (1 -
cos psi_e) / 2 - effort (a_u^2 + a_r^2) / 2`` with eta_e1 = |eta - eta_d| (m) and a the
clipped action; defaults (:class:`RewardWeights`) error_scale = 1 m, heading = 0, effort =
0.1, so a step is worth at most 1 and tracking to 0.1 m earns 0.9 a step.

``terminated`` when the run diverges, as the closed loop defines it (|u| + |v| + |r| >= 50 or
non-finite, or MuJoCo reset an unstable state; ``info["status"] = "diverged"``) or when the
tracking is lost (eta_e1 > ``max_error``, default 50 m: Case 1 starts 22 m off; ``"lost"``);
``truncated`` when t reaches the scenario's ``t_end`` (``"ok"``).

``info`` at every step: ``t`` (s), ``state`` (x, y, psi, u, v, r: the fields of
:class:`auv_mj.plant.PlantState`), ``reference`` (the desired trajectory at t: the fields of
:class:`auv_mj.trajectories.Reference`, plain tuples both), ``tau`` (the applied (tau_u,
tau_r)) and
``status`` ("running", then how the episode ended); with ``metrics=True`` the last step's
info also holds ``metrics``, the closed loop's tracking metrics of the episode
(:func:`auv_mj.outputs.metrics`, without the controller's own estimation metrics).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import gymnasium as gym
import mujoco
import numpy as np
from gymnasium import spaces

from auv_mj import callbacks, loop_step, outputs
from auv_mj.disturbances import Disturbance
from auv_mj.envs import rendering
from auv_mj.limits import INPUT_LIMIT
from auv_mj.plant import Plant
from auv_mj.results import RunResult
from auv_mj.scenario import Scenario, ScenarioError, load_table, resolve, source_dir
from auv_mj.signals import LOOP_SIGNALS, Schema
from auv_mj.simulation import BLOCK_ROWS, hydro_engine
from auv_mj.textio import suggest
from auv_mj.trajectories import Reference, get_trajectory

DEFAULT_PREVIEW = (2.0, 5.0, 10.0)
"""Preview times h (s) of the observation: eta_d(t + h) relative to the vehicle."""

OBS_NAMES = (
    "ex_b", "ey_b", "sin_psi_e", "cos_psi_e", "eu", "ev", "er", "u", "v", "r",
)  # fmt: skip
"""The observation's first entries, before the preview pairs (module docstring)."""

DEFAULT_RANDOM_START = {"position": 1.0, "heading": 0.3, "surge": 0.1}
"""``random_start=True``: uniform offsets of the initial pose and surge speed, +- these
(m on x and y, rad, m/s), drawn from the env's ``np_random``."""

DISTURBANCE_PRESETS = ("scenario", "none", "no_noise")
"""``disturbance=`` names: the scenario's eq. (40) (default), none at all, eq. (40) without
its white noise."""

OPTION_KEYS = (
    "scenario", "overrides", "trajectory", "disturbance", "vehicle", "current", "t_end",
    "noise_seed", "random_start", "record",
)  # fmt: skip
"""What ``reset(options=...)`` may give; each key given replaces the constructor's value of
the same name for that episode only."""

@dataclass(frozen=True)
class RewardWeights:
    """r = exp(-eta_e1 / error_scale) - heading (1 - cos psi_e) / 2 - effort |a|^2 / 2."""

    error_scale: float = 1.0  # m
    heading: float = 0.0
    effort: float = 0.1

    def __post_init__(self) -> None:
        if not (math.isfinite(self.error_scale) and self.error_scale > 0):
            raise ValueError(f"reward error_scale must be > 0 m, got {self.error_scale!r}")
        for name in ("heading", "effort"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0):
                raise ValueError(f"reward weight {name} must be >= 0, got {value!r}")


@dataclass(frozen=True)
class _Config:
    """One episode's configuration: the resolved scenario and what lies beside it."""

    scenario: Scenario
    current: tuple[float, float, float] | None
    noise_seed: int | str | None
    random_start: dict[str, float] | None
    record: str | None


def _as_pairs(overrides: Any) -> list[tuple[str, Any]]:
    if overrides is None:
        return []
    if isinstance(overrides, Mapping):
        return list(overrides.items())
    return [tuple(pair) for pair in overrides]


def _disturbance_overrides(disturbance: Any) -> list[tuple[str, Any]]:
    if disturbance is None or disturbance == "scenario":
        return []
    if disturbance == "none":
        zero = [0.0, 0.0, 0.0]
        return [
            ("disturbance.uncertainty", zero),
            ("disturbance.constant", zero),
            ("disturbance.amplitude", zero),
            ("disturbance.noise", False),
        ]
    if disturbance == "no_noise":
        return [("disturbance.noise", False)]
    if isinstance(disturbance, Mapping):
        return [(f"disturbance.{k}", v) for k, v in disturbance.items()]
    raise ValueError(
        f"disturbance must be one of {DISTURBANCE_PRESETS} or a table of [disturbance] keys "
        f"(eq. (40)'s coefficients), got {disturbance!r}"
    )


def _vehicle_overrides(vehicle: Any) -> list[tuple[str, Any]]:
    if vehicle is None:
        return []
    if isinstance(vehicle, str):
        return [("vehicle.model", vehicle)]
    if isinstance(vehicle, Mapping):
        return [(f"vehicle.{k}", v) for k, v in vehicle.items()]
    raise ValueError(
        f"vehicle must be a registered model name or a table of [vehicle] keys, got {vehicle!r}"
    )


def _plain(value: Any) -> Any:
    """Lists for tuples, floats for numpy scalars: what scenario overrides accept."""
    if isinstance(value, tuple | list | np.ndarray):
        return [_plain(v) for v in value]
    if isinstance(value, np.floating):
        return float(value)
    if isinstance(value, np.integer):
        return int(value)
    return value


def resolve_config(settings: Mapping[str, Any]) -> _Config:
    """The episode configuration of ``settings`` (the keys of :data:`OPTION_KEYS`)."""
    source = settings.get("scenario", "case1")
    overrides = _as_pairs(settings.get("overrides"))
    if settings.get("trajectory") is not None:
        overrides.append(("trajectory", settings["trajectory"]))
    overrides += _disturbance_overrides(settings.get("disturbance"))
    overrides += _vehicle_overrides(settings.get("vehicle"))
    if settings.get("t_end") is not None:
        overrides.append(("t_end", float(settings["t_end"])))
    overrides = [(k, _plain(v)) for k, v in overrides]
    if isinstance(source, Scenario):
        scenario = resolve(source.table, overrides)
    else:
        table, _ = load_table(source)
        scenario = resolve(table, overrides, base_dir=source_dir(source))

    current = settings.get("current")
    if current is not None:
        sequence = isinstance(current, Sequence | np.ndarray) and not isinstance(current, str)
        if not (sequence and len(current) == 3 and all(_real(c) and math.isfinite(c)
                                                       for c in current)):  # fmt: skip
            raise ValueError(
                f"current must be 3 finite numbers (u_c, v_c, r_c), got {current!r:.80}"
            )
        current = tuple(float(c) for c in current)
    noise_seed = settings.get("noise_seed")
    if not (
        noise_seed is None
        or noise_seed == "scenario"
        or (isinstance(noise_seed, int | np.integer) and not isinstance(noise_seed, bool)
            and noise_seed >= 0)
    ):  # fmt: skip
        raise ValueError(
            f"noise_seed must be None (drawn from the env's np_random), 'scenario' or an "
            f"integer >= 0, got {noise_seed!r}"
        )
    random_start = settings.get("random_start")
    if random_start is True:
        random_start = dict(DEFAULT_RANDOM_START)
    elif random_start is False or random_start is None:
        random_start = None
    elif isinstance(random_start, Mapping):
        unknown = sorted(set(random_start) - set(DEFAULT_RANDOM_START))
        if unknown:
            raise ValueError(
                f"random_start: unknown key {unknown[0]!r}"
                f"{suggest(unknown[0], DEFAULT_RANDOM_START)}; allowed: "
                f"{', '.join(DEFAULT_RANDOM_START)}"
            )
        random_start = {k: float(random_start.get(k, 0.0)) for k in DEFAULT_RANDOM_START}
        if not all(math.isfinite(v) and v >= 0 for v in random_start.values()):
            raise ValueError(f"random_start spreads must be >= 0, got {random_start!r}")
    else:
        raise ValueError(
            f"random_start must be True, False/None or a table with keys "
            f"{', '.join(DEFAULT_RANDOM_START)}, got {random_start!r}"
        )
    record = settings.get("record")
    return _Config(
        scenario, current, noise_seed, random_start, None if record is None else str(record)
    )


_ACTION_BOX = (1.0, 1.0)
"""The action space's bounds, (a_u, a_r) in [-1, 1]: an action is clamped to them."""

MAX_PIXELS = 8192
"""Largest width or height of a rendered frame (MuJoCo's offscreen buffer grows to it)."""

MAX_PREVIEW = 64
"""Most preview times an observation holds."""

MAX_PREVIEW_SAMPLES = 100_000
"""Largest preview horizon in control periods (the reference samples kept ahead: 100,000 is
8.3 min at Case 1's 5 ms; each sample is a few hundred bytes)."""


def _real(value: Any) -> bool:
    """A real number: Python's or numpy's, not a bool, a complex or a string."""
    return isinstance(value, int | float | np.integer | np.floating) and not isinstance(
        value, bool | np.bool_
    )


def _preview_times(preview: Any) -> tuple[float, ...]:
    """``preview`` as a tuple of at most :data:`MAX_PREVIEW` finite times >= 0 s."""
    if isinstance(preview, str | bytes) or not isinstance(preview, Sequence | np.ndarray):
        raise ValueError(f"preview must be a sequence of times (s), got {preview!r:.80}")
    if len(preview) > MAX_PREVIEW:
        raise ValueError(f"preview holds {len(preview)} times; at most {MAX_PREVIEW} are allowed")
    if not all(_real(h) and math.isfinite(h) and h >= 0 for h in preview):
        raise ValueError(f"preview times must be finite numbers >= 0 s, got {preview!r:.80}")
    return tuple(float(h) for h in preview)


def _check_horizon(sc: Scenario, action_repeat: int, preview: tuple[float, ...]) -> None:
    """An env step at most an episode long, a preview at most :data:`MAX_PREVIEW_SAMPLES`
    control periods ahead (both set what one step or one reset computes)."""
    steps = round(sc.t_end / sc.timestep)
    if action_repeat > steps:
        raise ValueError(
            f"action_repeat ({action_repeat}) must be at most the episode's {steps} physics "
            f"steps (t_end / simulation.timestep)"
        )
    period = action_repeat * sc.timestep
    if preview and max(preview) / period > MAX_PREVIEW_SAMPLES:
        raise ValueError(
            f"preview reaches {max(preview):g} s ahead, {max(preview) / period:.3g} control "
            f"periods of {period:g} s; at most {MAX_PREVIEW_SAMPLES} are allowed"
        )


def _action(action: Any) -> tuple[float, float]:
    """(a_u, a_r) of an action: 2 finite real numbers (a list, a tuple or an array of shape
    (2,)); anything else is one ValueError saying what came."""
    if isinstance(action, np.ndarray):
        ok = action.shape == (2,) and action.dtype.kind in "fiu"
        values = action.tolist() if ok else None
    else:
        ok = isinstance(action, list | tuple) and len(action) == 2 and all(map(_real, action))
        values = action if ok else None
    if values is not None:
        a_u, a_r = float(values[0]), float(values[1])
        if math.isfinite(a_u) and math.isfinite(a_r):
            return a_u, a_r
    shape = getattr(action, "shape", None)
    what = f"an array of shape {shape} and dtype {action.dtype}" if shape is not None else (
        f"{type(action).__name__} {action!r:.60}"
    )  # fmt: skip
    raise ValueError(
        "action must be 2 finite numbers (tau_u, tau_r scaled to [-1, 1]; a list, a tuple or "
        f"an array of shape (2,)), got {what}"
    )


class TrackingEnv(gym.Env):
    """Track a scenario's desired trajectory with the REMUS 100 plant (module docstring).

    Keyword arguments (each also a ``reset(options=...)`` key, for one episode):

    - ``scenario``: a built-in name (``case1``, the default), a TOML path or a
      :class:`auv_mj.scenario.Scenario`; ``overrides``: ``--set``-like ``{dotted key: value}``
      (or pairs), applied on top (e.g. ``{"initial.pose": [0, -5, 0]}``);
    - ``trajectory``: a registered trajectory name; ``disturbance``: ``"scenario"``,
      ``"none"``, ``"no_noise"`` or a table of ``[disturbance]`` keys; ``vehicle``: a
      registered model name or a table of ``[vehicle]`` keys (coefficients); ``t_end`` (s);
    - ``current``: the water's velocity in the body frame (u_c, v_c, r_c) (m/s, m/s, rad/s),
      through :meth:`auv_mj.plant.Plant.set_current`: damping and Munk terms act on the
      relative velocity, exact for a current constant in the body frame (an earth-fixed
      current would turn with the vehicle; not modelled here); default still water;
    - ``noise_seed``: eq. (40)'s white-noise seed: None (default) draws it from the env's
      ``np_random`` at each reset, ``"scenario"`` takes ``disturbance.seed`` (the paper's
      runs), an integer fixes it;
    - ``random_start``: False (default), True (:data:`DEFAULT_RANDOM_START`) or a table
      ``{"position": m, "heading": rad, "surge": m/s}`` of uniform offsets around the
      scenario's initial pose and surge speed, drawn from ``np_random``;
    - ``record``: a ``.rrd`` path: the episode is recorded there (headless,
      :class:`auv_mj.viz.recording.RunRecorder`); ``{episode}`` in the path is replaced by
      the episode's number.

    Constructor only: ``action_repeat`` (physics steps per env step, default 1),
    ``preview`` (preview times, s), ``max_error`` (m), ``reward`` (:class:`RewardWeights`),
    ``metrics`` (keep the episode's tracking metrics), ``render_mode`` (None or
    ``"rgb_array"``), ``width``, ``height`` (pixels of a rendered frame).
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 20}  # noqa: RUF012

    def __init__(
        self,
        scenario: str | Path | Scenario = "case1",
        overrides: Mapping[str, Any] | Sequence[tuple[str, Any]] | None = None,
        *,
        trajectory: str | None = None,
        disturbance: str | Mapping[str, Any] | None = None,
        vehicle: str | Mapping[str, Any] | None = None,
        current: Sequence[float] | None = None,
        t_end: float | None = None,
        noise_seed: int | str | None = None,
        random_start: bool | Mapping[str, float] | None = None,
        record: str | Path | None = None,
        action_repeat: int = 1,
        preview: Sequence[float] = DEFAULT_PREVIEW,
        max_error: float = 50.0,
        reward: RewardWeights | None = None,
        metrics: bool = False,
        render_mode: str | None = None,
        width: int = 480,
        height: int = 360,
    ):
        super().__init__()
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(
                f"render_mode must be None or one of {self.metadata['render_modes']}, "
                f"got {render_mode!r}"
            )
        if isinstance(action_repeat, bool) or not (
            isinstance(action_repeat, int) and action_repeat >= 1
        ):
            raise ValueError(f"action_repeat must be an integer >= 1, got {action_repeat!r:.80}")
        preview = _preview_times(preview)
        if not (_real(max_error) and math.isfinite(max_error) and max_error > 0):
            raise ValueError(f"max_error must be > 0 m, got {max_error!r:.80}")
        for name, pixels in (("width", width), ("height", height)):
            if not (isinstance(pixels, int | np.integer) and not isinstance(pixels, bool)
                    and 1 <= pixels <= MAX_PIXELS):  # fmt: skip
                raise ValueError(
                    f"{name} must be an integer from 1 to {MAX_PIXELS} pixels, got {pixels!r:.80}"
                )
        self._settings: dict[str, Any] = {
            "scenario": scenario, "overrides": overrides, "trajectory": trajectory,
            "disturbance": disturbance, "vehicle": vehicle, "current": current,
            "t_end": t_end, "noise_seed": noise_seed, "random_start": random_start,
            "record": record,
        }  # fmt: skip
        self._base = resolve_config(self._settings)
        _check_horizon(self._base.scenario, action_repeat, preview)
        self.config = self._base
        """The configuration of the current (or next) episode."""
        self.render_mode = render_mode
        self.width, self.height = int(width), int(height)
        self.action_repeat = action_repeat
        self.preview = preview
        self.max_error = float(max_error)
        self.reward_weights = reward if reward is not None else RewardWeights()
        w = self.reward_weights
        self._weights = (1.0 / w.error_scale, 0.5 * w.heading, 0.5 * w.effort)
        self.keep_metrics = bool(metrics)
        n_obs = len(OBS_NAMES) + 2 * len(preview)
        self.observation_space = spaces.Box(-np.inf, np.inf, (n_obs,), np.float32)
        self.action_space = spaces.Box(-1.0, 1.0, (2,), np.float32)
        self.metadata = {
            **type(self).metadata,
            "render_fps": 1.0 / self.control_period,
        }
        self.plant: Plant | None = None
        self._entered = False  # the plant's callback is registered (an episode runs)
        self._plant_key: tuple | None = None
        self._renderer = None
        self._trail = rendering.Trail(self.control_period)
        self._recorder = None
        self.episode = -1
        self.status = "not reset"
        self._metrics: dict | None = None

    # --- configuration ---------------------------------------------------------------------
    @property
    def scenario(self) -> Scenario:
        """The resolved scenario of the current (or next) episode."""
        return self.config.scenario

    @property
    def control_period(self) -> float:
        """Seconds per env step: ``action_repeat`` x the scenario's ``simulation.timestep``."""
        return self.action_repeat * self.config.scenario.timestep

    @property
    def observation_names(self) -> tuple[str, ...]:
        """The name of each observation entry (module docstring)."""
        return OBS_NAMES + tuple(f"p{ax}_b({h:g}s)" for h in self.preview for ax in "xy")

    def _episode_config(self, options: Mapping[str, Any] | None) -> _Config:
        if not options:
            return self._base
        unknown = sorted(set(options) - set(OPTION_KEYS))
        if unknown:
            raise ValueError(
                f"unknown reset option {unknown[0]!r}{suggest(unknown[0], OPTION_KEYS)}; "
                f"allowed: {', '.join(OPTION_KEYS)}"
            )
        return resolve_config({**self._settings, **options})

    def _plant_for(self, sc: Scenario) -> tuple[Plant, tuple]:
        """The plant an episode of ``sc`` runs on and its key: the env's own if it fits, else a
        new one (not yet the env's: :meth:`reset` installs it once nothing can fail)."""
        engine = hydro_engine(sc)  # compiled hydrodynamics where the scenario asks and can
        key = (sc.vehicle_model.name, sc.vehicle, sc.timestep, sc.integrator, sc.input_limits)
        key += (engine,)
        if self.plant is None or key != self._plant_key:
            plant = Plant.load(
                sc.vehicle,
                vehicle=sc.vehicle_model,
                timestep=sc.timestep,
                integrator=sc.integrator,
                input_limits=sc.input_limits,
                engine=engine,
            )
            if len(plant.actuators) != 2:  # refused before anything of the env changes
                raise ValueError(
                    f"the tracking env drives a vehicle with two inputs (tau_u, tau_r); "
                    f"{sc.vehicle_model.name} has {len(plant.actuators)}"
                )
            return plant, key
        return self.plant, key

    # --- the Gymnasium API -----------------------------------------------------------------
    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        """Start an episode; ``options`` (keys :data:`OPTION_KEYS`) configure this one only."""
        # everything that can refuse the options comes first: a refused reset leaves the env
        # as it was (its episode, if one runs, goes on)
        try:
            config = self._episode_config(options)
        except ScenarioError as exc:
            raise ValueError(str(exc)) from None
        _check_horizon(config.scenario, self.action_repeat, self.preview)
        plant, key = self._plant_for(config.scenario)
        super().reset(seed=seed)
        self._release_callback()
        self._end_recording("interrupted (reset)")
        if plant is not self.plant:
            self._close_renderer()  # a renderer is bound to its model
            self.plant, self._plant_key = plant, key
        self.config = config
        self.noise_seed = self._draw_noise_seed(config)
        self.initial = self._draw_start(config)
        self._start_plant(config.scenario)
        self._start_log(config)
        self._start_preview()
        meas = plant.state
        ref = self._future[0]
        self._meas, self._ref = meas, ref
        self._trail.restart(meas[0], meas[1])
        obs, _, _, _ = self._observe(meas, ref)
        self._hold_callback()
        return obs, self._info()

    def _draw_noise_seed(self, config: _Config) -> int | None:
        """The episode's white-noise seed of eq. (40) (``noise_seed``: drawn from
        ``np_random`` when None, the scenario's for ``"scenario"``, else the integer)."""
        noise_seed = int(self.np_random.integers(2**31)) if config.noise_seed is None else None
        if config.noise_seed == "scenario":
            noise_seed = config.scenario.disturbance.seed
        elif isinstance(config.noise_seed, int | np.integer):
            noise_seed = int(config.noise_seed)
        return noise_seed

    def _draw_start(self, config: _Config) -> tuple[tuple[float, ...], tuple[float, ...]]:
        """(pose, velocity) the episode starts from: the scenario's initial state, moved by
        the uniform offsets of ``random_start`` (drawn from ``np_random``) if any."""
        rng = self.np_random
        init = config.scenario.table["initial"]
        pose, velocity = list(init["pose"]), list(init["velocity"])
        if config.random_start is not None:
            spread = config.random_start
            dx, dy = rng.uniform(-1.0, 1.0, 2) * spread["position"]
            pose = [pose[0] + dx, pose[1] + dy, pose[2] + rng.uniform(-1, 1) * spread["heading"]]
            velocity[0] += rng.uniform(-1.0, 1.0) * spread["surge"]
        return tuple(float(p) for p in pose), tuple(float(v) for v in velocity)

    def _start_plant(self, sc: Scenario) -> None:
        """The plant at the episode's start (:attr:`initial`) with its disturbance (eq. (40),
        seeded with :attr:`noise_seed`) and current; the trajectory, the limits, the
        reference offset of eq. (6) and MuJoCo's warning counters the divergence check
        reads."""
        plant = self.plant
        self.dt = sc.timestep
        self.n_steps = round(sc.t_end / self.dt)
        self.log_every = sc.log_every
        disturbance_params = dataclasses.replace(sc.disturbance, seed=self.noise_seed)
        self.disturbance = Disturbance(disturbance_params, plant.params, sc.t_end)
        plant.set_disturbance(self.disturbance)
        plant.set_current(self.config.current)
        pose, velocity = self.initial
        plant.reset(list(pose), list(velocity))
        self.trajectory = get_trajectory(sc.table["trajectory"])
        self.tau_max = sc.tau_max
        self.ell = sc.controller().reference_offset(sc.controller_params())
        data = plant.data
        self._bad_pos = data.warning[int(mujoco.mjtWarning.mjWARN_BADQPOS)]
        self._bad_acc = data.warning[int(mujoco.mjtWarning.mjWARN_BADQACC)]
        self._warned = self._bad_pos.number + self._bad_acc.number

    def _start_log(self, config: _Config) -> None:
        """The episode's counters, per-step metrics and log (and its recording, if any)."""
        self.k = 0
        self.t = 0.0
        self.episode += 1
        self.status = "running"
        self._message = ""
        self._acc = loop_step.StepMetrics()
        self._tau = (0.0, 0.0)
        self._metrics = None
        self._rows: list[tuple[float, ...]] = []
        self._summary = outputs.MetricsAccumulator() if self.keep_metrics else None
        self._logging = self.keep_metrics or config.record is not None
        if config.record is not None:
            self._start_recording(config.record.replace("{episode}", str(self.episode)))

    def _start_preview(self) -> None:
        """The reference now and at the preview times: one sample per control period ahead
        (eta_d at physics step k is always sample(k dt), as the closed loop samples it), in
        a ring buffer whose head is now."""
        period = self.action_repeat
        self._preview_j = tuple(round(h / self.control_period) for h in self.preview)
        horizon = max(self._preview_j, default=0)
        sample = self.trajectory.sample
        self._future = [sample(j * period * self.dt) for j in range(horizon + 1)]
        self._head = 0

    def step(self, action) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        if self.status != "running":
            raise RuntimeError(
                f"step() after the episode ended ({self.status}) or before reset(): call reset()"
            )
        a_u, a_r = _action(action)
        a_u, a_r = loop_step.clamp(a_u, a_r, _ACTION_BOX)
        u_max, r_max = self.tau_max
        tau_u, tau_r = a_u * u_max, a_r * r_max
        if not loop_step.command_ok(tau_u, tau_r):  # only with limits beyond the input limit
            raise ValueError(
                f"the action scaled to the actuators' limits, (tau_u, tau_r) = ({tau_u:g}, "
                f"{tau_r:g}), is beyond the plant's input limit {INPUT_LIMIT:g}: lower "
                "actuators.tau_u_max and actuators.tau_r_max"
            )
        self._physics(tau_u, tau_r)
        meas, ref = self.plant.state, self._advance_preview()
        self._meas, self._ref = meas, ref
        if self.render_mode is not None:
            self._trail.add(meas[0], meas[1])
        obs, eta_e1, cos_e, finite = self._observe(meas, ref)
        inv_scale, half_heading, half_effort = self._weights
        reward = (
            math.exp(-eta_e1 * inv_scale)
            - half_heading * (1.0 - cos_e)
            - half_effort * (a_u * a_u + a_r * a_r)
        )
        terminated = truncated = False
        code = self._state_code(meas, finite)
        if code != loop_step.CONTINUE:
            terminated, self.status = True, "diverged"
            self._message = self._divergence_message(meas, code)
            obs = np.nan_to_num(obs)
            reward = 0.0 if not math.isfinite(reward) else reward
        elif not eta_e1 <= self.max_error:
            terminated, self.status = True, "lost"
            self._message = (
                f"tracking lost at t = {self.t:.3f} s: eta_e1 = {eta_e1:.3g} m > max_error = "
                f"{self.max_error:g} m"
            )
        elif self.k >= self.n_steps:
            truncated, self.status = True, "ok"
        info = self._info()
        if terminated or truncated:
            self._finish_episode(info)
        return obs, reward, terminated, truncated, info

    def _physics(self, tau_u: float, tau_r: float) -> None:
        """The env step's ``action_repeat`` physics steps with (tau_u, tau_r) held, each as
        the closed loop's (:func:`auv_mj.simulation.run`): the disturbance's noise latched, a
        log row every ``log_every``-th step (:func:`auv_mj.loop_step.loop_row`), then
        ``mj_step``; the per-step metrics (:func:`auv_mj.loop_step.accumulate`) once for
        them all: the held command adds nothing to the total variation after the first,
        and the action box keeps it within the caps, so none of them is above the limits."""
        plant = self.plant
        model, data = plant.model, plant.data
        ctrl = data.ctrl
        ctrl[0] = tau_u
        ctrl[1] = tau_r
        self._tau = (tau_u, tau_r)
        dt, k, hold, mj_step = self.dt, self.k, self.disturbance.hold, mujoco.mj_step
        self._acc = loop_step.accumulate(self._acc, tau_u, tau_r, self.tau_max)
        meas, ref = self._meas, self._ref
        if not callbacks.installed():  # e.g. removed by someone's set_mjcb_control(None)
            callbacks.ensure_installed()
        try:
            for i in range(self.action_repeat):
                t = k * dt
                if i:
                    meas = None  # read only where a row is logged
                hold(t)
                if self._logging and k % self.log_every == 0:
                    if meas is None:
                        meas, ref = plant.state, self.trajectory.sample(t)
                    self._log_row(t, meas, ref, tau_u, tau_r)
                mj_step(model, data)
                k += 1
        except BaseException:
            self.status = "error"
            self._release_callback()
            self._end_recording("error")
            raise
        self.k = k
        self.t = k * dt

    def _advance_preview(self) -> Reference:
        """The preview ring buffer one control period on (its new far end sampled); returns
        the reference now, sample(k dt)."""
        future, head = self._future, self._head
        n_future = len(future)
        far = self.k + (n_future - 1) * self.action_repeat  # the physics step sampled
        future[head] = self.trajectory.sample(far * self.dt)
        self._head = head = head + 1 if head + 1 < n_future else 0
        return future[head]

    def _state_code(self, meas, finite: bool) -> int:
        """:data:`auv_mj.loop_step.RESET` when MuJoCo reset an unstable state during the
        step, :data:`~auv_mj.loop_step.DIVERGED` when the state ran away or is not finite
        (:func:`auv_mj.loop_step.state_ok`), else :data:`~auv_mj.loop_step.CONTINUE`."""
        if self._bad_pos.number + self._bad_acc.number != self._warned:
            return loop_step.RESET
        u, v, r = meas[3:]
        ok = loop_step.state_ok(u, v, r) and finite
        return loop_step.CONTINUE if ok else loop_step.DIVERGED

    def _divergence_message(self, meas, code: int) -> str:
        u, v, r = meas[3:]
        message = f"the state diverged at t = {self.t:.3f} s (u, v, r = {u:.3g}, {v:.3g}, {r:.3g})"
        if code == loop_step.RESET:
            message += " (MuJoCo reset an unstable state)"
        return message

    def _observe(self, meas, ref: Reference) -> tuple[np.ndarray, float, float, bool]:
        """(observation, eta_e1, cos psi_e, state finite) at state ``meas``, reference ``ref``."""
        x, y, psi, u, v, r = meas
        c, s = math.cos(psi), math.sin(psi)
        dx, dy = ref.x - x, ref.y - y
        xd, yd = ref.x_dot, ref.y_dot
        speed = math.hypot(xd, yd)
        cd, sd = (xd / speed, yd / speed) if speed > 0.0 else (1.0, 0.0)  # psi_d
        sin_e, cos_e = s * cd - c * sd, c * cd + s * sd  # psi - psi_d
        values = [
            c * dx + s * dy, -s * dx + c * dy, sin_e, cos_e,
            c * xd + s * yd - u, -s * xd + c * yd - v, ref.r_d - r, u, v, r,
        ]  # fmt: skip
        future, head = self._future, self._head
        n_future = len(future)
        for j in self._preview_j:
            p = future[(head + j) % n_future]
            px, py = p.x - x, p.y - y
            values.append(c * px + s * py)
            values.append(-s * px + c * py)
        obs = np.array(values, dtype=np.float32)
        finite = math.isfinite(x + y + psi + u + v + r)
        return obs, math.hypot(dx, dy), cos_e, finite

    def _info(self) -> dict[str, Any]:
        # plain tuples, not the NamedTuples: vector envs and SB3 deep-copy every info, and a
        # NamedTuple's deepcopy costs about as much as the env step itself
        return {
            "t": self.t,
            "state": tuple(self._meas),
            "reference": tuple(self._ref),
            "tau": self._tau,
            "status": self.status,
        }

    # --- episode log: metrics and recording ------------------------------------------------
    def _log_row(self, t: float, meas, ref: Reference, tau_u: float, tau_r: float) -> None:
        """One row of the closed loop's :data:`auv_mj.signals.LOOP_SIGNALS`
        (:func:`auv_mj.loop_step.loop_row`)."""
        tau_d = self.disturbance(t, meas[3:])
        self._rows.append(loop_step.loop_row(t, meas, ref, self.ell, tau_u, tau_r, tau_d))
        if len(self._rows) == BLOCK_ROWS:
            self._flush_rows()

    def _flush_rows(self) -> None:
        if not self._rows:
            return
        table = np.array(self._rows, dtype=float)
        self._rows = []
        block = {s.name: table[:, i] for i, s in enumerate(LOOP_SIGNALS)}
        if self._summary is not None:
            self._summary(block)
        if self._recorder is not None:
            self._recorder.log_block(block)

    def episode_metrics(self) -> dict | None:
        """The closed loop's metrics of the last finished episode (``metrics=True``), as
        :func:`auv_mj.outputs.metrics` computes them from the same logged signals; None
        before one has finished or without ``metrics``. ``wall_time`` is not measured."""
        return self._metrics

    def _compute_metrics(self) -> dict:
        acc = self._acc
        result = RunResult(
            scenario=self.config.scenario,
            columns=None,
            steps=self.k,
            status=self.status,
            message=self._message,
            wall_time=0.0,
            limit_time=(acc.over_u * self.dt, acc.over_r * self.dt),
            total_variation=(acc.tv_u, acc.tv_r),
            summary=self._summary if self._summary is not None else outputs.MetricsAccumulator(),
        )
        out = outputs.metrics(result)
        out["controller"] = "env policy"
        out["wall_time"] = out["realtime_factor"] = None
        return out

    def _finish_episode(self, info: dict[str, Any]) -> None:
        self._release_callback()
        self._flush_rows()
        if self._summary is not None or self._recorder is not None:
            self._metrics = self._compute_metrics()
            if self._summary is not None:
                info["metrics"] = self._metrics
        self._end_recording(self.status)

    def _start_recording(self, path: str) -> None:
        from auv_mj.viz.recording import RunRecorder  # viz stays out of the physics core

        sc = self.config.scenario
        u_max, r_max = sc.tau_max
        info: dict[str, Any] = {
            "label": f"{sc.name} (env, episode {self.episode})",
            "controller": "env policy",
            "tau_u_max": u_max,
            "tau_r_max": r_max,
            "noise_seed": self.noise_seed,
            "control_period": self.control_period,
            "schema": Schema.of(),
            "hull_mesh": sc.vehicle_model.hull_mesh,
            "scenario": sc.to_toml(),
        }
        if self.ell > 0:
            info["l"] = self.ell
        self._recorder = RunRecorder(Path(path), info)

    def _end_recording(self, status: str) -> None:
        """Finish the episode's recording (if any) with ``status``; an interrupted one
        gets the rows logged so far and no metrics."""
        if self._recorder is None:
            return
        interrupted = status.startswith("interrupted")
        if interrupted:
            self._flush_rows()
        recorder, self._recorder = self._recorder, None
        recorder.finish(None if interrupted else self._metrics, status=status)

    # --- rendering -------------------------------------------------------------------------
    def render(self) -> np.ndarray | None:
        """An RGB frame (height x width x 3, uint8): the hull, the desired path around now,
        the desired point, the tracking error and the trail, from a camera that keeps them in
        view (:mod:`auv_mj.envs.rendering`); offscreen on a machine without a display
        (:data:`auv_mj.envs.rendering.RENDER_HELP`)."""
        if self.render_mode is None:
            gym.logger.warn("render() called without a render_mode (use render_mode='rgb_array')")
            return None
        if self.plant is None:
            raise RuntimeError("render() before reset()")
        if self._renderer is None:
            self._renderer = rendering.make_renderer(self.plant.model, self.height, self.width)
        path = rendering.desired_path(self.trajectory.sample, self.t)
        desired = (self._ref.x, self._ref.y)
        return rendering.draw(
            self._renderer, self.plant.data, self._meas, desired, path, self._trail
        )

    def _close_renderer(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None

    def close(self) -> None:
        self._release_callback()
        self._end_recording("interrupted (closed)")
        self._close_renderer()
        super().close()

    def __del__(self) -> None:
        try:
            self._release_callback()
        except Exception:  # at interpreter exit the modules may be gone
            pass

    # --- the plant's callback --------------------------------------------------------------
    def _hold_callback(self) -> None:
        """Register the plant's hydrodynamics callback for the episode (``with plant:`` from
        reset to the episode's end: registering it at every step would cost more than the
        step itself with the compiled hydrodynamics)."""
        if not self._entered:
            self.plant.__enter__()
            self._entered = True

    def _release_callback(self) -> None:
        if getattr(self, "_entered", False):
            self._entered = False
            self.plant.__exit__(None, None, None)
