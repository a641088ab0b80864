"""Disturbance observer (DO) of Section 4.1, eq. (15).

    Delta_hat = xi + K1 eta_2
    xi'       = K1 (-Phi(z) - g(psi) sigma(tau_c)) - K1 (xi + K1 eta_2)
              = -K1 (Phi(z) + g(psi) sigma(tau_c) + Delta_hat)

With eta_2' = Phi + Delta + g sigma from eq. (13), the estimation error e1 = Delta_hat - Delta
obeys e1' = -K1 e1 - Delta', eq. (16): a first-order filter, so after the transient
||e1|| <= sup ||Delta'|| / K1 (the bound behind eq. (17)).

Plain 2-tuples of floats: xi and Delta_hat in m/s^2, eta_2 in m/s, K1 in 1/s,
``g_tau = g(psi) sigma(tau_c)`` and Phi in m/s^2. ``g_tau`` must be the input actually applied
to the plant; for the CT controller it is sigma of its own state (see :mod:`controllers.ct`).
"""

from __future__ import annotations

Vec2 = tuple[float, float]


def estimate(xi: Vec2, eta2: Vec2, K1: float) -> Vec2:
    """Delta_hat = xi + K1 eta_2, eq. (15), m/s^2."""
    return xi[0] + K1 * eta2[0], xi[1] + K1 * eta2[1]


def rate(delta_hat: Vec2, phi: Vec2, g_tau: Vec2, K1: float) -> Vec2:
    """xi' of eq. (15) from the current estimate Delta_hat, m/s^3."""
    return (
        -K1 * (phi[0] + g_tau[0] + delta_hat[0]),
        -K1 * (phi[1] + g_tau[1] + delta_hat[1]),
    )


def xi_dot(xi: Vec2, eta2: Vec2, phi: Vec2, g_tau: Vec2, K1: float) -> Vec2:
    """xi' of eq. (15), m/s^3."""
    return rate(estimate(xi, eta2, K1), phi, g_tau, K1)


def initial_xi(eta2_0: Vec2 | None = None, delta_hat_0: Vec2 = (0.0, 0.0), K1: float = 0.0) -> Vec2:
    """Initial auxiliary state. The paper (Tables 1-2) uses xi(0) = 0, i.e. Delta_hat(0) =
    K1 eta_2(0); pass ``eta2_0`` and ``K1`` to start from Delta_hat(0) = ``delta_hat_0``
    instead (xi(0) = delta_hat_0 - K1 eta_2(0))."""
    if eta2_0 is None:
        return 0.0, 0.0
    return delta_hat_0[0] - K1 * eta2_0[0], delta_hat_0[1] - K1 * eta2_0[1]
