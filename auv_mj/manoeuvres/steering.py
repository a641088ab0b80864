"""The steering shared by the manoeuvres: the approach's heading hold, the depth hold and the
base class of a manoeuvre's rudder law (:class:`Steering`)."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

from auv_mj.controllers.depth import DepthAutopilot, DepthParams
from auv_mj.manoeuvres.params import ManoeuvreParams
from auv_mj.signals import unwrap_to

if TYPE_CHECKING:  # the annotation only
    from auv_mj.manoeuvres.vehicle import Vehicle


def depth_autopilot(p: ManoeuvreParams, depth: float) -> DepthAutopilot:
    """The project's depth and pitch autopilot (:class:`auv_mj.controllers.depth.DepthAutopilot`,
    the one the horizontal closed loop flies with) with the manoeuvre's gains, holding
    ``depth``."""
    return DepthAutopilot(DepthParams(
        depth=depth, k_z=p.depth_kp, k_iz=p.depth_ki, theta_max=math.radians(p.pitch_max_deg),
        k_theta=p.pitch_kp, k_q=p.pitch_kd,
    ))  # fmt: skip


def _clip(x: float, limit: float) -> float:
    return min(max(x, -limit), limit)


class Steering:
    """The inputs of a manoeuvre, from the time (0 at the execute) and the state: the
    approach (heading held at its initial value, :func:`depth_autopilot`), then :meth:`rudder`.
    Subclasses give :meth:`rudder`; a manoeuvre of the vertical plane overrides
    :meth:`stern`. ``heading`` is the unwrapped heading change since the execute (rad)."""

    def __init__(self, p: ManoeuvreParams, vehicle: Vehicle):
        self.p = p
        self.turn_sign = vehicle.turn_sign
        self.fin_max = vehicle.rudder_max
        self.depth_hold = depth_autopilot(p, p.depth)
        self._psi: float | None = None  # unwrapped heading
        self._psi0 = 0.0  # the unwrapped heading at the start, then at the execute
        self._executed = False

    def _unwrap(self, psi: float) -> float:
        if self._psi is None:
            self._psi = self._psi0 = psi
        else:
            self._psi = unwrap_to(self._psi, psi)
        return self._psi

    def __call__(self, t: float, s) -> tuple[float, float, float]:
        psi = self._unwrap(s.psi)
        if t >= 0 and not self._executed:
            self._executed, self._psi0 = True, psi
        if t < 0:
            rudder = self.hold_heading(psi - self._psi0, s.r)
        else:
            rudder = self.rudder(t, s, psi - self._psi0)
        return self.p.rpm, _clip(rudder, self.fin_max), _clip(self.stern(t, s), self.fin_max)

    def hold_heading(self, error: float, r: float) -> float:
        """The PD heading hold: the rudder that turns the heading error and yaw rate away."""
        p = self.p
        return -self.turn_sign * (p.heading_kp * error + p.heading_kd * r)

    def stern(self, t: float, s) -> float:
        if self.p.depth_hold:
            return self.depth_hold.step(s.z, s.theta, s.q, self.p.control_period)
        return math.radians(self.p.stern_deg)

    def rudder(self, t: float, s, heading: float) -> float:
        raise NotImplementedError
