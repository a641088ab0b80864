"""The registered manoeuvres (:class:`Manoeuvre`: parameters, steering law, metrics) and
their parameters resolved from ``--set`` overrides."""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from auv_mj.manoeuvres.params import ManoeuvreError, ManoeuvreParams
from auv_mj.manoeuvres.steering import Steering
from auv_mj.manoeuvres.vehicle import Vehicle
from auv_mj.textio import split_assignment, suggest


@dataclass(frozen=True)
class Manoeuvre:
    """A registered manoeuvre: its parameters, its steering law and its metrics."""

    name: str
    description: str
    params: type[ManoeuvreParams]
    steering: Callable[[Any, Vehicle], Steering]
    metrics: Callable[[Mapping[str, np.ndarray], Any], dict]


_REGISTRY: dict[str, Manoeuvre] = {}


def register(m: Manoeuvre) -> Manoeuvre:
    """Add a manoeuvre (its ``params.manoeuvre`` must be its name)."""
    if m.params.manoeuvre != m.name:
        raise ValueError(f"{m.params.__name__}.manoeuvre must be {m.name!r}")
    _REGISTRY[m.name] = m
    return m


def unregister(name: str) -> None:
    """Remove ``name`` from the registry (a no-op if it is not there)."""
    _REGISTRY.pop(name, None)


def names() -> tuple[str, ...]:
    return tuple(_REGISTRY)


def get(name: str) -> Manoeuvre:
    try:
        return _REGISTRY[name]
    except KeyError:
        raise ManoeuvreError(
            f"unknown manoeuvre {name!r}{suggest(name, _REGISTRY)}; the manoeuvres: "
            + ", ".join(_REGISTRY)
        ) from None


def keys(name: str) -> list[tuple[str, Any, str, str]]:
    """(key, default, unit, help) of every parameter of a manoeuvre."""
    return [
        (f.name, f.default, f.metadata.get("unit", ""), f.metadata.get("help", ""))
        for f in dataclasses.fields(get(name).params)
    ]


def parse_assignment(text: str) -> tuple[str, Any]:
    """``"rudder_deg=25"`` -> ``("rudder_deg", 25)``: the value read as TOML (numbers,
    true/false, "strings"), a bare word as a string (as ``auv-mj run --set``)."""
    try:
        parsed = split_assignment(text)
    except ValueError as exc:  # too deep, too long, too many digits
        raise ManoeuvreError(str(exc)) from None
    if parsed is None:
        raise ManoeuvreError(f"--set takes KEY=VALUE (e.g. rudder_deg=25), got {text!r:.80}")
    return parsed


def resolve(
    name: str, overrides: Mapping[str, Any] | Iterable[str | tuple[str, Any]] = ()
) -> ManoeuvreParams:
    """The parameters of manoeuvre ``name``: its defaults with ``overrides`` (a mapping, or
    ``"key=value"`` strings / (key, value) pairs), validated (:class:`ManoeuvreError`)."""
    m = get(name)
    items = overrides.items() if isinstance(overrides, Mapping) else overrides
    values: dict[str, Any] = {}
    allowed = [f.name for f in dataclasses.fields(m.params)]
    for item in items:
        key, value = parse_assignment(item) if isinstance(item, str) else item
        if key not in allowed:
            raise ManoeuvreError(
                f"{name}: unknown key {key!r}{suggest(key, allowed)}; its keys: "
                + ", ".join(allowed)
            )
        values[key] = value
    return m.params(**values)
