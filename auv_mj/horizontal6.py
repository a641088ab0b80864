"""The paper's horizontal closed loop on the 6-DOF vehicle: a planar view of a SixDofPlant.

:class:`HorizontalView` wraps a :class:`auv_mj.plant.SixDofPlant` so that the closed loop of
:func:`auv_mj.simulation.run` (written for eqs. (1)-(3)) flies it unchanged: its
:attr:`state` is the planar (x, y, psi, u, v, r) of the 6-DOF state, :meth:`set_input` takes
the horizontal controller's (tau_u, tau_r) and hands them to an allocation, and a depth and
pitch autopilot (:class:`auv_mj.controllers.depth.DepthAutopilot`) holds the depth on the
stern planes at every control step. Allocations (:data:`auv_mj.controllers.depth.ALLOCATIONS`,
the ``six_dof.allocation`` key): ``fins``, propeller and rudder, and ``direct``, the paper's
idealised surge force and yaw moment applied as such (the planar model's actuators on the
6-DOF hull).
:data:`auv_mj.signals.SIX_DOF_SIGNALS` is what the view adds to every logged row. Not the
paper: docs/6dof.md.
"""

from __future__ import annotations

from collections.abc import Sequence

from auv_mj.controllers.depth import ALLOCATIONS, DepthAutopilot, DepthParams
from auv_mj.disturbances import PlanarDisturbance
from auv_mj.plant import PlantState, SixDofPlant
from auv_mj.signals import unwrap_to


class HorizontalView:
    """A planar view of ``plant`` for the horizontal closed loop (see the module docstring).

    ``params``: the autopilot's and allocation's keys (:class:`DepthParams`); ``allocation``:
    a key of :data:`ALLOCATIONS`; ``dt``: the control step (s), the autopilot's integration
    step (the loop calls :meth:`set_input` once per physics step)."""

    def __init__(self, plant: SixDofPlant, params: DepthParams, allocation: str, dt: float):
        if allocation not in ALLOCATIONS:
            raise ValueError(
                f"six_dof.allocation must be one of {sorted(ALLOCATIONS)}, got {allocation!r}"
            )
        self.plant = plant
        self.depth = params
        self.allocation = ALLOCATIONS[allocation]()
        self.autopilot = DepthAutopilot(params)
        self.dt = dt
        self.model, self.data = plant.model, plant.data
        self.params = plant.params  # the nominal planar model (the controllers')
        self.vehicle = plant.vehicle
        self._last = plant.state6
        self._psi = self._last.psi  # psi unwrapped, as the planar plant's hinge angle is
        self._rudder_cmd = 0.0

    # --- what simulation.run uses of a plant -------------------------------------------
    @property
    def hydro_engine(self) -> str:
        return self.plant.hydro_engine

    @property
    def hydro(self):
        return self.plant.hydro

    def set_disturbance(self, disturbance) -> None:
        """A planar tau_d(t, (u, v, r)) -> (X, Y, N), applied as the 6-DOF (X, Y, 0, 0, 0, N)
        (:class:`PlanarDisturbance`; eq. (40)'s has a compiled form the native engine runs)."""
        self.plant.set_disturbance(None if disturbance is None else PlanarDisturbance(disturbance))

    def set_current_field(self, field) -> None:
        self.plant.set_current_field(field)

    def reset(self, pose: Sequence[float], velocity: Sequence[float]) -> None:
        """The planar pose (x, y, psi) and velocity (u, v, r) at the held depth, level."""
        x, y, psi = pose
        u, v, r = velocity
        self.plant.reset6((x, y, self.depth.depth), (0.0, 0.0, psi), (u, v, 0.0, 0.0, 0.0, r))
        self.autopilot.reset()
        self._rudder_cmd = 0.0
        self._last = self.plant.state6
        self._psi = float(psi)

    @property
    def state(self) -> PlantState:
        """(x, y, psi, u, v, r), psi unwrapped (continuous, as eq. (1)'s heading)."""
        s = self.plant.state6
        self._last = s
        self._psi = unwrap_to(self._psi, s.psi)
        return PlantState(s.x, s.y, self._psi, s.u, s.v, s.r)

    def set_input(self, tau_u: float, tau_r: float) -> None:
        s = self._last  # read by the loop's state access just before this call
        delta_s = self.autopilot.step(s.z, s.theta, s.q, self.dt)
        rpm, delta_r, ideal = self.allocation.apply(
            tau_u, tau_r, s.u, self.plant.hydrodynamics, self.depth.u_min
        )
        self._rudder_cmd = delta_r
        self.plant.set_input(rpm, delta_r, delta_s)
        self.plant.set_ideal(ideal)

    def log_row(self) -> list[float]:
        """The :data:`auv_mj.signals.SIX_DOF_SIGNALS` values at the current state."""
        s = self._last
        return [
            s.z, self.depth.depth, s.phi, s.theta, self.autopilot.theta_d, s.w, s.p, s.q,
            s.delta_r, s.delta_s, self._rudder_cmd, s.rpm,
        ]  # fmt: skip

    def __enter__(self):
        self.plant.__enter__()
        return self

    def __exit__(self, *exc) -> None:
        self.plant.__exit__(*exc)
