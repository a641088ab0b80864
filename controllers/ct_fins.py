"""BEYOND THE PAPER: the CT saturated controller with its saturation bounds taken from the
actuators of a finned vehicle (the propeller's thrust, the rudder's speed-dependent moment).

The seed paper's law (:mod:`auv_mj.controllers.ct`) saturates its commands with fixed bounds,
tau = sigma(tau_c, tau_max) of eqs. (5)/(26). On a vehicle steered by a rudder the largest yaw
moment is not fixed: it is |x_fin| rudder_lift u^2 fin_max (:func:`auv_mj.hydro6.yaw_authority`,
0.54 N m at 0.5 m/s on the REMUS 100, against Case 1's 30 N m), and the fin allocation clips
anything beyond it a second time, outside the CT design. This variant makes the two
saturations one: at every step

    tau_r,max(u) = rudder_moment max(|u|, u_floor)^2

with ``rudder_moment`` = |x_fin| rudder_lift fin_max (N m per (m/s)^2: 2.147 for the REMUS 100
of ``models/remus100_6dof``) and ``u_floor`` the allocation's speed floor (``six_dof.u_min``,
0.3 m/s), and tau_u,max is the scenario's ``actuators.tau_u_max`` (set it to the propeller's
k_thrust rpm_max^2 = 3.99 N). Everything else is the CT step (eqs. (15), (18), (26)) with those
bounds. The paper's contraction and error-bound arguments (27)-(35) assume fixed bounds; with
a bound that moves with u they are not claimed here. Pure: plain floats, no MuJoCo.
"""

from __future__ import annotations

from dataclasses import dataclass

from auv_mj.controllers import ct
from auv_mj.controllers.base import check_params, param
from auv_mj.controllers.registry import register


@dataclass(frozen=True)
class CTFinsParams(ct.CTParams):
    """The CT gains (:class:`~auv_mj.controllers.ct.CTParams`) and the rudder's authority."""

    rudder_moment: float = param(
        2.1467549799530254,
        unit="N m/(m/s)^2",
        doc="NOT THE PAPER: the rudder's largest yaw moment per u^2, |x_fin| rudder_lift "
        "fin_max (remus100_6dof's); tau_r,max = rudder_moment max(|u|, u_floor)^2",
    )
    u_floor: float = param(
        0.3,
        unit="m/s",
        doc="NOT THE PAPER: the speed floor of the yaw bound (the fin allocation's six_dof.u_min)",
    )

    def __post_init__(self) -> None:
        check_params(self, "ct_fins")


CASE1_FINS = CTFinsParams(**{f: getattr(ct.CASE1, f) for f in ("l", "K1", "K2", "K3", "mu")},
                          tau_u_max=30.0, tau_r_max=30.0)  # fmt: skip
"""Table 1's Case 1 gains with the REMUS 100's rudder (the defaults of ``ct_fins``)."""


def yaw_bound(u: float, params: CTFinsParams) -> float:
    """tau_r,max (N m) at surge speed ``u`` (m/s)."""
    speed = max(abs(u), params.u_floor)
    return params.rudder_moment * speed * speed


def step(meas, ref, state: ct.CTState, params: CTFinsParams, dt: float):
    """:func:`auv_mj.controllers.ct.step` with tau_r,max = :func:`yaw_bound` of the measured
    surge speed ``meas[3]``."""
    return ct.step_within(
        meas, ref, state, params, dt, (params.tau_u_max, yaw_bound(meas[3], params))
    )


@register
class CTFins(ct.CT):
    """NOT THE PAPER: the CT controller with its yaw saturation bound the rudder's moment at
    the measured speed: see the module docstring."""

    kind = "ct_fins"
    description = (
        "NOT THE PAPER: the CT controller (eqs. (15)-(26)) with saturation bounds from a "
        "finned vehicle's actuators (docs/6dof.md)"
    )
    Params = CTFinsParams
    defaults = CASE1_FINS
    step = staticmethod(step)
    continuous = False  # the bound moves with the measurement: no ODE form here
