"""python-control models of the 3-DOF vehicle (optional extra ``[control]``).

:func:`vehicle_system` wraps the analytic model, :func:`auv_mj.dynamics.derivative` (eqs. (1)
and (3): the one place the equations are written), as a ``control.nlsys`` with named signals:

- states ``x, y, psi, u, v, r`` (m, m, rad, m/s, m/s, rad/s): earth-frame pose, body velocity;
- inputs ``tau_u, tau_r`` (N, N m); the body-frame disturbance (tau_d1, tau_d2, tau_d3) of
  eq. (2) is the parameter ``tau_d`` (default zero), the coefficients the parameter
  ``vehicle`` (a :class:`auv_mj.params.VehicleParams`);
- outputs: the states, same names.

:func:`trim` finds the straight-ahead operating point at a surge speed, :func:`linearize` the
``control.StateSpace`` there (names kept), :func:`yaw_sway` the sway-yaw block and its
eigenvalues::

    from auv_mj import linear
    sys = linear.vehicle_system("case1")           # the scenario's coefficients
    xeq, ueq = linear.trim(sys, 1.5)              # u = 1.5 m/s, tau_u = 23.9 N
    lin = linear.linearize(sys, xeq, ueq)         # A, B, C, D with named signals
    linear.yaw_sway(sys, 1.5).eigenvalues         # one > 0: directionally unstable

The finless REMUS 100 is directionally unstable: the Munk moment (Y_vdot - X_udot) u v turns
the hull further into a sideslip, and with the sway Coriolis force it outgrows the damping
above 0.648 m/s. The sway-yaw block then has a positive eigenvalue: +1.196 1/s at 1.5 m/s, a
perturbation doubling every 0.58 s (``docs/envs.md``). ``tests/test_linear.py`` holds the
linearisation equal to finite differences of the MuJoCo plant's own step.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

try:
    import control
except ModuleNotFoundError as exc:  # pragma: no cover - the extra is missing
    raise ModuleNotFoundError(
        "auv_mj.linear needs python-control: pip install 'auv-mj[control]' (or control>=0.10)"
    ) from exc

from auv_mj import dynamics, vehicles
from auv_mj.params import REMUS100, VehicleParams

STATES = ("x", "y", "psi", "u", "v", "r")
INPUTS = ("tau_u", "tau_r")
OUTPUTS = STATES
UNITS = {
    "x": "m", "y": "m", "psi": "rad", "u": "m/s", "v": "m/s", "r": "rad/s",
    "tau_u": "N", "tau_r": "N m",
}  # fmt: skip

LINEARIZE_EPS = 1e-7
"""Forward-difference step of :func:`linearize` (python-control's default is 1e-6): the
truncation error, ~ eps x the second derivative, is then ~1e-7 relative for this model."""


def vehicle_params(source: object = None) -> VehicleParams:
    """The coefficients of ``source``: None (the REMUS 100 of the paper), a
    :class:`VehicleParams`, a :class:`auv_mj.scenario.Scenario` (its plant's ``vehicle``,
    overrides included), or a scenario name or TOML path."""
    if source is None:
        return REMUS100
    if isinstance(source, VehicleParams):
        return source
    from auv_mj.scenario import Scenario, load  # scenarios only when asked for one

    if isinstance(source, Scenario):
        return source.vehicle
    if isinstance(source, str | Path):
        return load(source).vehicle
    raise TypeError(f"expected VehicleParams, a Scenario, a scenario name or path; got {source!r}")


def vehicle_system(
    source: object = None,
    *,
    tau_d: Sequence[float] = (0.0, 0.0, 0.0),
    name: str = "remus100",
) -> control.NonlinearIOSystem:
    """The 3-DOF vehicle, eqs. (1)-(3), as a ``control.nlsys`` (module docstring).

    source: see :func:`vehicle_params`. tau_d: the default of the parameter ``tau_d``, the
    constant body-frame disturbance (N, N, N m). Parameters may be overridden per call
    (``params={"vehicle": ..., "tau_d": ...}``) as python-control allows.
    """
    vehicle = vehicle_params(source)
    tau_d = tuple(float(d) for d in tau_d)
    if len(tau_d) != 3:
        raise ValueError(f"tau_d must be 3 numbers (tau_d1 N, tau_d2 N, tau_d3 N m), got {tau_d}")

    def update(t, x, u, params):
        del t
        return dynamics.derivative(
            x, float(u[0]), float(u[1]), params.get("tau_d", tau_d), params.get("vehicle", vehicle)
        )

    return control.nlsys(
        update,
        None,  # the outputs are the states
        states=list(STATES),
        inputs=list(INPUTS),
        outputs=list(OUTPUTS),
        params={"vehicle": vehicle, "tau_d": tau_d},
        name=name,
    )


def trim(
    sys: control.NonlinearIOSystem, speed: float, psi: float = 0.0, params: dict | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """The straight-line operating point at surge speed ``speed`` (m/s) and heading ``psi``:
    (x_eq, u_eq) with u = speed, v = r = 0, tau_r = 0 and the surge force that holds the
    speed (u_dot = v_dot = r_dot = 0; x and y keep moving, so it is an operating point, not
    an equilibrium of the position states). Found with ``control.find_operating_point``."""
    x0 = [0.0, 0.0, psi, speed, 0.0, 0.0]
    op = control.find_operating_point(
        sys,
        x0,
        [0.0, 0.0],
        outputs=x0,
        params=params,
        output_indices=[3],  # hold u
        state_indices=[0, 1, 2],  # the pose is where the trim is taken
        input_indices=[1],  # tau_r = 0
        deriv_indices=[3, 4, 5],  # steady: nu_dot = 0 (eta_dot is the motion itself)
        derivs=[0.0] * 6,
        return_result=True,
    )
    xeq, ueq = np.asarray(op[0], dtype=float), np.asarray(op[1], dtype=float)
    result = op[-1]
    if not result.success:
        raise RuntimeError(f"no trim at u = {speed} m/s: {result.message}")
    return xeq, ueq


def linearize(
    sys: control.NonlinearIOSystem,
    xeq: Sequence[float],
    ueq: Sequence[float],
    params: dict | None = None,
    eps: float = LINEARIZE_EPS,
) -> control.StateSpace:
    """``control.linearize`` at (xeq, ueq), state, input and output names kept."""
    return control.linearize(
        sys, np.asarray(xeq, float), np.asarray(ueq, float), params=params, eps=eps,
        copy_names=True,
    )  # fmt: skip


@dataclass(frozen=True)
class YawSway:
    """The sway-yaw block of the linearisation at a straight-line trim: states (v, r).

    ``A`` (1/s and its units), ``B`` (column tau_r), the eigenvalues (1/s), the unstable one
    (largest real part; > 0 means directionally unstable) and its doubling time ln 2 /
    lambda (s; None when stable)."""

    speed: float
    A: np.ndarray
    B: np.ndarray
    eigenvalues: np.ndarray

    @property
    def unstable(self) -> float:
        return float(np.max(self.eigenvalues.real))

    @property
    def doubling_time(self) -> float | None:
        lam = self.unstable
        return math.log(2.0) / lam if lam > 0 else None


def yaw_sway(sys: control.NonlinearIOSystem, speed: float, params: dict | None = None) -> YawSway:
    """:class:`YawSway` of ``sys`` at surge speed ``speed`` (m/s), from :func:`linearize`."""
    xeq, ueq = trim(sys, speed, params=params)
    lin = linearize(sys, xeq, ueq, params=params)
    iv, ir = STATES.index("v"), STATES.index("r")
    idx = [iv, ir]
    A = np.asarray(lin.A)[np.ix_(idx, idx)]
    B = np.asarray(lin.B)[idx][:, [INPUTS.index("tau_r")]]
    return YawSway(float(speed), A, B, np.linalg.eigvals(A))


# --- the 6-DOF vehicle ------------------------------------------------------------------------

STATES6 = ("u", "v", "w", "p", "q", "r", "phi", "theta")
INPUTS6 = ("rpm", "delta_r", "delta_s")
SWAY_YAW = ("v", "r")


def trim_rpm6(six, speed: float) -> float:
    """The propeller speed (rpm) whose thrust k_thrust n|n| balances the axial drag
    X_u u + X_uu u|u| at surge speed ``speed`` (m/s) of a :class:`auv_mj.params6.SixDofParams`."""
    drag = -(six.X_u * speed + six.X_uu * speed * abs(speed))
    return math.copysign(math.sqrt(abs(drag) / six.k_thrust), drag)


def linearize6(vehicle: object = "remus100_6dof", speed: float = 1.5, eps: float = 1e-7):
    """The 6-DOF model linearised about straight and level running at surge speed ``speed``
    (m/s), as a ``control.StateSpace`` with named signals: states :data:`STATES6` (the body
    velocity and the roll and pitch angles, the ones the velocity dynamics depend on), inputs
    :data:`INPUTS6` (rpm and the fins' actual angles, rad: the servo is left out), outputs the
    states. ``vehicle``: a registered 6-DOF vehicle's name, a :class:`auv_mj.vehicles.Vehicle`
    or a :class:`auv_mj.params6.SixDofParams`.

    The model is :func:`auv_mj.dynamics6.body_acceleration` (Fossen's matrix form of the
    plant, M = M_RB + M_A coupling every axis), differentiated by central differences of step
    ``eps`` at nu = (speed, 0, ...), phi = theta = 0, fins at 0 and the trim rpm
    (:func:`trim_rpm6`); the Euler-angle rates there are p and q. The buoyancy margin B - W
    (3.3 N for the REMUS 100) is left unbalanced: an operating point, not an equilibrium of
    the heave and pitch states."""
    from auv_mj import dynamics6  # the analytic model imports SciPy: only when asked

    six = _six(vehicle)
    x0 = np.array((speed, 0, 0, 0, 0, 0, 0, 0), dtype=float)
    u0 = np.array((trim_rpm6(six, speed), 0.0, 0.0))

    def f(x: np.ndarray, u: np.ndarray) -> np.ndarray:
        quat = dynamics6.quat_from_euler(x[6], x[7], 0.0)
        inputs = dynamics6.Inputs6(rpm=u[0])
        nu_dot = dynamics6.body_acceleration(x[:6], quat, u[1:], inputs, six)
        phi, theta = x[6], x[7]
        p, q, r = x[3:6]
        phi_dot = p + (q * math.sin(phi) + r * math.cos(phi)) * math.tan(theta)
        theta_dot = q * math.cos(phi) - r * math.sin(phi)
        return np.concatenate((nu_dot, (phi_dot, theta_dot)))

    def jacobian(g, z0: np.ndarray) -> np.ndarray:
        cols = []
        for i in range(len(z0)):
            dz = np.zeros_like(z0)
            dz[i] = eps * max(1.0, abs(z0[i]))
            cols.append((g(z0 + dz) - g(z0 - dz)) / (2 * dz[i]))
        return np.column_stack(cols)

    A = jacobian(lambda x: f(x, u0), x0)
    B = jacobian(lambda u: f(x0, u), u0)
    return control.ss(
        A, B, np.eye(len(STATES6)), np.zeros((len(STATES6), len(INPUTS6))),
        states=list(STATES6), inputs=list(INPUTS6), outputs=list(STATES6),
        name="linear6",
    )  # fmt: skip


def sway_yaw6(vehicle: object = "remus100_6dof", speed: float = 1.5) -> YawSway:
    """The sway-yaw subsystem (states v, r; input the rudder angle, rad) at surge speed
    ``speed``: the classical directional-stability analysis, with the roll, heave and pitch
    couplings of M left out. From :func:`linearize6`'s A and B, the generalised forces'
    Jacobian J = M A (M = M_RB + M_A: the (v, r) rows and columns of the linearised
    hydrodynamic and Coriolis forces, the rigid body's -m u r included), then
    M_vr^-1 J_vr with M_vr the (v, r) block of M. Today's ``remus100_6dof`` has eigenvalues
    -2.27 and +0.996 1/s at 1.5 m/s (directionally unstable; docs/6dof.md)."""
    six = _six(vehicle)
    lin = linearize6(six, speed)
    mass = np.asarray(six.rigid_mass) + np.asarray(six.added_mass)
    idx = [STATES6.index(s) for s in SWAY_YAW]
    block = mass[np.ix_(idx, idx)]
    forces_x = mass @ np.asarray(lin.A)[:6, :6]
    forces_u = mass @ np.asarray(lin.B)[:6]
    A = np.linalg.solve(block, forces_x[np.ix_(idx, idx)])
    B = np.linalg.solve(block, forces_u[idx][:, [INPUTS6.index("delta_r")]])
    return YawSway(float(speed), A, B, np.linalg.eigvals(A))


def _six(vehicle: object):
    """The :class:`auv_mj.params6.SixDofParams` of a registered name, a Vehicle or itself."""
    six = getattr(vehicles.resolve(vehicle) if isinstance(vehicle, str) else vehicle,
                  "hydrodynamics", vehicle)  # fmt: skip
    if six is None:
        raise ValueError(f"vehicle {vehicle!r} is not a 6-DOF vehicle")
    return six
