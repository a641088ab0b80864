"""A user's controller, outside the package: line-of-sight (LOS) guidance, a PID heading
autopilot and a surge-speed controller for the REMUS 100 in the horizontal plane.

Not the paper's: a classic textbook design written only against the public controller
interface (:mod:`auv_mj.controllers`, :mod:`auv_mj.signals`), named by import path in
``los_pid.toml`` (``controller.kind = "los_pid:LosPid"``, found next to that file).

Reference: T. I. Fossen, *Handbook of Marine Craft Hydrodynamics and Motion Control*,
2nd ed., Wiley 2021 ("Fossen" below). The chapter and equation numbers given are those
that third-party course code for that edition quotes (NTNU TTK4190 assignments: "Fossen
(12.78)" for the LOS law, "(12.79)" for Kp = 1/Delta, "(12.106)" for crab-angle
compensation; "Chapter 15.3" for the PID pole-placement algorithm); they were not checked
against the book itself. The formulas agree with Fossen's own code: the MSS toolbox's
``LOSchi.m`` ("Ref. T. I. Fossen (2021)": chi_d = pi_p - atan(Kp y_e), Kp = 1/Delta, and
its course rate omega_chi_d) and the Python Vehicle Simulator's ``PIDpolePlacement``
(Kp = m wn^2 - k, Kd = 2 zeta wn m - d, Ki = (wn/10) Kp).

Guidance (Fossen Ch. 12, lookahead-based LOS steering). The desired trajectory of a
scenario is time-parameterised, p_d(t) = (x_d, y_d); at time t the path is taken as the
tangent line through p_d(t), with path-tangential angle

    pi_p = atan2(y_d', x_d')

and the vehicle's along-track and cross-track errors in the path frame (Fossen's
``x_e``, ``y_e`` of ``LOSchi.m``, with the target point p_d(t) for the waypoint)

    x_e =  (x - x_d) cos pi_p + (y - y_d) sin pi_p
    y_e = -(x - x_d) sin pi_p + (y - y_d) cos pi_p

The lookahead-based LOS law gives the desired course (Fossen (12.78)-(12.79))

    chi_d = pi_p - atan(y_e / Delta),        Kp = 1/Delta,

and the heading command subtracts the sideslip (crab) angle beta = atan2(v, u) (Fossen's
crab-angle compensation, chi = psi + beta; quoted as (12.106)), low-pass filtered with time
constant T_beta because beta reacts within about a second to the yaw rate and would feed
that back into the heading loop (see below):

    psi_c = chi_d - beta_f,     T_beta beta_f' = beta - beta_f.

Its rate, used as the heading autopilot's desired yaw rate, is analytic (Fossen's
``omega_chi_d`` of ``LOSchi.m``, extended by the moving target and the filter):

    r_c = pi_p' - (y_e' / Delta) / (1 + (y_e / Delta)^2) - beta_f',
    y_e' = -(x' - x_d') sin pi_p + (y' - y_d') cos pi_p - pi_p' x_e.

Heading autopilot (Fossen Ch. 15, PID pole placement for a mass-damper system, as in
``PIDpolePlacement``), with e_psi = wrap(psi - psi_c) and z the integral
of e_psi (own state):

    tau_r = sat(-Kp e_psi - Kd (r - r_c) - Ki z, tau_r_max)

Pole placement for m33 psi'' + d psi' = tau_r with m33 = Iz - N_rdot = 8.33 kg m^2 and
d = -N_r = 6.87 N m s: Kp = m33 wn^2, Kd = 2 zeta wn m33 - d, Ki = (wn / 10) Kp. The
defaults take wn = 2.2 rad/s, zeta = 1 (Kp = 40, Kd = 30, Ki = 9, rounded). The loop must
be this stiff: the finless REMUS 100 is directionally unstable, the Munk moment
(Y_vdot - X_udot) u v = -34.6 u v N m beats the yaw damping (the uncontrolled sway-yaw
subsystem, linearised, is unstable above 0.65 m/s), and the sway velocity it feeds on
follows the yaw rate within m22 / |Y_v| = 1 s. The paper's
model linearised about straight-line motion at speed U (states y_e, psi, v, r, z, beta_f,
the law exactly as coded, r_c included; quadratic damping left out) is stable from 0.2 to
1.5 m/s with these gains, Delta = 2 m and T_beta = 5 s (slowest pole -0.095 1/s at
0.2 m/s, -0.17 at 0.5 m/s, -0.19 at 1.3 m/s). The same placement with wn = 1 rad/s
(Kp = 8.3, Kd = 9.8, Ki = 0.83) is unstable above 0.9 m/s, with wn = 1.5 rad/s
(Kp = 18.7, Kd = 18.1, Ki = 2.8) above 1.23 m/s; simulating the nonlinear model on a
straight line confirms it (a limit cycle of 0.2 m cross-track at 1.2 m/s for wn = 1).
The beta filter matters less: nearly unfiltered (T_beta = 0.05 s) the loop loses stability
above 1.37 m/s, beyond u_max, but its slowest pole at 1.3 m/s is -0.05 instead of -0.19.

Surge-speed controller. To follow the moving target, not just its line, the speed command
regulates the along-track error (a path-tracking speed law; the saturation keeps it in a
range where the hull is steerable and the thrust suffices):

    u_d = sat(U_p - k_s x_e, u_min, u_max),     U_p = |p_d'|,

and the surge force cancels the nominal surge dynamics of the paper's eq. (3)
(m11 u' = m22 v r + X_u u + X_|u|u |u| u + tau_u) and adds PI feedback on e_u = u - u_d,
with w the integral of e_u (own state):

    tau_u = sat(-m22 v r - X_u u - X_|u|u |u| u + m11 (u_d' - k_u e_u - k_ui w), tau_u_max)

where u_d' = U_p' - k_s x_e' (0 while u_d is saturated), x_e' = (p' - p_d') . t + pi_p' y_e.
The speed loop's error obeys e_u'' + k_u e_u' + k_ui e_u = (disturbance rate): k_u = 2,
k_ui = 1 put both poles at -1 1/s, and the along-track loop x_e' = e_u - k_s x_e is the
slower one (-0.3 1/s). They are set against the surge disturbance of eq. (40),
2 sin(0.2 t) N plus noise: with k_s = 0.15, k_u = 1, k_ui = 0.2 the along-track error swung
+-0.2 m at 0.2 rad/s (eta_e1 mean 0.13 m over the last 100 s), with these 0.03 m.

Both commands are clamped to the actuator limits (the scenario's ``actuators``); the
integrals stop while their command is saturated and integrating would push it further
(conditional integration, anti-windup). Own state: (z, w, beta_f), forward Euler over the
control period. Units SI; angles in rad.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import NamedTuple

from auv_mj.controllers import (
    NONNEGATIVE,
    Controller,
    LogContext,
    ParamError,
    check_params,
    context,
    param,
)

from auv_mj.params import VehicleParams
from auv_mj.signals import Panel, Signal


@dataclass(frozen=True, kw_only=True)
class LosPidParams:
    """Gains of the LOS guidance, the heading PID and the surge controller (module
    docstring); the actuator limits and the nominal vehicle come from the scenario."""

    Delta: float = param(2.0, unit="m", doc="lookahead distance of chi_d = pi_p - atan(y_e/Delta)")
    T_beta: float = param(
        5.0, unit="s", doc="time constant of the low-pass filter on the sideslip angle beta"
    )
    Kp: float = param(40.0, unit="N m/rad", doc="heading PID proportional gain (m33 wn^2)")
    Ki: float = param(
        9.0,
        unit="N m/(rad s)",
        doc="heading PID integral gain ((wn/10) Kp); 0: PD",
        range=NONNEGATIVE,
    )
    Kd: float = param(
        30.0,
        unit="N m s/rad",
        doc="heading PID derivative gain on r - r_c (2 zeta wn m33 + N_r)",
        range=NONNEGATIVE,
    )
    k_s: float = param(
        0.3, unit="1/s", doc="along-track gain of u_d = U_p - k_s x_e", range=NONNEGATIVE
    )
    u_min: float = param(0.2, unit="m/s", doc="lowest surge speed command")
    u_max: float = param(1.0, unit="m/s", doc="highest surge speed command")
    k_u: float = param(2.0, unit="1/s", doc="surge speed proportional gain")
    k_ui: float = param(1.0, unit="1/s^2", doc="surge speed integral gain", range=NONNEGATIVE)
    tau_u_max: float = context("tau_u_max")  # N, the commands are clamped to it
    tau_r_max: float = context("tau_r_max")  # N m
    # the nominal model (m11, m22, m33, X_u, X_uu); a field spec, not a shared default:
    vehicle: VehicleParams = context("vehicle")

    def __post_init__(self) -> None:
        check_params(self)
        if not self.u_max > self.u_min:
            raise ParamError("u_max", f"must be > u_min ({self.u_min:g}), got {self.u_max!r}")


class LosPidState(NamedTuple):
    """Own state: the heading-error integral z (rad s), the surge-error integral w (m) and
    the filtered sideslip angle beta_f (rad)."""

    int_psi: float = 0.0
    int_u: float = 0.0
    beta_f: float = 0.0


class LosPidInfo(NamedTuple):
    """What :meth:`LosPid.log` logs, at the step's start time."""

    chi_d: float  # rad, LOS course command
    psi_c: float  # rad, heading command chi_d - beta_f
    psi: float  # rad, heading, wrapped
    beta_f: float  # rad
    y_e: float  # m, cross-track error
    x_e: float  # m, along-track error
    u_d: float  # m/s
    u: float  # m/s
    int_psi: float  # rad s
    int_u: float  # m


def _wrap(a: float) -> float:
    """An angle wrapped to (-pi, pi]."""
    w = math.remainder(a, 2.0 * math.pi)
    return math.pi if w == -math.pi else w


def _clamp(x: float, limit: float) -> float:
    return max(-limit, min(limit, x))


def _integrate(integral: float, error: float, raw: float, limit: float, dt: float) -> float:
    """Conditional integration: hold the integral while the command is saturated and the
    error would drive it further into saturation (the integral term enters with a minus)."""
    if abs(raw) >= limit and (raw > 0.0) == (error < 0.0):
        return integral
    return integral + dt * error


def los_step(
    meas: Sequence[float],
    ref,
    state: LosPidState,
    params: LosPidParams,
    dt: float,
) -> tuple[tuple[float, float], LosPidState, LosPidInfo]:
    """One control period of ``dt`` s (see the module docstring for every formula)."""
    x, y, psi, u, v, r = meas
    veh = params.vehicle
    c, s = math.cos(psi), math.sin(psi)
    xdot, ydot = u * c - v * s, u * s + v * c  # eq. (1) of the paper

    # path frame at the target point: pi_p, its rate, the path speed and its rate
    speed2 = ref.x_dot * ref.x_dot + ref.y_dot * ref.y_dot
    speed = math.sqrt(speed2)
    pi_p = math.atan2(ref.y_dot, ref.x_dot)
    if speed2 > 0.0:
        pi_p_dot = (ref.x_dot * ref.y_ddot - ref.y_dot * ref.x_ddot) / speed2
        speed_dot = (ref.x_dot * ref.x_ddot + ref.y_dot * ref.y_ddot) / speed
    else:
        pi_p_dot = speed_dot = 0.0
    cp, sp = math.cos(pi_p), math.sin(pi_p)
    dx, dy = x - ref.x, y - ref.y
    dxd, dyd = xdot - ref.x_dot, ydot - ref.y_dot
    # along- and cross-track errors in the path frame, as x_e, y_e of Fossen's LOSchi.m
    x_e = dx * cp + dy * sp  # along-track error (> 0: ahead of the target)
    y_e = -dx * sp + dy * cp  # cross-track error (> 0: left of the path)
    x_e_dot = dxd * cp + dyd * sp + pi_p_dot * y_e
    y_e_dot = -dxd * sp + dyd * cp - pi_p_dot * x_e

    # lookahead-based LOS steering, Fossen Ch. 12, (12.78)-(12.79): chi_d = pi_p - atan(Kp y_e)
    delta = params.Delta
    k = y_e / delta  # Kp y_e with Kp = 1/Delta
    chi_d = pi_p - math.atan(k)
    # crab-angle compensation (quoted as (12.106)): heading = course - sideslip, filtered
    beta = math.atan2(v, u) if (u != 0.0 or v != 0.0) else 0.0
    beta_f = state.beta_f
    beta_f_dot = _wrap(beta - beta_f) / params.T_beta
    psi_c = chi_d - beta_f
    # d/dt psi_c: LOSchi.m's omega_chi_d = -Kp y_e' / (1 + (Kp y_e)^2), plus pi_p' and beta_f'
    r_c = pi_p_dot - (y_e_dot / delta) / (1.0 + k * k) - beta_f_dot

    # heading PID, Fossen Ch. 15 (pole placement: Kp = m33 wn^2, Kd = 2 zeta wn m33 - d)
    e_psi = _wrap(psi - psi_c)
    tau_r_raw = -params.Kp * e_psi - params.Kd * (r - r_c) - params.Ki * state.int_psi
    tau_r = _clamp(tau_r_raw, params.tau_r_max)

    # surge speed: along-track regulation (not Fossen's: the target moves), then the
    # nominal surge dynamics of the paper's eq. (3) cancelled, plus PI feedback
    u_d_raw = speed - params.k_s * x_e
    u_d = min(max(u_d_raw, params.u_min), params.u_max)
    u_d_dot = speed_dot - params.k_s * x_e_dot if u_d == u_d_raw else 0.0
    e_u = u - u_d
    drag = veh.X_u * u + veh.X_uu * abs(u) * u  # N, negative for u > 0
    tau_u_raw = (
        -veh.m22 * v * r - drag + veh.m11 * (u_d_dot - params.k_u * e_u - params.k_ui * state.int_u)
    )
    tau_u = _clamp(tau_u_raw, params.tau_u_max)

    new_state = LosPidState(
        _integrate(state.int_psi, e_psi, tau_r_raw, params.tau_r_max, dt),
        _integrate(state.int_u, e_u, tau_u_raw, params.tau_u_max, dt),
        _wrap(beta_f + dt * beta_f_dot),
    )
    info = LosPidInfo(
        _wrap(chi_d), _wrap(psi_c), _wrap(psi), beta_f, y_e, x_e, u_d, u,
        state.int_psi, state.int_u,
    )  # fmt: skip
    return (tau_u, tau_r), new_state, info


_FIGURE = "los"  # los.png: the three panels below
_TITLE = "LOS guidance (Fossen 2021, Ch. 12) and PID heading autopilot"


class LosPid(Controller):
    """Lookahead-based LOS guidance + PID heading autopilot + along-track surge control."""

    kind = "los_pid"
    description = "LOS guidance + PID heading + surge speed control (Fossen 2021), an example"
    Params = LosPidParams
    settling_metric = "eta_e1_settling_time"  # it steers the vehicle itself onto the target
    signals = (
        Signal("chi_los", "rad", "LOS course command chi_d = pi_p - atan(y_e/Delta)",
               "los/heading", "chi_d (LOS course)", angle=True),
        Signal("psi_cmd", "rad", "heading command psi_c = chi_d - beta_f", "los/heading",
               "psi_c (heading command)", style="truth", angle=True),
        Signal("psi_los", "rad", "heading psi, wrapped to (-pi, pi]", "los/heading",
               "psi (heading)", angle=True),
        Signal("beta_f", "rad", "low-pass filtered sideslip angle atan2(v, u)", "los/heading",
               "beta_f (sideslip, filtered)", angle=True),
        Signal("y_e", "m", "cross-track error in the path frame at the target point",
               "los/errors", "y_e (cross-track)"),
        Signal("x_e", "m", "along-track error (> 0: ahead of the target)", "los/errors",
               "x_e (along-track)"),
        Signal("u_cmd", "m/s", "surge speed command u_d = sat(U_p - k_s x_e)", "los/surge",
               "u_d (command)", style="truth"),
        Signal("u_los", "m/s", "surge velocity u", "los/surge", "u (surge)"),
        Signal("int_psi", "rad s", "heading-error integral of the PID (own state)",
               "controller", "int e_psi dt"),
        Signal("int_u", "m", "surge-error integral of the speed controller (own state)",
               "controller", "int e_u dt"),
    )  # fmt: skip
    panels = (
        Panel("los/heading", "LOS: heading command vs heading [rad]", "main", _FIGURE, _TITLE),
        Panel("los/errors", "LOS: cross-track and along-track error [m]", "main", _FIGURE, _TITLE),
        Panel("los/surge", "LOS: surge speed command vs u [m/s]", "details", _FIGURE, _TITLE),
    )

    def initial_state(self, params: LosPidParams) -> LosPidState:
        del params
        return LosPidState()

    def step(self, meas, ref, state, params, dt):
        if not dt > 0.0:
            raise ValueError("dt must be > 0 (the control period, s)")
        return los_step(meas, ref, state, params, dt)

    def log(self, info: LosPidInfo, params: LosPidParams, ctx: LogContext) -> LosPidInfo:
        return info
