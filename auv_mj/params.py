"""Vehicle coefficients: the one place every number of the REMUS 100 model lives.

The MuJoCo plant (:mod:`auv_mj.plant`), the analytic model (:mod:`auv_mj.dynamics`) and the
controllers all read these; nothing else spells a coefficient. Values are the seed paper's
Section 6 list (its reference [52], Prestero 2001, horizontal-plane subset); SI units.

The hydrodynamic part is kept in the 6-DOF body-frame form (surge, sway, heave, roll, pitch,
yaw) so that a free-joint hull can use it later; the paper's planar model fills surge, sway
and yaw and leaves the other three at zero.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from functools import cached_property


@dataclass(frozen=True)
class VehicleParams:
    """Rigid-body and hydrodynamic coefficients of eq. (2), SNAME notation.

    Added-mass derivatives (``X_udot`` ...) and damping derivatives (``X_u``, ``X_uu`` ...)
    are hydrodynamic derivatives, hence negative for a stable hull. ``X_uu`` stands for
    X_{|u|u} (quadratic drag, force = X_uu * |u| * u).
    """

    m: float = 30.58  # kg, rigid-body mass (paper Sec. 6; Prestero 2001 Table 4.2 gives 30.48)
    Iz: float = 3.45  # kg m^2, yaw moment of inertia about the origin (= CG here)
    X_udot: float = -0.93  # kg, surge added mass
    Y_vdot: float = -35.5  # kg, sway added mass (exceeds m: the hard regime, see docs/plant.md)
    N_rdot: float = -4.88  # kg m^2, yaw added inertia
    X_u: float = -13.5  # kg/s, linear surge damping
    Y_v: float = -66.6  # kg/s, linear sway damping
    N_r: float = -6.87  # kg m^2/s, linear yaw damping
    X_uu: float = -1.62  # kg/m, quadratic surge damping X_{|u|u}
    Y_vv: float = -131.0  # kg/m, quadratic sway damping Y_{|v|v}
    N_rr: float = -188.0  # kg m^2, quadratic yaw damping N_{|r|r}

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):
            value = getattr(self, f.name)
            if not isinstance(value, int | float) or not math.isfinite(value):
                raise ValueError(f"vehicle.{f.name} must be a finite number, got {value!r}")
        if self.m <= 0 or self.Iz <= 0:
            raise ValueError("vehicle.m and vehicle.Iz must be > 0")
        for name in ("m11", "m22", "m33"):
            if getattr(self, name) <= 0:
                raise ValueError(f"vehicle {name} (rigid plus added mass) must be > 0")

    # eq. (2): m11 = m - X_udot, m22 = m - Y_vdot, m33 = Iz - N_rdot
    @property
    def m11(self) -> float:
        return self.m - self.X_udot

    @property
    def m22(self) -> float:
        return self.m - self.Y_vdot

    @property
    def m33(self) -> float:
        return self.Iz - self.N_rdot

    @cached_property
    def added_mass(self) -> tuple[float, ...]:
        """Diagonal of the body-frame added-mass matrix M_A (6-DOF order), positive, kg / kg m^2."""
        return (-self.X_udot, -self.Y_vdot, 0.0, 0.0, 0.0, -self.N_rdot)

    @cached_property
    def linear_damping(self) -> tuple[float, ...]:
        """Diagonal of the linear damping matrix D_l (6-DOF order), positive."""
        return (-self.X_u, -self.Y_v, 0.0, 0.0, 0.0, -self.N_r)

    @cached_property
    def quadratic_damping(self) -> tuple[float, ...]:
        """Diagonal of the quadratic damping D_q (6-DOF order), positive: force = -D_q |nu| nu."""
        return (-self.X_uu, -self.Y_vv, 0.0, 0.0, 0.0, -self.N_rr)

    def replace(self, **changes: float) -> VehicleParams:
        return dataclasses.replace(self, **changes)


REMUS100 = VehicleParams()
"""The seed paper's REMUS 100 (Section 6)."""

SEAWATER_DENSITY = 1025.0  # kg/m^3, used only for the displaced-volume sanity check
