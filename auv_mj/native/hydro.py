"""The compiled hydrodynamics callback, dispatched per simulation: the Python handlers'
pure functions, compiled.

One C function (:data:`callback`, a ``numba.cfunc``) serves every simulation in the process:
MuJoCo's ``mjcb_control`` pointer is process-global, so the function finds its simulation
through the ``mjModel`` and ``mjData`` it is handed. A model compiled for the native engine
ends its custom numeric data with :data:`RESERVED` slots (the ``<numeric>`` :data:`NUMERIC`,
added by :mod:`auv_mj.plant`): :data:`TAG`, then the address of a float64 context array
(:class:`Context`) that holds the address of the one ``mjData`` it serves, those of ``qpos``,
``qvel`` and the force arrays, the rigid body's diagonal, the current, the disturbance's
mode and held noise, and the coefficients as :mod:`auv_mj.native.views` views flattened into
it (read back by :func:`auv_mj.native.compile.load_view`). The callback does nothing for a
model without the tag or a data that is not the context's (another simulation's, or a
Python-engine one), keeps no state of its own, and is therefore safe for any number of
threads stepping different simulations at once. The tag lives in the model, not in the
data, because MuJoCo's automatic reset after an unstable step (``mj_resetData``) clears the
data's user fields and then evaluates the forces again.

The handlers only read MuJoCo's arrays and call the functions the Python handlers of
:class:`auv_mj.plant.Hydrodynamics` call: :func:`auv_mj.hydro.planar_force` and
:func:`~auv_mj.hydro.body_force`, the exact added-mass solve of :mod:`auv_mj.added_mass`,
eq. (40) of :mod:`auv_mj.disturbances`, and for the 6-DOF vehicle (:data:`SIX_DOF`) the
forces of :mod:`auv_mj.hydro6` with the fins' commands and the ideal wrench the context
holds (:meth:`Context.set_fin_command`, :meth:`Context.set_ideal`, kept up to date by
:class:`auv_mj.plant.SixDofPlant`). An earth-frame current field is sampled through its
kind's compiled sampler (:mod:`auv_mj.native.fields`, :meth:`Context.set_field`) and enters
through :mod:`auv_mj.currents`' ``body_current``/``planar_force_in_current`` (planar) and
``body_current6``/``added_mass_force`` (general), as in the Python handlers. Both handlers
round as the Python ones do (``tests/test_native.py`` compares them bit for bit).
"""

from __future__ import annotations

import ctypes
import math

import mujoco
import numba
import numpy as np
from numba import types

from auv_mj import added_mass, currents, disturbances, dynamics, hydro, hydro6, vehicles
from auv_mj.disturbances import DisturbanceParams
from auv_mj.native import ffi, fields, pure
from auv_mj.native.compile import (
    NNUMERICDATA_OFFSET,
    NUMERIC_DATA_OFFSET,
    TIME_OFFSET,
    as_address,
    as_pointer,
    cached_jit,
    doubles,
    int32_at,
    int64_at,
    load_view,
    mj_fullM,
    mj_fwdActuation,
    mj_jacBody,
    mj_jacDot,
    view_size,
)
from auv_mj.native.views import flatten, view
from auv_mj.params import REMUS100

TAG = 4.0e15 + 77.0  # numeric_data[n-2] of a model with native hydrodynamics
RESERVED = 2  # numeric slots a native model appends: the tag, the context's address
NUMERIC = "auv_mj_native_hydrodynamics"  # the name of that <numeric>

# the views the handlers read, typed once (every instance of each dataclass has these types)
VEHICLE = numba.typeof(view(REMUS100))  # auv_mj.params.VehicleParams
DISTURBANCE = numba.typeof(view(DisturbanceParams()))  # eq. (40)'s coefficients
SIX = numba.typeof(view(vehicles.get("remus100_6dof").hydrodynamics))  # params6.SixDofParams

# context layout (float64 slots; addresses stored exactly as floats, see ffi.exact_address)
QPOS, QVEL, PASSIVE, APPLIED, ACTUATOR = 0, 1, 2, 3, 4  # addresses
M_LIN, INV_U, INV_V, INV_R = 5, 6, 7, 8  # the rigid mass; 1 / (m11, m22, m33)
MOVING, CURRENT = 9, 10  # flag; (u_c, v_c, r_c)
MODE, CONSTANT = 13, 14  # disturbance mode; a constant tau_d (3)
NOISE = 17  # the held noise sample (3)
DATA = 20  # the address of the mjData this context serves
KIND = 21  # PLANAR, GENERAL or SIX_DOF
FIELD = 22  # the address of an earth-frame current's block (auv_mj.native.fields), or 0
VEHICLE_AT = 24  # view(VehicleParams)
DISTURBANCE_AT = VEHICLE_AT + view_size(VEHICLE)  # view(DisturbanceParams)
SIZE = DISTURBANCE_AT + view_size(DISTURBANCE)
NO_DISTURBANCE, CONSTANT_DISTURBANCE, EQ40 = 0.0, 1.0, 2.0
PLANAR, GENERAL, SIX_DOF = 0.0, 1.0, 2.0
# the general handler's slots, after the planar layout
G_BODY, G_NV, G_XPOS, G_XMAT, G_BIAS = SIZE, SIZE + 1, SIZE + 2, SIZE + 3, SIZE + 4
G_CURRENT = SIZE + 5  # nu_c (6)
G_CONSTANT = G_CURRENT + 6  # a constant tau_d (6)
G_ADDED = G_CONSTANT + 6  # M_A, 6 x 6 row-major (diagonal unless SIX_DOF)
G_EQ40 = G_ADDED + 36  # view(VehicleParams) of eq. (40)'s planar model: its f of eq. (3)
G_WORK = G_EQ40 + view_size(VEHICLE)  # the address of the general handler's scratch array
G_SIZE = G_WORK + 1
# the 6-DOF vehicle's slots (auv_mj.hydro6), after the general layout
S_ACT, S_CTRL, S_NA, S_NU = G_SIZE, G_SIZE + 1, G_SIZE + 2, G_SIZE + 3  # addresses, sizes
S_PROP, S_RUDDER, S_STERN = G_SIZE + 4, G_SIZE + 5, G_SIZE + 6  # actuator (ctrl) ids
S_ACT_R, S_ACT_S = G_SIZE + 7, G_SIZE + 8  # the fins' activation (angle) indices
S_COMMAND = G_SIZE + 9  # the fins' commanded angles (2), Hydrodynamics.fin_command
S_IDEAL = S_COMMAND + 2  # the ideal body-frame wrench (6), Hydrodynamics.ideal
S_COEF = S_IDEAL + 6  # view(SixDofParams)
S_SIZE = S_COEF + view_size(SIX)

_SOURCES = set()
for _f in (
    hydro.planar_force, hydro.body_force, dynamics.body_velocity, dynamics.f_uvr,
    disturbances.eq40, disturbances.disturbance, added_mass.planar_f, added_mass.planar_passive,
    added_mass.body_kinematics, added_mass.general_passive,
    hydro6.body_wrench, hydro6.buoyancy_wrench, hydro6.servo_rate,
    currents.body_current, currents.planar_force_in_current, currents.body_current6,
    currents.added_mass_force,
):  # fmt: skip
    _SOURCES |= pure.compilable(_f)
# cached under a stamp of this package and every source the handlers reach: a change to
# any of them recompiles the callback
jit, cfunc = cached_jit(pure.source_stamp(_SOURCES))


@jit
def _time(d):
    return doubles(as_address(d) + TIME_OFFSET, 1)[0]


@jit
def planar(m, d, ctx):
    """:meth:`auv_mj.plant.Hydrodynamics._make_planar`'s ``planar`` handler, compiled."""
    mj_fwdActuation(m, d)
    qpos = doubles(np.int64(ctx[QPOS]), 3)
    qvel = doubles(np.int64(ctx[QVEL]), 3)
    passive = doubles(np.int64(ctx[PASSIVE]), 3)
    applied = doubles(np.int64(ctx[APPLIED]), 3)
    actuator = doubles(np.int64(ctx[ACTUATOR]), 3)
    p = load_view(ctx, VEHICLE_AT, VEHICLE)
    psi = qpos[2]
    xd, yd, r = qvel[0], qvel[1], qvel[2]
    c, s = math.cos(psi), math.sin(psi)
    u, v = dynamics.body_velocity(psi, xd, yd)
    field = np.int64(ctx[FIELD])
    if field != 0:  # an earth-frame field: h(nu_r) + M_A nu_c_dot
        sample = fields.field_sample(field, _time(d), qpos[0], qpos[1])
        uc, vc, ucd, vcd = currents.body_current(sample, c, s, xd, yd, r)
        h = currents.planar_force_in_current(u, v, r, uc, vc, ucd, vcd, p)
    elif ctx[MOVING] != 0.0:  # hydrodynamics on nu_r = nu - nu_c
        h = hydro.planar_force(u - ctx[CURRENT], v - ctx[CURRENT + 1], r - ctx[CURRENT + 2], p)
    else:
        h = hydro.planar_force(u, v, r, p)
    inv = (ctx[INV_U], ctx[INV_V], ctx[INV_R])
    f = added_mass.planar_f(h, u, v, r, ctx[M_LIN], inv)
    mode = ctx[MODE]
    if mode == EQ40:
        noise = (ctx[NOISE], ctx[NOISE + 1], ctx[NOISE + 2])
        dist = load_view(ctx, DISTURBANCE_AT, DISTURBANCE)
        f_d = f
        if field != 0:  # eq. (40) on the f of eq. (3) at nu, as tau_d(t, nu) has it
            f_d = added_mass.planar_f(hydro.planar_force(u, v, r, p), u, v, r, ctx[M_LIN], inv)
        tau_d = disturbances.eq40(_time(d), f_d[0], f_d[1], f_d[2], dist, noise)
    elif mode == CONSTANT_DISTURBANCE:
        tau_d = (ctx[CONSTANT], ctx[CONSTANT + 1], ctx[CONSTANT + 2])
    else:
        tau_d = (0.0, 0.0, 0.0)
    a = p.added_mass
    passive[0], passive[1], passive[2] = added_mass.planar_passive(
        c, s, (passive[0], passive[1], passive[2]), (applied[0], applied[1], applied[2]),
        (actuator[0], actuator[1], actuator[2]), h, f, tau_d, (a[0], a[1], a[5]), inv,
    )  # fmt: skip


def work_size(nv: int) -> int:
    """The general handler's scratch for ``nv`` degrees of freedom (float64 slots): MuJoCo's
    Jacobians and their rates (3 x nv each), its mass matrix, F_o, the wrench, then an
    :class:`auv_mj.added_mass.Workspace`."""
    return 12 * nv + nv * nv + nv + 6 + sum(added_mass.workspace_sizes(nv))


@jit
def _slice(address, offset, n):
    """n float64 slots from ``offset`` of the array at ``address``, and the next offset."""
    return doubles(address + 8 * offset, n), offset + n


@jit
def six_dof_forces(ctx, rot, nu_r, out):
    """:meth:`auv_mj.plant.Hydrodynamics._six_dof_forces`' ``forces``, compiled: every term
    of :func:`auv_mj.hydro6.body_wrench` at nu_r, the fins' angles (their activations) and
    the propeller's rpm (its ctrl, clipped to +-rpm_max), buoyancy from the body-to-world
    rotation ``rot`` and the ideal wrench; sets the fins' ctrl to the servo rate toward the
    commanded angles; the wrench goes into ``out``."""
    c = load_view(ctx, S_COEF, SIX)
    act = doubles(np.int64(ctx[S_ACT]), np.int64(ctx[S_NA]))
    ctrl = doubles(np.int64(ctx[S_CTRL]), np.int64(ctx[S_NU]))
    rudder, stern, prop = np.int64(ctx[S_RUDDER]), np.int64(ctx[S_STERN]), np.int64(ctx[S_PROP])
    delta_r, delta_s = act[np.int64(ctx[S_ACT_R])], act[np.int64(ctx[S_ACT_S])]
    ctrl[rudder] = hydro6.servo_rate(ctx[S_COMMAND], delta_r, c)
    ctrl[stern] = hydro6.servo_rate(ctx[S_COMMAND + 1], delta_s, c)
    n = min(max(ctrl[prop], -c.rpm_max), c.rpm_max)
    w = hydro6.body_wrench(nu_r, delta_r, delta_s, n, c)
    b = hydro6.buoyancy_wrench(rot, c)
    for i in range(6):
        out[i] = w[i] + b[i] + ctx[S_IDEAL + i]


@jit
def _scratch(work, nv):
    """The general handler's arrays, carved from the simulation's scratch block at ``work``
    (:func:`work_size` doubles): MuJoCo's Jacobians and their rates, the mass matrix, the
    summed forces, the body wrench and the solve's :class:`auv_mj.added_mass.Workspace`."""
    jacp, at = _slice(work, 0, 3 * nv)
    jacr, at = _slice(work, at, 3 * nv)
    jacp_dot, at = _slice(work, at, 3 * nv)
    jacr_dot, at = _slice(work, at, 3 * nv)
    mass, at = _slice(work, at, nv * nv)
    forces, at = _slice(work, at, nv)
    wrench, at = _slice(work, at, 6)
    jac, at = _slice(work, at, 6 * nv)
    nu, at = _slice(work, at, 6)
    c, at = _slice(work, at, 6)
    wpr, at = _slice(work, at, 6)
    jta, at = _slice(work, at, 6 * nv)
    rhs, at = _slice(work, at, nv)
    lhs, at = _slice(work, at, nv * nv)
    w, at = _slice(work, at, 6)
    nu_dot, at = _slice(work, at, 6)
    out, at = _slice(work, at, nv)
    ws = added_mass.Workspace(jac, nu, c, wpr, jta, rhs, lhs, w, nu_dot, out)
    return jacp, jacr, jacp_dot, jacr_dot, mass, forces, wrench, ws


@jit
def general(m, d, ctx):
    """:meth:`auv_mj.plant.Hydrodynamics._make_general`'s handler, compiled, for a body-frame
    current or an earth-frame field (:data:`FIELD`) and no disturbance, a constant one or
    the planar eq. (40) of the nominal model (on nu, as the Python handler hands the
    disturbance nu), with
    :func:`auv_mj.hydro.body_force` (GENERAL) or the 6-DOF vehicle's forces (SIX_DOF,
    :func:`six_dof_forces`) and the full M_A of the context."""
    nv = np.int64(ctx[G_NV])
    body = np.int32(ctx[G_BODY])
    jacp, jacr, jacp_dot, jacr_dot, mass, forces, wrench, ws = _scratch(
        np.int64(ctx[G_WORK]), nv
    )
    nu, out = ws.nu, ws.out
    point = np.int64(ctx[G_XPOS]) + 24 * np.int64(body)  # xpos[body]
    mj_jacBody(m, d, as_pointer(jacp.ctypes.data), as_pointer(jacr.ctypes.data), body)
    mj_jacDot(
        m, d, as_pointer(jacp_dot.ctypes.data), as_pointer(jacr_dot.ctypes.data),
        as_pointer(point), body,
    )  # fmt: skip
    rot = doubles(np.int64(ctx[G_XMAT]) + 72 * np.int64(body), 9)  # body to world, row-major
    qvel = doubles(np.int64(ctx[QVEL]), nv)
    added_mass.body_kinematics(nv, rot, jacp, jacr, jacp_dot, jacr_dot, qvel, ws)
    cur = ctx[G_CURRENT : G_CURRENT + 6]
    cur = (cur[0], cur[1], cur[2], cur[3], cur[4], cur[5])
    nu_c_dot = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    field = np.int64(ctx[FIELD])
    if field != 0:  # the earth-frame field at the body origin: nu_c = R^T V_c, its rate
        origin = doubles(point, 3)
        sample = fields.field_sample(field, _time(d), origin[0], origin[1])
        cur, nu_c_dot = currents.body_current6(sample, rot, nu)
    nu_r = (
        nu[0] - cur[0], nu[1] - cur[1], nu[2] - cur[2],
        nu[3] - cur[3], nu[4] - cur[4], nu[5] - cur[5],
    )  # fmt: skip
    if ctx[KIND] == SIX_DOF:
        six_dof_forces(ctx, rot.reshape((3, 3)), nu_r, wrench)
    else:
        force = hydro.body_force(nu_r, load_view(ctx, VEHICLE_AT, VEHICLE))
        for i in range(6):
            wrench[i] = force[i]
    mode = ctx[MODE]
    if mode == CONSTANT_DISTURBANCE:
        for i in range(6):
            wrench[i] += ctx[G_CONSTANT + i]
    elif mode == EQ40:  # the planar eq. (40) at nu's (u, v, r), as (d1, d2, 0, 0, 0, d3)
        noise = (ctx[NOISE], ctx[NOISE + 1], ctx[NOISE + 2])
        d1, d2, d3 = disturbances.disturbance(
            _time(d), (nu[0], nu[1], nu[5]), load_view(ctx, DISTURBANCE_AT, DISTURBANCE),
            load_view(ctx, G_EQ40, VEHICLE), noise,
        )  # fmt: skip
        tau_d = (d1, d2, 0.0, 0.0, 0.0, d3)
        for i in range(6):
            wrench[i] += tau_d[i]
    if field != 0:  # + M_A nu_c_dot
        extra = currents.added_mass_force(ctx[G_ADDED : G_ADDED + 36], nu_c_dot)
        for i in range(6):
            wrench[i] += extra[i]
    mj_fwdActuation(m, d)  # after the forces: the 6-DOF ones set the fins' ctrl
    mj_fullM(m, d, as_pointer(mass.ctypes.data))
    passive = doubles(np.int64(ctx[PASSIVE]), nv)
    applied = doubles(np.int64(ctx[APPLIED]), nv)
    actuator = doubles(np.int64(ctx[ACTUATOR]), nv)
    bias = doubles(np.int64(ctx[G_BIAS]), nv)
    for j in range(nv):
        forces[j] = passive[j] + applied[j] + actuator[j] - bias[j]
    added_mass.general_passive(nv, wrench, mass, forces, ctx[G_ADDED : G_ADDED + 36], ws)
    for j in range(nv):
        passive[j] += out[j]


@jit
def context_address(m, d):
    """The context address of a native simulation, or 0 for any other model or data."""
    n = int32_at(as_address(m) + NNUMERICDATA_OFFSET)
    if n < RESERVED:
        return np.int64(0)
    numeric = doubles(int64_at(as_address(m) + NUMERIC_DATA_OFFSET), n)
    if numeric[n - 2] != TAG:
        return np.int64(0)
    address = np.int64(numeric[n - 1])
    if doubles(address, SIZE)[DATA] != float(as_address(d)):
        return np.int64(0)
    return address


def _callback(m, d):
    """MuJoCo's ``mjcb_control``: the hydrodynamics of a tagged simulation."""
    address = context_address(m, d)
    if address != 0:
        ctx = doubles(address, SIZE)
        kind = ctx[KIND]
        if kind == PLANAR:
            planar(m, d, ctx)
        elif kind == GENERAL:
            general(m, d, doubles(address, G_SIZE))
        else:
            general(m, d, doubles(address, S_SIZE))


with ffi.compile_lock():  # the cfunc compiles (or loads from the cache) everything it calls
    callback = cfunc(types.void(types.voidptr, types.voidptr))(_callback)


CALLBACK = ctypes.cast(callback.address, ctypes.CFUNCTYPE(None, ctypes.c_void_p, ctypes.c_void_p))
"""The callback as a ctypes function pointer, for ``mujoco.set_mjcb_control``."""


class Context:
    """The context array of one simulation, tagged into its model's numeric data.

    Built from the Python handler's own values (:class:`auv_mj.plant.Hydrodynamics`), so both
    engines read one set of coefficients. Keep the object alive while the data steps (the
    plant holds it); :meth:`detach` removes the tag.
    """

    def __init__(
        self,
        model: mujoco.MjModel,
        data: mujoco.MjData,
        rigid,
        params,
        body: int | None = None,
        six_dof=None,
    ) -> None:
        try:
            model.numeric(NUMERIC)
        except KeyError:
            raise ValueError(
                f"the model has no <numeric name='{NUMERIC}'> for the native hydrodynamics"
            ) from None
        if model.numeric(NUMERIC).adr[0] != model.nnumericdata - RESERVED:
            raise ValueError(f"<numeric name='{NUMERIC}'> must be the model's last numeric")
        self.model, self.data = model, data
        self.general = body is not None  # the general handler (any joints) for this body
        if six_dof is not None and body is None:
            raise ValueError("the 6-DOF hydrodynamics need the general handler's body")
        self.six_dof = six_dof is not None
        ctx = np.zeros(S_SIZE if self.six_dof else G_SIZE if self.general else SIZE)
        ctx[DATA] = ffi.exact_address(data._address)
        if self.general:
            ctx[KIND] = GENERAL
            ctx[G_BODY], ctx[G_NV] = body, model.nv
            ctx[G_XPOS] = ffi.exact_address(data.xpos.ctypes.data)
            ctx[G_XMAT] = ffi.exact_address(data.xmat.ctypes.data)
            ctx[G_BIAS] = ffi.exact_address(data.qfrc_bias.ctypes.data)
            self.work = np.zeros(work_size(model.nv))  # kept alive with the context
            ctx[G_WORK] = ffi.exact_address(self.work.ctypes.data)
            ctx[G_ADDED:G_EQ40] = np.diag(np.asarray(params.added_mass, dtype=float)).reshape(-1)
        if self.six_dof:  # auv_mj.hydro6's forces and the full M_A (a 6-DOF vehicle)
            ctx[KIND] = SIX_DOF
            ctx[G_ADDED:G_EQ40] = np.asarray(six_dof.added_mass, dtype=float).reshape(-1)
            ctx[S_ACT] = ffi.exact_address(data.act.ctypes.data)
            ctx[S_CTRL] = ffi.exact_address(data.ctrl.ctypes.data)
            ctx[S_NA], ctx[S_NU] = model.na, model.nu
            ids = [model.actuator(name).id for name in ("propeller", "rudder", "stern")]
            ctx[S_PROP], ctx[S_RUDDER], ctx[S_STERN] = ids
            ctx[S_ACT_R], ctx[S_ACT_S] = (int(model.actuator_actadr[a]) for a in ids[1:])
            if min(ctx[S_ACT_R], ctx[S_ACT_S]) < 0:
                raise ValueError("the 6-DOF vehicle's rudder and stern actuators need activations")
            ctx[S_COEF:S_SIZE] = _flat(six_dof, SIX)
        for slot, array in (
            (QPOS, data.qpos), (QVEL, data.qvel), (PASSIVE, data.qfrc_passive),
            (APPLIED, data.qfrc_applied), (ACTUATOR, data.qfrc_actuator),
        ):  # fmt: skip
            ctx[slot] = ffi.exact_address(array.ctypes.data)
        m_lin, m_rot = rigid
        a1, a2, _, _, _, a6 = params.added_mass
        ctx[M_LIN] = m_lin
        ctx[INV_U], ctx[INV_V], ctx[INV_R] = (
            1.0 / (m_lin + a1), 1.0 / (m_lin + a2), 1.0 / (m_rot + a6),
        )  # fmt: skip
        ctx[VEHICLE_AT:DISTURBANCE_AT] = _flat(params, VEHICLE)
        self.array = ctx
        self.field = None  # a current's fields.FieldBlock (set_field)
        self.attach()

    def attach(self) -> None:
        """Tag the model: from now on the callback serves this context's data."""
        self.model.numeric_data[-2] = TAG
        self.model.numeric_data[-1] = ffi.exact_address(self.array.ctypes.data)

    def detach(self) -> None:
        self.model.numeric_data[-RESERVED:] = 0.0

    def set_current(self, current: tuple[float, ...]) -> None:
        """nu_c: (u_c, v_c, r_c) for the planar handler, all six components for the general."""
        if self.general:
            self.array[G_CURRENT : G_CURRENT + 6] = current
            return
        self.array[CURRENT : CURRENT + 3] = current
        self.array[MOVING] = 1.0 if any(x != 0.0 for x in current) else 0.0

    def set_field(self, field) -> str:
        """An earth-frame current field (:class:`auv_mj.currents.CurrentField`; None: none)
        for the handlers to sample at every evaluation through its compiled sampler
        (:mod:`auv_mj.native.fields`). Returns "" when it has one, else why not (one line;
        the context then has no field, and the Python handler must step)."""
        self.array[FIELD] = 0.0
        self.field = None
        if field is None:
            return ""
        block, why = fields.compile_field(field)
        if block is None:
            return why
        self.field = block  # kept alive with the context
        self.array[FIELD] = block.address
        return ""

    def set_constant(self, tau_d: tuple[float, ...] | None) -> None:
        """A constant tau_d (None: none): 3 numbers planar, 6 general."""
        if tau_d is None:
            self.array[MODE] = NO_DISTURBANCE
        elif self.general:
            self.array[MODE] = CONSTANT_DISTURBANCE
            self.array[G_CONSTANT : G_CONSTANT + 6] = tau_d
        else:
            self.array[MODE] = CONSTANT_DISTURBANCE
            self.array[CONSTANT : CONSTANT + 3] = tau_d

    def set_fin_command(self, command) -> None:
        """The 6-DOF fins' commanded angles (rudder, stern; rad), what the servo follows."""
        array = self.array  # element by element: cheaper than a slice for two numbers
        array[S_COMMAND] = command[0]
        array[S_COMMAND + 1] = command[1]

    def set_ideal(self, wrench) -> None:
        """The 6-DOF vehicle's ideal body-frame wrench (6: X, Y, Z, K, M, N)."""
        self.array[S_IDEAL : S_IDEAL + 6] = wrench

    def set_eq40(self, disturbance_params, vehicle=None) -> None:
        """eq. (40) with ``disturbance_params``' coefficients; the noise through :meth:`hold`.
        The planar handler takes f of eq. (3) from its own solve; the general one evaluates it
        on ``vehicle`` (:class:`auv_mj.params.VehicleParams`, the planar model eq. (40) is
        written for) at the body velocity's (u, v, r) and applies (d1, d2, 0, 0, 0, d3), as
        :class:`auv_mj.horizontal6.PlanarDisturbance` does."""
        if self.general:
            if vehicle is None:
                raise ValueError("eq. (40) on the general handler needs its planar vehicle")
            self.array[G_EQ40:G_WORK] = _flat(vehicle, VEHICLE)
        self.array[MODE] = EQ40
        self.array[DISTURBANCE_AT:SIZE] = _flat(disturbance_params, DISTURBANCE)

    def hold(self, noise: tuple[float, float, float]) -> None:
        """Latch the noise sample for the coming step (what the Python loop held)."""
        self.array[NOISE : NOISE + 3] = noise


def _flat(params, view_type) -> list[float]:
    """``params``' view flattened for :func:`load_view`, checked to have the handlers' type."""
    v = view(params)
    if numba.typeof(v) != view_type:
        raise TypeError(
            f"{type(params).__name__} {v!r} does not have the types the compiled handlers read"
        )
    return flatten(v)
