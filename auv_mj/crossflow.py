"""Prestero's cross-flow drag coefficients, computed from the hull's own Myring profile.

Prestero 2001 (*Verification of a Six-Degree of Freedom Simulation Model for the REMUS
Autonomous Underwater Vehicle*, MIT/WHOI, Sec. 4, "Crossflow drag") treats the hull as a
stack of cylinders in cross flow, each slice of radius R(x) at axial position x (from the
centre of buoyancy, forward > 0) seeing the local cross velocity v + x r and pushing back with
the drag of a cylinder, plus the drag of two fins at x_fin::

    Y_vv = -1/2 rho c_dc int 2R dx             - 2 (1/2 rho S_fin c_df)
    M_ww = +1/2 rho c_dc int 2x R dx           + 2 x_fin (1/2 rho S_fin c_df)
    Y_rr = -1/2 rho c_dc int 2x|x| R dx        - 2 x_fin|x_fin| (1/2 rho S_fin c_df)
    N_rr = -1/2 rho c_dc int 2x^2|x| R dx      - 2 x_fin^2|x_fin| (1/2 rho S_fin c_df)

and by the hull's symmetry Z_ww = Y_vv, N_vv = -M_ww, Z_qq = -Y_rr, M_qq = N_rr. The integrals
run over the hull, tail (x_t < 0) to nose (x_b > 0); the fins are two more strips at x_fin,
weighted as the hull's. N_rr's weight is x^2|x|: a strip's drag -(x r)|x r| times its arm x,
a moment that always opposes the turn. Prestero's text as transcribed writes x^3 there,
whose integral over this hull is positive (a moment that drives the turn;
:func:`printed_n_rr`); docs/6dof.md gives both numbers.

The constants are Prestero's: c_dc = 1.1, Hoerner's cross-flow drag coefficient of a
cylinder; c_df = 0.56, the fins' cross-flow drag coefficient; S_fin = 0.00665 m^2, a fin's
planform area (the same values in the public re-implementation of Prestero's formulas,
ArizaWilmerUTAS/Semiempirical-coefficients-for-underwater-vehicles, AddedMassCalculatorRemus.m).
The hull is :data:`auv_mj.hull.REMUS100_HULL` with its origin at the volume centroid (the
centre of buoyancy, as the mesh), rho and x_fin the 6-DOF vehicle's.

``models/remus100_6dof_crossflow/vehicle.toml`` carries Y_vv, Z_ww, N_rr and M_qq from here
(``tests/test_crossflow.py`` fails if they drift); ``python -m auv_mj.crossflow`` prints them.
"""

from __future__ import annotations

import sys
from dataclasses import dataclass

import numpy as np

from auv_mj import vehicles
from auv_mj.hull import REMUS100_HULL, HullProfile

SAMPLES = 200_001
"""Points of the trapezoidal integrals over the hull's length (the integrals converge to
better than 1e-8 relative at this resolution)."""


@dataclass(frozen=True)
class CrossflowConstants:
    """Prestero's cross-flow drag constants (Sec. 4; see the module docstring)."""

    c_dc: float = 1.1  # Hoerner: cross-flow drag coefficient of a cylinder
    c_df: float = 0.56  # the fins' cross-flow drag coefficient
    S_fin: float = 0.00665  # m^2, one fin's planform area


def stations(profile: HullProfile = REMUS100_HULL) -> tuple[np.ndarray, np.ndarray]:
    """(x, R): axial positions from the centre of buoyancy (forward > 0, nose first) and the
    hull radius there, m, at :data:`SAMPLES` points."""
    s = np.linspace(0.0, profile.length, SAMPLES)  # aft of the nose tip
    radius = profile.radius(s)
    area = np.pi * radius**2
    centroid = np.trapezoid(area * s, s) / np.trapezoid(area, s)
    return centroid - s, radius


class _Strips:
    """The hull's strips and the two fins, ready to integrate a cross-flow weight w(x):
    ``hull(w)`` is -1/2 rho c_dc int 2 w R dx, ``fins(w)`` is -w(x_fin) (2 fins' drag)."""

    def __init__(self, profile, constants, rho, x_fin):
        six = vehicles.get("remus100_6dof").hydrodynamics
        self.rho = six.rho if rho is None else rho
        self.x_fin = six.x_fin if x_fin is None else x_fin
        self.x, self.radius = stations(profile)
        self.k_hull = 0.5 * self.rho * constants.c_dc
        self.k_fins = 2.0 * 0.5 * self.rho * constants.S_fin * constants.c_df

    def __call__(self, weight) -> float:
        """-(hull + fins) for the weight function ``weight`` (x -> array or float)."""
        along = float(-np.trapezoid(2.0 * weight(self.x) * self.radius, self.x))  # nose first
        return -self.k_hull * along - self.k_fins * float(weight(np.float64(self.x_fin)))


def coefficients(
    profile: HullProfile = REMUS100_HULL,
    constants: CrossflowConstants = CrossflowConstants(),
    *,
    rho: float | None = None,
    x_fin: float | None = None,
) -> dict[str, float]:
    """The eight cross-flow coefficients (kg/m, kg, kg m^2, SNAME names as in
    :mod:`auv_mj.params6`) of ``profile``; ``rho`` and ``x_fin`` default to the
    ``remus100_6dof`` vehicle's."""
    drag = _Strips(profile, constants, rho, x_fin)
    y_vv = drag(lambda x: np.ones_like(x))
    m_ww = -drag(lambda x: x)
    y_rr = drag(lambda x: x * np.abs(x))
    n_rr = drag(lambda x: x * x * np.abs(x))
    return {
        "Y_vv": y_vv, "Z_ww": y_vv, "M_ww": m_ww, "N_vv": -m_ww,
        "Y_rr": y_rr, "Z_qq": -y_rr, "N_rr": n_rr, "M_qq": n_rr,
    }  # fmt: skip


def printed_n_rr(
    profile: HullProfile = REMUS100_HULL, constants: CrossflowConstants = CrossflowConstants()
) -> float:
    """N_rr with the x^3 weight of Prestero's text as transcribed (hull and fins), kg m^2:
    positive for this hull (see the module docstring)."""
    return _Strips(profile, constants, None, None)(lambda x: x**3)


def main() -> int:
    for key, value in coefficients().items():
        print(f"{key} = {value:.6f}")
    print(f"N_rr with Prestero's printed x^3 weight = {printed_n_rr():.6f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
