"""Eq. (40) (auv_mj.disturbances) as the plant takes it: the plant hands the disturbance the f
of eq. (3) from its own solve (``Disturbance.of_f``); that must give the same motion as
evaluating the disturbance from (t, nu), nu = (u, v, r), and the shortcut must not be taken
for a disturbance written for another vehicle.
"""

from __future__ import annotations

import math

import numpy as np

from auv_mj.disturbances import Disturbance, DisturbanceParams
from auv_mj.dynamics import f_uvr
from auv_mj.params import REMUS100
from auv_mj.plant import Plant


def _run(plant: Plant, disturbance, noise: Disturbance, n: int = 3000) -> np.ndarray:
    plant.reset((0.0, -2.0, 0.3), (0.5, 0.1, 0.05))
    plant.set_disturbance(disturbance)
    states = np.empty((n, 6))
    with plant:
        for k in range(n):
            noise.hold(k * plant.model.opt.timestep)  # the runner latches the noise per step
            plant.set_input(18.0, 6.0 * math.sin(0.05 * k))
            plant.step()
            states[k] = plant.state
    return states


def test_eq40_through_the_plants_f_matches_eq40_from_the_state():
    plant = Plant.load(input_limits=None)
    dist = Disturbance(DisturbanceParams(), REMUS100, 30.0)
    assert callable(dist.of_f)
    fast = _run(plant, dist, dist)
    assert plant.hydro._disturbance_f is not None  # the shortcut was taken

    def from_state(t, nu):  # the same disturbance, seen only as tau_d(t, nu)
        return dist(t, nu)

    slow = _run(plant, from_state, dist)
    assert plant.hydro._disturbance_f is None
    np.testing.assert_allclose(fast, slow, rtol=0, atol=1e-11)
    # and the two forms of eq. (40) agree at a state
    f = f_uvr(0.4, -0.1, 0.2, REMUS100)
    assert dist(3.0, (0.4, -0.1, 0.2)) == dist.of_f(3.0, *f)


def test_eq40_shortcut_is_not_taken_for_another_vehicle():
    plant = Plant.load(input_limits=None)
    other = REMUS100.replace(Y_vdot=-60.0)
    plant.set_disturbance(Disturbance(DisturbanceParams(), other, 10.0))
    assert plant.hydro._disturbance_f is None  # f must be eq. (3) of the disturbance's model
