"""Contraction-theory (CT) saturated controller with disturbance observer, eqs. (15), (18)-(26).

A dynamic controller in the Drake style: own state ``(xi_x, xi_y, tau_cu, tau_cr)``
(:class:`CTState`), a continuous-time :func:`derivative`, an :func:`output` that depends only on
the own state, and a forward-Euler :func:`step` the simulator calls once per physics step.

    e2    = eta_1 - eta_d,   e2' = eta_2 - eta_d'                               (18)
    S     = e2' + K2 e2                                                        (18)
    Delta_hat = xi + K1 eta_2,  xi' = -K1 (Phi + g sigma(tau_c) + Delta_hat)   (15)
    mu tau_c' = -g^T (K3 S + Phi + Delta_hat + g sigma(tau_c) - eta_d'' + K2 e2')  (26)
    tau   = sigma(tau_c, tau_max)                                              (26)

Units: SI. eta in m, eta' in m/s, Phi/Delta in m/s^2, tau_cu and tau_u in N, tau_cr and tau_r
in N m, gains K1, K2, K3 in 1/s. ``mu`` is the paper's scalar; dimensionally it is s/kg^2 in
the surge row of (26) and s/(kg m)^2 in the yaw row, so only its number is meaningful.
``meas`` is the plant state ``(x, y, psi, u, v, r)`` (m, m, rad, m/s, m/s, rad/s); ``ref`` a
:class:`auv_mj.trajectories.Reference`. See ``docs/controllers.md`` for the derivation.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from dataclasses import dataclass
from functools import cached_property
from typing import NamedTuple

from auv_mj.controllers import observer
from auv_mj.controllers.base import Controller, LogContext, check_params, context, param
from auv_mj.controllers.registry import register
from auv_mj.controllers.saturation import sigma
from auv_mj.controllers.transform import delta_from_body, transform

from auv_mj.params import REMUS100, VehicleParams
from auv_mj.signals import Panel, Signal
from auv_mj.trajectories import Reference

Vec2 = tuple[float, float]


@dataclass(frozen=True)
class CTParams:
    """Gains of eqs. (6), (15), (18), (21)/(26) and the actuator limits of eq. (5).

    The declared gains are the scenario's ``[controller]`` keys (defaults: :data:`CASE1`);
    ``tau_u_max``, ``tau_r_max`` come from ``[actuators]``; ``vehicle`` is the model the
    controller assumes (Phi and g); the plant may differ.
    """

    l: float = param(unit="m", doc="reference-point distance ahead of the hull, eq. (6)")  # noqa: E741
    K1: float = param(unit="1/s", doc="disturbance-observer gain, eq. (15)")
    K2: float = param(unit="1/s", doc="tracking-error gain of S, eq. (18)")
    K3: float = param(unit="1/s", doc="gain on S in the fast subsystem, eq. (21)")
    mu: float = param(unit="-", doc="singular-perturbation parameter, eq. (21)")
    tau_u_max: float = context("tau_u_max")  # N, eq. (5)
    tau_r_max: float = context("tau_r_max")  # N m, eq. (5)
    vehicle: VehicleParams = context("vehicle", REMUS100)

    def __post_init__(self) -> None:
        check_params(self, "ct")

    @property
    def tau_max(self) -> Vec2:
        """(tau_u,max N, tau_r,max N m)."""
        return self.tau_u_max, self.tau_r_max

    @cached_property
    def masses(self) -> Vec2:
        """(m11 kg, m33 kg m^2) of ``vehicle``, looked up once (they are used every step)."""
        return self.vehicle.m11, self.vehicle.m33

    def replace(self, **changes: object) -> CTParams:
        return dataclasses.replace(self, **changes)


CASE1 = CTParams(l=0.35, K1=10.0, K2=0.024, K3=500.0, mu=0.01, tau_u_max=30.0, tau_r_max=30.0)
"""Table 1, Case 1 (trajectory 1)."""

CASE3 = CTParams(l=0.25, K1=50.0, K2=0.08, K3=500.0, mu=0.02, tau_u_max=30.0, tau_r_max=25.0)
"""Table 2, Case 3 (trajectory 2)."""


class CTState(NamedTuple):
    """Own state: observer auxiliary xi (m/s^2) and unsaturated command tau_c (N, N m).

    Also used for its time derivative (:func:`derivative` returns a CTState of rates).
    """

    xi_x: float = 0.0
    xi_y: float = 0.0
    tau_cu: float = 0.0
    tau_cr: float = 0.0


def initial_state(params: CTParams | None = None) -> CTState:
    """xi(0) = 0, tau_c(0) = 0 as in Tables 1-2 (``params`` accepted for a uniform API)."""
    del params
    return CTState()


class CTInfo(NamedTuple):
    """Signals for logging, all at the step's start time (SI units)."""

    tau_c: Vec2  # unsaturated command (N, N m)
    tau: Vec2  # applied sigma(tau_c) (N, N m), eq. (26)
    delta_hat: Vec2  # DO estimate, eq. (15) (m/s^2)
    S: Vec2  # eq. (18) (m/s)
    e2: Vec2  # eta_1 - eta_d (m)
    e2_dot: Vec2  # eta_2 - eta_d' (m/s)
    eta1: Vec2  # reference point (x_r, y_r), eq. (6) (m)
    eta2: Vec2  # (x_r', y_r'), eq. (7) (m/s)


def output(state: CTState, params: CTParams) -> Vec2:
    """Applied input (tau_u N, tau_r N m) = sigma(tau_c, tau_max), eqs. (5)/(26).

    Depends on the own state only, not directly on the measurement.
    """
    return _saturated(state, params.tau_max)


def _saturated(state: CTState, tau_max: Vec2) -> Vec2:
    return sigma(state.tau_cu, tau_max[0]), sigma(state.tau_cr, tau_max[1])


def _evaluate(
    meas: Sequence[float],
    ref: Reference,
    state: CTState,
    params: CTParams,
    delta: Vec2 | None,
    tau_max: Vec2,
) -> tuple[tuple[float, float, float, float], Vec2, CTInfo]:
    """(rate (xi_x', xi_y', tau_cu', tau_cr'), applied input, info): the one evaluation of
    eqs. (15), (18), (26) that :func:`derivative` and :func:`step` share, with the bounds
    ``tau_max`` = (tau_u,max N, tau_r,max N m) of eq. (5). Plain floats and tuple unpacking:
    it runs once per physics step."""
    ell, K1, K2 = params.l, params.K1, params.K2
    m11, m33 = params.masses
    x_r, y_r, xr_dot, yr_dot, phi_x, phi_y, c, s = transform(meas, ell, params.vehicle)
    x_d, y_d, xd_dot, yd_dot, xd_ddot, yd_ddot, _, _ = ref
    xi_x, xi_y, tau_cu, tau_cr = state
    e2x, e2y = x_r - x_d, y_r - y_d
    e2dx, e2dy = xr_dot - xd_dot, yr_dot - yd_dot
    Sx, Sy = e2dx + K2 * e2x, e2dy + K2 * e2y  # eq. (18)

    tau_u, tau_r = _saturated(state, tau_max)  # eq. (26), second line
    a, b = tau_u / m11, ell * tau_r / m33
    gsx, gsy = a * c - b * s, a * s + b * c  # g(psi) sigma(tau_c), eq. (14)

    dhx, dhy = observer.estimate((xi_x, xi_y), (xr_dot, yr_dot), K1)  # eq. (15)
    xi_dx, xi_dy = observer.rate((dhx, dhy), (phi_x, phi_y), (gsx, gsy), K1)

    dx, dy = (dhx, dhy) if delta is None else delta  # eq. (26) uses Delta_hat, (21) Delta
    wx = params.K3 * Sx + phi_x + dx + gsx - xd_ddot + K2 * e2dx  # eq. (21)/(26)
    wy = params.K3 * Sy + phi_y + dy + gsy - yd_ddot + K2 * e2dy
    inv_mu = 1.0 / params.mu
    tcu_d = -inv_mu * (wx * c + wy * s) / m11  # -g^T w / mu
    tcr_d = -inv_mu * ell * (-wx * s + wy * c) / m33

    info = CTInfo(
        (tau_cu, tau_cr),
        (tau_u, tau_r),
        (dhx, dhy),
        (Sx, Sy),
        (e2x, e2y),
        (e2dx, e2dy),
        (x_r, y_r),
        (xr_dot, yr_dot),
    )
    return (xi_dx, xi_dy, tcu_d, tcr_d), (tau_u, tau_r), info


def derivative(
    meas: Sequence[float],
    ref: Reference,
    state: CTState,
    params: CTParams,
    *,
    delta: Vec2 | None = None,
) -> CTState:
    """Own-state time derivative (xi', tau_c'): eqs. (15) and (26).

    ``delta`` (m/s^2), if given, replaces Delta_hat in the tau_c law: the ideal controller of
    eq. (21) with the true Delta (the observer still runs and its rate is still returned).
    """
    rate, _, _ = _evaluate(meas, ref, state, params, delta, params.tau_max)
    return CTState(*rate)


def step(
    meas: Sequence[float],
    ref: Reference,
    state: CTState,
    params: CTParams,
    dt: float,
) -> tuple[Vec2, CTState, CTInfo]:
    """One control period of length ``dt`` (s), measurement held: forward Euler.

    Returns ``(command, new_state, info)``: ``command = output(state)`` is the input to apply
    over [t, t + dt) (sigma of the state at t, so the plant and the controller advance as one
    explicit Euler step of the interconnection), ``new_state = state + dt * derivative``.
    """
    return step_within(meas, ref, state, params, dt, params.tau_max)


def step_within(
    meas: Sequence[float],
    ref: Reference,
    state: CTState,
    params: CTParams,
    dt: float,
    tau_max: Vec2,
) -> tuple[Vec2, CTState, CTInfo]:
    """:func:`step` with the saturation bounds ``tau_max`` = (tau_u,max N, tau_r,max N m) in
    place of ``params``' (a variant whose bounds move, e.g. with the speed)."""
    if not dt > 0.0:
        raise ValueError("dt must be > 0 (the control period, s)")
    (rx, ry, ru, rr), command, info = _evaluate(meas, ref, state, params, None, tau_max)
    xi_x, xi_y, tau_cu, tau_cr = state
    new_state = CTState(xi_x + dt * rx, xi_y + dt * ry, tau_cu + dt * ru, tau_cr + dt * rr)
    return command, new_state, info


# --- analysis helpers (tests, docs, logging; not needed per step) ---------------------------


def fast_rate(
    meas: Sequence[float],
    ref: Reference,
    tau_c: Vec2,
    delta: Vec2,
    params: CTParams,
) -> Vec2:
    """tau_c' = H(z, tau_c, Delta, e2) / mu of the fast subsystem eq. (21), given Delta (m/s^2)."""
    rate = derivative(meas, ref, CTState(0.0, 0.0, tau_c[0], tau_c[1]), params, delta=delta)
    return rate.tau_cu, rate.tau_cr


def quasi_steady_input(
    meas: Sequence[float],
    ref: Reference,
    delta: Vec2,
    params: CTParams,
) -> Vec2:
    """sigma(tau_d) of eq. (23): g^-1(psi) (-K3 S - Phi - Delta + eta_d'' - K2 e2'), (N, N m).

    The input the fast subsystem (21) settles to when the slow variables are frozen. If a
    component is outside (-tau_max, tau_max) there is no quasi-steady state tau_d: tau_c then
    winds up without bound (see ``docs/controllers.md``).
    """
    p = params.vehicle
    ell, K2 = params.l, params.K2
    tr_ = transform(meas, ell, p)
    c, s = tr_.cos_psi, tr_.sin_psi
    e2dx, e2dy = tr_.xr_dot - ref.x_dot, tr_.yr_dot - ref.y_dot
    Sx = e2dx + K2 * (tr_.x_r - ref.x)
    Sy = e2dy + K2 * (tr_.y_r - ref.y)
    wx = -params.K3 * Sx - tr_.phi_x - delta[0] + ref.x_ddot - K2 * e2dx
    wy = -params.K3 * Sy - tr_.phi_y - delta[1] + ref.y_ddot - K2 * e2dy
    return p.m11 * (wx * c + wy * s), p.m33 * (-wx * s + wy * c) / ell  # g^-1 w


def fast_jacobian(psi: float, tau_c: Vec2, params: CTParams) -> tuple[Vec2, Vec2]:
    """J_b of eq. (22): -(1/mu) g^T(psi) g(psi) diag(sigma'(tau_cu), sigma'(tau_cr)).

    Because g^T g = diag(1/m11^2, l^2/m33^2), J_b is diagonal and independent of psi; it is
    negative definite for finite tau_c but not uniformly so (sigma' -> 0 as |tau_c| -> inf).
    """
    p = params.vehicle
    tu = math.tanh(tau_c[0] / params.tau_u_max)
    tr = math.tanh(tau_c[1] / params.tau_r_max)
    c, s = math.cos(psi), math.sin(psi)
    a, b = 1.0 / p.m11, params.l / p.m33
    g11, g12, g21, g22 = a * c, -b * s, a * s, b * c  # eq. (14)
    gtg11 = g11 * g11 + g21 * g21
    gtg12 = g11 * g12 + g21 * g22
    gtg22 = g12 * g12 + g22 * g22
    d1, d2 = 1.0 - tu * tu, 1.0 - tr * tr
    k = -1.0 / params.mu
    return (k * gtg11 * d1, k * gtg12 * d2), (k * gtg12 * d1, k * gtg22 * d2)


# --- the registered controller -------------------------------------------------------------


@register
class CT(Controller):
    """The CT saturated controller with its DO, as the loop runs it (:func:`step`)."""

    kind = "ct"
    description = (
        "contraction-theory saturated controller with disturbance observer, eqs. (15)-(26)"
    )
    Params = CTParams
    defaults = CASE1
    settling_metric = "eta_e2_settling_time"  # it steers the reference point onto the path
    signals = (
        Signal("tau_cu", "N", "unsaturated surge command tau_c, eq. (26)", "controller",
               "tau_cu (before saturation)", overlay="tau_u"),
        Signal("tau_cr", "N m", "unsaturated yaw command tau_c, eq. (26)", "controller",
               "tau_cr (before saturation)", overlay="tau_r"),
        Signal("dhat_x", "m/s^2", "DO estimate of Delta_x, eq. (15)", "observer/x",
               "Delta_x estimate (DO)"),
        Signal("dhat_y", "m/s^2", "DO estimate of Delta_y, eq. (15)", "observer/y",
               "Delta_y estimate (DO)"),
        Signal("delta_x", "m/s^2", "true Delta_x of eqs. (11)-(13)", "observer/x",
               "Delta_x (true, eq. 11)", style="truth"),
        Signal("delta_y", "m/s^2", "true Delta_y of eqs. (11)-(13)", "observer/y",
               "Delta_y (true, eq. 12)", style="truth"),
    )  # fmt: skip
    panels = (
        Panel("observer/x", "DO x [m/s^2] (Fig. 5)", "main", "disturbance",
              "disturbance observer, eq. (15)"),
        Panel("observer/y", "DO y [m/s^2] (Fig. 5)", "main", "disturbance",
              "disturbance observer, eq. (15)"),
    )  # fmt: skip
    estimates = {  # noqa: RUF012  (read-only declaration)
        "do_rms_error": {"x": ("dhat_x", "delta_x"), "y": ("dhat_y", "delta_y")}
    }

    initial_state = staticmethod(initial_state)
    step = staticmethod(step)
    continuous = True  # eqs. (15), (26) as an ODE: output and derivative below
    output = staticmethod(output)
    state_from = staticmethod(CTState._make)

    @staticmethod
    def derivative(meas, ref, state, params):  # the module's, without the keyword argument
        return derivative(meas, ref, state, params)

    def log(self, info: CTInfo, params: CTParams, ctx: LogContext) -> tuple[float, ...]:
        dx, dy = delta_from_body(ctx.meas[2], ctx.tau_d, params.l, ctx.vehicle)
        return (*info.tau_c, *info.delta_hat, dx, dy)

    def reference_offset(self, params: CTParams) -> float:
        return params.l
