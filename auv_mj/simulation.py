"""The closed loop: a controller from ``controllers/`` driving the MuJoCo plant, every step.

At every physics step k (time t = k dt): measure the plant state, sample the desired
trajectory, latch the disturbance noise, call the controller's ``step`` (its own states,
xi and tau_c for CT, advance by forward Euler over the step with the measurement held, as
:mod:`controllers.ct` documents), apply the command (held over the step, clamped if the
scenario's actuators clamp), log every ``log_every``-th step, then ``mj_step``. The
disturbance of eq. (40) itself is evaluated inside the hydrodynamics callback at every
integrator stage.

Logged samples are kept in preallocated columns and handed to ``sink`` in blocks, so a run
can stream them (the Rerun recorder does); metrics that must see every step (time above the
actuator limits, total variation of the inputs) are accumulated in the loop.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field

import mujoco
import numpy as np

from auv_mj.disturbances import Disturbance
from auv_mj.plant import Plant
from auv_mj.scenario import Scenario
from auv_mj.trajectories import get_trajectory
from controllers import ct, smc
from controllers.transform import delta_from_body

BASE_COLUMNS = (
    "t", "x", "y", "psi", "u", "v", "r", "x_d", "y_d", "psi_d", "x_r", "y_r",
    "tau_u", "tau_r", "eta_e1", "eta_e2", "psi_e", "tau_d1", "tau_d2", "tau_d3",
)  # fmt: skip
CT_COLUMNS = ("tau_cu", "tau_cr", "dhat_x", "dhat_y", "delta_x", "delta_y")
SMC_COLUMNS = ("s1", "s2")
UNITS = {
    "t": "s", "x": "m", "y": "m", "psi": "rad", "u": "m/s", "v": "m/s", "r": "rad/s",
    "x_d": "m", "y_d": "m", "psi_d": "rad", "x_r": "m", "y_r": "m", "tau_u": "N",
    "tau_r": "N m", "eta_e1": "m", "eta_e2": "m", "psi_e": "rad", "tau_d1": "N",
    "tau_d2": "N", "tau_d3": "N m", "tau_cu": "N", "tau_cr": "N m", "dhat_x": "m/s^2",
    "dhat_y": "m/s^2", "delta_x": "m/s^2", "delta_y": "m/s^2", "s1": "m/s", "s2": "m/s^2",
}  # fmt: skip

SPEED_LIMIT = 50.0  # m/s or rad/s: beyond this the state has run away (REMUS cruises at 1.5)
BLOCK_ROWS = 2000

Block = Mapping[str, np.ndarray]


def columns_for(kind: str) -> tuple[str, ...]:
    return BASE_COLUMNS + (CT_COLUMNS if kind == "ct" else SMC_COLUMNS)


def wrap_angle(a: float) -> float:
    """Wrap to (-pi, pi]."""
    w = math.remainder(a, 2.0 * math.pi)
    return math.pi if w == -math.pi else w


@dataclass
class RunResult:
    """What a run produced: logged columns, per-step accumulators, status and timings."""

    scenario: Scenario
    columns: dict[str, np.ndarray]
    steps: int
    status: str  # "ok" | "diverged" | "interrupted"
    message: str = ""
    wall_time: float = 0.0
    limit_time: tuple[float, float] = (0.0, 0.0)  # s above |tau_u|max, |tau_r|max
    total_variation: tuple[float, float] = (0.0, 0.0)  # sum |delta tau| over all steps
    extra: dict = field(default_factory=dict)

    @property
    def sim_time(self) -> float:
        return self.steps * self.scenario.timestep


class _Controller:
    """Binds a controller module's pure step to one run's parameters and logging columns."""

    def __init__(self, scenario: Scenario):
        self.kind = scenario.kind
        self.params = scenario.controller_params()
        module = ct if self.kind == "ct" else smc
        self.step = module.step
        self.state = module.initial_state(self.params)
        self.ell = self.params.l if self.kind == "ct" else 0.0  # SMC: reference point = vehicle


def run(
    scenario: Scenario,
    *,
    sink: Callable[[Block], None] | None = None,
    progress: Callable[[float], None] | None = None,
    stop: Callable[[], bool] | None = None,
    plant: Plant | None = None,
) -> RunResult:
    """Simulate ``scenario``; returns a :class:`RunResult`.

    ``sink(block)`` receives logged samples in blocks as the run goes; ``progress(t)`` is
    called about every 2 % of the run; ``stop()`` is polled as often and ends the run early
    (status ``interrupted``) when it returns True. The run also stops, status ``diverged``,
    when the state becomes non-finite or a speed exceeds :data:`SPEED_LIMIT`.
    """
    dt = scenario.timestep
    n_steps = round(scenario.t_end / dt)
    log_every = scenario.log_every
    if plant is None:
        plant = Plant.load(
            scenario.vehicle,
            timestep=dt,
            integrator=scenario.integrator,
            input_limits=scenario.input_limits,
        )
    vehicle = plant.params
    disturbance = Disturbance(scenario.disturbance, vehicle, scenario.t_end)
    plant.set_disturbance(disturbance)
    init = scenario.table["initial"]
    plant.reset(init["pose"], init["velocity"])
    trajectory = get_trajectory(scenario.table["trajectory"])
    controller = _Controller(scenario)
    kind, ell, params = controller.kind, controller.ell, controller.params
    step_controller = controller.step
    cstate = controller.state
    limits = scenario.input_limits
    u_max, r_max = scenario.tau_max

    names = columns_for(kind)
    n_rows = (n_steps + log_every - 1) // log_every
    buf = np.empty((n_rows, len(names)))
    rows = 0
    flushed = 0
    prev_u = prev_r = None
    over_u = over_r = 0
    tv_u = tv_r = 0.0
    status, message = "ok", ""
    check_every = max(1, n_steps // 50)
    model, data = plant.model, plant.data
    mj_step = mujoco.mj_step
    wall0 = time.perf_counter()

    def flush(upto: int) -> None:
        nonlocal flushed
        if sink is not None and upto > flushed:
            sink({name: buf[flushed:upto, i] for i, name in enumerate(names)})
        flushed = upto

    k = 0
    with plant:
        for k in range(n_steps):
            t = k * dt
            meas = plant.state
            x, y, psi, u, v, r = meas
            if not (abs(u) + abs(v) + abs(r) < SPEED_LIMIT):  # also catches NaN
                status = "diverged"
                message = (
                    f"state ran away at t = {t:.3f} s (u, v, r = {u:.3g}, {v:.3g}, {r:.3g}); "
                    "likely cause: gains or timestep outside the stable range"
                )
                break
            ref = trajectory.sample(t)
            disturbance.hold(t)
            command, cstate, info = step_controller(meas, ref, cstate, params, dt)
            tau_u, tau_r = command
            if limits is not None:
                tau_u = min(max(tau_u, -limits[0]), limits[0])
                tau_r = min(max(tau_r, -limits[1]), limits[1])
            plant.set_input(tau_u, tau_r)
            # per-step metrics: time above the limits, total variation (chattering)
            if abs(tau_u) > u_max:
                over_u += 1
            if abs(tau_r) > r_max:
                over_r += 1
            if prev_u is not None:
                tv_u += abs(tau_u - prev_u)
                tv_r += abs(tau_r - prev_r)
            prev_u, prev_r = tau_u, tau_r

            if k % log_every == 0:
                c, s = math.cos(psi), math.sin(psi)
                x_r, y_r = x + ell * c, y + ell * s
                psi_d = ref.psi_d
                d1, d2, d3 = disturbance(t, u, v, r)
                row = [
                    t, x, y, psi, u, v, r, ref.x, ref.y, psi_d, x_r, y_r, tau_u, tau_r,
                    math.hypot(x - ref.x, y - ref.y), math.hypot(x_r - ref.x, y_r - ref.y),
                    wrap_angle(psi - psi_d), d1, d2, d3,
                ]  # fmt: skip
                if kind == "ct":
                    dx, dy = delta_from_body(psi, (d1, d2, d3), ell, vehicle)
                    row += [*info.tau_c, *info.delta_hat, dx, dy]
                else:
                    row += [info.S1, info.S2]
                buf[rows] = row
                rows += 1
                if rows - flushed >= BLOCK_ROWS:
                    flush(rows)
            if k % check_every == 0:
                if progress is not None:
                    progress(t)
                if stop is not None and stop():
                    status, message = "interrupted", f"interrupted at t = {t:.3f} s"
                    break
            mj_step(model, data)
        else:
            k = n_steps
    flush(rows)
    wall = time.perf_counter() - wall0
    return RunResult(
        scenario=scenario,
        columns={name: buf[:rows, i] for i, name in enumerate(names)},
        steps=k,
        status=status,
        message=message,
        wall_time=wall,
        limit_time=(over_u * dt, over_r * dt),
        total_variation=(tv_u, tv_r),
    )
