"""Fodrea's revised linear sway-yaw coefficients of the REMUS 100, on the 6-DOF model's fields.

The REMUS 100 coefficient file that ``models/remus100_6dof`` takes Prestero's numbers from
(D. Sgarioto, DTA, 2006, "REMUS Hydrodynamic Coefficients", printed in R. Hall and S. Anstee,
*Trim Calculation Methods for a Dynamical Model of the REMUS 100 AUV*, DSTO, 2011) says "most
are Prestero's estimates, but revised values of some linear coefficients are due to Fodrea".
Those revised values are linear derivatives at the file's speed U0 (here 1.5 m/s, Prestero's
cruise), in the sway-yaw plane:

- Y_v = Z_wc + Z_wl + Z_wf = -15.7 - 1/2 rho d^2 C_ydb U0 - 1/2 rho c_La S_fin U0 = -65.55 kg/s
  (the file's Y_v = Z_w);
- N_v = -4.47 kg m/s (printed);
- N_r = M_qc + M_qa + M_qf = -2.16 - Z_qdot U0 - 1/2 rho c_La S_fin x_fin^2 U0 = -6.74 kg m^2/s
  (the file's N_r = M_q);
- Y_r = 2.2 kg m/s (printed);
- the rudder: Y_dr = rho c_La S_fin U0^2 / 3.5, N_dr = x_fin Y_dr (the file's Y_dr = -Z_ds/3.5,
  N_dr = M_ds/3.5), about 37 % below Prestero's Y_uudr = 9.64 u^2;

with the file's rho = 1030, d = 0.191 m, C_ydb = 1.2, c_La = 3.12, S_fin = 0.00665 m^2,
x_fin = -0.6827 m. :func:`fields` maps them onto :class:`auv_mj.params6.SixDofParams`, whose
sway-yaw linear terms at a surge speed u are (:mod:`auv_mj.hydro6`, v = r = 0, u > 0)::

    Y_v(u) = Y_v + (Y_uv_l - rudder_lift) u
    N_v(u) = (N_uv_l - (X_udot - Y_vdot) - x_fin rudder_lift) u
    Y_r(u) = (X_udot - x_fin rudder_lift) u
    Y_r(u) = Y_r + (X_udot - x_fin rudder_lift) u
    N_r(u) = N_r + (Y_rdot - x_fin^2 rudder_lift) u

(the X_udot, Y_vdot and Y_rdot parts are the added mass's Munk and Coriolis terms): the rudder
as the file's (rudder_lift = Y_dr / U0^2, x_fin the file's), the body lift Y_uv_l, N_uv_l so
that Y_v(U0), N_v(U0) are Fodrea's, the linear yaw damping N_r so that N_r(U0) is and the
linear cross term Y_r so that Y_r(U0) is (without it the model's Y_r(U0) would be
(X_udot - x_fin rudder_lift) U0 = 4.86 against Fodrea's 2.2). N_v is set through the body
lift's moment N_uv_l (so that it scales with u like Prestero's), so the linear N_v stays 0.
The dive plane keeps Prestero's terms (Z_q = M_w = 0 too): with this model's single
stern-plane lift slope the file's M_q would need a positive (destabilising) linear pitch
damping.

``models/remus100_6dof_fodrea/vehicle.toml`` carries :func:`fields` (``tests/test_fodrea.py``
fails if they drift, and linearises the variant to find Fodrea's derivatives);
``python -m auv_mj.fodrea`` prints them.
"""

from __future__ import annotations

import sys

from auv_mj import vehicles
from auv_mj.params6 import SixDofParams

U0 = 1.5  # m/s: the speed of the revised derivatives (Prestero's cruise)
RHO = 1030.0  # kg/m^3
D = 0.191  # m, hull diameter
C_YDB = 1.2  # body-lift coefficient
C_LA = 3.12  # fin lift-curve slope, 1/rad
S_FIN = 0.00665  # m^2
X_FIN = -0.6827  # m
Z_WC = -15.7  # kg/s
M_QC = -2.16  # kg m^2/s
N_V = -4.47  # kg m/s
Y_R = 2.2  # kg m/s
RUDDER_FACTOR = 3.5  # Y_dr = -Z_ds / 3.5


def derivatives(z_qdot: float = -1.93) -> dict[str, float]:
    """Fodrea's sway-yaw derivatives at :data:`U0` as the file computes them: Y_v, N_v, Y_r,
    N_r (SI, per m/s or rad/s) and the rudder's Y_dr, N_dr (per rad); ``z_qdot`` is the
    file's Z_qdot (= Prestero's, in M_qa)."""
    fin = 0.5 * RHO * C_LA * S_FIN * U0
    y_v = Z_WC - 0.5 * RHO * D**2 * C_YDB * U0 - fin
    n_r = M_QC - z_qdot * U0 - fin * X_FIN**2
    y_dr = RHO * C_LA * S_FIN * U0**2 / RUDDER_FACTOR
    return {"Y_v": y_v, "N_v": N_V, "Y_r": Y_R, "N_r": n_r, "Y_dr": y_dr, "N_dr": X_FIN * y_dr}


def fields(base: SixDofParams) -> dict[str, float]:
    """The :class:`SixDofParams` fields that give ``base`` Fodrea's sway-yaw derivatives at
    :data:`U0` (module docstring): rudder_lift, x_fin, Y_uv_l, N_uv_l, N_r, Y_r."""
    d = derivatives(base.Z_qdot)
    rudder_lift = d["Y_dr"] / U0**2
    munk = -(base.X_udot - base.Y_vdot)  # N_v's added-mass part, per u
    return {
        "rudder_lift": rudder_lift,
        "x_fin": X_FIN,
        "Y_uv_l": (d["Y_v"] - base.Y_v) / U0 + rudder_lift,
        "N_uv_l": d["N_v"] / U0 - munk + X_FIN * rudder_lift,
        "N_r": d["N_r"] - (base.Y_rdot - X_FIN**2 * rudder_lift) * U0,
        "Y_r": d["Y_r"] - (base.X_udot - X_FIN * rudder_lift) * U0,
    }


def main() -> int:
    print("Fodrea's derivatives at U0 = 1.5 m/s:")
    for key, value in derivatives().items():
        print(f"  {key} = {value:.6f}")
    print("on the remus100_6dof fields:")
    for key, value in fields(vehicles.get("remus100_6dof").hydrodynamics).items():
        print(f"  {key} = {value!r}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
