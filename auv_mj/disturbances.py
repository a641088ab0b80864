"""The total disturbance of eq. (40): model uncertainty, constant, sinusoid and white noise.

    tau_d1 = 0.1  f_u - 3 + 2   sin(0.2 t) + 2 eps_1
    tau_d2 = 0.2  f_v + 5 + 0.2 sin(0.2 t) + 5 eps_2          (40)
    tau_d3 = 0.15 f_r + 2 +     sin(0.1 t) + 3 eps_3

Implemented as printed, in body-frame N, N, N m. Two readings had to be chosen:

- ``0.1 f_u`` adds an acceleration-like quantity (f_u of eq. (3), m/s^2) to a force: the
  number is used as a force in N, as eq. (40) prints it (the paper calls the term the degree
  of model uncertainty and gives it no mass or unit).
- ``eps(5)``, "zero-mean white noise with power intensity of 5%", is read as Simulink's
  Band-Limited White Noise block with noise power P = 0.05: a zero-mean Gaussian sample held
  for a sample time Ts, with variance P / Ts. The paper does not print Ts; the default here is
  0.1 s (a parameter: ``disturbance.noise_sample_time``), giving a standard deviation of
  sqrt(0.05 / 0.1) = 0.71 before the gains 2, 5, 3. The three channels are independent.

The noise is a sampled input like the actuator command: the simulator calls :meth:`hold` at
the start of every physics step, so the held value never changes inside a step (an RK4 stage
never straddles a noise switch), and the samples are drawn from a seeded generator up front,
so the same seed gives the same noise whatever the timestep.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from auv_mj.dynamics import f_uvr
from auv_mj.params import VehicleParams

Vec3 = tuple[float, float, float]


@dataclass(frozen=True)
class DisturbanceParams:
    """Coefficients of eq. (40), per channel (surge N, sway N, yaw N m)."""

    uncertainty: Vec3 = (0.1, 0.2, 0.15)  # gains on (f_u, f_v, f_r)
    constant: Vec3 = (-3.0, 5.0, 2.0)
    amplitude: Vec3 = (2.0, 0.2, 1.0)
    frequency: Vec3 = (0.2, 0.2, 0.1)  # rad/s
    noise_gain: Vec3 = (2.0, 5.0, 3.0)
    noise: bool = True  # switch the white noise on or off
    noise_power: float = 0.05  # P of the band-limited white noise
    noise_sample_time: float = 0.1  # Ts, s
    seed: int = 1

    def __post_init__(self) -> None:
        for name in ("uncertainty", "constant", "amplitude", "frequency", "noise_gain"):
            value = getattr(self, name)
            if len(value) != 3 or not all(math.isfinite(float(x)) for x in value):
                raise ValueError(f"disturbance.{name} must be 3 finite numbers, got {value!r}")
        if not (math.isfinite(self.noise_power) and self.noise_power >= 0):
            raise ValueError(f"disturbance.noise_power must be >= 0, got {self.noise_power!r}")
        if not (math.isfinite(self.noise_sample_time) and self.noise_sample_time > 0):
            raise ValueError(
                f"disturbance.noise_sample_time must be > 0 s, got {self.noise_sample_time!r}"
            )


NONE = DisturbanceParams(
    uncertainty=(0.0, 0.0, 0.0),
    constant=(0.0, 0.0, 0.0),
    amplitude=(0.0, 0.0, 0.0),
    noise=False,
)
"""No disturbance at all."""


class Disturbance:
    """tau_d(t, nu) of eq. (40) for one run, nu = (u, v, r): call :meth:`hold` once per
    physics step.

    Eq. (40) depends on the state only through f_u, f_v, f_r of eq. (3); :meth:`of_f` is the
    equation itself, given f, and calling the object evaluates f with
    :func:`auv_mj.dynamics.f_uvr` first. The MuJoCo plant, which computes f in its own solve,
    calls :meth:`of_f` directly (see :meth:`auv_mj.plant.Plant.set_disturbance`).
    """

    def __init__(self, params: DisturbanceParams, vehicle: VehicleParams, t_end: float):
        self.params = params
        self.vehicle = vehicle
        n = math.floor(t_end / params.noise_sample_time) + 2
        sigma = math.sqrt(params.noise_power / params.noise_sample_time)
        rng = np.random.default_rng(params.seed)
        samples = rng.standard_normal((n, 3)) * sigma * np.asarray(params.noise_gain, float)
        self._samples = samples if params.noise else np.zeros((n, 3))
        self._rows = self._samples.tolist()
        self._ts, self._last = float(params.noise_sample_time), len(self._rows) - 1
        self._held: Vec3 = (0.0, 0.0, 0.0)
        self._latch = None  # also hand each held sample to this (a compiled plant's context)
        self.of_f = self._make_of_f()

    def noise_at(self, t: float) -> Vec3:
        """The noise terms (gain x eps) in force at time t: sample floor(t / Ts)."""
        n1, n2, n3 = self._rows[noise_index(t, self._ts, self._last)]
        return n1, n2, n3

    def hold(self, t: float) -> None:
        """Latch the noise sample for the step starting at t (the step's inputs are held)."""
        held = self.noise_at(t)
        if self._latch is not None and held != self._held:  # a new sample every Ts only
            self._latch(held)
        self._held = held

    @property
    def samples(self) -> np.ndarray:
        """The noise samples (gain x eps, N and N m), one row per sample time Ts."""
        return self._samples

    def latch_into(self, sink) -> None:
        """Also hand every held sample to ``sink(sample)`` (None: stop): how the compiled
        hydrodynamics (:mod:`auv_mj.native.hydro`) see the noise the Python loop holds."""
        self._latch = sink
        if sink is not None:
            sink(self._held)

    def _make_of_f(self):
        params = self.params

        def of_f(t: float, f_u: float, f_v: float, f_r: float) -> Vec3:
            """:func:`eq40` with this run's coefficients and held noise sample."""
            return eq40(t, f_u, f_v, f_r, params, self._held)

        return of_f

    def __call__(self, t: float, nu: Vec3) -> Vec3:
        """Body-frame (tau_d1 N, tau_d2 N, tau_d3 N m) at time t and body-frame velocity
        nu = (u, v, r) (m/s, m/s, rad/s): the plant's disturbance signature."""
        return disturbance(t, nu, self.params, self.vehicle, self._held)


def eq40(t: float, f_u: float, f_v: float, f_r: float, p: DisturbanceParams, noise: Vec3) -> Vec3:
    """Body-frame (tau_d1 N, tau_d2 N, tau_d3 N m) of eq. (40) at time t, given f_u, f_v
    (m/s^2) and f_r (rad/s^2) of eq. (3) at the current state and the held noise sample
    ``noise`` (gain x eps, N and N m)."""
    ku, kv, kr = p.uncertainty
    c1, c2, c3 = p.constant
    a1, a2, a3 = p.amplitude
    w1, w2, w3 = p.frequency
    n1, n2, n3 = noise
    return (
        ku * f_u + c1 + a1 * math.sin(w1 * t) + n1,
        kv * f_v + c2 + a2 * math.sin(w2 * t) + n2,
        kr * f_r + c3 + a3 * math.sin(w3 * t) + n3,
    )


def disturbance(
    t: float, nu: Vec3, p: DisturbanceParams, vehicle: VehicleParams, noise: Vec3
) -> Vec3:
    """:func:`eq40` at body velocity nu = (u, v, r) (m/s, m/s, rad/s), f of eq. (3) on
    ``vehicle``."""
    u, v, r = nu
    f_u, f_v, f_r = f_uvr(u, v, r, vehicle)
    return eq40(t, f_u, f_v, f_r, p, noise)


def noise_index(t: float, ts: float, last: int) -> int:
    """The noise sample held at time t (s): floor(t / Ts), within the drawn samples 0..last."""
    k = min(math.floor(t / ts + 1e-9), last)
    return max(k, 0)


class PlanarDisturbance:
    """A planar tau_d(t, (u, v, r)) -> (X, Y, N) as the 6-DOF vehicle's disturbance
    tau_d(t, nu) = (X, Y, 0, 0, 0, N) at nu's (u, v, r). When :attr:`planar` is eq. (40)'s
    :class:`Disturbance`, the compiled general handler evaluates it itself
    (:meth:`auv_mj.native.hydro.Context.set_eq40`: f of eq. (3) on the disturbance's vehicle,
    the noise it latches)."""

    __slots__ = ("planar",)

    def __init__(self, planar) -> None:
        self.planar = planar

    def __call__(self, t: float, nu: Sequence[float]) -> tuple[float, ...]:
        d1, d2, d3 = self.planar(t, (nu[0], nu[1], nu[5]))
        return (d1, d2, 0.0, 0.0, 0.0, d3)

    def latch_into(self, sink) -> None:
        """The planar disturbance's held noise to ``sink`` too (see
        :meth:`auv_mj.disturbances.Disturbance.latch_into`), if it latches any."""
        latch = getattr(self.planar, "latch_into", None)
        if latch is not None:
            latch(sink)
