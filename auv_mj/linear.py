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

from auv_mj import dynamics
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
