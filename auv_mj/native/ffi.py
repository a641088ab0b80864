"""MuJoCo's C API from numba-compiled code: the library, two entry points, raw memory.

The ``mujoco`` wheel ships ``libmujoco.so.<version>`` next to its Python bindings, which link
against that very file, so loading it again (``llvmlite.binding.load_library_permanently``)
gives compiled code the same functions and the same process-global ``mjcb_control`` the
bindings use. Compiled functions call ``mj_step`` and ``mj_fwdActuation`` by symbol name
(``numba.types.ExternalFunction``), which keeps them cacheable on disk.

Compiled code reaches an ``mjData`` through two of its fields only, ``time`` and
``userdata``, and an ``mjModel`` through ``nuserdata``, whose byte offsets are found once per
process by looking for known values in probes (each checked on a second probe of another
size); everything else it reads
(``qpos``, ``qvel``, the force arrays) it gets as addresses from a per-simulation context
array (:mod:`auv_mj.native.hydro`). No offsets are hard-coded, so a MuJoCo release that moves
the fields still works, and one that the probe cannot read makes :func:`problem` say so.
"""

from __future__ import annotations

import ctypes
import functools
import os
from pathlib import Path

import mujoco
import numpy as np

# numba is imported by the modules that compile; this one stays importable without it
# (auv_mj.native.available() reports why the native engine is unavailable).


def library_path() -> Path:
    """The MuJoCo shared library the bindings themselves link (``libmujoco.so.4.0.1``)."""
    folder = Path(mujoco.__file__).parent
    candidates = sorted(folder.glob("libmujoco.so*")) + sorted(folder.glob("libmujoco*.dylib"))
    candidates += sorted(folder.glob("mujoco*.dll"))
    if not candidates:
        raise OSError(f"no MuJoCo shared library next to the bindings in {folder}")
    return candidates[0]


@functools.cache
def load_library() -> Path:
    """Make MuJoCo's symbols resolvable for compiled code (once per process)."""
    import llvmlite.binding as llvm

    path = library_path()
    llvm.load_library_permanently(str(path))
    return path


_PROBE = """<mujoco><size nuserdata="{n}"/><worldbody><body><joint type="slide"/>
<geom size="0.1" mass="1"/></body></worldbody></mujoco>"""
_SCAN_WORDS = 1 << 18  # 2 MiB: mjData's fixed part (solver statistics, timers) is ~170 KB


def _probe_offsets(nuserdata: int, time_value: float) -> tuple[set[int], set[int]]:
    model = mujoco.MjModel.from_xml_string(_PROBE.format(n=nuserdata))
    data = mujoco.MjData(model)
    data.time = time_value
    base = data._address
    words = np.ctypeslib.as_array((ctypes.c_int64 * _SCAN_WORDS).from_address(base))
    target = data.userdata.ctypes.data
    userdata = {8 * int(i) for i in np.flatnonzero(words == target)}
    doubles = words.view(np.float64)
    time = {8 * int(i) for i in np.flatnonzero(doubles == time_value)}
    return userdata, time


def _probe_model_offsets(nuserdata: int) -> set[int]:
    model = mujoco.MjModel.from_xml_string(_PROBE.format(n=nuserdata))
    words = np.ctypeslib.as_array((ctypes.c_int32 * 4096).from_address(model._address))
    return {4 * int(i) for i in np.flatnonzero(words == nuserdata)}


@functools.cache
def model_offset() -> int:
    """Byte offset of ``mjModel.nuserdata`` (an int), found as :func:`data_offsets` finds
    its fields: the one offset two probes with different, unusual sizes agree on."""
    hits = _probe_model_offsets(1237) & _probe_model_offsets(2741)
    if len(hits) != 1:
        raise OSError(
            f"could not locate mjModel.nuserdata in MuJoCo {mujoco.__version__} "
            f"(candidates {sorted(hits)})"
        )
    return hits.pop()


@functools.cache
def data_offsets() -> tuple[int, int]:
    """Byte offsets of ``mjData.time`` and ``mjData.userdata`` (the pointer), found on two
    probes of different sizes (only an offset both agree on counts); OSError if either is
    not found exactly once."""
    ud1, t1 = _probe_offsets(3, 1234.5678125)
    ud2, t2 = _probe_offsets(7, 8765.4321875)
    # The first probe may hit a neighbouring pointer that happens to be equal (an array of
    # size zero right after userdata); the lowest common offset is the field itself.
    userdata = sorted(ud1 & ud2)
    time = sorted(t1 & t2)
    if not userdata or len(time) != 1:
        raise OSError(
            f"could not locate mjData.time / mjData.userdata in MuJoCo {mujoco.__version__} "
            f"(candidates {time}, {userdata})"
        )
    return time[0], userdata[0]


def exact_address(address: int) -> float:
    """An address as a float64 slot value: exact, since user-space addresses are below 2^53
    on every platform MuJoCo ships for (ValueError otherwise)."""
    value = float(address)
    if not (0 < address < 2**53 and int(value) == address):
        raise ValueError(f"address {address:#x} does not fit a float64 exactly")
    return value


def environment_problem() -> str | None:
    """Why compiled code cannot run here, or None."""
    if os.environ.get("AUV_MJ_NATIVE", "1") == "0":
        return "AUV_MJ_NATIVE=0 is set"
    try:
        import numba  # noqa: F401
    except ImportError as exc:
        return f"numba is not installed ({exc})"
    try:
        load_library()
        data_offsets()
        model_offset()
    except OSError as exc:
        return str(exc)
    return None
