"""Ocean currents: the water's earth-frame velocity V_c(t, x, y), as scenario data.

Not in the seed paper (it models its environment as the forces of eq. (40)); this is the
kinematic current every marine simulator uses (Fossen, *Handbook of Marine Craft
Hydrodynamics and Motion Control*, 2nd ed., 2021): the hydrodynamic terms act on the velocity
relative to the water, nu_r = nu - nu_c. ``docs/plant.md`` derives the model and
``docs/currents.md`` documents the kinds and the study.

A current is a :class:`CurrentField`: :meth:`CurrentField.sample` returns, at time t and
earth position (x, y), the water velocity and its first derivatives,

    (V_x, V_y, dV_x/dt, dV_y/dt, dV_x/dx, dV_x/dy, dV_y/dx, dV_y/dy)

(m/s, m/s^2, 1/s), from which :func:`body_current` (planar) and :func:`body_current6` (any
attitude) form the body-frame current nu_c and its rate nu_c_dot along the vehicle's motion.

One source for both engines: a field's numbers are a frozen dataclass, :attr:`CurrentField.data`
(floats, ints, bools, tuples and float64 numpy arrays: the Gauss-Markov path drawn up front,
a grid's axes and tables), and its value is a module-level function of them,
:attr:`CurrentField.sample_data` ``(data, held, t, x, y) -> Sample``, where ``held`` is the
start time of the physics step being integrated (:meth:`CurrentField.hold`; NaN outside a
step). :meth:`CurrentField.sample` calls that function; the compiled engine compiles the same
function and reads ``data`` through its view (:mod:`auv_mj.native.fields`).

The kinds are registered (:func:`register_current`, :data:`KINDS`): ``none``, ``constant``,
``gauss_markov``, ``shear`` and ``grid``. Each declares its scenario keys with their defaults
(the ``[current]`` table of a scenario), checks them (:class:`CurrentError`: one line naming
the field and the allowed values) and builds the field of one run. Plain floats: a field is
sampled at every integrator stage of the plant.

Earth frame: the paper's x, y plane, angles from +x toward +y (as psi); a direction is where
the water flows *to*.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from auv_mj.hydro import planar_force

Sample = tuple[float, float, float, float, float, float, float, float]
"""(V_x, V_y, dV_x/dt, dV_y/dt, dV_x/dx, dV_x/dy, dV_y/dx, dV_y/dy) at one (t, x, y)."""

MAX_GRID_BYTES = 64 * 1024 * 1024
"""Largest current-grid CSV read (64 MiB, about a million samples)."""

MAX_GRID_POINTS = 1_000_000
"""Most samples of a current grid."""

MAX_SPEED = 10.0
"""Largest current speed (m/s) a scenario may ask for: beyond it the run is a typo (the
REMUS 100 cruises at 1.5 m/s; the strongest tidal streams run near 5 m/s)."""

MAX_GM_SAMPLES = 2 * 10**6
"""Most samples a Gauss-Markov current draws up front (t_end / sample_time)."""


class CurrentError(ValueError):
    """A ``[current]`` field is out of range, or its grid file is not a grid. The message
    names the field (``current.<key>``) and the allowed values, on one line."""


# --------------------------------------------------------------------------------------------
# the field and what the vehicle sees of it


class CurrentField:
    """The water's earth-frame velocity over time and the plane.

    A kind sets :attr:`data` (its numbers, a frozen dataclass) and :attr:`sample_data` (a
    module-level function of them, in the compilable subset of :mod:`auv_mj.native.pure` for
    the compiled engine to run it); :meth:`sample` and :meth:`hold` then need no override.
    :meth:`velocity` is the vectorised value, for the figures. A subclass that overrides
    :meth:`sample` or :meth:`hold` instead runs on the Python engine, which says why."""

    kind = "field"
    spatial = False  # varies with x, y
    steady = True  # constant in time
    knots: tuple[float, ...] = ()  # times where dV/dt jumps (integrate piecewise across them)
    data: Any = None  # the field's numbers: a frozen dataclass (see the module docstring)
    held: float = math.nan  # the start time of the step being integrated (NaN: none)
    _latch: Callable[[float], None] | None = None  # also hand each held time to this

    @staticmethod
    def sample_data(data: Any, held: float, t: float, x: float, y: float) -> Sample:
        """The field's :data:`Sample` at (t, x, y) from its ``data`` (``held``: see
        :meth:`hold`); a kind sets it to its own module-level function."""
        raise NotImplementedError  # pragma: no cover

    def sample(self, t: float, x: float, y: float) -> Sample:
        return self.sample_data(self.data, self.held, t, x, y)

    def hold(self, t: float) -> None:
        """Called at the start of every physics step at t (as the disturbance's noise is
        latched): a field whose rate jumps at :attr:`knots` keeps the piece that starts the
        step for every stage of it, so no RK4 stage reads the next piece's rate. It sets
        :attr:`held`, which :attr:`sample_data` receives."""
        self.held = t
        if self._latch is not None:
            self._latch(t)

    def latch_into(self, sink: Callable[[float], None] | None) -> None:
        """Also hand every held time to ``sink(t)`` (None: stop): how the compiled
        hydrodynamics see the step the Python loop holds."""
        self._latch = sink
        if sink is not None:
            sink(self.held)

    def velocity(self, t: float, x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(V_x, V_y) at every point of the arrays ``x``, ``y`` (m) at time ``t``."""
        xs, ys = np.broadcast_arrays(np.asarray(x, float), np.asarray(y, float))
        vx, vy = np.empty(xs.shape), np.empty(xs.shape)
        for i in np.ndindex(xs.shape):
            vx[i], vy[i] = self.sample(t, float(xs[i]), float(ys[i]))[:2]
        return vx, vy

    @property
    def label(self) -> str:
        return self.kind


def body_current(
    sample: Sample, c: float, s: float, xd: float, yd: float, r: float
) -> tuple[float, float, float, float]:
    """(u_c, v_c, u_c_dot, v_c_dot): the current's body-frame velocity at heading psi
    (c = cos psi, s = sin psi) and its rate along the vehicle's motion (earth velocity
    (xd, yd), yaw rate r):

        nu_c = R(psi)^T V_c,
        nu_c_dot = R^T (dV_c/dt + (grad V_c) p_dot) - S(r) nu_c,

    the last term (r v_c, -r u_c) the rotation of the body frame (Fossen 2021: for a current
    constant in the earth frame, nu_c_dot = -S(r) nu_c). The current has no angular part.
    """
    vx, vy, vxt, vyt, vxx, vxy, vyx, vyy = sample
    uc = c * vx + s * vy
    vc = -s * vx + c * vy
    ax = vxt + vxx * xd + vxy * yd
    ay = vyt + vyx * xd + vyy * yd
    return uc, vc, c * ax + s * ay + r * vc, -s * ax + c * ay - r * uc


def planar_force_in_current(
    u: float, v: float, r: float, uc: float, vc: float, ucd: float, vcd: float, p
) -> tuple[float, float, float]:
    """h(nu_r) + M_A nu_c_dot on the planar model (N, N, N m): :func:`auv_mj.hydro.planar_force`
    at nu_r = (u - u_c, v - v_c, r) plus the added mass of the water the current accelerates
    past the hull (docs/plant.md); (u_c, v_c) and their rate from :func:`body_current`."""
    hx, hy, hn = planar_force(u - uc, v - vc, r, p)
    a = p.added_mass
    return hx + a[0] * ucd, hy + a[1] * vcd, hn


def body_current6(sample: Sample, rot, nu):
    """(nu_c, nu_c_dot), six components each: the current at the body origin in body axes
    for any attitude, ``rot`` the body-to-world rotation (9 numbers, row-major), ``nu`` the
    body velocity (u, v, w, p, q, r):

        nu_c = R^T V_c,   nu_c_dot = R^T (dV_c/dt + (grad V_c) p_dot) - omega x nu_c,

    p_dot = R (u, v, w) the origin's earth velocity; the current is horizontal and has no
    angular part. :func:`body_current` is the planar case."""
    vx, vy, vxt, vyt, vxx, vxy, vyx, vyy = sample
    r00, r01, r02, r10, r11, r12 = rot[0], rot[1], rot[2], rot[3], rot[4], rot[5]
    u, v, w, p, q, r = nu[0], nu[1], nu[2], nu[3], nu[4], nu[5]
    xd = r00 * u + r01 * v + r02 * w
    yd = r10 * u + r11 * v + r12 * w
    ax = vxt + vxx * xd + vxy * yd
    ay = vyt + vyx * xd + vyy * yd
    c0, c1, c2 = r00 * vx + r10 * vy, r01 * vx + r11 * vy, r02 * vx + r12 * vy  # R^T V_c
    a0, a1, a2 = r00 * ax + r10 * ay, r01 * ax + r11 * ay, r02 * ax + r12 * ay
    nu_c = (c0, c1, c2, 0.0, 0.0, 0.0)
    nu_c_dot = (
        a0 - (q * c2 - r * c1), a1 - (r * c0 - p * c2), a2 - (p * c1 - q * c0), 0.0, 0.0, 0.0,
    )  # fmt: skip
    return nu_c, nu_c_dot


def added_mass_force(added, nu_c_dot) -> tuple[float, float, float, float, float, float]:
    """M_A nu_c_dot (N, N m): ``added`` the 6 x 6 added-mass matrix, 36 numbers row-major."""
    out = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
    for i in range(6):
        acc = 0.0
        for j in range(6):
            acc += added[6 * i + j] * nu_c_dot[j]
        out[i] = acc
    return out[0], out[1], out[2], out[3], out[4], out[5]


# --------------------------------------------------------------------------------------------
# the registry


@dataclass(frozen=True)
class CurrentKind:
    """One registered kind: its scenario keys (name -> default), what it is, how its keys
    are checked and how its field is built.

    ``check(table, base_dir)`` returns the table to store (e.g. a grid file's path made
    absolute) or raises :class:`CurrentError`; ``build(table, t_end)`` returns the field of
    one run, or None for still water."""

    name: str
    keys: Mapping[str, Any]
    description: str
    check: Callable[[dict, Path | None], dict]
    build: Callable[[dict, float], CurrentField | None]
    units: Mapping[str, str] = None  # type: ignore[assignment]
    meaning: Mapping[str, str] = None  # type: ignore[assignment]


KINDS: dict[str, CurrentKind] = {}
"""The registered kinds, by name (``current.kind``)."""


def register_current(kind: CurrentKind) -> CurrentKind:
    """Register ``kind`` under its name (a later registration of the name replaces it)."""
    if not kind.name.isidentifier():
        raise ValueError(f"current kind name must be an identifier, got {kind.name!r}")
    KINDS[kind.name] = kind
    return kind


def get(name: str) -> CurrentKind:
    try:
        return KINDS[name]
    except KeyError:
        raise CurrentError(
            f"'current.kind' must be one of {', '.join(sorted(KINDS))}, got {name!r}"
        ) from None


def check(table: Mapping[str, Any], base_dir: str | Path | None = None) -> dict:
    """The ``[current]`` table checked (and normalised) by its kind; raises CurrentError."""
    kind = get(table["kind"])
    out = kind.check(dict(table), None if base_dir is None else Path(base_dir))
    out["kind"] = kind.name
    return out


def build(table: Mapping[str, Any], t_end: float) -> CurrentField | None:
    """The field of a checked ``[current]`` table for a run of ``t_end`` s (None: none)."""
    return get(table["kind"]).build(dict(table), float(t_end))


# --------------------------------------------------------------------------------------------
# checks shared by the kinds


def _speed(table: dict, key: str = "speed") -> float:
    value = float(table[key])
    if not (math.isfinite(value) and 0.0 <= value <= MAX_SPEED):
        raise CurrentError(
            f"'current.{key}' must be a speed in [0, {MAX_SPEED:g}] m/s, got {table[key]!r}"
        )
    return value


def _finite(table: dict, key: str, unit: str, low: float = -math.inf, high: float = math.inf,
            open_low: bool = False) -> float:  # fmt: skip
    value = float(table[key])
    ok = math.isfinite(value) and (value > low if open_low else value >= low) and value <= high
    if not ok:
        lo = "(" if open_low else "["
        raise CurrentError(
            f"'current.{key}' must be a finite number in {lo}{low:g}, {high:g}] {unit}, "
            f"got {table[key]!r}"
        )
    return value


def _unit_vector(direction: float) -> tuple[float, float]:
    return math.cos(direction), math.sin(direction)


def _compass(direction: float) -> str:
    return f"{math.degrees(direction):.0f} deg from +x"


# --------------------------------------------------------------------------------------------
# none, constant


def _check_none(table: dict, base_dir: Path | None) -> dict:
    return table


register_current(
    CurrentKind(
        "none", {}, "still water (the paper's model and every run's default)", _check_none,
        lambda table, t_end: None,
    )
)  # fmt: skip


@dataclass(frozen=True)
class ConstantData:
    """A uniform constant current's earth-frame velocity (m/s)."""

    vx: float
    vy: float


def constant_sample(data: ConstantData, held: float, t: float, x: float, y: float) -> Sample:
    """V_c = (vx, vy) everywhere, always; no derivative."""
    return (data.vx, data.vy, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)


class ConstantCurrent(CurrentField):
    """V_c = speed (cos direction, sin direction), everywhere, always: the irrotational
    constant current of Fossen (2021)."""

    kind = "constant"
    sample_data = staticmethod(constant_sample)

    def __init__(self, speed: float, direction: float):
        self.speed, self.direction = speed, direction
        ex, ey = _unit_vector(direction)
        self.data = ConstantData(speed * ex, speed * ey)

    def velocity(self, t, x, y):
        xs = np.broadcast_to(np.asarray(x, float), np.broadcast(x, y).shape)
        return np.full(xs.shape, self.data.vx), np.full(xs.shape, self.data.vy)

    @property
    def label(self) -> str:
        return f"constant {self.speed:g} m/s toward {_compass(self.direction)}"


def _check_constant(table: dict, base_dir: Path | None) -> dict:
    _speed(table)
    _finite(table, "direction", "rad")
    return table


register_current(
    CurrentKind(
        "constant",
        {"speed": 0.2, "direction": 0.0},
        "uniform and constant in the earth frame",
        _check_constant,
        lambda t, t_end: ConstantCurrent(float(t["speed"]), float(t["direction"])),
        units={"speed": "m/s", "direction": "rad"},
        meaning={
            "speed": "current speed |V_c| (>= 0)",
            "direction": "where the water flows to, from +x toward +y (as psi)",
        },
    )
)


# --------------------------------------------------------------------------------------------
# Gauss-Markov: slowly varying speed and direction


@dataclass(frozen=True)
class GaussMarkovData:
    """A Gauss-Markov current's path: speed and direction at the samples k h, k = 0..last."""

    h: float  # sample time, s
    speeds: np.ndarray  # m/s, last + 1 samples
    directions: np.ndarray  # rad, last + 1 samples
    last: int


def gauss_markov_state(g: GaussMarkovData, held: float, t: float):
    """(V, beta, V_dot, beta_dot) at t, linear between the samples, on the piece of the step
    held at ``held`` (NaN: the piece containing t); after the last sample they hold."""
    if math.isnan(held):
        k = math.floor(t / g.h + 1e-12)
    else:
        k = math.floor(held / g.h + 1e-9)
    if k >= g.last:
        return g.speeds[g.last], g.directions[g.last], 0.0, 0.0
    k = max(k, 0)
    a = t / g.h - k
    v0, v1, b0, b1 = g.speeds[k], g.speeds[k + 1], g.directions[k], g.directions[k + 1]
    return v0 + a * (v1 - v0), b0 + a * (b1 - b0), (v1 - v0) / g.h, (b1 - b0) / g.h


def gauss_markov_sample(g: GaussMarkovData, held: float, t: float, x: float, y: float) -> Sample:
    """V_c = V (cos beta, sin beta) of :func:`gauss_markov_state`, and its rate."""
    v, b, vd, bd = gauss_markov_state(g, held, t)
    c, s = math.cos(b), math.sin(b)
    return (v * c, v * s, vd * c - v * bd * s, vd * s + v * bd * c, 0.0, 0.0, 0.0, 0.0)


class GaussMarkovCurrent(CurrentField):
    """Uniform current whose speed V and direction beta are first-order Gauss-Markov
    processes (Fossen 2021: V_dot + mu V = w, bounded by a saturating element), here
    mean-reverting to the given speed and direction and integrated by Euler at the sample
    time h:

        V_(k+1) = sat(V_k + h (-mu_V (V_k - V_0) + w_k)),   w_k ~ N(0, sigma_V^2),

    likewise beta about beta_0 within +-direction_span; seeded, drawn up front (the path is
    :attr:`data`). Between samples V and beta are interpolated linearly, so V_c is continuous
    in time and its rate dV_c/dt (which the added mass feels) is finite; after the last sample
    they hold. The rate jumps at the samples: :meth:`hold` keeps one piece over a physics step
    (a step that starts at a sample uses the piece after it, also at its last RK4 stage).
    """

    kind = "gauss_markov"
    steady = False
    sample_data = staticmethod(gauss_markov_sample)

    def __init__(self, t: dict, t_end: float):
        h = float(t["sample_time"])
        n = math.floor(t_end / h) + 2
        rng = np.random.default_rng(int(t["seed"]))
        w = rng.standard_normal((n, 2)) * (float(t["sigma_speed"]), float(t["sigma_direction"]))
        speed = np.empty(n)
        beta = np.empty(n)
        v0, b0 = float(t["speed"]), float(t["direction"])
        lo, hi, span = float(t["speed_min"]), float(t["speed_max"]), float(t["direction_span"])
        mu_v, mu_b = float(t["mu_speed"]), float(t["mu_direction"])
        speed[0], beta[0] = v0, b0
        for k in range(n - 1):
            speed[k + 1] = min(max(speed[k] + h * (-mu_v * (speed[k] - v0) + w[k, 0]), lo), hi)
            db = beta[k] - b0
            beta[k + 1] = b0 + min(max(db + h * (-mu_b * db + w[k, 1]), -span), span)
        self.h, self.speeds, self.directions = h, speed, beta
        self.data = GaussMarkovData(h, speed, beta, n - 1)
        self.knots = tuple(k * h for k in range(1, n))
        self.mean = (v0, b0)

    def velocity(self, t, x, y):
        v, b, _, _ = gauss_markov_state(self.data, self.held, t)
        shape = np.broadcast(x, y).shape
        return np.full(shape, v * math.cos(b)), np.full(shape, v * math.sin(b))

    @property
    def label(self) -> str:
        v0, b0 = self.mean
        return f"Gauss-Markov about {v0:g} m/s toward {_compass(b0)}"


def _check_gauss_markov(table: dict, base_dir: Path | None) -> dict:
    v0 = _speed(table)
    _finite(table, "direction", "rad")
    lo = _speed(table, "speed_min")
    hi = _speed(table, "speed_max")
    if not lo <= v0 <= hi:
        raise CurrentError(
            f"'current.speed' must lie within [current.speed_min, current.speed_max] = "
            f"[{lo:g}, {hi:g}] m/s, got {v0!r}"
        )
    _finite(table, "direction_span", "rad", 0.0, math.pi)
    for key in ("mu_speed", "mu_direction"):
        _finite(table, key, "1/s", 0.0)
    _finite(table, "sigma_speed", "m/s^2", 0.0)
    _finite(table, "sigma_direction", "rad/s", 0.0)
    h = _finite(table, "sample_time", "s", 0.0, 3600.0, open_low=True)
    for key in ("mu_speed", "mu_direction"):
        if float(table[key]) * h > 1.0:
            raise CurrentError(
                f"'current.{key}' x 'current.sample_time' must be <= 1 (the Euler step of the "
                f"process is stable), got {float(table[key]) * h:g}"
            )
    if int(table["seed"]) < 0:
        raise CurrentError(f"'current.seed' must be an integer >= 0, got {table['seed']!r}")
    return table


register_current(
    CurrentKind(
        "gauss_markov",
        {
            "speed": 0.2,
            "direction": 0.0,
            "speed_min": 0.0,
            "speed_max": 0.5,
            "direction_span": 0.5,
            "mu_speed": 0.05,
            "sigma_speed": 0.01,
            "mu_direction": 0.05,
            "sigma_direction": 0.02,
            "sample_time": 1.0,
            "seed": 1,
        },
        "uniform, speed and direction first-order Gauss-Markov (Fossen 2021), seeded, bounded",
        _check_gauss_markov,
        lambda t, t_end: GaussMarkovCurrent(t, t_end),
        units={
            "speed": "m/s",
            "direction": "rad",
            "speed_min": "m/s",
            "speed_max": "m/s",
            "direction_span": "rad",
            "mu_speed": "1/s",
            "sigma_speed": "m/s^2",
            "mu_direction": "1/s",
            "sigma_direction": "rad/s",
            "sample_time": "s",
            "seed": "",
        },
        meaning={
            "speed": "mean speed V_0 (the process starts there)",
            "direction": "mean direction beta_0 (flows to, from +x toward +y)",
            "speed_min": "lower bound of the speed (saturation)",
            "speed_max": "upper bound of the speed (saturation)",
            "direction_span": "bound of |beta - beta_0|",
            "mu_speed": "mean-reversion rate of the speed (0: random walk)",
            "sigma_speed": "standard deviation of the speed's white noise w",
            "mu_direction": "mean-reversion rate of the direction",
            "sigma_direction": "standard deviation of the direction's white noise",
            "sample_time": "Euler step h of the processes (linear in between)",
            "seed": "seed of the noise (numpy default_rng)",
        },
    )
)


# --------------------------------------------------------------------------------------------
# linear shear


@dataclass(frozen=True)
class ShearData:
    """A linear shear current: speed on the line through (x0, y0) along e = (ex, ey), its
    rate across (1/s) and grad V_c (dV_x/dx, dV_x/dy, dV_y/dx, dV_y/dy)."""

    speed: float
    shear: float
    x0: float
    y0: float
    ex: float
    ey: float
    grad: tuple[float, float, float, float]


def shear_sample(data: ShearData, held: float, t: float, x: float, y: float) -> Sample:
    """V_c = (speed + shear n) e, n the distance left of the line; steady."""
    n = -(x - data.x0) * data.ey + (y - data.y0) * data.ex
    w = data.speed + data.shear * n
    g = data.grad
    return (w * data.ex, w * data.ey, 0.0, 0.0, g[0], g[1], g[2], g[3])


class ShearCurrent(CurrentField):
    """A current along ``direction`` whose speed varies linearly across it:

        V_c = (speed + shear n) e,   e = (cos direction, sin direction),
        n = -(x - x_0) sin direction + (y - y_0) cos direction

    (n the distance left of the line through ``origin`` along e). Steady; its vorticity,
    ``-shear``, is not modelled (the current enters as a translation at the body origin)."""

    kind = "shear"
    spatial = True
    sample_data = staticmethod(shear_sample)

    def __init__(self, speed: float, direction: float, shear: float, origin):
        self.speed, self.direction, self.shear = speed, direction, shear
        self.x0, self.y0 = (float(o) for o in origin)
        self.ex, self.ey = _unit_vector(direction)
        # grad V = shear e (x) grad n, grad n = (-ey, ex)
        grad = (-shear * self.ex * self.ey, shear * self.ex * self.ex,
                -shear * self.ey * self.ey, shear * self.ey * self.ex)  # fmt: skip
        self.data = ShearData(speed, shear, self.x0, self.y0, self.ex, self.ey, grad)

    def velocity(self, t, x, y):
        n = -(np.asarray(x, float) - self.x0) * self.ey + (np.asarray(y, float) - self.y0) * self.ex
        w = self.speed + self.shear * n
        return w * self.ex, w * self.ey

    @property
    def label(self) -> str:
        return (
            f"shear {self.speed:g} m/s toward {_compass(self.direction)}, "
            f"{self.shear:g} (m/s)/m across"
        )


def _check_shear(table: dict, base_dir: Path | None) -> dict:
    _speed(table)
    _finite(table, "direction", "rad")
    _finite(table, "shear", "1/s", -1.0, 1.0)
    for i, o in enumerate(table["origin"]):
        if not (math.isfinite(float(o)) and abs(float(o)) < 1e9):
            raise CurrentError(f"'current.origin[{i}]' must be a finite position (m), got {o!r}")
    return table


register_current(
    CurrentKind(
        "shear",
        {"speed": 0.2, "direction": 0.0, "shear": 0.01, "origin": [0.0, 0.0]},
        "steady, along a direction, speed linear in the distance across it",
        _check_shear,
        lambda t, t_end: ShearCurrent(
            float(t["speed"]), float(t["direction"]), float(t["shear"]), t["origin"]
        ),
        units={"speed": "m/s", "direction": "rad", "shear": "1/s", "origin": "m"},
        meaning={
            "speed": "speed on the line through origin along direction (>= 0)",
            "direction": "where the water flows to, from +x toward +y",
            "shear": "rate of change of the speed per metre to the left of the flow, in [-1, 1]",
            "origin": "a point (x, y) of the line where the speed is `speed`",
        },
    )
)


# --------------------------------------------------------------------------------------------
# a gridded field from a CSV file


OUTSIDE = ("clamp", "zero")
"""What a grid gives outside its rectangle: ``clamp``, the value at the nearest point of the
grid's edge (the field continues constant outward, its outward gradient zero); ``zero``,
still water."""


@dataclass(frozen=True)
class GridData:
    """A rectilinear grid: its axes (increasing), u_c and v_c at (xs[i], ys[j]) stored at
    j nx + i (m/s), and whether it is still water outside (else clamped)."""

    xs: np.ndarray
    ys: np.ndarray
    u: np.ndarray
    v: np.ndarray
    nx: int
    ny: int
    zero_outside: bool


def bisect_right(a, x: float, n: int) -> int:
    """The index where ``x`` would be inserted in the sorted ``a[:n]``, after any equal
    entries (Python's ``bisect.bisect_right``)."""
    lo, hi = 0, n
    while lo < hi:
        mid = (lo + hi) // 2
        if x < a[mid]:
            hi = mid
        else:
            lo = mid + 1
    return lo


def bilinear(f, nx: int, i: int, j: int, a: float, b: float, dx: float, dy: float,
             inside_x: bool, inside_y: bool):  # fmt: skip
    """(value, d/dx, d/dy) of the table ``f`` in cell (i, j) at fractions (a, b); a gradient
    across an edge the point was clamped to is zero."""
    f00, f10 = f[j * nx + i], f[j * nx + i + 1]
    f01, f11 = f[(j + 1) * nx + i], f[(j + 1) * nx + i + 1]
    val = (1 - a) * (1 - b) * f00 + a * (1 - b) * f10 + (1 - a) * b * f01 + a * b * f11
    gx = ((1 - b) * (f10 - f00) + b * (f11 - f01)) / dx if inside_x else 0.0
    gy = ((1 - a) * (f01 - f00) + a * (f11 - f10)) / dy if inside_y else 0.0
    return val, gx, gy


def grid_sample(g: GridData, held: float, t: float, x: float, y: float) -> Sample:
    """Bilinear in the cell holding (x, y); :data:`OUTSIDE` beyond the grid; steady."""
    xs, ys, nx, ny = g.xs, g.ys, g.nx, g.ny
    inside_x = xs[0] <= x <= xs[nx - 1]
    inside_y = ys[0] <= y <= ys[ny - 1]
    if not (inside_x and inside_y):
        if g.zero_outside:
            return (0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
        x, y = min(max(x, xs[0]), xs[nx - 1]), min(max(y, ys[0]), ys[ny - 1])
    i = min(max(bisect_right(xs, x, nx) - 1, 0), nx - 2)
    j = min(max(bisect_right(ys, y, ny) - 1, 0), ny - 2)
    dx, dy = xs[i + 1] - xs[i], ys[j + 1] - ys[j]
    a, b = (x - xs[i]) / dx, (y - ys[j]) / dy
    uu, ux, uy = bilinear(g.u, nx, i, j, a, b, dx, dy, inside_x, inside_y)
    vv, vx, vy = bilinear(g.v, nx, i, j, a, b, dx, dy, inside_x, inside_y)
    return (uu, vv, 0.0, 0.0, ux, uy, vx, vy)


class GridCurrent(CurrentField):
    """A steady field sampled on a rectilinear grid, bilinear inside each cell (continuous;
    its gradient jumps across cell edges), :data:`OUTSIDE` beyond the grid."""

    kind = "grid"
    spatial = True
    sample_data = staticmethod(grid_sample)

    def __init__(self, xs, ys, u, v, outside: str = "clamp", source: str = ""):
        self.xs, self.ys = [float(a) for a in xs], [float(a) for a in ys]
        self.u, self.v = np.asarray(u, float), np.asarray(v, float)  # shape (ny, nx)
        self.outside, self.source = outside, source
        ny, nx = self.u.shape
        self.data = GridData(
            np.array(self.xs), np.array(self.ys), self.u.ravel().copy(), self.v.ravel().copy(),
            nx, ny, outside == "zero",
        )  # fmt: skip
        # the Python engine reads the same numbers as lists (CPython indexes them faster)
        self._lists = GridData(
            self.xs, self.ys, self.data.u.tolist(), self.data.v.tolist(), nx, ny,
            outside == "zero",
        )  # fmt: skip

    def sample(self, t: float, x: float, y: float) -> Sample:
        return grid_sample(self._lists, self.held, t, x, y)

    @property
    def label(self) -> str:
        return f"grid {Path(self.source).name} ({len(self.xs)} x {len(self.ys)})"


def read_grid(path: str | Path) -> tuple[list[float], list[float], np.ndarray, np.ndarray]:
    """(x values, y values, u_c[j, i], v_c[j, i]) of a CSV with the header ``x,y,u_c,v_c``
    (any column order) and one sample per line, on a rectilinear grid: every (x, y) of the
    product of its distinct x values and distinct y values exactly once (at least 2 of each),
    every number finite. Raises CurrentError (one line) otherwise."""
    from auv_mj import inputs

    where = f"'current.file' {path}"
    try:
        text = inputs.read_text(path, "current grid", limit=MAX_GRID_BYTES)
    except inputs.InputFileError as exc:
        raise CurrentError(f"'current.file': {exc}") from None
    lines = [ln for ln in text.splitlines() if ln.strip() and not ln.lstrip().startswith("#")]
    if not lines:
        raise CurrentError(f"{where}: empty; expected a header x,y,u_c,v_c and samples")
    header = [h.strip() for h in lines[0].split(",")]
    if sorted(header) != ["u_c", "v_c", "x", "y"]:
        raise CurrentError(
            f"{where}: the header must name the columns x, y, u_c, v_c (any order), got "
            f"{lines[0].strip()[:80]!r}"
        )
    if len(lines) - 1 > MAX_GRID_POINTS:
        raise CurrentError(f"{where}: more than {MAX_GRID_POINTS} samples")
    col = [header.index(k) for k in ("x", "y", "u_c", "v_c")]
    rows = []
    for n, line in enumerate(lines[1:], start=2):
        cells = line.split(",")
        try:
            if len(cells) != 4:
                raise ValueError
            values = [float(cells[c]) for c in col]
        except ValueError:
            raise CurrentError(
                f"{where}: line {n} is not 4 numbers x,y,u_c,v_c: {line.strip()[:60]!r}"
            ) from None
        if not all(math.isfinite(q) for q in values):
            raise CurrentError(f"{where}: line {n} has a non-finite number (NaN or inf)")
        rows.append(values)
    data = np.asarray(rows, float).reshape(-1, 4)
    xs, ys = np.unique(data[:, 0]), np.unique(data[:, 1])
    if xs.size < 2 or ys.size < 2:
        raise CurrentError(
            f"{where}: not a grid: needs at least 2 distinct x and 2 distinct y values, got "
            f"{xs.size} x {ys.size}"
        )
    i = np.searchsorted(xs, data[:, 0])
    j = np.searchsorted(ys, data[:, 1])
    count = np.zeros((ys.size, xs.size), int)
    np.add.at(count, (j, i), 1)
    if (count > 1).any():
        jj, ii = np.argwhere(count > 1)[0]
        raise CurrentError(
            f"{where}: not a grid: the point (x = {xs[ii]:g}, y = {ys[jj]:g}) appears "
            f"{count[jj, ii]} times"
        )
    if (count == 0).any():
        jj, ii = np.argwhere(count == 0)[0]
        raise CurrentError(
            f"{where}: not a grid (a hole): {int((count == 0).sum())} of the "
            f"{xs.size} x {ys.size} points are missing, e.g. (x = {xs[ii]:g}, y = {ys[jj]:g})"
        )
    u, v = np.empty((ys.size, xs.size)), np.empty((ys.size, xs.size))
    u[j, i], v[j, i] = data[:, 2], data[:, 3]
    if np.abs(np.hypot(u, v)).max() > MAX_SPEED:
        raise CurrentError(f"{where}: a sample is faster than {MAX_SPEED:g} m/s")
    return xs.tolist(), ys.tolist(), u, v


def _grid_path(table: dict, base_dir: Path | None) -> Path:
    name = str(table["file"])
    if not name:
        raise CurrentError(
            "'current.file' must name a CSV of x,y,u_c,v_c samples (current.kind = 'grid')"
        )
    path = Path(name).expanduser()
    if not path.is_absolute():
        path = (base_dir or Path.cwd()) / path
    return path.resolve()


def _check_grid(table: dict, base_dir: Path | None) -> dict:
    if table["outside"] not in OUTSIDE:
        raise CurrentError(
            f"'current.outside' must be one of {', '.join(OUTSIDE)}, got {table['outside']!r}"
        )
    path = _grid_path(table, base_dir)
    read_grid(path)
    table["file"] = str(path)  # the resolved scenario reruns from any folder
    return table


register_current(
    CurrentKind(
        "grid",
        {"file": "", "outside": "clamp"},
        "steady, bilinear in a CSV grid of (x, y, u_c, v_c) samples",
        _check_grid,
        lambda t, t_end: GridCurrent(*read_grid(t["file"]), t["outside"], t["file"]),
        units={"file": "", "outside": ""},
        meaning={
            "file": "CSV with header x,y,u_c,v_c (m, m, m/s, m/s), relative to the scenario",
            "outside": "beyond the grid: clamp (nearest edge value) or zero (still water)",
        },
    )
)
