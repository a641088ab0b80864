"""The closed loop's limits: where a run counts as diverged, and what the plant refuses.

Both drivers of the loop (the Python one in :mod:`auv_mj.simulation` and the compiled one in
:mod:`auv_mj.native.loop`), the plants and the Gymnasium env read them from here.
"""

SPEED_LIMIT = 50.0
"""m/s or rad/s: |u| + |v| + |r| at or beyond this, the state has run away (the REMUS cruises
at 1.5 m/s)."""

INPUT_LIMIT = 1e9
"""N, N m (or rpm, rad): a larger or non-finite command has run away, and the plant refuses
it. MuJoCo 4.0 deadlocks when it warns about a "huge" control (> 1e10) inside a Python
callback, and its actuation hangs on a non-finite one, so none is ever applied."""
