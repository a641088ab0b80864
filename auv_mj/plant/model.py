"""The vehicle's compiled MuJoCo model and what the plant reads from it: the compile cache,
the integrators, the planar-hull test, the declared body and actuators, the rigid mass
diagonal and the body Jacobian."""

from __future__ import annotations

import copy
import functools
from pathlib import Path

import mujoco
import numpy as np

from auv_mj import callbacks, vehicles
from auv_mj.params6 import SixDofParams

INTEGRATORS = {
    "euler": mujoco.mjtIntegrator.mjINT_EULER,
    "rk4": mujoco.mjtIntegrator.mjINT_RK4,
}


def model_path(name: str = "remus100") -> Path:
    """The MJCF of the registered vehicle ``name`` (``models/remus100/remus100.xml``)."""
    return vehicles.get(name).mjcf


def rigid_diagonal(model: mujoco.MjModel, data: mujoco.MjData) -> tuple[float, float]:
    """(M[0, 0], M[-1, -1]) of the joint-space mass matrix: for the planar hull the rigid
    mass m and the yaw inertia Iz (plus armature), constant."""
    full = np.zeros((model.nv, model.nv))
    mujoco.mj_forward(model, data)
    mujoco.mj_fullM(model, data, full)
    return float(full[0, 0]), float(full[-1, -1])


def compiled_model(mjcf: Path, engine: str) -> mujoco.MjModel:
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
        from auv_mj.native.hydro import NUMERIC, RESERVED  # numba: only for the native engine

        spec = mujoco.MjSpec.from_file(str(mjcf))  # the same model, with the tag slots
        spec.add_numeric(name=NUMERIC, size=RESERVED, data=[0.0] * RESERVED)
        return spec.compile()


@functools.cache
def planar_vehicle(mjcf: Path, body: str) -> bool:
    """Whether the vehicle MJCF ``mjcf`` (its ``body``) is the planar slide-slide-hinge hull
    the planar handlers (Python and compiled) serve; compiles it once per process."""
    with callbacks.suspended():
        model = mujoco.MjModel.from_xml_path(str(mjcf))
    return is_planar(model, model.body(body).id)


def is_planar(model: mujoco.MjModel, body: int) -> bool:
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


def body_jacobian(model: mujoco.MjModel, data: mujoco.MjData, body: int) -> np.ndarray:
    """The 6 x nv body-frame Jacobian of ``body`` (nu = J qvel) at ``data.qpos``; updates
    ``data``'s kinematics."""
    jacp, jacr = np.zeros((3, model.nv)), np.zeros((3, model.nv))
    mujoco.mj_kinematics(model, data)
    mujoco.mj_comPos(model, data)
    mujoco.mj_jacBody(model, data, jacp, jacr, body)
    rot_t = data.xmat[body].reshape(3, 3).T
    return np.vstack((rot_t @ jacp, rot_t @ jacr))


def body_name(model: mujoco.MjModel, vehicle: vehicles.Vehicle) -> str:
    body_id(model, vehicle)
    return vehicle.body


def body_id(model: mujoco.MjModel, vehicle: vehicles.Vehicle) -> int:
    """The id of the vehicle's declared body; ValueError if the model lacks it."""
    try:
        return model.body(vehicle.body).id
    except KeyError:
        bodies = [model.body(i).name for i in range(1, model.nbody)]
        raise ValueError(
            f"vehicle {vehicle.name} declares body '{vehicle.body}' ({vehicle.toml}), which "
            f"the MJCF does not have; its bodies: {bodies}"
        ) from None


def actuator_names(model: mujoco.MjModel, vehicle: vehicles.Vehicle) -> tuple[str, ...]:
    """The vehicle's declared actuators, checked against the model's, in order."""
    have = tuple(model.actuator(i).name for i in range(model.nu))
    if have != vehicle.actuator_names:
        raise ValueError(
            f"the MJCF's actuators {list(have)} are not the actuators "
            f"{list(vehicle.actuator_names)} that {vehicle.toml} declares (same names, same order)"
        )
    return have


def write_rigid_body(model: mujoco.MjModel, body: int, six: SixDofParams) -> None:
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
