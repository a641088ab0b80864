"""The compiled closed loop: :func:`auv_mj.simulation.run`'s step, with no Python between
log blocks.

:func:`advance` is the body of the Python loop in :mod:`auv_mj.simulation`, statement for
statement: measure, check for divergence, sample the trajectory, latch the noise, step the
controller, clamp, check the command, apply it, accumulate the per-step metrics, log every
``log_every``-th step, ``mj_step`` (whose control callback is the compiled hydrodynamics of
:mod:`auv_mj.native.hydro`). It returns to Python when a block of rows is full, at every
``stop``/progress poll point and when the run ends, so the driver in
:mod:`auv_mj.simulation` hands blocks to the sinks and polls ``stop()`` at exactly the steps
the Python loop does, and the two engines write the same rows (``tests/test_native.py``).

Components with a compiled form are registered in :data:`CONTROLLERS` and
:data:`TRAJECTORIES` (by class); :func:`plan` says whether a scenario's are all there.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import mujoco
import numpy as np
from numba import types

from auv_mj.disturbances import Disturbance
from auv_mj.native import ffi, hydro, kernels
from auv_mj.native.compile import (
    BAD_QACC_OFFSET,
    BAD_QPOS_OFFSET,
    as_pointer,
    int32_at,
    jit,
    mj_step,
)

# codes advance() returns
CONTINUE, FULL, DONE, DIVERGED, RESET, RUNAWAY = 0, 1, 2, 3, 4, 5
BAD_QPOS, BAD_QACC = mujoco.mjtWarning.mjWARN_BADQPOS, mujoco.mjtWarning.mjWARN_BADQACC
ACC_SIZE = 7  # over_u, over_r, tv_u, tv_r, prev_u, prev_r, has_prev
TWO_PI = 2.0 * math.pi


# C99's remainder() is the exact IEEE remainder, as Python's math.remainder
_remainder = types.ExternalFunction("remainder", types.float64(types.float64, types.float64))


@jit
def wrap_angle(a):
    """:func:`auv_mj.signals.wrap_angle`: to (-pi, pi]."""
    w = _remainder(a, TWO_PI)
    return math.pi if w == -math.pi else w


@jit
def advance(
    m, d, step_first, k, n_steps, return_at, dt, log_every,
    qpos, qvel, ctrl, warned, ctx, noise, ts,
    traj_kind, tp, ctl_kind, cp, cstate,
    clamp, caps, acc, buf, rows, pv, dp, ell, speed_limit, input_limit, out,
):  # fmt: skip
    """Run steps k, k+1, ... (stepping MuJoCo first if ``step_first``) until a return point:
    the step ``return_at`` (after its logging, before its ``mj_step``), a full ``buf``, the
    end, or a divergence. Returns (k, rows, code); ``out`` holds the state or command that
    diverged."""
    mp, dp_ = as_pointer(m), as_pointer(d)
    last = noise.shape[0] - 1
    lc = np.zeros(kernels.LOG_SIZE)
    log_width = buf.shape[1] - 20
    stepping = step_first
    while True:
        if stepping:
            mj_step(mp, dp_)
            k += 1
        stepping = True
        if k == n_steps:
            return k, rows, DONE
        t = k * dt
        x, y, psi = qpos[0], qpos[1], qpos[2]
        xd, yd, r = qvel[0], qvel[1], qvel[2]
        c, s = math.cos(psi), math.sin(psi)
        u = c * xd + s * yd
        v = -s * xd + c * yd
        # MuJoCo resets the state when it finds it unstable (a warning, no error)
        reset = int32_at(d + BAD_QPOS_OFFSET) + int32_at(d + BAD_QACC_OFFSET) != warned
        if not (abs(u) + abs(v) + abs(r) < speed_limit) or reset:
            out[0], out[1], out[2], out[3], out[4], out[5] = x, y, psi, u, v, r
            return k, rows, RESET if reset else DIVERGED
        ref = kernels.sample(traj_kind, t, tp)
        i = kernels.noise_row(t, ts, last)
        n1, n2, n3 = noise[i, 0], noise[i, 1], noise[i, 2]
        ctx[hydro.NOISE], ctx[hydro.NOISE + 1], ctx[hydro.NOISE + 2] = n1, n2, n3
        logging = k % log_every == 0
        d1 = d2 = d3 = 0.0
        if logging:  # Disturbance.__call__(t, (u, v, r)) on the plant's vehicle
            fu, fv, fr = kernels.f_uvr(u, v, r, pv)
            d1, d2, d3 = kernels.eq40(t, fu, fv, fr, dp, n1, n2, n3)
        meas = (x, y, psi, u, v, r)
        tau_u, tau_r = kernels.control(ctl_kind, meas, ref, cstate, cp, dt, lc, pv, (d1, d2, d3))
        if clamp[0] != 0.0:
            tau_u = min(max(tau_u, -clamp[1]), clamp[1])
            tau_r = min(max(tau_r, -clamp[2]), clamp[2])
        if not (abs(tau_u) < input_limit and abs(tau_r) < input_limit):
            out[0], out[1] = tau_u, tau_r
            return k, rows, RUNAWAY
        ctrl[0] = tau_u
        ctrl[1] = tau_r
        if abs(tau_u) > caps[0]:
            acc[0] += 1.0
        if abs(tau_r) > caps[1]:
            acc[1] += 1.0
        if acc[6] != 0.0:
            acc[2] += abs(tau_u - acc[4])
            acc[3] += abs(tau_r - acc[5])
        acc[4], acc[5], acc[6] = tau_u, tau_r, 1.0
        full = False
        if logging:
            rx, ry = ref[0], ref[1]
            psi_d = math.atan2(ref[3], ref[2])
            x_r, y_r = x + ell * c, y + ell * s
            row = buf[rows]
            row[0], row[1], row[2], row[3], row[4], row[5], row[6] = t, x, y, psi, u, v, r
            row[7], row[8], row[9], row[10], row[11] = rx, ry, psi_d, x_r, y_r
            row[12], row[13] = tau_u, tau_r
            # row[14], row[15]: the tracking errors, by Compiled.finish (CPython's hypot)
            row[16] = wrap_angle(psi - psi_d)
            row[17], row[18], row[19] = d1, d2, d3
            for j in range(log_width):
                row[20 + j] = lc[j]
            rows += 1
            full = rows == buf.shape[0]
        if full or k == return_at:
            return k, rows, FULL if full else CONTINUE


# --- which components have a compiled form ------------------------------------------------------


@dataclass(frozen=True)
class NativeController:
    kind: int  # kernels.CT, kernels.SMC
    pack: Callable  # params -> float64 array (kernels.CONTROLLER_SIZE)


@dataclass(frozen=True)
class NativeTrajectory:
    kind: int
    pack: Callable


CONTROLLERS: dict[type, NativeController] = {}
"""Controller class -> its compiled form (filled by :func:`register_controller`)."""
TRAJECTORIES: dict[type, NativeTrajectory] = {}
"""Trajectory class -> its compiled form."""


def register_controller(cls: type, form: NativeController) -> None:
    CONTROLLERS[cls] = form


def register_trajectory(cls: type, form: NativeTrajectory) -> None:
    TRAJECTORIES[cls] = form


def _register_builtins() -> None:
    from auv_mj.controllers.ct import CT
    from auv_mj.controllers.ct_aw import CTAW
    from auv_mj.controllers.smc import SMC
    from auv_mj.trajectories import LineThenCircle, Sinusoid

    register_controller(CT, NativeController(kernels.CT, kernels.pack_ct))
    register_controller(SMC, NativeController(kernels.SMC, kernels.pack_smc))
    register_controller(CTAW, NativeController(kernels.CT_AW, kernels.pack_ct_aw))
    register_trajectory(Sinusoid, NativeTrajectory(kernels.SINUSOID, kernels.pack_sinusoid))
    register_trajectory(
        LineThenCircle, NativeTrajectory(kernels.LINE_THEN_CIRCLE, kernels.pack_line_then_circle)
    )


_register_builtins()


def missing(controller, trajectory, disturbance, plant) -> str | None:
    """Why the compiled loop cannot run these components (None: it can)."""
    if type(controller) not in CONTROLLERS:
        return f"controller {type(controller).__name__} has no compiled form"
    if type(trajectory) not in TRAJECTORIES:
        return f"trajectory {trajectory!r} has no compiled form"
    if not plant.hydro.planar:
        return "the compiled loop steers the planar hull only (x, y, psi; u, v, r)"
    if not plant.hydro.native_ready:
        return "the plant's hydrodynamics have no compiled form"
    if type(disturbance) is not Disturbance:
        return "the disturbance has no compiled form (only eq. (40)'s Disturbance has)"
    return None


class Compiled:
    """One run's arrays for :func:`advance`, built from the objects the Python loop uses
    (the plant, the controller and its params, the trajectory, the disturbance)."""

    def __init__(self, plant, controller, params, trajectory, disturbance, scenario, width):
        from auv_mj.simulation import INPUT_LIMIT, SPEED_LIMIT

        form = CONTROLLERS[type(controller)]
        path = TRAJECTORIES[type(trajectory)]
        data = plant.data
        self._m, self._d = plant.model._address, data._address
        self._qpos, self._qvel, self._ctrl = data.qpos, data.qvel, data.ctrl
        warnings = data.warning
        self._warned = sum(warnings[int(w)].number for w in (BAD_QPOS, BAD_QACC))
        self._ctx = plant.hydro.native.array
        self._noise = np.ascontiguousarray(disturbance.samples, dtype=float)
        self._ts = float(disturbance.params.noise_sample_time)
        self._traj = (path.kind, path.pack(trajectory))
        self._ctl = (form.kind, form.pack(params))
        self._cstate = np.array(controller.initial_state(params), dtype=float)
        limits = scenario.input_limits
        self._clamp = np.array([0.0, 0.0, 0.0] if limits is None else [1.0, *limits])
        self._caps = np.array(scenario.tau_max, dtype=float)
        self.acc = np.zeros(ACC_SIZE)
        self._pv = kernels.pack_vehicle(disturbance.vehicle)
        self._dp = kernels.pack_disturbance(disturbance.params)
        self._ell = float(controller.reference_offset(params))
        self._dt = scenario.timestep
        self._n = round(scenario.t_end / self._dt)
        self._log_every = scenario.log_every
        self._limits = (float(SPEED_LIMIT), float(INPUT_LIMIT))
        if width - 20 > kernels.LOG_SIZE:
            raise ValueError(
                f"the compiled loop logs at most {kernels.LOG_SIZE} controller signals"
            )
        self.out = np.zeros(6)

    def advance(self, step_first: bool, k: int, buf, rows: int, poll_every: int, polled: bool):
        """Steps from k (after ``mj_step`` if ``step_first``) to the next poll point (a
        multiple of ``poll_every``, if ``polled``), a full ``buf``, the end or a divergence."""
        if step_first:
            k_next = k + 1
        else:
            k_next = k
        return_at = -(-k_next // poll_every) * poll_every if polled else self._n
        if not advance.signatures:  # the first call compiles or loads: one process at a time
            with ffi.compile_lock():
                return self._advance(step_first, k, buf, rows, return_at)
        return self._advance(step_first, k, buf, rows, return_at)

    def _advance(self, step_first: bool, k: int, buf, rows: int, return_at: int):
        return advance(
            self._m, self._d, step_first, k, self._n, return_at, self._dt, self._log_every,
            self._qpos, self._qvel, self._ctrl, self._warned, self._ctx, self._noise, self._ts,
            self._traj[0], self._traj[1], self._ctl[0], self._ctl[1], self._cstate,
            self._clamp, self._caps, self.acc, buf, rows, self._pv, self._dp, self._ell,
            self._limits[0], self._limits[1], self.out,
        )  # fmt: skip

    @staticmethod
    def finish(buf: np.ndarray, start: int, stop: int) -> None:
        """Fill the tracking-error columns of rows [start, stop) with CPython's math.hypot
        (correctly rounded by 3.11's own algorithm; numba's, numpy's and the C library's
        round differently in the last bit for about 0.5 % of arguments, and the engines are
        meant to write the same bytes). The differences are IEEE subtractions, the same in
        numpy as in Python."""
        rows = buf[start:stop]
        x, y, xd, yd, xr, yr = (rows[:, i] for i in (1, 2, 7, 8, 10, 11))
        hypot = math.hypot
        rows[:, 14] = list(map(hypot, (x - xd).tolist(), (y - yd).tolist()))
        rows[:, 15] = list(map(hypot, (xr - xd).tolist(), (yr - yd).tolist()))

    def accumulated(self) -> tuple[int, int, float, float]:
        """(over_u, over_r, tv_u, tv_r): the per-step metrics the Python loop accumulates."""
        a = self.acc
        return int(a[0]), int(a[1]), float(a[2]), float(a[3])
