"""The plant: one MjModel, one MjData and its hydrodynamics callback (:class:`Plant`), the
planar hull's state (:class:`PlantState`), loading a vehicle and stepping it."""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import ClassVar, NamedTuple

import mujoco

from auv_mj import callbacks, vehicles
from auv_mj.dynamics import body_velocity
from auv_mj.integrators import ENGINES
from auv_mj.limits import INPUT_LIMIT
from auv_mj.params import VehicleParams
from auv_mj.params6 import SixDofParams
from auv_mj.plant.hydrodynamics import NU_NAMES, Disturbance, Hydrodynamics
from auv_mj.plant.model import (
    INTEGRATORS,
    actuator_names,
    body_id,
    body_name,
    compiled_model,
    write_rigid_body,
)

MAX_INPUT = INPUT_LIMIT  # N, N m: beyond this (or non-finite) MuJoCo 4.0's actuation hangs


class PlantState(NamedTuple):
    """Earth-frame pose (m, m, rad) and body-frame velocity (m/s, m/s, rad/s)."""

    x: float
    y: float
    psi: float
    u: float
    v: float
    r: float


_new_state = tuple.__new__


class Plant:
    """A vehicle simulation: one MjModel, one MjData and its hydrodynamics callback.

    Create with :meth:`load`. Step inside ``with plant:`` (callback installed for the whole
    block, the fast way) or call :meth:`step` outside one (installed for that call only).
    A model without the planar slide-slide-hinge structure (e.g. a free joint) is a
    :class:`GeneralPlant`, whose :attr:`state` and :meth:`reset` are in generalized form.
    """

    _flavours: ClassVar[list[type[Plant]]] = []
    """The subclasses for other vehicles, the most recently defined (most specific) first;
    each says which vehicles it serves (:meth:`serves`)."""

    def __init_subclass__(cls, **kwargs) -> None:
        super().__init_subclass__(**kwargs)
        Plant._flavours.insert(0, cls)

    @classmethod
    def serves(cls, vehicle: vehicles.Vehicle, model: mujoco.MjModel) -> bool:
        """Whether this class is the plant for ``vehicle`` compiled as ``model``."""
        return True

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
            cls = next((k for k in Plant._flavours if k.serves(v, model)), Plant)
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
            write_rigid_body(model, body_id(model, self.vehicle), six)
        self.hydro = Hydrodynamics(model, self.data, params, body_name(model, self.vehicle), six)
        if engine not in ENGINES:
            raise ValueError(f"engine must be one of {list(ENGINES)}, got {engine!r}")
        if engine == "native":
            self.hydro.enable_native(model, self.data)
        self._ctrl = self.data.ctrl
        self._qpos, self._qvel = self.data.qpos, self.data.qvel
        self.actuators = actuator_names(model, self.vehicle)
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
        model = compiled_model(Path(path or v.mjcf), engine)
        if path is None:
            joints = tuple(model.joint(i).name for i in range(model.njnt))
            if joints != v.joints:
                raise ValueError(
                    f"{v.mjcf}: the MJCF's joints {list(joints)} are not the joints "
                    f"{list(v.joints)} that {v.toml} declares"
                )
        body = body_id(model, v)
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
            from auv_mj.native.hydro import CALLBACK  # numba: only for the native engine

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
