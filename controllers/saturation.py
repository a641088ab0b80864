"""Smooth actuator saturation, eqs. (4)-(5): sigma(tau_c, tau_max) = tau_max tanh(tau_c / tau_max).

Plain floats; forces in N, moments in N m (the function is unit-agnostic). Each channel has its
own limit (Case 3: tau_u,max = 30 N, tau_r,max = 25 N m).
"""

from __future__ import annotations

import math


def _check_limit(tau_max: float) -> None:
    if not tau_max > 0.0:  # also rejects NaN
        raise ValueError("tau_max must be > 0 (a saturation limit, N or N m)")


def sigma(tau_c: float, tau_max: float) -> float:
    """eq. (4)/(5): tau_max tanh(tau_c / tau_max), odd, increasing, |sigma| <= tau_max.

    Finite for any tau_c including +-inf (math.tanh saturates to exactly +-1.0).
    """
    _check_limit(tau_max)
    return tau_max * math.tanh(tau_c / tau_max)


def sigma_prime(tau_c: float, tau_max: float) -> float:
    """d sigma / d tau_c = sech^2(tau_c / tau_max) = 1 - tanh^2, in (0, 1]; -> 0 as |tau_c| -> inf.

    The limit 0 matters: the fast subsystem (21) loses its contraction rate, eq. (22), as
    tau_c winds up (see ``docs/controllers.md``).
    """
    _check_limit(tau_max)
    th = math.tanh(tau_c / tau_max)
    return 1.0 - th * th


def sigma_inverse(tau: float, tau_max: float) -> float:
    """tau_c with sigma(tau_c, tau_max) = tau, for |tau| < tau_max (ValueError otherwise)."""
    _check_limit(tau_max)
    if not abs(tau) < tau_max:
        raise ValueError(f"|tau| = {abs(tau)!r} is not inside the limit {tau_max!r}")
    return tau_max * math.atanh(tau / tau_max)


def saturate(tau_c: tuple[float, float], tau_max: tuple[float, float]) -> tuple[float, float]:
    """Per-channel eq. (5): (sigma(tau_cu, tau_u,max), sigma(tau_cr, tau_r,max)), (N, N m)."""
    return sigma(tau_c[0], tau_max[0]), sigma(tau_c[1], tau_max[1])


def saturate_prime(tau_c: tuple[float, float], tau_max: tuple[float, float]) -> tuple[float, float]:
    """Per-channel derivative, the diagonal of the matrix in eq. (22)."""
    return sigma_prime(tau_c[0], tau_max[0]), sigma_prime(tau_c[1], tau_max[1])
