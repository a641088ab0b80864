"""The 6-DOF vehicle as a plant (:class:`SixDofPlant`): a free hull in NED whose forces are
:mod:`auv_mj.hydro6`'s, its inputs (rpm, fins), its state (:class:`SixDofState`) and its rigid
body written into the model."""

from __future__ import annotations

from collections.abc import Sequence
from typing import NamedTuple

import mujoco
import numpy as np

from auv_mj import vehicles
from auv_mj.attitude import euler_to_quat, free_body_velocity, rotation_to_euler
from auv_mj.plant.general import GeneralPlant
from auv_mj.plant.planar import MAX_INPUT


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

    @classmethod
    def serves(cls, vehicle: vehicles.Vehicle, model: mujoco.MjModel) -> bool:
        return vehicle.six_dof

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
        rot = quat_to_rotation(qpos[3:7])
        phi, theta, psi = rotation_to_euler(rot)
        unit = np.array(qpos[3:7])
        mujoco.mju_normalize4(unit)
        rot_unit = [x for row in quat_to_rotation(unit) for x in row]
        nu = free_body_velocity(rot_unit, self.data.qvel.tolist())
        act = self.data.act
        rpm = min(max(float(self._ctrl[self._prop]), -self.hydrodynamics.rpm_max),
                  self.hydrodynamics.rpm_max)  # fmt: skip
        return SixDofState(
            *qpos[:3],
            phi,
            theta,
            psi,
            *nu,
            float(act[self._fins[0]]),
            float(act[self._fins[1]]),
            rpm,
        )


def quat_to_rotation(quat) -> list[list[float]]:
    mat = np.zeros(9)
    mujoco.mju_quat2Mat(mat, np.asarray(quat, dtype=float))
    return mat.reshape(3, 3).tolist()
