"""A plant whose joints are not the planar hull (:class:`GeneralPlant`, e.g. a free joint):
its state in MuJoCo's generalized positions and the body-frame velocity."""

from __future__ import annotations

from collections.abc import Sequence
from typing import NamedTuple

import mujoco
import numpy as np

from auv_mj import vehicles
from auv_mj.params import VehicleParams
from auv_mj.params6 import SixDofParams
from auv_mj.plant.model import body_id, body_jacobian, is_planar
from auv_mj.plant.planar import Plant


class GeneralState(NamedTuple):
    """The state of a plant that is not the planar hull: MuJoCo's generalized positions
    (``qpos``, e.g. x, y, z and a unit quaternion for a free joint) and the body-frame
    velocity ``nu`` of :attr:`Hydrodynamics.nu_index` (m/s, rad/s)."""

    qpos: tuple[float, ...]
    nu: tuple[float, ...]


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

    @classmethod
    def serves(cls, vehicle: vehicles.Vehicle, model: mujoco.MjModel) -> bool:
        return not is_planar(model, body_id(model, vehicle))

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
            jac = body_jacobian(model, data, self.hydro.body)[list(index)]
            data.qvel[:] = np.linalg.lstsq(jac, nu, rcond=None)[0]

    @property
    def state(self) -> GeneralState:  # type: ignore[override]
        """(qpos, nu): generalized positions and the body-frame velocity."""
        self._scratch.qpos[:] = self.data.qpos
        jac = body_jacobian(self.model, self._scratch, self.hydro.body)
        nu = (jac @ self.data.qvel).tolist()
        qpos = tuple(self.data.qpos.tolist())
        return GeneralState(qpos, tuple(nu[i] for i in self.hydro.nu_index))
