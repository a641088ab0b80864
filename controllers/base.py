"""The controller interface: what a controller declares once, and what the loop calls.

A controller is a class deriving from :class:`Controller` (register it with
``@auv_mj.register_controller``, or name it in a scenario by import path,
``controller.kind = "my_module:MyController"``). It declares, in one place:

- ``kind``: its name in scenarios, metrics and labels;
- ``Params``: a frozen dataclass of its parameters. Fields made with :func:`param` (default,
  unit, allowed range, meaning) are the scenario's ``[controller]`` keys: their validation,
  error messages and the docs table come from that declaration. Fields made with
  :func:`context` are filled from the scenario (actuator limits, the nominal vehicle);
  fields with neither are internal constants, left at their defaults;
- ``defaults``: a ``Params`` instance whose declared values are the scenario defaults
  (default: ``Params()``);
- its own state (:meth:`Controller.initial_state`) and :meth:`Controller.step`;
- ``signals`` (:class:`auv_mj.signals.Signal`): what :meth:`Controller.log` returns for each
  logged row, with units and where they are plotted, and ``panels`` for plots of its own.

Pure: nothing here (nor in any controller) imports MuJoCo, a viewer or the plant, so the
same controller can fly another simulator or a vehicle.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any, ClassVar, NamedTuple

from auv_mj.params import VehicleParams
from auv_mj.signals import Panel, Schema, Signal
from auv_mj.trajectories import Reference

Command = tuple[float, float]  # (tau_u N, tau_r N m)

CONTEXT_SOURCES = ("tau_u_max", "tau_r_max", "vehicle")
"""What :func:`context` fields may be filled with: the scenario's actuator limits
``actuators.tau_u_max`` (N), ``actuators.tau_r_max`` (N m), and the controller's nominal
vehicle model (a :class:`auv_mj.params.VehicleParams`)."""


class ParamError(ValueError):
    """A controller parameter is of the wrong type or out of its declared range.
    :attr:`field` names it; the message says what is allowed."""

    def __init__(self, field: str, message: str, owner: str = ""):
        super().__init__(f"{owner}.{field} {message}" if owner else f"{field} {message}")
        self.field = field
        self.message = message


@dataclass(frozen=True)
class Range:
    """Allowed values of a parameter: bounds (None: unbounded), open or closed."""

    low: float | None = None
    high: float | None = None
    low_open: bool = True
    high_open: bool = False

    def check(self, value: float) -> str | None:
        """None if ``value`` is allowed, else what is allowed."""
        if self.low is not None and (value <= self.low if self.low_open else value < self.low):
            return self.text()
        if self.high is not None and (value >= self.high if self.high_open else value > self.high):
            return self.text()
        return None

    def text(self) -> str:
        parts = []
        if self.low is not None:
            parts.append(f"{'>' if self.low_open else '>='} {self.low:g}")
        if self.high is not None:
            parts.append(f"{'<' if self.high_open else '<='} {self.high:g}")
        return " and ".join(parts) or "any finite number"


POSITIVE = Range(0.0)
NONNEGATIVE = Range(0.0, low_open=False)


def param(
    default: Any = dataclasses.MISSING,
    *,
    unit: str,
    doc: str,
    range: Range = POSITIVE,
) -> Any:
    """A declared, scenario-settable parameter: a finite number in ``range`` (default > 0),
    in ``unit``, meaning ``doc`` (cite the equation)."""
    return dataclasses.field(default=default, metadata={"unit": unit, "doc": doc, "range": range})


def context(source: str, default: Any = dataclasses.MISSING) -> Any:
    """A parameter filled from the scenario: one of :data:`CONTEXT_SOURCES`."""
    if source not in CONTEXT_SOURCES:
        raise ValueError(f"context source must be one of {CONTEXT_SOURCES}, got {source!r}")
    return dataclasses.field(default=default, metadata={"context": source})


def declared(params_type: type) -> tuple[dataclasses.Field, ...]:
    """The :func:`param` fields of a parameter dataclass, in declaration order."""
    return tuple(f for f in dataclasses.fields(params_type) if "range" in f.metadata)


def check_params(params: Any, owner: str = "") -> None:
    """Raise :class:`ParamError` unless every declared parameter of ``params`` is a finite
    number in its range and every context field holds what its source provides. Call it
    from ``__post_init__``; ``owner`` (the controller's kind) prefixes the message."""
    for f in dataclasses.fields(params):
        value = getattr(params, f.name)
        source = f.metadata.get("context")
        if source == "vehicle":
            if not isinstance(value, VehicleParams):
                raise ParamError(f.name, f"must be a VehicleParams, got {value!r}", owner)
            continue
        if "range" not in f.metadata and source is None:
            continue
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise ParamError(f.name, f"must be a number, got {value!r}", owner)
        if not math.isfinite(value):
            raise ParamError(f.name, f"must be finite, got {value!r}", owner)
        allowed = f.metadata.get("range", POSITIVE).check(value)
        if allowed is not None:
            raise ParamError(f.name, f"must be {allowed}, got {value!r}", owner)


class ControlContext(NamedTuple):
    """What a scenario hands a controller besides its declared parameters."""

    tau_u_max: float  # N, actuators.tau_u_max
    tau_r_max: float  # N m, actuators.tau_r_max
    vehicle: VehicleParams  # the nominal model the controller assumes


class LogContext(NamedTuple):
    """What the loop knows at a logged step, for :meth:`Controller.log`: time (s), the
    measured state ``(x, y, psi, u, v, r)``, the desired trajectory's sample, the true
    body-frame disturbance ``(tau_d1 N, tau_d2 N, tau_d3 N m)`` and the plant's coefficients
    (which may differ from the controller's nominal model)."""

    t: float
    meas: Sequence[float]
    ref: Reference
    tau_d: tuple[float, float, float]
    vehicle: VehicleParams


class Controller:
    """Base class of a registered controller. Subclass it, set the class attributes and
    implement :meth:`step` (and :meth:`initial_state`, :meth:`log` when there is state or
    there are signals). The loop makes one instance per run."""

    kind: ClassVar[str]
    Params: ClassVar[type]
    defaults: ClassVar[Any] = None
    description: ClassVar[str] = ""
    signals: ClassVar[tuple[Signal, ...]] = ()
    panels: ClassVar[tuple[Panel, ...]] = ()
    settling_metric: ClassVar[str] = "eta_e1_settling_time"
    """The metric that says when the tracked point reached the path (``eta_e2_...`` for a
    controller that tracks the reference point of eq. (6))."""
    estimates: ClassVar[Mapping[str, Mapping[str, tuple[str, str]]]] = {}
    """Estimation metrics: ``{metric: {axis: (estimate signal, true signal)}}``; each becomes
    RMS errors ``{axis: whole run, axis_last: last 100 s}`` in metrics.json."""

    continuous: ClassVar[bool] = False
    """True when the controller also has a continuous-time form (the limit of :meth:`step`
    as dt -> 0), for the SciPy reference loop :func:`auv_mj.reference.closed_loop`: a
    command that depends on the own state only, :meth:`output`, and the own state's rate,
    :meth:`derivative`, with the state a flat tuple of floats (:meth:`state_from`)."""

    def output(self, state: Any, params: Any) -> Command:
        """Continuous form: the command of own state ``state``."""
        raise NotImplementedError(f"{self.kind} has no continuous-time form")

    def derivative(self, meas: Sequence[float], ref: Reference, state: Any, params: Any) -> Any:
        """Continuous form: the own state's time derivative."""
        raise NotImplementedError(f"{self.kind} has no continuous-time form")

    def state_from(self, values: Sequence[float]) -> Any:
        """The own state from its flat values (the reference loop's ODE state)."""
        return tuple(values)

    def initial_state(self, params: Any) -> Any:
        """The controller's own state at t = 0 (default: none)."""
        del params
        return ()

    def step(
        self, meas: Sequence[float], ref: Reference, state: Any, params: Any, dt: float
    ) -> tuple[Command, Any, Any]:
        """One control period of ``dt`` s with the measurement ``(x, y, psi, u, v, r)`` held:
        returns ``(command, new_state, info)``; ``command = (tau_u N, tau_r N m)`` is applied
        over [t, t + dt); ``info`` is handed to :meth:`log` at logged steps."""
        raise NotImplementedError

    def log(self, info: Any, params: Any, ctx: LogContext) -> Sequence[float]:
        """The values of :attr:`signals`, in order, at a logged step (a tuple, for the
        compiled loop)."""
        return ()

    def reference_offset(self, params: Any) -> float:
        """Distance l (m) ahead of the vehicle of the point it steers onto the path, eq. (6);
        0 for a controller that tracks the vehicle's own position."""
        del params
        return 0.0

    @classmethod
    def schema(cls) -> Schema:
        """The signals a run with this controller logs: the loop's, then :attr:`signals`."""
        return Schema.of(cls.signals, cls.panels)

    @classmethod
    def default_params(cls) -> Any:
        return cls.defaults if cls.defaults is not None else cls.Params()

    @classmethod
    def keys(cls) -> dict[str, Any]:
        """The scenario keys of ``[controller]`` with their defaults, in declaration order."""
        defaults = cls.defaults
        out = {}
        for f in declared(cls.Params):
            if defaults is not None:
                out[f.name] = getattr(defaults, f.name)
            elif f.default is not dataclasses.MISSING:
                out[f.name] = f.default
            else:
                raise TypeError(f"{cls.kind}: parameter {f.name} has no default")
        return out

    @classmethod
    def make_params(cls, values: Mapping[str, Any], ctx: ControlContext) -> Any:
        """``Params`` from the scenario's declared values and the context fields."""
        kwargs = dict(values)
        for f in dataclasses.fields(cls.Params):
            source = f.metadata.get("context")
            if source is not None:
                kwargs[f.name] = getattr(ctx, source)
        params = cls.Params(**kwargs)
        check_params(params, cls.kind)  # the declared ranges hold, whatever __post_init__ does
        return params
