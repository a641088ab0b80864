"""auv-mj: a MuJoCo sandbox for underactuated AUVs.

Import what you need from the submodules; this package file imports nothing heavy, so the
pure modules (:mod:`auv_mj.params`, :mod:`auv_mj.dynamics`) load without MuJoCo.
"""

__version__ = "0.1.0"
