"""Sliding-mode baseline of Section 6, eqs. (36)-(39) (Elmokadem, Zribi, Youcef-Toumi 2016).

Surfaces, with e_u = u - u_d and e_v = v - v_d (eq. (36), integral gain of S2 = lambda3):

    S1 = e_u + lambda1 int e_u
    S2 = e_v' + lambda2 e_v + lambda3 int e_v

Desired body velocities, eq. (37): (u_d, v_d) = R(psi)^T alpha with
alpha = (x_d' - lx tanh(kx x_e / lx), y_d' - ly tanh(ky y_e / ly)), x_e = x - x_d, y_e = y - y_d.
The laws (eq. (38), re-derived; ``docs/controllers.md`` has every step) make the nominal model
obey S1' = -k1 S1 - W1 sgn(S1) and S2' = -k2 S2 - W2 sgn(S2):

    tau_u = m11 (-f_u + u_d' - lambda1 e_u - k1 S1 - W1 sgn S1)
    tau_r = -m33 f_r + (-A + Gamma - lambda2 e_v' - lambda3 e_v - k2 S2 - W2 sgn S2) / b
    b     = (u_d - (m11/m22) u) / m33
    A     = -(m11/m22) u' r + (Y_v + 2 Y_|v|v |v|) v' / m22     (f_v' without its r' term)
    Gamma = v_d'' + r' u_d                                     (v_d'' without its r' term)

The law needs u', v' (through e_v', A and Gamma): it takes them from the nominal model of
:mod:`auv_mj.dynamics` without disturbance, u' = f_u + tau_u/m11 with the tau_u just computed
(after the optional clamp), v' = f_v. Gamma needs x_d''' and y_d''' (from the Reference).

Own state: the integrals (int e_u m, int e_v m) of :class:`SMCState`. Unlike the CT controller
the command depends on the measurement directly: ``output(meas, ref, state, params)``.
Units: SI (m, s, rad, N, N m). ``meas = (x, y, psi, u, v, r)``.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import NamedTuple

from auv_mj.controllers.base import (
    NONNEGATIVE,
    Controller,
    LogContext,
    check_params,
    context,
    param,
)
from auv_mj.controllers.registry import register

from auv_mj.dynamics import f_uvr
from auv_mj.params import REMUS100, VehicleParams
from auv_mj.signals import Signal
from auv_mj.trajectories import Reference

Vec2 = tuple[float, float]

_OPTIONAL_POSITIVE = ("tau_u_max", "tau_r_max")
_GUIDANCE = "saturation constant of the guidance law, eq. (37)"


@dataclass(frozen=True)
class SMCParams:
    """Gains of eqs. (36)-(38). Table 1 prints ``l1 = l2 = l3 = 1``: lambda1..3 = 1.

    The declared gains are the scenario's ``[controller]`` keys (defaults: :data:`CASE2`).
    ``tau_u_max`` (N), ``tau_r_max`` (N m): optional symmetric clamp of the output; None (the
    paper's Cases 2 and 4) leaves it unlimited (scenarios clamp at the plant instead,
    ``actuators.clamp``). ``b_min``: the guard on the division by b (see :func:`output`),
    1/(kg m s). ``vehicle``: the nominal model the law cancels.
    """

    lx: float = param(1.0, unit="m/s", doc=f"x {_GUIDANCE}")
    ly: float = param(1.0, unit="m/s", doc=f"y {_GUIDANCE}")
    kx: float = param(0.5, unit="1/s", doc="x position gain, eq. (37)")
    ky: float = param(0.5, unit="1/s", doc="y position gain, eq. (37)")
    lambda1: float = param(1.0, unit="1/s", doc="surge surface gain of S1, eq. (36) (Table 1's l1)")
    lambda2: float = param(1.0, unit="1/s", doc="sway surface gain of S2, eq. (36) (l2)")
    lambda3: float = param(1.0, unit="1/s^2", doc="sway integral gain of S2, eq. (36) (l3)")
    k1: float = param(1.0, unit="1/s", doc="surge reaching gain, eq. (38)")
    k2: float = param(1.0, unit="1/s", doc="sway reaching gain, eq. (38)")
    W1: float = param(0.1, unit="m/s^2", doc="surge switching gain, eq. (38)", range=NONNEGATIVE)
    W2: float = param(0.1, unit="m/s^3", doc="sway switching gain, eq. (38)", range=NONNEGATIVE)
    tau_u_max: float | None = None
    tau_r_max: float | None = None
    boundary_layer: float = param(
        0.0,
        unit="as S",
        doc="0: sgn(S) as printed; phi > 0 replaces it by clip(S/phi, -1, 1) (not the paper)",
        range=NONNEGATIVE,
    )
    b_min: float = 1e-3
    vehicle: VehicleParams = context("vehicle", REMUS100)

    def __post_init__(self) -> None:
        check_params(self, "smc")
        for name in (*_OPTIONAL_POSITIVE, "b_min"):
            value = getattr(self, name)
            if value is None and name in _OPTIONAL_POSITIVE:
                continue
            if isinstance(value, bool) or not isinstance(value, int | float):
                raise ValueError(f"smc.{name} must be a number, got {value!r}")
            if not (math.isfinite(value) and value > 0.0):
                raise ValueError(f"smc.{name} must be finite and > 0, got {value!r}")

    def replace(self, **changes: object) -> SMCParams:
        return dataclasses.replace(self, **changes)


CASE2 = SMCParams()
"""Tables 1-2, Cases 2 and 4: lx = ly = 1, kx = ky = 0.5, lambda1..3 = 1, k1 = k2 = 1,
W1 = W2 = 0.1, no actuator limit."""


class SMCState(NamedTuple):
    """Own state: int_0^t e_u (m) and int_0^t e_v (m). Also used for its derivative."""

    int_eu: float = 0.0
    int_ev: float = 0.0


def initial_state(params: SMCParams | None = None) -> SMCState:
    """Zero integrals at t = 0, as eq. (36) prescribes."""
    del params
    return SMCState()


class SMCInfo(NamedTuple):
    """Signals for logging, at the step's start time (SI units)."""

    S1: float  # m/s
    S2: float  # m/s^2
    e_u: float  # m/s
    e_v: float  # m/s
    e_v_dot: float  # m/s^2
    u_d: float  # m/s
    v_d: float  # m/s
    u_d_dot: float  # m/s^2
    v_d_dot: float  # m/s^2
    b: float  # as used (after the guard), 1/(kg m s)
    b_guarded: bool  # True if |b| < b_min was replaced
    tau_unclamped: Vec2  # (N, N m), before the optional clamp
    tau: Vec2  # applied (N, N m)
    # Parts of S2' = b tau_r + c2 on the nominal model (for tests and logging):
    c2: float  # m/s^3; S2' = b_raw * tau_r + c2 with b_raw the unguarded b
    b_raw: float


def _sgn(s: float, phi: float) -> float:
    if phi > 0.0:
        return max(-1.0, min(1.0, s / phi))
    return float((s > 0.0) - (s < 0.0))


def _clamp(x: float, lim: float | None) -> float:
    if lim is None:
        return x
    return max(-lim, min(lim, x))


class _Guidance(NamedTuple):
    """The guidance law at one instant: eq. (37)'s desired body velocities, their derivatives
    of eq. (39), and the pieces of alpha' that Gamma differentiates again."""

    ud: float  # u_d, m/s
    vd: float  # v_d, m/s
    ud_dot: float  # m/s^2
    vd_dot: float  # m/s^2
    tx: float  # tanh(kx x_e / lx)
    ty: float  # tanh(ky y_e / ly)
    sx: float  # sech^2(kx x_e / lx)
    sy: float  # sech^2(ky y_e / ly)
    g1: float  # gamma1 of eq. (38): d/dt lx tanh(kx x_e / lx), m/s^2
    g2: float  # gamma2, m/s^2
    xe_d: float  # x_e', m/s
    ye_d: float  # y_e', m/s
    xdot: float  # x' of eq. (1), m/s
    ydot: float  # y', m/s


def _guidance(meas: Sequence[float], ref: Reference, params: SMCParams) -> _Guidance:
    """Eq. (37): alpha = eta_d' + l tanh(-k/l e), (u_d, v_d) = R^T alpha; eq. (39): their
    derivatives through alpha' (gamma1, gamma2 of eq. (38): d/dt of lx tanh(kx xe / lx) =
    kx xe' sech^2)."""
    x, y, psi, u, v, r = meas
    lx, ly, kx, ky = params.lx, params.ly, params.kx, params.ky
    c, s = math.cos(psi), math.sin(psi)
    xe, ye = x - ref.x, y - ref.y
    tx, ty = math.tanh(kx * xe / lx), math.tanh(ky * ye / ly)
    ax, ay = ref.x_dot - lx * tx, ref.y_dot - ly * ty
    ud, vd = c * ax + s * ay, -s * ax + c * ay

    xdot, ydot = u * c - v * s, u * s + v * c  # eq. (1)
    xe_d, ye_d = xdot - ref.x_dot, ydot - ref.y_dot
    sx, sy = 1.0 - tx * tx, 1.0 - ty * ty  # sech^2
    g1, g2 = kx * xe_d * sx, ky * ye_d * sy
    axd, ayd = ref.x_ddot - g1, ref.y_ddot - g2  # alpha'

    ud_dot = r * vd + c * axd + s * ayd  # eq. (39)
    vd_dot = -r * ud - s * axd + c * ayd
    return _Guidance(ud, vd, ud_dot, vd_dot, tx, ty, sx, sy, g1, g2, xe_d, ye_d, xdot, ydot)


def _surge_law(
    u: float, fu: float, g: _Guidance, state: SMCState, params: SMCParams
) -> tuple[float, float, float]:
    """(e_u, S1, tau_u before the clamp): the surge surface of eq. (36) and its law, eq. (38)."""
    eu = u - g.ud
    S1 = eu + params.lambda1 * state.int_eu
    tau_u_raw = params.vehicle.m11 * (
        -fu
        + g.ud_dot
        - params.lambda1 * eu
        - params.k1 * S1
        - params.W1 * _sgn(S1, params.boundary_layer)
    )
    return eu, S1, tau_u_raw


def _gamma(
    meas: Sequence[float],
    u_dot: float,
    v_dot: float,
    ref: Reference,
    g: _Guidance,
    params: SMCParams,
) -> float:
    """Gamma = v_d'' + r' u_d of eq. (38) (v_d'' without its r' term): needs x_e'', y_e''
    (hence the nominal u', v') and x_d''', y_d'''."""
    psi, r = meas[2], meas[5]
    lx, ly, kx, ky = params.lx, params.ly, params.kx, params.ky
    c, s = math.cos(psi), math.sin(psi)
    xddot = u_dot * c - v_dot * s - r * g.ydot
    yddot = u_dot * s + v_dot * c + r * g.xdot
    xe_dd, ye_dd = xddot - ref.x_ddot, yddot - ref.y_ddot
    g1_dot = kx * g.sx * (xe_dd - 2.0 * (kx / lx) * g.tx * g.xe_d * g.xe_d)
    g2_dot = ky * g.sy * (ye_dd - 2.0 * (ky / ly) * g.ty * g.ye_d * g.ye_d)
    return (
        -ref.x_dddot * s
        + ref.y_dddot * c
        - ref.x_ddot * r * c
        - ref.y_ddot * r * s
        - g.ud_dot * r
        + g.g1 * r * c
        + g.g2 * r * s
        + g1_dot * s
        - g2_dot * c
    )


def _sway_law(
    meas: Sequence[float],
    fr: float,
    u_dot: float,
    v_dot: float,
    ev: float,
    ev_dot: float,
    S2: float,
    gamma: float,
    ud: float,
    params: SMCParams,
) -> tuple[float, float, bool, float, float]:
    """(tau_r before the clamp, b as used, b guarded, b unguarded, c2): the sway law of
    eq. (38) on the surface S2 of eq. (36), with b = (u_d - (m11/m22) u) / m33 (|b| below
    ``b_min`` replaced by ``b_min`` with b's sign), A = f_v' without its r' term, and
    S2' = b tau_r + c2 on the nominal model."""
    u, v, r = meas[3], meas[4], meas[5]
    p = params.vehicle
    m11, m22, m33 = p.m11, p.m22, p.m33
    # f_v' = A - (m11/m22) u r'   (d/dt |v| v = 2 |v| v')
    A = -(m11 / m22) * u_dot * r + (p.Y_v + 2.0 * p.Y_vv * abs(v)) * v_dot / m22
    b_raw = (ud - (m11 / m22) * u) / m33
    # S2' = e_v'' + lambda2 e_v' + lambda3 e_v = b tau_r + c2 on the nominal model
    c2 = m33 * b_raw * fr + A - gamma + params.lambda2 * ev_dot + params.lambda3 * ev

    b = b_raw
    guarded = abs(b_raw) < params.b_min
    if guarded:
        b = params.b_min if b_raw >= 0.0 else -params.b_min
    tau_r_raw = (
        -m33 * fr
        + (
            -A
            + gamma
            - params.lambda2 * ev_dot
            - params.lambda3 * ev
            - params.k2 * S2
            - params.W2 * _sgn(S2, params.boundary_layer)
        )
        / b
    )
    return tau_r_raw, b, guarded, b_raw, c2


def _evaluate(
    meas: Sequence[float],
    ref: Reference,
    state: SMCState,
    params: SMCParams,
    tau_u_override: float | None = None,
) -> SMCInfo:
    """Every signal of the law at one instant (:class:`SMCInfo`): the guidance of eqs. (37),
    (39), the surge law, then the sway surface of eq. (36) and its law, eq. (38), on the
    nominal accelerations."""
    u, v, r = meas[3], meas[4], meas[5]
    fu, fv, fr = f_uvr(u, v, r, params.vehicle)  # eq. (3), nominal
    g = _guidance(meas, ref, params)
    eu, S1, tau_u_raw = _surge_law(u, fu, g, state, params)
    if tau_u_override is None:
        tau_u = _clamp(tau_u_raw, params.tau_u_max)
    else:  # analysis only: the sway part sees this surge input instead
        tau_u = tau_u_override

    # nominal accelerations the sway law needs (no disturbance)
    u_dot = fu + tau_u / params.vehicle.m11
    v_dot = fv

    # sway surface, eq. (36)
    ev = v - g.vd
    ev_dot = v_dot - g.vd_dot
    S2 = ev_dot + params.lambda2 * ev + params.lambda3 * state.int_ev

    gamma = _gamma(meas, u_dot, v_dot, ref, g, params)
    tau_r_raw, b, guarded, b_raw, c2 = _sway_law(
        meas, fr, u_dot, v_dot, ev, ev_dot, S2, gamma, g.ud, params
    )
    tau_r = _clamp(tau_r_raw, params.tau_r_max)
    return SMCInfo(
        S1, S2, eu, ev, ev_dot, g.ud, g.vd, g.ud_dot, g.vd_dot, b, guarded,
        (tau_u_raw, tau_r_raw), (tau_u, tau_r), c2, b_raw,
    )  # fmt: skip


def output(meas: Sequence[float], ref: Reference, state: SMCState, params: SMCParams) -> Vec2:
    """Command (tau_u N, tau_r N m) of eq. (38), optionally clamped to +-tau_max.

    Division by b: b = (u_d - (m11/m22) u)/m33 vanishes when the desired surge speed is about
    0.48 u (REMUS 100), e.g. when the vehicle faces away from where it should go. If
    |b| < ``b_min`` it is replaced by ``b_min`` with b's sign (+b_min for b = 0), so tau_r
    stays finite (large: clamp it with ``tau_r_max``); ``info.b_guarded`` reports it. The
    sliding condition on S2 then does not hold while the guard is active.
    """
    return _evaluate(meas, ref, state, params).tau


def derivative(
    meas: Sequence[float], ref: Reference, state: SMCState, params: SMCParams
) -> SMCState:
    """Own-state derivative: (e_u, e_v) in m/s, the integrands of eq. (36)."""
    info = _evaluate(meas, ref, state, params)
    return SMCState(info.e_u, info.e_v)


def step(
    meas: Sequence[float],
    ref: Reference,
    state: SMCState,
    params: SMCParams,
    dt: float,
) -> tuple[Vec2, SMCState, SMCInfo]:
    """One control period ``dt`` (s), measurement held: command from the state at t, then the
    integrals advance by forward Euler. Returns ``(command, new_state, info)``."""
    if not dt > 0.0:
        raise ValueError("dt must be > 0 (the control period, s)")
    info = _evaluate(meas, ref, state, params)
    new_state = SMCState(state.int_eu + dt * info.e_u, state.int_ev + dt * info.e_v)
    return info.tau, new_state, info


def evaluate(
    meas: Sequence[float],
    ref: Reference,
    state: SMCState,
    params: SMCParams,
    *,
    tau_u: float | None = None,
) -> SMCInfo:
    """All intermediate signals of the law (:class:`SMCInfo`).

    ``tau_u`` (N), if given, replaces the surge law's output in the nominal u' the sway part
    uses (for tests of S2' under arbitrary inputs: S2' = b_raw tau_r + c2 on the nominal model).
    """
    return _evaluate(meas, ref, state, params, tau_u)


def surface_rates(
    meas: Sequence[float],
    ref: Reference,
    state: SMCState,
    params: SMCParams,
    tau_u: float,
    tau_r: float,
) -> Vec2:
    """(S1', S2') of eq. (36) on the nominal model (no disturbance) under inputs (tau_u, tau_r).

    S1' = u' - u_d' + lambda1 e_u with u' = f_u + tau_u/m11; S2' = b tau_r + c2 (see the
    module docstring). Analytic; the tests check it against finite differences.
    """
    info = _evaluate(meas, ref, state, params, tau_u)
    fu, _, _ = f_uvr(meas[3], meas[4], meas[5], params.vehicle)
    s1_dot = fu + tau_u / params.vehicle.m11 - info.u_d_dot + params.lambda1 * info.e_u
    s2_dot = info.b_raw * tau_r + info.c2
    return s1_dot, s2_dot


# --- the registered controller -------------------------------------------------------------


@register
class SMC(Controller):
    """The sliding-mode baseline as the loop runs it (:func:`step`)."""

    kind = "smc"
    description = "sliding-mode baseline, eqs. (36)-(39)"
    Params = SMCParams
    defaults = CASE2
    settling_metric = "eta_e1_settling_time"  # it steers the vehicle itself onto the path
    signals = (
        Signal("s1", "m/s", "surge sliding surface S1, eq. (36)", "controller", "S1 (eq. 36)"),
        Signal("s2", "m/s^2", "sway sliding surface S2, eq. (36)", "controller", "S2 (eq. 36)"),
    )

    initial_state = staticmethod(initial_state)
    step = staticmethod(step)

    def log(self, info: SMCInfo, params: SMCParams, ctx: LogContext) -> tuple[float, float]:
        return (info.S1, info.S2)
