"""Gymnasium environments of auv-mj (optional extra ``[gym]``: ``pip install auv-mj[gym]``).

Importing this package registers ``auv_mj/Tracking-v0`` (:class:`TrackingEnv`, the planar
vehicle) and ``auv_mj/Fins6-v0`` (:class:`FinsEnv`, the 6-DOF vehicle on its fins and
propeller, not the paper) with Gymnasium, so ``gymnasium.make("auv_mj/Tracking-v0",
scenario="case1")`` works after ``import auv_mj.envs``, and
``gymnasium.make("auv_mj.envs:auv_mj/Tracking-v0")`` imports it by itself (Gymnasium 1.x loads
no plugin entry points). ``docs/envs.md`` documents the observation, action, reward, options
and rendering. On a machine without a display, importing it before mujoco picks MuJoCo's
headless OpenGL backend (:mod:`auv_mj.envs.gl_backend`).
"""

from __future__ import annotations

try:
    import gymnasium
except ModuleNotFoundError as exc:  # pragma: no cover - the extra is missing
    raise ModuleNotFoundError(
        "auv_mj.envs needs Gymnasium: pip install 'auv-mj[gym]' (or gymnasium>=1.4)"
    ) from exc

import auv_mj.envs.gl_backend  # noqa: F401 - first: it sets MUJOCO_GL before mujoco loads
from auv_mj.envs.fins import FinsEnv
from auv_mj.envs.policy import ControllerPolicy
from auv_mj.envs.rendering import RENDER_HELP
from auv_mj.envs.tracking import (
    DEFAULT_PREVIEW,
    DEFAULT_RANDOM_START,
    OBS_NAMES,
    OPTION_KEYS,
    RewardWeights,
    TrackingEnv,
)

TRACKING_ID = "auv_mj/Tracking-v0"
"""The planar trajectory-tracking env (the REMUS 100, exact added mass, eq. (40))."""

FINS6_ID = "auv_mj/Fins6-v0"
"""The 6-DOF REMUS 100 with its fins and propeller as the action (not the paper)."""


def register() -> None:
    """Register :data:`TRACKING_ID` and :data:`FINS6_ID` with Gymnasium (done on import;
    idempotent)."""
    if TRACKING_ID not in gymnasium.registry:
        gymnasium.register(id=TRACKING_ID, entry_point="auv_mj.envs.tracking:TrackingEnv")
    if FINS6_ID not in gymnasium.registry:
        gymnasium.register(id=FINS6_ID, entry_point="auv_mj.envs.fins:FinsEnv")


register()

__all__ = [
    "DEFAULT_PREVIEW",
    "DEFAULT_RANDOM_START",
    "FINS6_ID",
    "OBS_NAMES",
    "OPTION_KEYS",
    "RENDER_HELP",
    "TRACKING_ID",
    "ControllerPolicy",
    "FinsEnv",
    "RewardWeights",
    "TrackingEnv",
    "register",
]
