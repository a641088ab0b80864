"""A sweep spec: the TOML file read, validated and turned into groups of axes.

:func:`load_spec` reads a file or a shipped spec (``auv_mj/sweeps/*.toml``),
:func:`parse_spec` validates a table already read; both raise :class:`SpecError` naming the
field. The ``figures`` table picks the metrics (:data:`KNOWN_METRICS`) and the kind of map,
the ``outcome`` table the convergence rule (:class:`Outcome`).
"""

from __future__ import annotations

import dataclasses
import math
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from auv_mj import errors, inputs
from auv_mj.scenario import builtin_names
from auv_mj.textio import NAME, suggest

KNOWN_METRICS = (
    "steps", "sim_time", "wall_time", "realtime_factor", "window_0", "window_1",
    "eta_e1_mean", "eta_e1_max", "eta_e2_mean", "eta_e2_max", "abs_psi_e_mean",
    "abs_psi_e_max", "eta_e2_settling_time", "eta_e1_settling_time", "tau_u_max", "tau_r_max",
    "max_abs_tau_u", "max_abs_tau_r", "time_above_limit_u", "time_above_limit_r",
    "total_variation_per_s_u", "total_variation_per_s_r", "do_rms_error_x", "do_rms_error_y",
    "do_rms_error_x_last", "do_rms_error_y_last", "max_abs_tau_cu", "max_abs_tau_cr",
)  # fmt: skip
"""Numeric columns of a row: metrics.json flattened (``eta_e1.mean`` -> ``eta_e1_mean``, a
list's items get ``_0``, ``_1``) plus the sweep's own extras ``max_abs_tau_cu/_cr`` (CT)."""

DEFAULT_METRICS = (
    "eta_e2_settling_time",
    "eta_e1_mean",
    "eta_e2_mean",
    "total_variation_per_s_u",
    "total_variation_per_s_r",
)
OUTCOMES = ("converged", "saturated", "not_converged", "diverged", "error")
AXIS_KINDS = ("values", "grid", "random", "seeds")

MAX_AXIS_VALUES = 10_000
"""Most values one axis may take (a grid's num, random samples, seeds, a values list),
checked before any is made."""

MAX_RUNS = 100_000
"""Most runs one spec may plan (the product of its axes' lengths over its groups), checked
from the spec before the plan is built (100,000 runs of Case 1 take over a day on 2 cores)."""


class SpecError(ValueError):
    """A sweep spec field is missing, unknown, of the wrong type or out of range."""


InputError = errors.InputError  # bad input: one line, exit 2 (auv_mj.errors)


@dataclass(frozen=True)
class Axis:
    """One axis: a scenario key (``[i]`` selects one item of a list) and its values.

    ``kind`` is how the values were given (values, grid, random, seeds); ``scale`` (linear or
    log) is for the figures; ``relative`` values are offsets added to the base value.
    """

    key: str
    values: tuple
    kind: str = "values"
    scale: str = "linear"
    relative: bool = False
    label: str = ""
    origin: str = ""  # where the spec defines it, e.g. "groups[1].axes[0]", for errors

    @property
    def spread(self) -> bool:
        """Seeds are repetitions: figures and summaries aggregate over them."""
        return self.kind == "seeds"


@dataclass(frozen=True)
class Group:
    name: str
    base: str  # a built-in scenario name or a TOML path
    fixed: tuple[tuple[str, Any], ...]
    axes: tuple[Axis, ...]
    origin: str = ""  # "groups[i]", or "" for a spec without groups


@dataclass(frozen=True)
class Outcome:
    """How a row is classified (the ``outcome`` column); docs/sweeps.md defines each class.

    ``hold`` (s): a run has converged when its tracking error (eta_e2 for CT, eta_e1 for SMC)
    stays below 0.1 m from at least ``hold`` s before the end. ``windup``: a converged run is
    ``saturated`` when it spent time above the actuator limits, or (CT) its unsaturated command
    tau_c wound up beyond ``windup`` times the limit.
    """

    hold: float = 50.0
    windup: float = 10.0


@dataclass(frozen=True)
class Spec:
    name: str
    description: str
    groups: tuple[Group, ...]
    metrics: tuple[str, ...] = DEFAULT_METRICS
    map: str = "metrics"  # 2-D figures: "metrics" (heatmaps) or "outcome" (class maps)
    outcome: Outcome = field(default_factory=Outcome)
    path: Path | None = None
    text: str = ""


def _check_keys(table: Mapping, allowed: Sequence[str], where: str) -> None:
    for key in table:
        if key not in allowed:
            at = f"{where}.{key}" if where else key
            raise SpecError(
                f"unknown spec key '{at}'{suggest(key, allowed)}; "
                f"allowed here: {', '.join(allowed)}"
            )


def _number(value: Any, where: str, *, positive: bool = False) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise SpecError(f"'{where}' must be a finite number, got {value!r}")
    if positive and not value > 0:
        raise SpecError(f"'{where}' must be > 0, got {value!r}")
    return float(value)


def _count(value: Any, where: str) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or value < 1:
        raise SpecError(f"'{where}' must be an integer >= 1, got {value!r}")
    if value > MAX_AXIS_VALUES:
        raise SpecError(f"'{where}' must be at most {MAX_AXIS_VALUES}, got {value}")
    return value


def _string(value: Any, where: str) -> str:
    if not isinstance(value, str) or not value:
        raise SpecError(f"'{where}' must be a non-empty string, got {value!r}")
    return value


def _round(v: float) -> float:
    """Grid values to 12 significant digits: 0.30000000000000004 -> 0.3."""
    return float(f"{float(v):.12g}")


_AXIS_FIELDS = {
    "values": ("values",),
    "grid": ("start", "stop", "num"),
    "random": ("samples", "low", "high", "distribution", "seed"),
    "seeds": ("seeds", "first"),
}
_AXIS_COMMON = ("key", "relative", "label", "scale")


def _parse_axis(t: Any, where: str) -> Axis:
    """The :class:`Axis` of the spec table ``t`` at ``where``: its kind, the keys every kind
    shares, then its values (:data:`_AXIS_VALUES`), none repeated."""
    if not isinstance(t, Mapping):
        raise SpecError(f"'{where}' must be a table (key = ..., values = [...] or a grid)")
    allowed = _AXIS_COMMON + tuple(k for ks in _AXIS_FIELDS.values() for k in ks)
    _check_keys(t, allowed, where)
    kind = _axis_kind(t, where)
    key, relative, label, scale = _axis_common(t, where, kind)
    values, scale = _AXIS_VALUES[kind](t, where, scale)
    if len(set(map(repr, values))) != len(values):
        raise SpecError(f"'{where}' has repeated values: {list(values)}")
    return Axis(key, values, kind, scale, relative, label, where)


def _axis_kind(t: Mapping, where: str) -> str:
    """The kind of the axis table ``t`` (one of :data:`AXIS_KINDS`, told by its marker key),
    refusing the keys of the other kinds."""
    marker = {"values": "values", "grid": "start", "random": "samples", "seeds": "seeds"}
    kinds = [kind for kind, k in marker.items() if k in t]
    if len(kinds) != 1:
        raise SpecError(
            f"'{where}' needs exactly one of 'values', 'start' (grid), 'samples' (random) or "
            f"'seeds', got {sorted(marker[k] for k in kinds) or 'none'}"
        )
    kind = kinds[0]
    for other, keys in _AXIS_FIELDS.items():
        if other != kind:
            for k in keys:
                if k in t and k not in _AXIS_FIELDS[kind]:
                    raise SpecError(f"'{where}.{k}' does not belong to a {kind} axis")
    return kind


def _axis_common(t: Mapping, where: str, kind: str) -> tuple[str, bool, str, str]:
    """(key, relative, label, scale) of an axis table: what every kind shares."""
    if "key" in t:
        key = _string(t["key"], f"{where}.key")
    elif kind == "seeds":
        key = "disturbance.seed"
    else:
        raise SpecError(f"'{where}.key' is missing (the scenario key to vary, e.g. controller.l)")
    relative = t.get("relative", False)
    if not isinstance(relative, bool):
        raise SpecError(f"'{where}.relative' must be true or false, got {relative!r}")
    label = t.get("label", key)
    if not isinstance(label, str):
        raise SpecError(f"'{where}.label' must be a string, got {label!r}")
    scale = t.get("scale", "linear")
    if scale not in ("linear", "log"):
        raise SpecError(f"'{where}.scale' must be 'linear' or 'log', got {scale!r}")
    return key, relative, label, scale


def _listed_values(t: Mapping, where: str, scale: str) -> tuple[tuple, str]:
    """(values, scale) of a ``values`` axis: the list as given."""
    values = t["values"]
    if not isinstance(values, list) or not values:
        raise SpecError(f"'{where}.values' must be a non-empty list, got {values!r}")
    if len(values) > MAX_AXIS_VALUES:
        raise SpecError(f"'{where}.values': {len(values)} values, at most {MAX_AXIS_VALUES}")
    return tuple(values), scale


def _require(t: Mapping, keys: Sequence[str], where: str, needs: str) -> None:
    """SpecError naming the first of ``keys`` missing from ``t`` and what ``needs`` it."""
    for k in keys:
        if k not in t:
            raise SpecError(f"'{where}.{k}' is missing ({needs})")


def _grid_values(t: Mapping, where: str, scale: str) -> tuple[tuple, str]:
    """(values, scale) of a grid axis: ``num`` points from ``start`` to ``stop``, evenly
    spaced on the axis' scale."""
    _require(t, ("stop", "num"), where, "a grid needs start, stop and num")
    start = _number(t["start"], f"{where}.start")
    stop = _number(t["stop"], f"{where}.stop")
    num = _count(t["num"], f"{where}.num")
    if scale == "linear":
        grid = np.linspace(start, stop, num)
    else:
        if not (start > 0 and stop > 0):
            raise SpecError(f"'{where}': a log grid needs start and stop > 0")
        grid = np.geomspace(start, stop, num)
    return tuple(_round(v) for v in grid), scale


def _random_values(t: Mapping, where: str, scale: str) -> tuple[tuple, str]:
    """(values, scale) of a random axis: ``samples`` draws between ``low`` and ``high`` from
    ``seed``, uniform or log-uniform (which makes the scale ``log``)."""
    _require(t, ("low", "high"), where, "random samples need low and high")
    n = _count(t["samples"], f"{where}.samples")
    low = _number(t["low"], f"{where}.low")
    high = _number(t["high"], f"{where}.high")
    if not high > low:
        raise SpecError(f"'{where}': 'high' ({high}) must be > 'low' ({low})")
    seed = t.get("seed", 0)
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise SpecError(f"'{where}.seed' must be an integer >= 0, got {seed!r}")
    rng = np.random.default_rng(seed)
    dist = t.get("distribution", "uniform")
    if dist == "uniform":
        draws = rng.uniform(low, high, n)
    elif dist == "log-uniform":
        if not low > 0:
            raise SpecError(f"'{where}': log-uniform samples need low > 0")
        draws = np.exp(rng.uniform(math.log(low), math.log(high), n))
        scale = "log"
    else:
        raise SpecError(f"'{where}.distribution' must be 'uniform' or 'log-uniform', got {dist!r}")
    return tuple(float(v) for v in draws), scale


def _seed_values(t: Mapping, where: str, scale: str) -> tuple[tuple, str]:
    """(values, scale) of a seeds axis: ``seeds`` consecutive integers from ``first``."""
    n = _count(t["seeds"], f"{where}.seeds")
    first = t.get("first", 1)
    if isinstance(first, bool) or not isinstance(first, int):
        raise SpecError(f"'{where}.first' must be an integer, got {first!r}")
    return tuple(range(first, first + n)), scale


_AXIS_VALUES = {
    "values": _listed_values,
    "grid": _grid_values,
    "random": _random_values,
    "seeds": _seed_values,
}
"""An axis kind's values from its table: (table, where, scale) -> (values, scale)."""


def _flatten_set(t: Any, where: str, prefix: str = "") -> list[tuple[str, Any]]:
    """``[set]`` as (dotted key, value) pairs; nested tables (``controller.mu = 1`` written
    unquoted in TOML) are flattened, since no scenario value is itself a table."""
    if not isinstance(t, Mapping):
        raise SpecError(f"'{where}' must be a table of KEY = VALUE overrides, got {t!r}")
    out = []
    for key, value in t.items():
        if isinstance(value, Mapping):
            out += _flatten_set(value, where, f"{prefix}{key}.")
        else:
            out.append((f"{prefix}{key}", value))
    return out


def _resolve_base(base: Any, where: str, folder: Path | None) -> str:
    base = _string(base, where)
    if folder is not None and (folder / base).is_file():
        return str(folder / base)
    if Path(base).is_file() or base in builtin_names():
        return base
    raise SpecError(
        f"'{where}': scenario '{base}' is neither a built-in ({', '.join(builtin_names())}) "
        "nor an existing TOML file (paths are relative to the spec's folder)"
    )


_TOP_KEYS = ("name", "description", "base", "set", "axes", "groups", "figures", "outcome")
_GROUP_KEYS = ("name", "description", "base", "set", "axes")


def _axes(value: Any, where: str) -> list[Axis]:
    if not isinstance(value, list):
        raise SpecError(f"'{where}' must be an array of tables ([[{where}]])")
    axes = [_parse_axis(a, f"{where}[{i}]") for i, a in enumerate(value)]
    keys = [a.key for a in axes]
    for k in keys:
        if keys.count(k) > 1:
            raise SpecError(f"'{where}': key '{k}' appears on more than one axis")
    return axes


def parse_spec(table: Mapping, *, name: str = "sweep", folder: Path | None = None) -> Spec:
    """Validate a spec table (already read from TOML); raises :class:`SpecError`."""
    _check_keys(table, _TOP_KEYS, "")
    name = _string(table.get("name", name), "name")
    if not NAME.fullmatch(name) or len(name) > 100:
        raise SpecError(
            "'name' names the output folder (runs/sweeps/<name>): 1 to 100 letters, digits, "
            f"'_', '-', '+' or '.', not starting with '.', '-' or '+'; got {name!r}"
        )
    description = table.get("description", "")
    if not isinstance(description, str):
        raise SpecError(f"'description' must be a string, got {description!r}")
    fixed = _flatten_set(table.get("set", {}), "set")
    shared = _axes(table.get("axes", []), "axes")
    base = table.get("base")
    groups: list[Group] = []
    raw_groups = table.get("groups")
    if raw_groups is None:
        if base is None:
            raise SpecError("'base' is missing (a built-in scenario name or a TOML path)")
        groups.append(Group(name, _resolve_base(base, "base", folder), tuple(fixed), tuple(shared)))
    else:
        if not isinstance(raw_groups, list) or not raw_groups:
            raise SpecError("'groups' must be a non-empty array of tables ([[groups]])")
        for i, g in enumerate(raw_groups):
            where = f"groups[{i}]"
            if not isinstance(g, Mapping):
                raise SpecError(f"'{where}' must be a table")
            _check_keys(g, _GROUP_KEYS, where)
            gname = _string(g.get("name", f"group{i}"), f"{where}.name")
            if not re.fullmatch(r"[\w.-]+", gname):
                raise SpecError(f"'{where}.name' may hold letters, digits, '_', '.', '-' only")
            if gname in [x.name for x in groups]:
                raise SpecError(f"'{where}.name': group '{gname}' is defined twice")
            gbase = g.get("base", base)
            if gbase is None:
                raise SpecError(f"'{where}.base' is missing and the spec has no top-level base")
            where_base = f"{where}.base" if "base" in g else "base"
            gaxes = _axes(g.get("axes", []), f"{where}.axes")
            keys = {a.key for a in gaxes}
            for a in shared:
                if a.key in keys:
                    raise SpecError(f"'{where}.axes': key '{a.key}' is also a top-level axis")
            groups.append(
                Group(
                    gname,
                    _resolve_base(gbase, where_base, folder),
                    tuple(fixed + _flatten_set(g.get("set", {}), f"{where}.set")),
                    tuple(gaxes + shared),
                    where,
                )
            )
    planned = sum(math.prod(len(a.values) for a in g.axes) for g in groups)
    if planned > MAX_RUNS:
        raise SpecError(f"the spec plans {planned} runs; at most {MAX_RUNS} are allowed")
    figures = table.get("figures", {})
    if not isinstance(figures, Mapping):
        raise SpecError("'figures' must be a table")
    _check_keys(figures, ("metrics", "map"), "figures")
    metrics = figures.get("metrics", list(DEFAULT_METRICS))
    if not isinstance(metrics, list) or not metrics:
        raise SpecError(f"'figures.metrics' must be a non-empty list of names, got {metrics!r}")
    for m in metrics:
        if m not in KNOWN_METRICS:
            raise SpecError(
                f"'figures.metrics': unknown metric {m!r}{suggest(str(m), KNOWN_METRICS)}; "
                f"known: {', '.join(KNOWN_METRICS)}"
            )
    fmap = figures.get("map", "metrics")
    if fmap not in ("metrics", "outcome"):
        raise SpecError(f"'figures.map' must be 'metrics' or 'outcome', got {fmap!r}")
    o = table.get("outcome", {})
    if not isinstance(o, Mapping):
        raise SpecError("'outcome' must be a table")
    _check_keys(o, ("hold", "windup"), "outcome")
    outcome = Outcome(
        hold=_number(o.get("hold", Outcome.hold), "outcome.hold"),
        windup=_number(o.get("windup", Outcome.windup), "outcome.windup", positive=True),
    )
    return Spec(name, description, tuple(groups), tuple(metrics), fmap, outcome, folder)


def builtin_sweeps() -> list[str]:
    return sorted(
        p.name.removesuffix(".toml")
        for p in resources.files("auv_mj.sweeps").iterdir()
        if p.name.endswith(".toml")
    )


def load_spec(source: str | Path) -> Spec:
    """Read and validate a spec: a TOML path, or the name of a shipped sweep."""
    path = Path(source)
    if path.exists() and not path.is_file():
        try:
            inputs.check_file(path)
        except inputs.InputFileError as exc:
            raise SpecError(str(exc)) from None
    if not path.is_file():
        if str(source) in builtin_sweeps():
            path = Path(str(resources.files("auv_mj.sweeps").joinpath(f"{source}.toml")))
        else:
            raise SpecError(f"neither a file nor a shipped sweep ({', '.join(builtin_sweeps())})")
    try:
        text = inputs.read_text(path)
        table = inputs.parse_toml(text, str(path))
    except inputs.InputFileError as exc:
        raise SpecError(str(exc)) from None
    spec = parse_spec(table, name=path.stem, folder=path.parent)
    return dataclasses.replace(spec, path=path, text=text)
