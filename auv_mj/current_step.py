"""What one closed-loop step logs of an ocean current (not the paper), written once.

:func:`auv_mj.simulation.run` (the Python loop) and the compiled drivers
(:mod:`auv_mj.native.loop`, which compile this very function) call :func:`current_columns`
at every logged step of a run with a current field (:mod:`auv_mj.currents`): the current's
body-frame velocity, the force it adds to the still-water model (:func:`auv_mj.dynamics.
current_force`), the crab angle, and the total disturbance the controller's observer must
estimate. Plain floats and tuples.
"""

from __future__ import annotations

import math

from auv_mj.currents import body_current
from auv_mj.dynamics import current_force


def current_columns(sample, meas, tau_d, vehicle):
    """(tau_d + tau_c, (u_c, v_c, tau_c1, tau_c2, tau_c3, crab)) at the measured state
    ``meas`` = (x, y, psi, u, v, r), the field's ``sample`` there (:data:`auv_mj.currents.
    Sample`) and the disturbance ``tau_d`` of eq. (40): the logged columns of
    :data:`auv_mj.signals.CURRENT_SIGNALS` (crab = psi - chi, chi the course over ground)
    and what the disturbance observer estimates (the current acts as the body-frame force
    tau_c on top of tau_d)."""
    _, _, psi, u, v, r = meas
    d1, d2, d3 = tau_d
    c, s = math.cos(psi), math.sin(psi)
    xd, yd = c * u - s * v, s * u + c * v
    uc, vc, ucd, vcd = body_current(sample, c, s, xd, yd, r)
    c1, c2, c3 = current_force(u, v, r, uc, vc, ucd, vcd, vehicle)
    return (d1 + c1, d2 + c2, d3 + c3), (uc, vc, c1, c2, c3, -math.atan2(v, u))
