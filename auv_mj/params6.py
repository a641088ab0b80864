"""Coefficients of a 6-DOF vehicle: the field list, units and validation (SNAME notation).

A 6-DOF vehicle folder's ``vehicle.toml`` holds a ``[hydrodynamics]`` table with every field
of :class:`SixDofParams`, each ``{ value = <number>, source = "..." }`` like the planar
``[coefficients]`` (:mod:`auv_mj.params`); ``models/remus100_6dof/vehicle.toml`` is the REMUS
100 of Prestero 2001 (T. Prestero, *Verification of a Six-Degree of Freedom Simulation Model
for the REMUS Autonomous Underwater Vehicle*, MIT/WHOI, 2001). :mod:`auv_mj.hydro6` is the
one place these numbers enter the equations; docs/6dof.md derives them.

Frames (Fossen's, as Prestero's): the world is NED (x north, y east, z down, gravity +z) and
the body frame is x forward, y starboard, z down, with its origin at the centre of buoyancy.
Velocities nu = (u, v, w, p, q, r); forces (X, Y, Z, K, M, N).

The coefficient groups, each term the force it names (``X_uu`` is X_{|u|u}, force
``X_uu |u| u``; ``Y_uv_l`` is the body-lift part of Y_uv, force ``Y_uv_l u v``):

- rigid body and hydrostatics: ``m``, the inertia about the body origin ``Ixx Iyy Izz``
  (principal axes along the body axes), the centre of gravity ``x_g y_g z_g`` and of buoyancy
  ``x_b y_b z_b`` relative to the origin, buoyancy ``B`` (N), gravity ``g``, water density
  ``rho`` (used only for the displaced-volume check);
- added mass, the symmetric 6 x 6 M_A with Prestero's cross terms: diagonal ``X_udot ...
  N_rdot`` and ``Y_rdot = N_vdot``, ``Z_qdot = M_wdot`` (both halves listed; they must agree);
  its Coriolis and Munk terms follow from M_A itself (:func:`auv_mj.hydro6.added_mass_wrench`);
- linear damping ``X_u ... N_r`` (Prestero: none; the planar reduction uses the paper's) and
  its cross terms ``Y_r`` (force Y_r r), ``N_v`` (N_v v), ``Z_q``, ``M_w`` (Prestero: none;
  Fodrea's revised set has a Y_r, :mod:`auv_mj.fodrea`);
- quadratic (axial and cross-flow) drag ``X_uu Y_vv Z_ww K_pp M_qq N_rr`` and the cross-flow
  cross terms ``Y_rr`` (force Y_rr r|r|), ``Z_qq``, ``M_ww``, ``N_vv``;
- body lift and its moment ``Y_uv_l Z_uw_l M_uw_l N_uv_l``;
- fins: lift per radian and per u^2 of the rudder ``rudder_lift`` (Prestero's Y_uudr) and of
  the stern planes ``stern_lift`` (-Z_uuds), their axial position ``x_fin`` (m, aft is < 0),
  angle limit ``fin_max`` (rad), rate limit ``fin_rate`` (rad/s) and servo time constant
  ``fin_tau`` (s);
- propeller: thrust ``k_thrust n|n|`` (N, n in rpm) and roll torque ``k_torque n|n|`` (N m),
  rpm limit ``rpm_max``.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from functools import cached_property

import numpy as np

_POSITIVE = ("m", "Ixx", "Iyy", "Izz", "B", "g", "rho", "fin_max", "fin_rate", "fin_tau", "rpm_max")
_DAMPING = (
    "X_u", "Y_v", "Z_w", "K_p", "M_q", "N_r", "X_uu", "Y_vv", "Z_ww", "K_pp", "M_qq", "N_rr",
)  # fmt: skip
"""Coefficients that dissipate (each force opposes its own velocity): <= 0 (0: none)."""
_DRIVING = ("rudder_lift", "stern_lift", "k_thrust")
"""Fin lift per radian and propeller thrust per rpm^2 in Prestero's signs: >= 0 (0: none; a
negative one reverses the fins or the propeller)."""


@dataclass(frozen=True)
class SixDofParams:
    """Every coefficient of the 6-DOF model (SI units; see the module docstring)."""

    # rigid body and hydrostatics
    m: float
    Ixx: float
    Iyy: float
    Izz: float
    x_g: float
    y_g: float
    z_g: float
    x_b: float
    y_b: float
    z_b: float
    B: float
    g: float
    rho: float
    # added mass (M_A = -[these])
    X_udot: float
    Y_vdot: float
    Z_wdot: float
    K_pdot: float
    M_qdot: float
    N_rdot: float
    Y_rdot: float
    N_vdot: float
    Z_qdot: float
    M_wdot: float
    # linear damping
    X_u: float
    Y_v: float
    Z_w: float
    K_p: float
    M_q: float
    N_r: float
    Y_r: float
    N_v: float
    Z_q: float
    M_w: float
    # quadratic drag and cross-flow cross terms
    X_uu: float
    Y_vv: float
    Z_ww: float
    K_pp: float
    M_qq: float
    N_rr: float
    Y_rr: float
    Z_qq: float
    M_ww: float
    N_vv: float
    # body lift and moment
    Y_uv_l: float
    Z_uw_l: float
    M_uw_l: float
    N_uv_l: float
    # fins
    rudder_lift: float
    stern_lift: float
    x_fin: float
    fin_max: float
    fin_rate: float
    fin_tau: float
    # propeller
    k_thrust: float
    k_torque: float
    rpm_max: float

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):
            value = getattr(self, f.name)
            if isinstance(value, bool) or not isinstance(value, int | float):
                raise ValueError(f"hydrodynamics.{f.name} must be a number, got {value!r}")
            if not math.isfinite(value):
                raise ValueError(f"hydrodynamics.{f.name} must be finite, got {value!r}")
        for name in _POSITIVE:
            if getattr(self, name) <= 0:
                raise ValueError(f"hydrodynamics.{name} must be > 0, got {getattr(self, name)!r}")
        for name in _DAMPING:
            if getattr(self, name) > 0:
                raise ValueError(
                    f"hydrodynamics.{name} must be <= 0 (damping dissipates energy), got "
                    f"{getattr(self, name)!r}"
                )
        for name in _DRIVING:
            if getattr(self, name) < 0:
                raise ValueError(
                    f"hydrodynamics.{name} must be >= 0 (Prestero's sign: a positive fin angle "
                    f"or rpm gives positive lift or thrust), got {getattr(self, name)!r}"
                )
        for a, b in (("Y_rdot", "N_vdot"), ("Z_qdot", "M_wdot")):
            if getattr(self, a) != getattr(self, b):
                raise ValueError(
                    f"hydrodynamics.{a} = {getattr(self, a)!r} and {b} = {getattr(self, b)!r} "
                    "must be equal: the added-mass matrix of an ideal fluid is symmetric "
                    "(otherwise its Coriolis terms do work)"
                )
        if np.linalg.eigvalsh(self.added_mass).min() < 0:
            raise ValueError(
                "hydrodynamics: the added-mass matrix -[X_udot ... N_rdot] must be positive "
                "semi-definite"
            )
        if np.linalg.eigvalsh(self.rigid_mass).min() <= 0:
            raise ValueError(
                "hydrodynamics: the rigid-body inertia about the origin (Ixx, Iyy, Izz with "
                "the centre of gravity's offset) is not positive definite"
            )

    @property
    def W(self) -> float:
        """Weight m g, N."""
        return self.m * self.g

    @property
    def r_g(self) -> np.ndarray:
        return np.array((self.x_g, self.y_g, self.z_g))

    @property
    def r_b(self) -> np.ndarray:
        return np.array((self.x_b, self.y_b, self.z_b))

    @cached_property
    def added_mass(self) -> np.ndarray:
        """M_A, 6 x 6, symmetric, positive: -(the added-mass derivatives), with Prestero's
        cross terms Y_rdot = N_vdot (sway-yaw) and Z_qdot = M_wdot (heave-pitch)."""
        ma = 0.0 - np.diag(
            (self.X_udot, self.Y_vdot, self.Z_wdot, self.K_pdot, self.M_qdot, self.N_rdot)
        )
        ma[1, 5], ma[5, 1] = -self.Y_rdot, -self.N_vdot
        ma[2, 4], ma[4, 2] = -self.Z_qdot, -self.M_wdot
        ma.setflags(write=False)
        return ma

    @cached_property
    def added_mass_rows(self) -> tuple[tuple[float, ...], ...]:
        """M_A as 6 rows of 6 floats: what the Kirchhoff momentum p = M_A nu reads
        (:func:`auv_mj.hydro6.added_mass_wrench`, once per integrator stage) without
        indexing the array."""
        return tuple(tuple(float(x) for x in row) for row in self.added_mass)

    @cached_property
    def inertia_cg(self) -> np.ndarray:
        """The rigid body's inertia tensor about its centre of gravity (parallel axis from
        the origin's Ixx, Iyy, Izz), 3 x 3."""
        r = self.r_g
        i_o = np.diag((self.Ixx, self.Iyy, self.Izz))
        out = i_o - self.m * (r @ r * np.eye(3) - np.outer(r, r))
        out.setflags(write=False)
        return out

    @cached_property
    def rigid_mass(self) -> np.ndarray:
        """M_RB about the body origin, 6 x 6 (Fossen 2021, eq. (3.44))."""
        r = self.r_g
        s = np.array(((0.0, -r[2], r[1]), (r[2], 0.0, -r[0]), (-r[1], r[0], 0.0)))
        out = np.zeros((6, 6))
        out[:3, :3] = self.m * np.eye(3)
        out[:3, 3:] = -self.m * s
        out[3:, :3] = self.m * s
        out[3:, 3:] = np.diag((self.Ixx, self.Iyy, self.Izz))
        out.setflags(write=False)
        return out

    def replace(self, **changes: float) -> SixDofParams:
        return dataclasses.replace(self, **changes)
