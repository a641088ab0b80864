"""The REMUS 100 as a MuJoCo body, with its hydrodynamics applied through a callback.

Usage::

    from auv_mj.plant import Plant
    plant = Plant.load()                       # paper coefficients, RK4, default timestep
    plant.reset(pose=(0.0, -2.0, 0.0), velocity=(0.2, 0.0, 0.0))
    plant.set_input(10.0, 0.5)                 # surge force N, yaw moment N m (held per step)
    plant.set_disturbance(lambda t, u, v, r: (1.0, 0.0, 0.0))
    with plant:                                # hydrodynamics callback installed
        plant.step(1000)
    plant.state                                # PlantState(x, y, psi, u, v, r)

Added mass is exact: at every evaluation (every RK4 stage) the callback solves the full
equations of motion, rigid plus added mass, for the current acceleration and applies
-M_A nu_dot with that acceleration; nothing is lagged or filtered. docs/plant.md derives it.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from pathlib import Path
from typing import NamedTuple

import mujoco
import numpy as np

from auv_mj import callbacks
from auv_mj.hydro import body_force, planar_force
from auv_mj.params import REMUS100, VehicleParams
from auv_mj.paths import models_dir

Disturbance = Callable[[float, float, float, float], tuple[float, float, float]]
"""tau_d(t, u, v, r) -> (tau_d1, tau_d2, tau_d3): body-frame N, N, N m (eq. (2))."""

DisturbanceOfF = Callable[[float, float, float, float], tuple[float, float, float]]
"""tau_d(t, f_u, f_v, f_r): a disturbance that depends on the state only through f of eq. (3)
(m/s^2, m/s^2, rad/s^2), as eq. (40) does; offered as a disturbance's ``of_f`` method."""

JOINTS = ("x", "y", "yaw")
ACTUATORS = ("surge", "yaw")
BODY = "hull"
MAX_INPUT = 1e9  # N, N m: beyond this (or non-finite) MuJoCo 4.0's actuation hangs
INTEGRATORS = {
    "euler": mujoco.mjtIntegrator.mjINT_EULER,
    "rk4": mujoco.mjtIntegrator.mjINT_RK4,
}


def model_path() -> Path:
    """The REMUS 100 MJCF (``models/remus100/remus100.xml``)."""
    return models_dir() / "remus100" / "remus100.xml"


class PlantState(NamedTuple):
    """Earth-frame pose (m, m, rad) and body-frame velocity (m/s, m/s, rad/s)."""

    x: float
    y: float
    psi: float
    u: float
    v: float
    r: float


_new_state = tuple.__new__


def _no_disturbance(t: float, u: float, v: float, r: float) -> tuple[float, float, float]:
    return (0.0, 0.0, 0.0)


class Hydrodynamics:
    """The hydrodynamics callback of one simulation: added mass, Munk terms, damping, tau_d.

    Inside ``mjcb_control`` the bias (``qfrc_bias``) and passive forces are current; the
    actuator forces are brought up to date with ``mj_fwdActuation`` (MuJoCo computes them
    again right after, identically). With F_o the sum of every non-hydrodynamic generalized
    force and J the body Jacobian (nu = J qdot, nu_dot = J qddot + c), the exact acceleration
    solves  (M + J^T M_A J) qddot = F_o + J^T (h(nu) + tau_d - M_A c),  and the callback adds
    J^T (h(nu) + tau_d - M_A nu_dot) to ``qfrc_passive``, so MuJoCo's own M qddot = F_o + f
    reproduces it. h is :func:`auv_mj.hydro.body_force`.

    Two implementations of that one formula: a general one through ``mj_jacBody``,
    ``mj_jacDot`` and ``mj_fullM`` (any joint tree, e.g. a 6-DOF free joint), and one in plain
    floats for the planar slide-slide-hinge hull, whose Jacobian is a rotation by psi and whose
    bias force is identically zero. The planar one is used when the model has that structure;
    a test holds the two equal. Both handlers return at once when called with any MjData but
    their own, so the planar one can be installed as MuJoCo's callback directly.
    """

    def __init__(self, model: mujoco.MjModel, data: mujoco.MjData, params: VehicleParams):
        self.params = params
        self.planar = _is_planar(model, model.body(BODY).id)
        self._rigid = _rigid_diagonal(model, data)
        self.set_disturbance(None)
        self.general = self._make_general(model, data)
        self.handler: callbacks.Handler = (
            self._make_planar(model, data) if self.planar else self.general
        )

    @property
    def disturbance(self) -> Disturbance:
        """tau_d(t, u, v, r) applied at every evaluation (assigning it calls
        :meth:`set_disturbance`)."""
        return self._disturbance

    @disturbance.setter
    def disturbance(self, disturbance: Disturbance | None) -> None:
        self.set_disturbance(disturbance)

    def set_disturbance(self, disturbance: Disturbance | None) -> None:
        """tau_d(t, u, v, r), or None for none. See :meth:`Plant.set_disturbance`."""
        self._disturbance: Disturbance = _no_disturbance if disturbance is None else disturbance
        self._disturbed = disturbance is not None  # False: tau_d = 0, nothing is called
        self._disturbance_f: DisturbanceOfF | None = None
        of_f = getattr(disturbance, "of_f", None)
        m_lin, m_rot = self._rigid
        if (
            self.planar
            and callable(of_f)
            and getattr(disturbance, "vehicle", None) == self.params
            and (m_lin, m_rot) == (self.params.m, self.params.Iz)
        ):
            # The planar solve computes eq. (3)'s f_u, f_v, f_r of exactly this model anyway
            # (the MJCF's rigid mass and inertia are the params'), so hand them over instead
            # of letting the disturbance evaluate the hydrodynamics a second time.
            self._disturbance_f = of_f

    def _fail(self, d: mujoco.MjData, exc: Exception) -> callbacks.CallbackError:
        return callbacks.CallbackError(
            f"hydrodynamics callback (mjcb_control) failed at t = {d.time:.6g} s: "
            f"{type(exc).__name__}: {exc}"
        )

    def _make_planar(self, model: mujoco.MjModel, data: mujoco.MjData) -> callbacks.Handler:
        m_lin, m_rot = self._rigid  # diag(m, m, Iz + armature), constant
        params = self.params
        a1, a2, _, _, _, a6 = params.added_mass
        inv_u, inv_v, inv_r = 1.0 / (m_lin + a1), 1.0 / (m_lin + a2), 1.0 / (m_rot + a6)
        qpos, qvel = data.qpos, data.qvel
        passive, applied, actuator = data.qfrc_passive, data.qfrc_applied, data.qfrc_actuator
        fwd_actuation, cos, sin = mujoco.mj_fwdActuation, math.cos, math.sin

        def planar(m: mujoco.MjModel, d: mujoco.MjData) -> None:
            if d is not data:
                return  # another simulation's MjData: never touch it
            try:
                fwd_actuation(m, d)
                psi = qpos[2]
                xd, yd, r = qvel.tolist()
                c, s = cos(psi), sin(psi)
                u = c * xd + s * yd
                v = -s * xd + c * yd
                # F_o: every other generalized force (qfrc_bias is zero for this structure),
                # and its body-frame components F_b = J^-T F_o.
                p0, p1, p2 = passive.tolist()
                q0, q1, q2 = applied.tolist()
                t0, t1, t2 = actuator.tolist()
                fx, fy, fn = p0 + q0 + t0, p1 + q1 + t1, p2 + q2 + t2
                fbu, fbv = c * fx + s * fy, -s * fx + c * fy
                hx, hy, hn = planar_force(u, v, r, params)
                # Body-frame eq. (2), rigid plus added mass, solved for nu_dot:
                # (m + a1) u_dot = F_u + h_u + m v r + tau_d1, ..., i.e. eq. (3):
                # nu_dot = f + M^-1 (F_b + tau_d) with f = (f_u, f_v, f_r) below.
                f_u = (hx + m_lin * v * r) * inv_u
                f_v = (hy - m_lin * u * r) * inv_v
                f_r = hn * inv_r
                if self._disturbance_f is not None:
                    d1, d2, d3 = self._disturbance_f(d.time, f_u, f_v, f_r)
                elif self._disturbed:
                    d1, d2, d3 = self._disturbance(d.time, u, v, r)
                else:
                    d1 = d2 = d3 = 0.0
                u_dot = f_u + (fbu + d1) * inv_u
                v_dot = f_v + (fbv + d2) * inv_v
                r_dot = f_r + (fn + d3) * inv_r
                # Callback wrench h + tau_d - M_A nu_dot, rotated to generalized forces.
                bx = hx + d1 - a1 * u_dot
                by = hy + d2 - a2 * v_dot
                passive[0] = p0 + c * bx - s * by
                passive[1] = p1 + s * bx + c * by
                passive[2] = p2 + hn + d3 - a6 * r_dot
            except Exception as exc:
                raise self._fail(d, exc) from exc

        return planar

    def _make_general(self, model: mujoco.MjModel, data: mujoco.MjData) -> callbacks.Handler:
        body = model.body(BODY).id
        nv = model.nv
        jacp, jacr = np.zeros((3, nv)), np.zeros((3, nv))
        jacp_dot, jacr_dot = np.zeros((3, nv)), np.zeros((3, nv))
        mass = np.zeros((nv, nv))
        added = np.diag(self.params.added_mass)
        params = self.params

        def general(m: mujoco.MjModel, d: mujoco.MjData) -> None:
            if d is not data:
                return  # another simulation's MjData: never touch it
            try:
                mujoco.mj_fwdActuation(m, d)
                mujoco.mj_jacBody(m, d, jacp, jacr, body)
                mujoco.mj_jacDot(m, d, jacp_dot, jacr_dot, d.xpos[body], body)
                rot_t = d.xmat[body].reshape(3, 3).T
                jac = np.vstack((rot_t @ jacp, rot_t @ jacr))  # body-frame Jacobian, 6 x nv
                qvel = d.qvel
                nu = jac @ qvel
                lin, ang = nu[:3], nu[3:]
                # nu_dot = J qddot + c: c from the moving point and the rotating frame.
                c_bias = np.concatenate(
                    (rot_t @ (jacp_dot @ qvel) - np.cross(ang, lin), rot_t @ (jacr_dot @ qvel))
                )
                u, v, r = float(nu[0]), float(nu[1]), float(nu[5])
                d1, d2, d3 = self._disturbance(d.time, u, v, r)
                wrench = np.array(body_force(tuple(nu.tolist()), params))
                wrench += (d1, d2, 0.0, 0.0, 0.0, d3)
                mujoco.mj_fullM(m, d, mass)
                forces = d.qfrc_passive + d.qfrc_applied + d.qfrc_actuator - d.qfrc_bias
                jac_t_added = jac.T @ added
                qacc = np.linalg.solve(
                    mass + jac_t_added @ jac, forces + jac.T @ wrench - jac_t_added @ c_bias
                )
                nu_dot = jac @ qacc + c_bias
                d.qfrc_passive += jac.T @ (wrench - added @ nu_dot)
            except Exception as exc:
                raise self._fail(d, exc) from exc

        return general


def _rigid_diagonal(model: mujoco.MjModel, data: mujoco.MjData) -> tuple[float, float]:
    """(M[0, 0], M[-1, -1]) of the joint-space mass matrix: for the planar hull the rigid
    mass m and the yaw inertia Iz (plus armature), constant."""
    full = np.zeros((model.nv, model.nv))
    mujoco.mj_forward(model, data)
    mujoco.mj_fullM(model, data, full)
    return float(full[0, 0]), float(full[-1, -1])


def _is_planar(model: mujoco.MjModel, body: int) -> bool:
    """Slide x, slide y (world axes), hinge z at the body origin, COM at the origin."""
    if model.nv != 3 or model.njnt != 3:
        return False
    kinds = [int(t) for t in model.jnt_type]
    slide, hinge = mujoco.mjtJoint.mjJNT_SLIDE, mujoco.mjtJoint.mjJNT_HINGE
    axes = np.asarray(model.jnt_axis)
    return (
        kinds == [slide, slide, hinge]
        and all(int(b) == body for b in model.jnt_bodyid)
        and np.allclose(axes, np.eye(3))
        and np.allclose(model.jnt_pos[2], 0.0)
        and np.allclose(model.body_ipos[body], 0.0)
    )


class Plant:
    """A REMUS 100 simulation: one MjModel, one MjData and its hydrodynamics callback.

    Create with :meth:`load`. Step inside ``with plant:`` (callback installed for the whole
    block, the fast way) or call :meth:`step` outside one (installed for that call only).
    """

    def __init__(self, model: mujoco.MjModel, params: VehicleParams):
        self.model = model
        self.data = mujoco.MjData(model)
        self.params = params
        self.hydro = Hydrodynamics(model, self.data, params)
        self._ctrl = self.data.ctrl
        self._qpos, self._qvel = self.data.qpos, self.data.qvel
        self._act = {name: model.actuator(name).id for name in ACTUATORS}
        self._depth = 0

    @classmethod
    def load(
        cls,
        params: VehicleParams = REMUS100,
        *,
        timestep: float | None = None,
        integrator: str | None = None,
        input_limits: tuple[float, float] | None = None,
        path: str | Path | None = None,
    ) -> Plant:
        """Compile the MJCF and apply ``params`` (mass, yaw inertia) to it.

        timestep: s, > 0 (default: the MJCF's). integrator: ``"rk4"`` or ``"euler"``
        (default: the MJCF's). input_limits: (tau_u_max N, tau_r_max N m) to clamp the
        actuators, or None for unlimited inputs.
        """
        with callbacks.suspended():  # compiling fails while a Python callback is installed
            model = mujoco.MjModel.from_xml_path(str(path or model_path()))
        body = model.body(BODY).id
        model.body_mass[body] = params.m
        model.body_inertia[body, 2] = params.Iz
        if timestep is not None:
            if not (math.isfinite(timestep) and timestep > 0):
                raise ValueError(f"timestep must be a finite number > 0 s, got {timestep!r}")
            model.opt.timestep = timestep
        if integrator is not None:
            if integrator not in INTEGRATORS:
                raise ValueError(
                    f"integrator must be one of {sorted(INTEGRATORS)}, got {integrator!r}"
                )
            model.opt.integrator = INTEGRATORS[integrator]
        plant = cls(model, params)
        plant.set_input_limits(input_limits)
        return plant

    # --- configuration -------------------------------------------------------------------
    def set_input_limits(self, limits: tuple[float, float] | None) -> None:
        """Clamp (tau_u_max, tau_r_max), both > 0, or None for unlimited actuators."""
        for i, name in enumerate(ACTUATORS):
            a = self._act[name]
            if limits is None:
                self.model.actuator_ctrllimited[a] = 0
                continue
            lim = float(limits[i])
            if not (math.isfinite(lim) and lim > 0):
                raise ValueError(f"input limit for {name} must be a finite number > 0, got {lim!r}")
            self.model.actuator_ctrllimited[a] = 1
            self.model.actuator_ctrlrange[a] = (-lim, lim)

    def set_disturbance(self, disturbance: Disturbance | tuple[float, float, float] | None) -> None:
        """Body-frame tau_d of eq. (2): a constant triple, or a function (t, u, v, r) -> triple.

        The function is evaluated at every integrator stage (stage time and state), so a
        smooth disturbance keeps the integrator's order. If it also has an ``of_f(t, f_u, f_v,
        f_r)`` method and a ``vehicle`` equal to this plant's params (as
        :class:`auv_mj.disturbances.Disturbance` has), the planar plant calls that instead
        with the f of eq. (3) its own solve computes, so the hydrodynamics are evaluated once
        per stage; both must give the same tau_d.
        """
        if disturbance is None or callable(disturbance):
            self.hydro.set_disturbance(disturbance)
        else:
            const = tuple(float(x) for x in disturbance)
            if len(const) != 3:
                raise ValueError("disturbance must be (tau_d1, tau_d2, tau_d3)")
            self.hydro.set_disturbance(lambda t, u, v, r: const)

    # --- state ---------------------------------------------------------------------------
    def reset(
        self,
        pose: tuple[float, float, float] = (0.0, 0.0, 0.0),
        velocity: tuple[float, float, float] = (0.0, 0.0, 0.0),
        time: float = 0.0,
    ) -> None:
        """Set earth-frame pose (x, y, psi) and body-frame velocity (u, v, r); zero inputs."""
        mujoco.mj_resetData(self.model, self.data)
        x, y, psi = (float(p) for p in pose)
        u, v, r = (float(p) for p in velocity)
        c, s = math.cos(psi), math.sin(psi)
        self.data.qpos[:] = (x, y, psi)
        self.data.qvel[:] = (c * u - s * v, s * u + c * v, r)
        self.data.time = time
        mujoco.mj_kinematics(self.model, self.data)

    @property
    def time(self) -> float:
        return self.data.time

    @property
    def state(self) -> PlantState:
        """(x, y, psi, u, v, r): eq. (1)'s pose and body-frame velocities."""
        x, y, psi = self._qpos.tolist()
        xd, yd, r = self._qvel.tolist()
        c, s = math.cos(psi), math.sin(psi)
        # PlantState(...) without NamedTuple.__new__'s Python frame: read once per step
        return _new_state(PlantState, (x, y, psi, c * xd + s * yd, -s * xd + c * yd, r))

    def set_input(self, tau_u: float, tau_r: float) -> None:
        """Surge force (N) and yaw moment (N m), held constant over each following step.

        Raises ValueError for a non-finite input or one beyond +-1e9: MuJoCo 4.0's
        ``mj_fwdActuation`` does not return on such a control (it hangs inside the callback).
        """
        if not (abs(tau_u) < MAX_INPUT and abs(tau_r) < MAX_INPUT):  # also catches NaN
            raise ValueError(
                f"plant input must be finite and within +-{MAX_INPUT:g}, got "
                f"tau_u = {tau_u!r}, tau_r = {tau_r!r}"
            )
        ctrl = self._ctrl
        ctrl[0] = tau_u
        ctrl[1] = tau_r

    # --- stepping ------------------------------------------------------------------------
    def __enter__(self) -> Plant:
        if self._depth == 0:
            callbacks.register(self.data, self.hydro.handler, guarded=True)
        self._depth += 1
        return self

    def __exit__(self, *exc) -> None:
        if self._depth > 0:
            self._depth -= 1
            if self._depth == 0:
                callbacks.unregister(self.data)

    def step(self, n: int = 1) -> None:
        """Advance n timesteps. On any error the callback is removed before re-raising."""
        temporary = self._depth == 0
        if temporary:
            callbacks.register(self.data, self.hydro.handler, guarded=True)
        else:
            callbacks.ensure_installed()
        try:
            for _ in range(n):
                mujoco.mj_step(self.model, self.data)
        except BaseException:
            self._depth = 0  # leave nothing installed, even inside a with-block
            callbacks.unregister(self.data)
            raise
        if temporary:
            callbacks.unregister(self.data)
