"""A vehicle folder checked against what its vehicle type needs, before any output is written.

:mod:`auv_mj.vehicles` reads ``vehicle.toml`` without MuJoCo; this module compiles the MJCF it
names (once per file version) and checks the model against the declaration and the type:

- the MJCF compiles (a file that is not MJCF, an ``<include>`` or a mesh that is missing:
  MuJoCo's own message, on one line);
- one body besides the world, the declared ``body``; the declared ``joints`` and
  ``actuators`` are the model's, in order;
- a planar vehicle (no ``[hydrodynamics]``): the slide x, slide y, hinge z hull the planar
  plant and the paper's loop need, and two actuators (tau_u, tau_r);
- a 6-DOF vehicle: one free joint on the body and the actuators ``propeller``, ``rudder``,
  ``stern`` the 6-DOF plant drives.

:func:`check` raises :class:`VehicleError` (an InputError: exit 2) naming the file and the
field. Deferred import of MuJoCo: validating a scenario stays MuJoCo-free, the commands call
this after it.
"""

from __future__ import annotations

import functools
from pathlib import Path

from auv_mj.errors import InputError
from auv_mj.vehicles import Vehicle

SIX_DOF_ACTUATORS = ("propeller", "rudder", "stern")
"""The 6-DOF plant's inputs (:class:`auv_mj.plant.SixDofPlant`), by name."""


class VehicleError(InputError):
    """A vehicle folder whose MJCF does not fit its declaration or its type (exit 2)."""


def check(vehicle: Vehicle) -> None:
    """Raise :class:`VehicleError` unless ``vehicle``'s MJCF fits (module docstring)."""
    stat = vehicle.mjcf.stat()
    key = (vehicle.body, vehicle.joints, vehicle.actuator_names, vehicle.six_dof)
    problem = _problem(vehicle.mjcf, *key, stat.st_mtime_ns, stat.st_size)
    if problem is not None:
        raise VehicleError(f"vehicle {vehicle.name} ({vehicle.toml}): {problem}")


@functools.lru_cache(maxsize=64)
def _problem(
    mjcf: Path, body: str, declared_joints: tuple, declared_actuators: tuple, six_dof: bool,
    mtime: int, size: int,
) -> str | None:  # fmt: skip
    """What is wrong with the MJCF (of this modification time and size: an edited file is
    checked again) against the declaration, or None."""
    del mtime, size
    import mujoco  # deferred: see the module docstring

    from auv_mj import callbacks

    try:
        with callbacks.suspended():  # MuJoCo refuses to compile under a Python callback
            model = mujoco.MjModel.from_xml_path(str(mjcf))
    except (ValueError, OSError) as exc:
        return f"mjcf {mjcf.name} does not compile: {' '.join(str(exc).split())}"
    bodies = [model.body(i).name for i in range(1, model.nbody)]
    if bodies != [body]:
        return (
            f"body: the MJCF {mjcf.name} must hold one body, {body!r} (the hydrodynamics act "
            f"on it alone), besides the world; it holds {bodies}"
        )
    joints = tuple(model.joint(i).name for i in range(model.njnt))
    if joints != declared_joints:
        return f"joints: declared {list(declared_joints)}, the MJCF has {list(joints)}"
    actuators = tuple(model.actuator(i).name for i in range(model.nu))
    if actuators != declared_actuators:
        return f"actuators: declared {list(declared_actuators)}, the MJCF has {list(actuators)}"
    free = int(mujoco.mjtJoint.mjJNT_FREE)
    if six_dof:
        if [int(t) for t in model.jnt_type] != [free]:
            return f"joints: a 6-DOF vehicle needs one free joint; {_kinds(model)}"
        if actuators != SIX_DOF_ACTUATORS:
            return (
                f"actuators: a 6-DOF vehicle needs {list(SIX_DOF_ACTUATORS)}, in this order; "
                f"the MJCF has {list(actuators)}"
            )
        return None
    from auv_mj.plant import planar_vehicle  # deferred with MuJoCo, which it imports

    if not planar_vehicle(mjcf, body):
        return (
            "joints: a planar vehicle needs slide x, slide y and hinge z (world axes) at the "
            f"body's origin, its centre of mass there too; {_kinds(model)}"
        )
    if len(actuators) != 2:
        return f"actuators: a planar vehicle needs two (tau_u, tau_r); it has {len(actuators)}"
    return None


def _kinds(model) -> str:
    import mujoco  # deferred: see the module docstring

    names = {int(v): k.removeprefix("mjJNT_").lower()
             for k, v in mujoco.mjtJoint.__members__.items()}  # fmt: skip
    kinds = [f"{model.joint(i).name} ({names[int(t)]})" for i, t in enumerate(model.jnt_type)]
    return f"the MJCF has {', '.join(kinds) or 'no joints'}"
