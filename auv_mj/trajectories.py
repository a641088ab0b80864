"""Desired planar trajectories eta_d(t) = (x_d, y_d) with time derivatives up to third order.

Pure Python floats (no numpy): :meth:`Trajectory.sample` runs once per physics step.

The CT controller needs eta_d, eta_d' and eta_d'' (eqs. (18)-(26)); the sliding-mode baseline
also needs eta_d''' (the Gamma term of eq. (38), see ``docs/controllers.md``). Positions in m,
time in s, heading in rad.

Adding a trajectory
-------------------
Either subclass :class:`Trajectory` (a frozen dataclass is the house style) and implement
:meth:`Trajectory.sample`, or wrap a plain function ``t -> Reference`` (or ``t -> 8-tuple``
``(x, y, x', y', x'', y'', x''', y''')``) in :class:`FunctionTrajectory`; then register it::

    from auv_mj.trajectories import FunctionTrajectory, Reference, register_trajectory

    def line(t: float) -> Reference:
        return Reference(0.3 * t, 5.0, 0.3, 0.0, 0.0, 0.0, 0.0, 0.0)

    register_trajectory("line", FunctionTrajectory(line, duration=300.0))
    # or simply register_trajectory("line", line): a callable is wrapped for you

``tests/test_trajectories.py`` checks every registered trajectory's derivatives against central
finite differences, so a new entry is tested as soon as it is registered at import time.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from collections.abc import Callable
from dataclasses import dataclass
from typing import NamedTuple


class Reference(NamedTuple):
    """Desired position and its first three time derivatives at one instant (m, m/s, ...)."""

    x: float
    y: float
    x_dot: float
    y_dot: float
    x_ddot: float
    y_ddot: float
    x_dddot: float
    y_dddot: float

    @property
    def psi_d(self) -> float:
        """Desired heading of Assumption 3, rad: ``atan2(y_d', x_d')``.

        The paper prints ``arctan(y_d'/x_d')``; atan2 keeps the quadrant (the circle of
        trajectory 2 heads in every direction). Wrapped to (-pi, pi]; 0 when at rest.
        """
        return desired_heading(self)

    @property
    def r_d(self) -> float:
        """Time derivative of :attr:`psi_d`, rad/s (0 where the desired speed is zero)."""
        v2 = self.x_dot * self.x_dot + self.y_dot * self.y_dot
        if v2 == 0.0:
            return 0.0
        return (self.x_dot * self.y_ddot - self.y_dot * self.x_ddot) / v2

    @property
    def speed(self) -> float:
        """Desired speed |eta_d'|, m/s."""
        return math.hypot(self.x_dot, self.y_dot)


def desired_heading(ref: Reference) -> float:
    """:attr:`Reference.psi_d` as a function (compiled code reads no properties), rad."""
    return math.atan2(ref.y_dot, ref.x_dot)


class Trajectory(ABC):
    """A desired trajectory: :meth:`sample` gives eta_d and its derivatives at time t (s).

    ``duration`` is the paper's total simulation time for the trajectory (s), or None.
    """

    duration: float | None = None

    @abstractmethod
    def sample(self, t: float) -> Reference:
        """The desired :class:`Reference` at time ``t`` (s)."""

    def __call__(self, t: float) -> Reference:
        return self.sample(t)


@dataclass(frozen=True)
class Sinusoid(Trajectory):
    """x_d = vx t, y_d = amplitude cos(omega t + phase) (m). Trajectory 1 by default.

    ``vx`` in m/s, ``amplitude`` in m, ``omega`` in rad/s, ``phase`` in rad.
    """

    vx: float = 0.5
    amplitude: float = 20.0
    omega: float = 0.02
    phase: float = 0.0
    duration: float | None = 200.0 * math.pi  # s, Table 1 / Section 6

    def sample(self, t: float) -> Reference:
        a, w = self.amplitude, self.omega
        th = w * t + self.phase
        c, s = math.cos(th), math.sin(th)
        return Reference(
            self.vx * t,
            a * c,
            self.vx,
            -a * w * s,
            0.0,
            -a * w * w * c,
            0.0,
            a * w * w * w * s,
        )


@dataclass(frozen=True)
class LineThenCircle(Trajectory):
    """Straight line, then a circle. Trajectory 2 (Section 6) by default.

    For t < t_switch: x_d = line_speed t, y_d = line_y. For t >= t_switch:
    x_d = cx + radius cos(omega t + phase), y_d = cy + radius sin(omega t + phase), with
    phase = 1.5 pi - 2 rad (the paper prints ``1.5 pi / - 2``, a misprint, see
    ``docs/controllers.md``). With the defaults the joint at t = 100 s is continuous in
    position and velocity (C1) but the acceleration jumps from 0 to the centripetal
    radius omega^2 = 0.008 m/s^2 (the jerk has a Dirac there, which the derivatives omit).
    Units: m, m/s, s, rad/s, rad.
    """

    line_speed: float = 0.4
    line_y: float = 20.0
    t_switch: float = 100.0
    cx: float = 40.0
    cy: float = 40.0
    radius: float = 20.0
    omega: float = 0.02
    phase: float = 1.5 * math.pi - 2.0
    duration: float | None = 100.0 * math.pi + 100.0  # s, Table 2 / Section 6

    def sample(self, t: float) -> Reference:
        if t < self.t_switch:
            return Reference(
                self.line_speed * t, self.line_y, self.line_speed, 0.0, 0.0, 0.0, 0.0, 0.0
            )
        rad, w = self.radius, self.omega
        th = w * t + self.phase
        c, s = math.cos(th), math.sin(th)
        rw, rw2, rw3 = rad * w, rad * w * w, rad * w * w * w
        return Reference(
            self.cx + rad * c,
            self.cy + rad * s,
            -rw * s,
            rw * c,
            -rw2 * c,
            -rw2 * s,
            rw3 * s,
            -rw3 * c,
        )


class FunctionTrajectory(Trajectory):
    """Wrap a function ``t -> Reference`` (or ``t -> 8 floats``) as a :class:`Trajectory`."""

    def __init__(
        self,
        fn: Callable[[float], Reference | tuple[float, ...]],
        duration: float | None = None,
    ) -> None:
        self.fn = fn
        self.duration = duration

    def sample(self, t: float) -> Reference:
        out = self.fn(t)
        if isinstance(out, Reference):
            return out
        return Reference(*(float(v) for v in out))

    def __repr__(self) -> str:
        name = getattr(self.fn, "__name__", repr(self.fn))
        return f"FunctionTrajectory({name}, duration={self.duration!r})"


TRAJECTORIES: dict[str, Trajectory] = {
    "trajectory1": Sinusoid(),
    "trajectory2": LineThenCircle(),
}
"""Named trajectories of the paper (Section 6); extend with :func:`register_trajectory`."""


def register_trajectory(
    name: str,
    trajectory: Trajectory | Callable[[float], Reference | tuple[float, ...]],
    *,
    replace: bool = False,
    duration: float | None = None,
) -> Trajectory:
    """Add ``trajectory`` to :data:`TRAJECTORIES` under ``name`` and return it.

    A plain callable is wrapped in :class:`FunctionTrajectory` (with ``duration``, s).
    Raises ValueError if the name is taken and ``replace`` is False.
    """
    if name in TRAJECTORIES and not replace:
        raise ValueError(f"trajectory {name!r} is already registered (pass replace=True)")
    if not isinstance(trajectory, Trajectory):
        if not callable(trajectory):
            raise TypeError(f"trajectory {name!r} must be a Trajectory or a callable")
        trajectory = FunctionTrajectory(trajectory, duration=duration)
    TRAJECTORIES[name] = trajectory
    return trajectory


def get_trajectory(name: str) -> Trajectory:
    """The registered trajectory ``name``; ValueError listing the known names otherwise."""
    try:
        return TRAJECTORIES[name]
    except KeyError:
        known = ", ".join(sorted(TRAJECTORIES))
        raise ValueError(f"unknown trajectory {name!r}; known: {known}") from None
