"""The MuJoCo integrators a scenario may choose, by name.

Pure (no MuJoCo import), so that validating a scenario does not load MuJoCo;
:mod:`auv_mj.plant` maps each name to its ``mujoco.mjtIntegrator`` value.
"""

INTEGRATOR_NAMES = ("euler", "rk4")
"""``euler``: MuJoCo's semi-implicit Euler; ``rk4``: its fourth-order Runge-Kutta (the
callback then runs at each of the four stages)."""

ENGINES = ("python", "native")
"""``simulation.engine``: ``python``, the reference loop and hydrodynamics in Python;
``native``, the compiled loop and hydrodynamics of :mod:`auv_mj.native` (where a component
has no compiled form the Python loop runs it, with the compiled hydrodynamics where those
have one)."""
