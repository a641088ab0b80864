"""The hydrodynamics callback of one simulation (:class:`Hydrodynamics`): exact added mass,
Munk terms, damping, the current and tau_d, as Python handlers for MuJoCo's ``mjcb_control``
(the compiled ones are :mod:`auv_mj.native.hydro`'s). docs/plant.md derives the solve."""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence

import mujoco
import numpy as np

from auv_mj import callbacks, hydro6
from auv_mj.added_mass import (
    body_kinematics,
    general_passive,
    planar_f,
    planar_passive,
    workspace,
)
from auv_mj.currents import added_mass_force, body_current, body_current6, planar_force_in_current
from auv_mj.disturbances import Disturbance as Eq40  # eq. (40) exactly: type(x) is Eq40
from auv_mj.disturbances import PlanarDisturbance
from auv_mj.dynamics import body_velocity
from auv_mj.hydro import body_force, planar_force
from auv_mj.params import VehicleParams
from auv_mj.params6 import SixDofParams
from auv_mj.plant.model import is_planar, rigid_diagonal

Disturbance = Callable[[float, tuple[float, ...]], tuple[float, ...]]
"""tau_d(t, nu) -> tau_d: body-frame disturbance at time t (s) and body-frame velocity nu, a
tuple with one entry per velocity component of the model, returned as a tuple of the same
length. Planar: nu = (u, v, r) (m/s, m/s, rad/s) -> (tau_d1 N, tau_d2 N, tau_d3 N m), eq. (2);
6-DOF: nu = (u, v, w, p, q, r) -> (X, Y, Z, K, M, N)."""

DisturbanceOfF = Callable[[float, float, float, float], tuple[float, float, float]]
"""tau_d(t, f_u, f_v, f_r): a disturbance that depends on the state only through f of eq. (3)
(m/s^2, m/s^2, rad/s^2), as eq. (40) does; offered as a disturbance's ``of_f`` method."""

PLANAR_NU = (0, 1, 5)
"""The planar model's velocity components in the 6-DOF order (u, v, w, p, q, r): u, v, r."""
NU_NAMES = ("u", "v", "w", "p", "q", "r")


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
        self.planar = six_dof is None and is_planar(model, self.body)
        self.nu_index: tuple[int, ...] = PLANAR_NU if self.planar else tuple(range(6))
        """The model's body-frame velocity components, as indices into (u, v, w, p, q, r):
        what ``nu`` holds for the disturbance, :meth:`set_current` and the plant's state."""
        self._rigid = rigid_diagonal(model, data)
        self.native = None  # a native.hydro.Context once enable_native() was called
        self._current = [0.0] * 6  # nu_c, 6-DOF order; mutated in place, the handlers read it
        self._current_planar = [0.0, 0.0, 0.0]  # its (u_c, v_c, r_c), for the planar handler
        self._field = None  # an earth-frame current field (auv_mj.currents), or None
        self._native_field_why = ""  # why the compiled handler cannot sample it ("" : it can)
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
        called as tau_d(t, nu) (eq. (40) on the f of eq. (3) at nu, as in still water). The
        compiled handler serves a field whose kind compiles (:mod:`auv_mj.native.fields`),
        and sees the step the field holds (:meth:`auv_mj.currents.CurrentField.hold`);
        :attr:`native_why` says why another one steps in Python.
        """
        if field is not None and not callable(getattr(field, "sample", None)):
            raise ValueError(f"current field must have a sample(t, x, y) method, got {field!r}")
        previous = self._field
        if previous is not None and hasattr(previous, "latch_into"):
            previous.latch_into(None)
        self._field = field
        self._set_planar_field(field)
        self._sync_native_field()

    def _sync_native_field(self) -> None:
        self._native_field_why = ""
        native, field = self.native, self._field
        if native is None:
            return
        self._native_field_why = native.set_field(field)
        if field is not None and native.field is not None:
            field.latch_into(native.field.hold)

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
        self._sync_native_field()

    @property
    def native_ready(self) -> bool:
        """True when the compiled handler runs this simulation's hydrodynamics: enabled, the
        disturbance has a compiled form (none, a constant, eq. (40) on the planar hull, or the
        planar eq. (40) on any other through :class:`auv_mj.disturbances.PlanarDisturbance`)
        and the earth-frame current field, if any, too (:mod:`auv_mj.native.fields`)."""
        return self.native is not None and self._native_disturbance and not self._native_field_why

    @property
    def native_why(self) -> str:
        """Why the Python handler steps this simulation, in one line ("" when the compiled
        one does)."""
        if self.native is None:
            return "the hydrodynamics run in Python (no compiled code)"
        if not self._native_disturbance:
            return "the disturbance has no compiled form"
        return self._native_field_why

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
                    h = planar_force_in_current(u, v, r, uc, vc, ucd, vcd, params)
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
                    pos = d.xpos[body]
                    water, water_dot = body_current6(field.sample(d.time, pos[0], pos[1]), rot,
                                                     full)  # fmt: skip
                # hydrodynamics on the velocity relative to the water, nu_r = nu - nu_c
                nu_r = tuple(a - b for a, b in zip(full, water, strict=True))
                rows = (rot[0:3], rot[3:6], rot[6:9])
                wrench = [w + x for w, x in zip(hydrodynamics(nu_r, d, rows), dist, strict=True)]
                if water_dot is not None:  # + M_A nu_c_dot
                    extra = added_mass_force(added_flat, water_dot)
                    wrench = [w + x for w, x in zip(wrench, extra, strict=True)]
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
