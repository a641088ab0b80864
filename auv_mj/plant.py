"""A vehicle as a MuJoCo body, with its hydrodynamics applied through a callback.

Usage::

    from auv_mj.plant import Plant
    plant = Plant.load()                       # the REMUS 100, paper coefficients, RK4
    plant.reset(pose=(0.0, -2.0, 0.0), velocity=(0.2, 0.0, 0.0))
    plant.set_input(10.0, 0.5)                 # surge force N, yaw moment N m (held per step)
    plant.set_disturbance(lambda t, nu: (1.0, 0.0, 0.0))   # tau_d(t, nu), nu = (u, v, r)
    with plant:                                # hydrodynamics callback installed
        plant.step(1000)
    plant.state                                # PlantState(x, y, psi, u, v, r)

The vehicle is data (:mod:`auv_mj.vehicles`): ``Plant.load(vehicle="remus100")`` compiles the
MJCF its ``vehicle.toml`` names and takes its body, joints, actuators and coefficients from
there.

Added mass is exact: at every evaluation (every RK4 stage) the callback solves the full
equations of motion, rigid plus added mass, for the current acceleration and applies
-M_A nu_dot with that acceleration; nothing is lagged or filtered. docs/plant.md derives it.
"""

from __future__ import annotations

import copy
import functools
import math
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import NamedTuple

import mujoco
import numpy as np

from auv_mj import callbacks, hydro6, vehicles
from auv_mj.added_mass import (
    body_kinematics,
    general_passive,
    planar_f,
    planar_passive,
    workspace,
)
from auv_mj.currents import body_current
from auv_mj.disturbances import Disturbance as Eq40  # eq. (40) exactly: type(x) is Eq40
from auv_mj.disturbances import PlanarDisturbance
from auv_mj.dynamics import body_velocity
from auv_mj.hydro import body_force, planar_force
from auv_mj.integrators import ENGINES
from auv_mj.limits import INPUT_LIMIT
from auv_mj.params import VehicleParams
from auv_mj.params6 import SixDofParams

Disturbance = Callable[[float, tuple[float, ...]], tuple[float, ...]]
"""tau_d(t, nu) -> tau_d: body-frame disturbance at time t (s) and body-frame velocity nu, a
tuple with one entry per velocity component of the model, returned as a tuple of the same
length. Planar: nu = (u, v, r) (m/s, m/s, rad/s) -> (tau_d1 N, tau_d2 N, tau_d3 N m), eq. (2);
6-DOF: nu = (u, v, w, p, q, r) -> (X, Y, Z, K, M, N)."""

DisturbanceOfF = Callable[[float, float, float, float], tuple[float, float, float]]
"""tau_d(t, f_u, f_v, f_r): a disturbance that depends on the state only through f of eq. (3)
(m/s^2, m/s^2, rad/s^2), as eq. (40) does; offered as a disturbance's ``of_f`` method."""

MAX_INPUT = INPUT_LIMIT  # N, N m: beyond this (or non-finite) MuJoCo 4.0's actuation hangs
INTEGRATORS = {
    "euler": mujoco.mjtIntegrator.mjINT_EULER,
    "rk4": mujoco.mjtIntegrator.mjINT_RK4,
}
PLANAR_NU = (0, 1, 5)
"""The planar model's velocity components in the 6-DOF order (u, v, w, p, q, r): u, v, r."""
NU_NAMES = ("u", "v", "w", "p", "q", "r")


def model_path(name: str = "remus100") -> Path:
    """The MJCF of the registered vehicle ``name`` (``models/remus100/remus100.xml``)."""
    return vehicles.get(name).mjcf


class PlantState(NamedTuple):
    """Earth-frame pose (m, m, rad) and body-frame velocity (m/s, m/s, rad/s)."""

    x: float
    y: float
    psi: float
    u: float
    v: float
    r: float


class GeneralState(NamedTuple):
    """The state of a plant that is not the planar hull: MuJoCo's generalized positions
    (``qpos``, e.g. x, y, z and a unit quaternion for a free joint) and the body-frame
    velocity ``nu`` of :attr:`Hydrodynamics.nu_index` (m/s, rad/s)."""

    qpos: tuple[float, ...]
    nu: tuple[float, ...]


_new_state = tuple.__new__


class Hydrodynamics:
    """The hydrodynamics callback of one simulation: added mass, Munk terms, damping, tau_d.

    Inside ``mjcb_control`` the bias (``qfrc_bias``) and passive forces are current; the
    actuator forces are brought up to date with ``mj_fwdActuation`` (MuJoCo computes them
    again right after, identically). With F_o the sum of every non-hydrodynamic generalized
    force and J the body Jacobian (nu = J qdot, nu_dot = J qddot + c), the exact acceleration
    solves  (M + J^T M_A J) qddot = F_o + J^T (h(nu_r) + tau_d - M_A c),  and the callback adds
    J^T (h(nu_r) + tau_d - M_A nu_dot) to ``qfrc_passive``, so MuJoCo's own M qddot = F_o + f
    reproduces it. h is :func:`auv_mj.hydro.body_force` at the velocity relative to the water,
    nu_r = nu - nu_c (:attr:`current`, zero by default); the disturbance sees nu itself.

    Two implementations of that one formula: a general one through ``mj_jacBody``,
    ``mj_jacDot`` and ``mj_fullM`` (any joint tree, e.g. a 6-DOF free joint), and one in plain
    floats for the planar slide-slide-hinge hull, whose Jacobian is a rotation by psi and whose
    bias force is identically zero. The planar one is used when the model has that structure;
    a test holds the two equal. Both handlers return at once when called with any MjData but
    their own, so the planar one can be installed as MuJoCo's callback directly.
    """

    def __init__(
        self,
        model: mujoco.MjModel,
        data: mujoco.MjData,
        params: VehicleParams,
        body: str = "hull",
        six_dof: SixDofParams | None = None,
    ):
        self.params = params
        self.six_dof = six_dof
        """The 6-DOF coefficients when the hydrodynamics are :mod:`auv_mj.hydro6`'s (the
        6-DOF vehicle; fins, propeller, buoyancy), else None (:func:`body_force` of
        ``params``)."""
        self.body = model.body(body).id
        self.planar = six_dof is None and _is_planar(model, self.body)
        self.nu_index: tuple[int, ...] = PLANAR_NU if self.planar else tuple(range(6))
        """The model's body-frame velocity components, as indices into (u, v, w, p, q, r):
        what ``nu`` holds for the disturbance, :meth:`set_current` and the plant's state."""
        self._rigid = _rigid_diagonal(model, data)
        self.native = None  # a native.hydro.Context once enable_native() was called
        self._current = [0.0] * 6  # nu_c, 6-DOF order; mutated in place, the handlers read it
        self._current_planar = [0.0, 0.0, 0.0]  # its (u_c, v_c, r_c), for the planar handler
        self._field = None  # an earth-frame current field (auv_mj.currents), or None
        self._set_planar_field = lambda field: None  # rebound by _make_planar
        self.fin_command = [0.0, 0.0]  # 6-DOF: commanded rudder and stern-plane angles, rad
        self.ideal = [0.0] * 6  # 6-DOF: an ideal body-frame force/moment input (N, N m)
        self.set_disturbance(None)
        self.general = self._make_general(model, data)
        self.handler: callbacks.Handler = (
            self._make_planar(model, data) if self.planar else self.general
        )

    # --- the water's velocity ------------------------------------------------------------
    @property
    def current(self) -> tuple[float, ...]:
        """nu_c: the body-frame velocity of the water (components :attr:`nu_index`), zero by
        default. Damping and the Munk/Coriolis added-mass terms act on nu_r = nu - nu_c."""
        return tuple(self._current[i] for i in self.nu_index)

    def set_current(self, nu_c: Sequence[float] | None) -> None:
        """Set nu_c (one entry per :attr:`nu_index` component; None: still water). Read at
        every evaluation, so it may change between steps, also inside ``with plant:``.

        This nu_c is held constant in the body frame (nu_c_dot = 0), so the added-mass
        term stays -M_A nu_dot; a current given in the earth frame, whose body-frame value
        turns with the hull and varies along its path, is :meth:`set_current_field`.
        """
        n = len(self.nu_index)
        values = (0.0,) * n if nu_c is None else tuple(float(x) for x in nu_c)
        if len(values) != n or not all(math.isfinite(x) for x in values):
            names = ", ".join(f"{NU_NAMES[i]}_c" for i in self.nu_index)
            raise ValueError(f"current must be {n} finite numbers ({names}), got {nu_c!r}")
        full = [0.0] * 6
        for i, x in zip(self.nu_index, values, strict=True):
            full[i] = x
        self._current[:] = full
        self._current_planar[:] = (full[0], full[1], full[5])
        if self.planar:
            self._set_planar_moving(any(x != 0.0 for x in self._current_planar))
        if self.native is not None:
            self.native.set_current(tuple(self._current_planar if self.planar else full))

    @property
    def current_field(self):
        """The earth-frame current field (:class:`auv_mj.currents.CurrentField`), or None."""
        return self._field

    def set_current_field(self, field) -> None:
        """An earth-frame current (:class:`auv_mj.currents.CurrentField`; None: none), sampled
        at every evaluation at the stage's time and the body's position: nu_c = R^T V_c and
        its rate nu_c_dot along the motion (:func:`auv_mj.currents.body_current`) enter as
        h(nu_r) + M_A nu_c_dot (docs/plant.md). It replaces the body-frame :attr:`current`
        (which stays as set, unused, while a field is on). With a field the disturbance is
        called as tau_d(t, nu) (eq. (40) on the f of eq. (3) at nu, as in still water), and
        the Python handler steps (the compiled one has no fields).
        """
        if field is not None and not callable(getattr(field, "sample", None)):
            raise ValueError(f"current field must have a sample(t, x, y) method, got {field!r}")
        self._field = field
        self._set_planar_field(field)

    # --- the compiled handler ------------------------------------------------------------
    def enable_native(self, model: mujoco.MjModel, data: mujoco.MjData) -> None:
        """Give this simulation the compiled handlers of :mod:`auv_mj.native.hydro` (the same
        formulas as the Python ones; the model must have been compiled with its numeric tag
        slots, as ``Plant.load(engine="native")`` does): the planar one for the planar hull,
        the general one (a body-frame current, no or a constant disturbance) for any other,
        with the 6-DOF vehicle's forces (:mod:`auv_mj.hydro6`) when it has them; the 6-DOF
        plant keeps the context's fin commands and ideal wrench up to date
        (:meth:`SixDofPlant.set_input`, :meth:`SixDofPlant.set_ideal`)."""
        from auv_mj.native.hydro import Context  # numba is imported only when asked for

        body = None if self.planar else self.body  # the general handler for any other joints
        self.native = Context(model, data, self._rigid, self.params, body, self.six_dof)
        self.native.set_current(tuple(self._current_planar if self.planar else self._current))
        if self.six_dof is not None:  # the inputs the compiled 6-DOF forces read
            self.native.set_fin_command(self.fin_command)
            self.native.set_ideal(self.ideal)
        self._sync_native_disturbance()

    @property
    def native_ready(self) -> bool:
        """True when the compiled handler runs this simulation's hydrodynamics: enabled, the
        disturbance has a compiled form (none, a constant, eq. (40) on the planar hull, or the
        planar eq. (40) on any other through :class:`auv_mj.disturbances.PlanarDisturbance`)
        and no earth-frame current field is set (the compiled handler serves a body-frame
        :attr:`current` only)."""
        return self.native is not None and self._native_disturbance and self._field is None

    def _sync_native_disturbance(self) -> None:
        self._native_disturbance = False
        native = self.native
        if native is None:
            return
        if not self._disturbed:
            native.set_constant(None)
            self._native_disturbance = True
        elif self._constant is not None:
            native.set_constant(self._constant)
            self._native_disturbance = True
        elif self.planar and self._disturbance_f is not None and type(self._disturbance) is Eq40:
            native.set_eq40(self._disturbance.params)
            self._disturbance.latch_into(native.hold)
            self._native_disturbance = True
        elif not self.planar:  # the planar eq. (40) as (d1, d2, 0, 0, 0, d3) at nu's (u, v, r)
            wrapper = self._disturbance
            if type(wrapper) is PlanarDisturbance and type(wrapper.planar) is Eq40:
                native.set_eq40(wrapper.planar.params, wrapper.planar.vehicle)
                wrapper.planar.latch_into(native.hold)
                self._native_disturbance = True

    # --- the disturbance -----------------------------------------------------------------
    @property
    def disturbance(self) -> Disturbance:
        """tau_d(t, nu) applied at every evaluation (assigning it calls
        :meth:`set_disturbance`)."""
        return self._disturbance

    @disturbance.setter
    def disturbance(self, disturbance: Disturbance | None) -> None:
        self.set_disturbance(disturbance)

    def set_disturbance(
        self, disturbance: Disturbance | None, constant: tuple[float, ...] | None = None
    ) -> None:
        """tau_d(t, nu), or None for none. See :meth:`Plant.set_disturbance`. ``constant``:
        the value a constant ``disturbance`` always returns (for the compiled handler)."""
        previous = getattr(self, "_disturbance", None)
        if previous is not None and hasattr(previous, "latch_into"):
            previous.latch_into(None)
        self._constant = constant
        zero = (0.0,) * len(self.nu_index)
        self._disturbance: Disturbance = (
            (lambda t, nu: zero) if disturbance is None else disturbance
        )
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
        if self.native is not None:
            self._sync_native_disturbance()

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
        current = self._current_planar  # (u_c, v_c, r_c), updated in place by set_current
        moving = False  # nu_c != 0; rebound by set_current (through set_moving below)
        field = None  # an earth-frame current field; rebound by set_current_field
        sample = None  # its sample method
        a1_, a2_ = a1, a2

        def set_moving(flag: bool) -> None:
            nonlocal moving
            moving = flag

        def set_field(new) -> None:
            nonlocal field, sample
            field, sample = new, (None if new is None else new.sample)

        self._set_planar_moving = set_moving
        self._set_planar_field = set_field
        set_field(self._field)

        inv, added = (inv_u, inv_v, inv_r), (a1, a2, a6)

        def planar(m: mujoco.MjModel, d: mujoco.MjData) -> None:
            if d is not data:
                return  # another simulation's MjData: never touch it
            try:
                fwd_actuation(m, d)
                psi = qpos[2]
                xd, yd, r = qvel.tolist()
                c, s = cos(psi), sin(psi)
                u, v = body_velocity(psi, xd, yd)
                # hydrodynamics on the velocity relative to the water, nu_r = nu - nu_c
                if field is not None:  # earth-frame field: h(nu_r) + M_A nu_c_dot
                    uc, vc, ucd, vcd = body_current(sample(d.time, qpos[0], qpos[1]), c, s,
                                                    xd, yd, r)  # fmt: skip
                    hx, hy, hn = planar_force(u - uc, v - vc, r, params)
                    h = (hx + a1_ * ucd, hy + a2_ * vcd, hn)
                elif moving:
                    uc, vc, rc = current
                    h = planar_force(u - uc, v - vc, r - rc, params)
                else:  # still water, nu_r = nu: skip the subtraction (a cell read, no more)
                    h = planar_force(u, v, r, params)
                f = planar_f(h, u, v, r, m_lin, inv)  # eq. (3)'s f of the plant's own solve
                if self._disturbance_f is not None:
                    if field is None:
                        tau_d = self._disturbance_f(d.time, *f)
                    else:  # eq. (40) on the f of eq. (3) at nu, as tau_d(t, nu) has it
                        still = planar_f(planar_force(u, v, r, params), u, v, r, m_lin, inv)
                        tau_d = self._disturbance_f(d.time, *still)
                elif self._disturbed:
                    tau_d = self._disturbance(d.time, (u, v, r))
                else:
                    tau_d = (0.0, 0.0, 0.0)
                passive[:] = planar_passive(
                    c, s, passive.tolist(), applied.tolist(), actuator.tolist(), h, f, tau_d,
                    added, inv,
                )  # fmt: skip
            except Exception as exc:
                raise self._fail(d, exc) from exc

        return planar

    def _make_general(self, model: mujoco.MjModel, data: mujoco.MjData) -> callbacks.Handler:
        body = self.body
        nv = model.nv
        jacp, jacr = np.zeros((3, nv)), np.zeros((3, nv))
        jacp_dot, jacr_dot = np.zeros((3, nv)), np.zeros((3, nv))
        mass = np.zeros((nv, nv))
        params, six = self.params, self.six_dof
        added = np.diag(params.added_mass) if six is None else np.array(six.added_mass)
        added_flat = added.ravel().tolist()
        ws = workspace(nv)
        index, current = self.nu_index, self._current
        if six is None:

            def hydrodynamics(nu_r, d, rot):
                return body_force(nu_r, params)

        else:
            hydrodynamics = self._six_dof_forces(model, six)

        def general(m: mujoco.MjModel, d: mujoco.MjData) -> None:
            if d is not data:
                return  # another simulation's MjData: never touch it
            try:
                mujoco.mj_jacBody(m, d, jacp, jacr, body)
                mujoco.mj_jacDot(m, d, jacp_dot, jacr_dot, d.xpos[body], body)
                rot = d.xmat[body].tolist()  # body to world, row-major
                body_kinematics(
                    nv, rot, jacp.ravel().tolist(), jacr.ravel().tolist(),
                    jacp_dot.ravel().tolist(), jacr_dot.ravel().tolist(), d.qvel.tolist(), ws,
                )  # fmt: skip
                full = ws.nu
                tau_d = self._disturbance(d.time, tuple(full[i] for i in index))
                dist = [0.0] * 6
                for i, x in zip(index, tau_d, strict=True):
                    dist[i] = x
                field = self._field
                if field is None:  # a body-frame nu_c, held in the body frame
                    water, water_dot = current, None
                else:  # the earth-frame field at the body origin: nu_c = R^T V_c, its rate
                    rot_m = np.array(rot).reshape(3, 3)
                    ang = np.array(full[3:])
                    pos, pdot = d.xpos[body], rot_m @ np.array(full[:3])  # the origin's velocity
                    vx, vy, vxt, vyt, vxx, vxy, vyx, vyy = field.sample(d.time, pos[0], pos[1])
                    world = np.array((vx, vy, 0.0))
                    accel = np.array(
                        (vxt + vxx * pdot[0] + vxy * pdot[1], vyt + vyx * pdot[0] + vyy * pdot[1],
                         0.0)
                    )  # fmt: skip
                    nu_c = rot_m.T @ world
                    nu_c_dot = rot_m.T @ accel - np.cross(ang, nu_c)
                    water = (*nu_c.tolist(), 0.0, 0.0, 0.0)
                    water_dot = np.array((*nu_c_dot.tolist(), 0.0, 0.0, 0.0))
                # hydrodynamics on the velocity relative to the water, nu_r = nu - nu_c
                nu_r = tuple(a - b for a, b in zip(full, water, strict=True))
                rows = (rot[0:3], rot[3:6], rot[6:9])
                wrench = [w + x for w, x in zip(hydrodynamics(nu_r, d, rows), dist, strict=True)]
                if water_dot is not None:
                    wrench = (np.array(wrench) + added @ water_dot).tolist()  # + M_A nu_c_dot
                mujoco.mj_fwdActuation(m, d)  # after the hydrodynamics: they may set ctrl
                mujoco.mj_fullM(m, d, mass)
                forces = d.qfrc_passive + d.qfrc_applied + d.qfrc_actuator - d.qfrc_bias
                general_passive(nv, wrench, mass.ravel().tolist(), forces.tolist(), added_flat, ws)
                d.qfrc_passive += ws.out
            except Exception as exc:
                raise self._fail(d, exc) from exc

        return general

    def _six_dof_forces(self, model: mujoco.MjModel, six: SixDofParams):
        """The 6-DOF vehicle's body-frame forces for the general handler: every term of
        :func:`auv_mj.hydro6.body_wrench` at the fins' angles (the rudder and stern actuators'
        activations) and the propeller's rpm (its ctrl, clipped to +-rpm_max), buoyancy, and
        the :attr:`ideal` input. It also sets the fin actuators' ctrl to the servo's rate
        toward :attr:`fin_command` (:func:`auv_mj.hydro6.servo_rate`), which MuJoCo integrates
        into the activations (the fin angles): the servo is part of the state."""
        prop = model.actuator("propeller").id
        rudder, stern = model.actuator("rudder").id, model.actuator("stern").id
        act_r, act_s = int(model.actuator_actadr[rudder]), int(model.actuator_actadr[stern])
        command, ideal, n_max = self.fin_command, self.ideal, six.rpm_max

        def forces(nu_r, d, rot):
            act, ctrl = d.act, d.ctrl
            delta_r, delta_s = float(act[act_r]), float(act[act_s])
            ctrl[rudder] = hydro6.servo_rate(command[0], delta_r, six)
            ctrl[stern] = hydro6.servo_rate(command[1], delta_s, six)
            n = min(max(float(ctrl[prop]), -n_max), n_max)
            w = hydro6.body_wrench(nu_r, delta_r, delta_s, n, six)
            b = hydro6.buoyancy_wrench(rot, six)
            return [w[i] + b[i] + ideal[i] for i in range(6)]

        return forces


def _rigid_diagonal(model: mujoco.MjModel, data: mujoco.MjData) -> tuple[float, float]:
    """(M[0, 0], M[-1, -1]) of the joint-space mass matrix: for the planar hull the rigid
    mass m and the yaw inertia Iz (plus armature), constant."""
    full = np.zeros((model.nv, model.nv))
    mujoco.mj_forward(model, data)
    mujoco.mj_fullM(model, data, full)
    return float(full[0, 0]), float(full[-1, -1])


def _compiled(mjcf: Path, engine: str) -> mujoco.MjModel:
    """A fresh copy of the model compiled from ``mjcf`` (for the native engine with the
    handler's tag slots): each file is compiled once per process while it is unchanged (its
    size and modification time), then copied (``mj_copyModel``, 0.7 ms instead of 4 ms)."""
    stat = mjcf.stat()
    return copy.copy(_compile(mjcf.resolve(), engine, stat.st_size, stat.st_mtime_ns))


@functools.lru_cache(maxsize=16)
def _compile(mjcf: Path, engine: str, size: int, mtime: int) -> mujoco.MjModel:
    del size, mtime  # the cache key: a changed file compiles again
    with callbacks.suspended():  # compiling fails while a Python callback is installed
        if engine != "native":
            return mujoco.MjModel.from_xml_path(str(mjcf))
        from auv_mj.native.hydro import NUMERIC, RESERVED

        spec = mujoco.MjSpec.from_file(str(mjcf))  # the same model, with the tag slots
        spec.add_numeric(name=NUMERIC, size=RESERVED, data=[0.0] * RESERVED)
        return spec.compile()


@functools.cache
def planar_vehicle(mjcf: Path, body: str) -> bool:
    """Whether the vehicle MJCF ``mjcf`` (its ``body``) is the planar slide-slide-hinge hull
    the planar handlers (Python and compiled) serve; compiles it once per process."""
    with callbacks.suspended():
        model = mujoco.MjModel.from_xml_path(str(mjcf))
    return _is_planar(model, model.body(body).id)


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
    """A vehicle simulation: one MjModel, one MjData and its hydrodynamics callback.

    Create with :meth:`load`. Step inside ``with plant:`` (callback installed for the whole
    block, the fast way) or call :meth:`step` outside one (installed for that call only).
    A model without the planar slide-slide-hinge structure (e.g. a free joint) is a
    :class:`GeneralPlant`, whose :attr:`state` and :meth:`reset` are in generalized form.
    """

    def __new__(
        cls,
        model: mujoco.MjModel,
        params: VehicleParams,
        vehicle: vehicles.Vehicle | str = "remus100",
        engine: str = "python",
        hydrodynamics: SixDofParams | None = None,
    ) -> Plant:
        if cls is Plant:  # the subclass for this model, as pathlib.Path picks its flavour
            v = vehicles.resolve(vehicle)
            if v.six_dof:
                cls = SixDofPlant
            elif not _is_planar(model, _body_id(model, v)):
                cls = GeneralPlant
        return super().__new__(cls)

    def __init__(
        self,
        model: mujoco.MjModel,
        params: VehicleParams,
        vehicle: vehicles.Vehicle | str = "remus100",
        engine: str = "python",
        hydrodynamics: SixDofParams | None = None,
    ):
        self.vehicle = vehicles.resolve(vehicle)
        self.model = model
        self.data = mujoco.MjData(model)
        self.params = params
        six = None
        if self.vehicle.six_dof:
            six = hydrodynamics or self.vehicle.hydrodynamics
        elif hydrodynamics is not None:
            raise ValueError(
                f"vehicle {self.vehicle.name} is planar: it takes no 6-DOF hydrodynamics"
            )
        self.hydrodynamics: SixDofParams | None = six
        """The 6-DOF coefficients (a 6-DOF vehicle), else None."""
        if six is not None:
            _write_rigid_body(model, _body_id(model, self.vehicle), six)
        self.hydro = Hydrodynamics(
            model, self.data, params, _body_name(model, self.vehicle), six
        )
        if engine not in ENGINES:
            raise ValueError(f"engine must be one of {list(ENGINES)}, got {engine!r}")
        if engine == "native":
            self.hydro.enable_native(model, self.data)
        self._ctrl = self.data.ctrl
        self._qpos, self._qvel = self.data.qpos, self.data.qvel
        self.actuators = _actuator_names(model, self.vehicle)
        """The inputs, in ``ctrl`` order: the vehicle's declared actuators."""
        self._act = {name: model.actuator(name).id for name in self.actuators}
        if len(self.actuators) != 2:
            self.set_input = self._set_inputs  # the two-input method below is for two only
        self._depth = 0

    @classmethod
    def load(
        cls,
        params: VehicleParams | None = None,
        *,
        vehicle: vehicles.Vehicle | str = "remus100",
        timestep: float | None = None,
        integrator: str | None = None,
        input_limits: Sequence[float] | None = None,
        path: str | Path | None = None,
        engine: str = "python",
        hydrodynamics: SixDofParams | None = None,
    ) -> Plant:
        """Compile the vehicle's MJCF and apply ``params`` (mass, yaw inertia) to it.

        vehicle: a registered name (:func:`auv_mj.vehicles.names`) or a
        :class:`auv_mj.vehicles.Vehicle`. params: its coefficients (default: the vehicle's
        own). timestep: s, > 0 (default: the MJCF's). integrator: ``"rk4"`` or ``"euler"``
        (default: the MJCF's). input_limits: one bound per actuator (REMUS 100: tau_u_max N,
        tau_r_max N m) to clamp the actuators, or None for unlimited inputs. path: another
        MJCF to compile instead of the vehicle's (it must have the vehicle's body and
        actuators; its joints are its own). engine: ``"python"`` (the reference handler) or
        ``"native"`` (the compiled one of :mod:`auv_mj.native.hydro`, while the disturbance
        and the current have a compiled form; :attr:`hydro_engine` says which one steps).
        """
        v = vehicles.resolve(vehicle)
        if params is None:
            params = v.params
        model = _compiled(Path(path or v.mjcf), engine)
        if path is None:
            joints = tuple(model.joint(i).name for i in range(model.njnt))
            if joints != v.joints:
                raise ValueError(
                    f"{v.mjcf}: the MJCF's joints {list(joints)} are not the joints "
                    f"{list(v.joints)} that {v.toml} declares"
                )
        body = _body_id(model, v)
        if not v.six_dof:  # a 6-DOF vehicle's rigid body is its hydrodynamics' (__init__)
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
        plant = cls(model, params, v, engine, hydrodynamics)
        plant.set_input_limits(input_limits)
        return plant

    # --- configuration -------------------------------------------------------------------
    def set_input_limits(self, limits: Sequence[float] | None) -> None:
        """Clamp each input to +-its limit (one per actuator, each > 0; REMUS 100:
        (tau_u_max, tau_r_max)), or None for unlimited actuators."""
        if limits is not None and len(limits) != len(self.actuators):
            raise ValueError(
                f"input limits must be {len(self.actuators)} numbers, one per actuator "
                f"({', '.join(self.actuators)}), got {limits!r}"
            )
        for i, name in enumerate(self.actuators):
            a = self._act[name]
            if limits is None:
                self.model.actuator_ctrllimited[a] = 0
                continue
            lim = float(limits[i])
            if not (math.isfinite(lim) and lim > 0):
                raise ValueError(f"input limit for {name} must be a finite number > 0, got {lim!r}")
            self.model.actuator_ctrllimited[a] = 1
            self.model.actuator_ctrlrange[a] = (-lim, lim)

    def set_disturbance(self, disturbance: Disturbance | Sequence[float] | None) -> None:
        """Body-frame tau_d: a constant (one number per velocity component of the model,
        planar: (tau_d1, tau_d2, tau_d3) of eq. (2)), a function (t, nu) -> tuple of the same
        length with nu the body-frame velocity (planar: (u, v, r)), or None for none.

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
            n = len(self.hydro.nu_index)
            if len(const) != n:
                names = ", ".join(f"tau_d along {NU_NAMES[i]}" for i in self.hydro.nu_index)
                raise ValueError(f"disturbance must be {n} numbers ({names}), got {const!r}")
            self.hydro.set_disturbance(lambda t, nu: const, constant=const)

    def set_current(self, nu_c: Sequence[float] | None) -> None:
        """The water's body-frame velocity nu_c (planar: (u_c, v_c, r_c)), or None for still
        water (the default). See :meth:`Hydrodynamics.set_current`."""
        self.hydro.set_current(nu_c)

    @property
    def current(self) -> tuple[float, ...]:
        """nu_c, zero unless :meth:`set_current` was called."""
        return self.hydro.current

    def set_current_field(self, field) -> None:
        """An earth-frame current field (:mod:`auv_mj.currents`), or None. See
        :meth:`Hydrodynamics.set_current_field`."""
        self.hydro.set_current_field(field)

    @property
    def current_field(self):
        """The earth-frame current field, or None."""
        return self.hydro.current_field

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
        u, v = body_velocity(psi, xd, yd)
        # PlantState(...) without NamedTuple.__new__'s Python frame: read once per step
        return _new_state(PlantState, (x, y, psi, u, v, r))

    def set_input(self, tau_u: float, tau_r: float) -> None:
        """Surge force (N) and yaw moment (N m), held constant over each following step.

        For a vehicle with two actuators: its two inputs in declared order (REMUS 100: surge
        force, yaw moment); with any other number this is :meth:`_set_inputs`, one argument
        per actuator. Raises ValueError for a non-finite input or one beyond +-1e9: MuJoCo
        4.0's ``mj_fwdActuation`` does not return on such a control (it hangs inside the
        callback).
        """
        if not (abs(tau_u) < MAX_INPUT and abs(tau_r) < MAX_INPUT):  # also catches NaN
            raise ValueError(
                f"plant input must be finite and within +-{MAX_INPUT:g}, got "
                f"tau_u = {tau_u!r}, tau_r = {tau_r!r}"
            )
        ctrl = self._ctrl
        ctrl[0] = tau_u
        ctrl[1] = tau_r

    def _set_inputs(self, *inputs: float) -> None:
        """One input per actuator, in declared order (units in the vehicle's vehicle.toml)."""
        if len(inputs) != len(self.actuators):
            raise ValueError(
                f"vehicle {self.vehicle.name} takes {len(self.actuators)} inputs "
                f"({', '.join(self.actuators)}), got {len(inputs)}"
            )
        if not all(abs(x) < MAX_INPUT for x in inputs):  # also catches NaN
            raise ValueError(
                f"plant input must be finite and within +-{MAX_INPUT:g}, got {inputs!r}"
            )
        self._ctrl[:] = inputs

    # --- stepping ------------------------------------------------------------------------
    @property
    def hydro_engine(self) -> str:
        """``"native"`` when the compiled handler steps this plant, else ``"python"``."""
        return "native" if self.hydro.native_ready else "python"

    def _register(self) -> None:
        if self.hydro.native_ready:
            from auv_mj.native.hydro import CALLBACK

            callbacks.register_native(self.data, CALLBACK)
        else:
            callbacks.register(self.data, self.hydro.handler, guarded=True)

    def __enter__(self) -> Plant:
        if self._depth == 0:
            self._register()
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
            self._register()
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


class GeneralPlant(Plant):
    """A plant whose joints are not the planar slide-slide-hinge hull (e.g. a 6-DOF free
    joint): state and reset in MuJoCo's generalized positions and the body-frame velocity
    (all six components, :attr:`Hydrodynamics.nu_index`). :meth:`Plant.load` returns one
    for such a model; stepping, inputs and disturbances are as for :class:`Plant`."""

    def __init__(
        self,
        model: mujoco.MjModel,
        params: VehicleParams,
        vehicle: vehicles.Vehicle | str = "remus100",
        engine: str = "python",
        hydrodynamics: SixDofParams | None = None,
    ):
        super().__init__(model, params, vehicle, engine, hydrodynamics)
        self._scratch = mujoco.MjData(model)  # kinematics for :attr:`state`, not self.data's

    def reset(
        self,
        pose: Sequence[float] | None = None,
        velocity: Sequence[float] | None = None,
        time: float = 0.0,
    ) -> None:
        """Set ``qpos`` (default: the model's ``qpos0``) and the body-frame velocity nu
        (m/s, rad/s; default zero), mapped to ``qvel`` through the body Jacobian at that
        pose (least squares where the joints cannot produce it); zero inputs."""
        model, data = self.model, self.data
        mujoco.mj_resetData(model, data)
        if pose is not None:
            q = np.asarray(pose, dtype=float)
            if q.shape != (model.nq,):
                raise ValueError(f"pose must be {model.nq} numbers (qpos), got {pose!r}")
            data.qpos[:] = q
        data.time = time
        mujoco.mj_kinematics(model, data)
        mujoco.mj_comPos(model, data)
        if velocity is not None:
            nu = np.asarray(velocity, dtype=float)
            index = self.hydro.nu_index
            if nu.shape != (len(index),):
                raise ValueError(f"velocity must be {len(index)} numbers (nu), got {velocity!r}")
            jac = _body_jacobian(model, data, self.hydro.body)[list(index)]
            data.qvel[:] = np.linalg.lstsq(jac, nu, rcond=None)[0]

    @property
    def state(self) -> GeneralState:  # type: ignore[override]
        """(qpos, nu): generalized positions and the body-frame velocity."""
        self._scratch.qpos[:] = self.data.qpos
        jac = _body_jacobian(self.model, self._scratch, self.hydro.body)
        nu = (jac @ self.data.qvel).tolist()
        qpos = tuple(self.data.qpos.tolist())
        return GeneralState(qpos, tuple(nu[i] for i in self.hydro.nu_index))


class SixDofState(NamedTuple):
    """The 6-DOF vehicle's state: NED position of the body origin (m; z is depth), Euler
    angles (rad, ZYX: roll phi, pitch theta, yaw psi), body-frame velocity (m/s, rad/s), the
    fins' angles (rad) and the propeller's speed (rpm)."""

    x: float
    y: float
    z: float
    phi: float
    theta: float
    psi: float
    u: float
    v: float
    w: float
    p: float
    q: float
    r: float
    delta_r: float
    delta_s: float
    rpm: float


def euler_to_quat(phi: float, theta: float, psi: float) -> tuple[float, float, float, float]:
    """The unit quaternion (w, x, y, z) of R = Rz(psi) Ry(theta) Rx(phi) (Fossen's ZYX)."""
    cr, sr = math.cos(phi / 2), math.sin(phi / 2)
    cp, sp = math.cos(theta / 2), math.sin(theta / 2)
    cy, sy = math.cos(psi / 2), math.sin(psi / 2)
    return (
        cr * cp * cy + sr * sp * sy,
        sr * cp * cy - cr * sp * sy,
        cr * sp * cy + sr * cp * sy,
        cr * cp * sy - sr * sp * cy,
    )


def free_body_velocity(rot, qvel) -> tuple[float, float, float, float, float, float]:
    """nu = (u, v, w, p, q, r) of a free joint's body from its body-to-world rotation ``rot``
    (3 x 3, row-major, flat) and its qvel (MuJoCo's: the linear velocity in the world frame,
    the angular velocity in the body frame): (R^T qvel[:3], qvel[3:])."""
    v0, v1, v2 = qvel[0], qvel[1], qvel[2]
    return (
        rot[0] * v0 + rot[3] * v1 + rot[6] * v2,
        rot[1] * v0 + rot[4] * v1 + rot[7] * v2,
        rot[2] * v0 + rot[5] * v1 + rot[8] * v2,
        qvel[3], qvel[4], qvel[5],
    )  # fmt: skip


def rotation_to_euler(rot) -> tuple[float, float, float]:
    """(phi, theta, psi) of a body-to-NED rotation matrix (rows indexable), ZYX."""
    theta = -math.asin(min(max(rot[2][0], -1.0), 1.0))
    return math.atan2(rot[2][1], rot[2][2]), theta, math.atan2(rot[1][0], rot[0][0])


class SixDofPlant(GeneralPlant):
    """The 6-DOF vehicle (a vehicle with ``[hydrodynamics]``, e.g. ``remus100_6dof``): a free
    hull in NED (gravity +z, z is depth) whose hydrodynamics are :mod:`auv_mj.hydro6`'s,
    applied with the exact added-mass solve of :class:`Hydrodynamics` (the full, non-diagonal
    M_A). Inputs: propeller rpm and the fins' commanded angles (:meth:`set_input`); the fins
    follow through their rate-limited servo. :attr:`state6` reads everything at once."""

    def __init__(self, model, params, vehicle="remus100_6dof", engine="python", hydrodynamics=None):
        super().__init__(model, params, vehicle, engine, hydrodynamics)
        six = self.hydrodynamics
        assert six is not None
        self._prop = model.actuator("propeller").id
        self._fins = tuple(
            int(model.actuator_actadr[model.actuator(name).id]) for name in ("rudder", "stern")
        )
        for name, lim in (("propeller", six.rpm_max), ("rudder", six.fin_rate),
                          ("stern", six.fin_rate)):  # fmt: skip
            a = model.actuator(name).id
            model.actuator_ctrllimited[a] = 1
            model.actuator_ctrlrange[a] = (-lim, lim)
        for name in ("rudder", "stern"):
            a = model.actuator(name).id
            model.actuator_actlimited[a] = 1
            model.actuator_actrange[a] = (-six.fin_max, six.fin_max)

    def set_input_limits(self, limits: Sequence[float] | None) -> None:
        """The 6-DOF vehicle's limits are its coefficients' (rpm_max, fin_max, fin_rate)."""
        if limits is not None:
            raise ValueError(
                f"vehicle {self.vehicle.name}: its input limits are its [hydrodynamics] "
                "rpm_max, fin_max and fin_rate; input_limits must be None"
            )

    def set_input(self, rpm: float, delta_r: float, delta_s: float) -> None:  # type: ignore[override]
        """Propeller speed (rpm, clipped to +-rpm_max) and the fins' commanded angles (rad,
        clipped to +-fin_max), held until the next call."""
        if not all(abs(x) < MAX_INPUT for x in (rpm, delta_r, delta_s)):  # also NaN
            raise ValueError(
                f"plant input must be finite and within +-{MAX_INPUT:g}, got "
                f"rpm = {rpm!r}, delta_r = {delta_r!r}, delta_s = {delta_s!r}"
            )
        self._ctrl[self._prop] = rpm
        command = self.hydro.fin_command
        command[:] = (float(delta_r), float(delta_s))
        native = self.hydro.native
        if native is not None:  # the compiled handler reads its own copy
            native.set_fin_command(command)

    _set_inputs = set_input

    def set_ideal(self, wrench: Sequence[float] | None) -> None:
        """An ideal body-frame force and moment (X, Y, Z, K, M, N; N, N m) added to the
        hydrodynamics, e.g. the paper's direct (tau_u, tau_r); None for none."""
        values = (0.0,) * 6 if wrench is None else tuple(float(x) for x in wrench)
        if len(values) != 6 or not all(abs(x) < MAX_INPUT for x in values):
            raise ValueError(
                f"ideal wrench must be 6 finite numbers (X, Y, Z, K, M, N), got {wrench!r}"
            )
        self.hydro.ideal[:] = values
        native = self.hydro.native
        if native is not None:
            # the compiled handler's copies: the ideal wrench, and the fin commands too, which
            # reset6 writes into hydro.fin_command directly before it calls this
            native.set_ideal(values)
            native.set_fin_command(self.hydro.fin_command)

    def reset6(
        self,
        position: Sequence[float] = (0.0, 0.0, 0.0),
        attitude: Sequence[float] = (0.0, 0.0, 0.0),
        velocity: Sequence[float] = (0.0,) * 6,
        fins: Sequence[float] = (0.0, 0.0),
        time: float = 0.0,
    ) -> None:
        """NED position (m), Euler angles (phi, theta, psi; rad), body velocity nu (6) and the
        fins' angles (rad, also their commands); zero rpm, no ideal input."""
        qpos = (*(float(x) for x in position), *euler_to_quat(*(float(a) for a in attitude)))
        self.reset(qpos, velocity, time)
        for adr, angle in zip(self._fins, fins, strict=True):
            self.data.act[adr] = angle
        self.hydro.fin_command[:] = (float(fins[0]), float(fins[1]))
        self.set_ideal(None)

    @property
    def state6(self) -> SixDofState:
        """Position, attitude, body velocity, fin angles and rpm (:class:`SixDofState`): the
        Euler angles of qpos's quaternion, the body velocity of the free joint's qvel
        (:func:`free_body_velocity`, with the rotation of the normalised quaternion, as
        MuJoCo's kinematics build it)."""
        qpos = self.data.qpos.tolist()
        rot = _quat_to_rotation(qpos[3:7])
        phi, theta, psi = rotation_to_euler(rot)
        unit = np.array(qpos[3:7])
        mujoco.mju_normalize4(unit)
        rot_unit = [x for row in _quat_to_rotation(unit) for x in row]
        nu = free_body_velocity(rot_unit, self.data.qvel.tolist())
        act = self.data.act
        rpm = min(max(float(self._ctrl[self._prop]), -self.hydrodynamics.rpm_max),
                  self.hydrodynamics.rpm_max)  # fmt: skip
        return SixDofState(
            *qpos[:3], phi, theta, psi, *nu, float(act[self._fins[0]]), float(act[self._fins[1]]),
            rpm,
        )


def _quat_to_rotation(quat) -> list[list[float]]:
    mat = np.zeros(9)
    mujoco.mju_quat2Mat(mat, np.asarray(quat, dtype=float))
    return mat.reshape(3, 3).tolist()


def _write_rigid_body(model: mujoco.MjModel, body: int, six: SixDofParams) -> None:
    """Mass, centre of gravity and inertia (principal axes about the CG) of ``six`` into
    ``model``'s ``body``; gravity along NED +z."""
    values, vectors = np.linalg.eigh(np.asarray(six.inertia_cg))
    if np.linalg.det(vectors) < 0:
        vectors[:, 0] *= -1
    quat = np.zeros(4)
    mujoco.mju_mat2Quat(quat, vectors.reshape(-1))
    order = np.argsort(np.argmax(np.abs(vectors), axis=0))  # keep body-axis order if aligned
    if np.allclose(np.abs(vectors[:, order]), np.eye(3)):
        values, quat = values[order], np.array((1.0, 0.0, 0.0, 0.0))
    model.body_mass[body] = six.m
    model.body_ipos[body] = six.r_g
    model.body_inertia[body] = values
    model.body_iquat[body] = quat
    # the compiler's shortcut flag for this body's inertial frame must describe the new one,
    # or MuJoCo keeps the old (e.g. "rotation = the body's") and drops products of inertia
    same = mujoco.mjtSameFrame
    if np.array_equal(quat, (1.0, 0.0, 0.0, 0.0)):
        flag = same.mjSAMEFRAME_BODY if not np.any(six.r_g) else same.mjSAMEFRAME_BODYROT
    else:
        flag = same.mjSAMEFRAME_NONE
    model.body_sameframe[body] = int(flag)
    model.opt.gravity[:] = (0.0, 0.0, six.g)


def _body_jacobian(model: mujoco.MjModel, data: mujoco.MjData, body: int) -> np.ndarray:
    """The 6 x nv body-frame Jacobian of ``body`` (nu = J qvel) at ``data.qpos``; updates
    ``data``'s kinematics."""
    jacp, jacr = np.zeros((3, model.nv)), np.zeros((3, model.nv))
    mujoco.mj_kinematics(model, data)
    mujoco.mj_comPos(model, data)
    mujoco.mj_jacBody(model, data, jacp, jacr, body)
    rot_t = data.xmat[body].reshape(3, 3).T
    return np.vstack((rot_t @ jacp, rot_t @ jacr))


def _body_name(model: mujoco.MjModel, vehicle: vehicles.Vehicle) -> str:
    _body_id(model, vehicle)
    return vehicle.body


def _body_id(model: mujoco.MjModel, vehicle: vehicles.Vehicle) -> int:
    """The id of the vehicle's declared body; ValueError if the model lacks it."""
    try:
        return model.body(vehicle.body).id
    except KeyError:
        bodies = [model.body(i).name for i in range(1, model.nbody)]
        raise ValueError(
            f"vehicle {vehicle.name} declares body '{vehicle.body}' ({vehicle.toml}), which "
            f"the MJCF does not have; its bodies: {bodies}"
        ) from None


def _actuator_names(model: mujoco.MjModel, vehicle: vehicles.Vehicle) -> tuple[str, ...]:
    """The vehicle's declared actuators, checked against the model's, in order."""
    have = tuple(model.actuator(i).name for i in range(model.nu))
    if have != vehicle.actuator_names:
        raise ValueError(
            f"the MJCF's actuators {list(have)} are not the actuators "
            f"{list(vehicle.actuator_names)} that {vehicle.toml} declares (same names, same order)"
        )
    return have
