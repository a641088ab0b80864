"""BEYOND THE PAPER: the CT saturated controller of eqs. (15)-(26) with an anti-windup.

The seed paper's law (:mod:`auv_mj.controllers.ct`) integrates tau_c without bound whenever
the quasi-steady state of eq. (23) lies outside the actuator limits: sigma(tau_c) then sits on
its limit, sigma' = sech^2(tau_c / tau_max) underflows towards 0, the fast subsystem's
contraction rate of eq. (22) with it, and the recovery waits until tau_c has been integrated
back (``auv-mj analyze`` measures it: Case 1 winds tau_cr up to ~27 tau_r,max in its first
10 s, Case 3 as printed to ~370 tau_r,max, docs/theory.md).

This variant keeps tau_c inside the band |tau_c,i| <= ``aw_band`` tau_max,i where sigma is not
flat (sigma' >= sech^2(aw_band): 0.071 at the default 2, so the fast rate keeps at least 7 % of
its unsaturated value and the applied input can still reach tanh(2) = 96.4 % of the limit):
each forward-Euler update of tau_c that would leave the band is projected back onto it
(conditional integration, i.e. back-calculation with a gain of 1/dt on the excess). The
observer is untouched (it sees sigma(tau_c), the applied input). Whenever the CT update stays
inside the band the step is the CT step itself, bit for bit (``tests/test_ct_aw.py``).
"""

from __future__ import annotations

from dataclasses import dataclass

from auv_mj.controllers import ct
from auv_mj.controllers.base import check_params, param
from auv_mj.controllers.registry import register


@dataclass(frozen=True)
class CTAWParams(ct.CTParams):
    """The CT gains (:class:`~auv_mj.controllers.ct.CTParams`) and the anti-windup band."""

    aw_band: float = param(
        2.0,
        unit="x tau_max",
        doc="NOT THE PAPER: anti-windup band, |tau_c| is kept <= aw_band tau_max "
        "(sigma' >= sech^2(aw_band))",
    )

    def __post_init__(self) -> None:
        check_params(self, "ct_aw")


CASE1_AW = CTAWParams(**{f: getattr(ct.CASE1, f) for f in ("l", "K1", "K2", "K3", "mu")},
                      tau_u_max=30.0, tau_r_max=30.0)  # fmt: skip
"""Table 1's Case 1 gains with the default band (the defaults of ``ct_aw``)."""


def step(meas, ref, state: ct.CTState, params: CTAWParams, dt: float):
    """:func:`auv_mj.controllers.ct.step`, then tau_c projected onto the band."""
    command, new_state, info = ct.step(meas, ref, state, params, dt)
    xi_x, xi_y, tau_cu, tau_cr = new_state
    bu = params.aw_band * params.tau_u_max
    br = params.aw_band * params.tau_r_max
    if -bu <= tau_cu <= bu and -br <= tau_cr <= br:
        return command, new_state, info  # the CT step, unchanged
    tau_cu = min(max(tau_cu, -bu), bu)
    tau_cr = min(max(tau_cr, -br), br)
    return command, ct.CTState(xi_x, xi_y, tau_cu, tau_cr), info


@register
class CTAW(ct.CT):
    """NOT THE PAPER: the CT controller with tau_c kept inside a band (conditional
    integration): see the module docstring."""

    kind = "ct_aw"
    description = (
        "NOT THE PAPER: the CT controller (eqs. (15)-(26)) with an anti-windup band on tau_c "
        "(docs/theory.md)"
    )
    Params = CTAWParams
    defaults = CASE1_AW
    step = staticmethod(step)
    continuous = False  # the projection has no ODE form here; the SciPy loop is CT's
