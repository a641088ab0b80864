"""MuJoCo's C API from numba-compiled code: the library, two entry points, raw memory.

The ``mujoco`` wheel ships ``libmujoco.so.<version>`` next to its Python bindings, which link
against that very file, so loading it again (``llvmlite.binding.load_library_permanently``)
gives compiled code the same functions and the same process-global ``mjcb_control`` the
bindings use. Compiled functions call ``mj_step`` and ``mj_fwdActuation`` by symbol name
(``numba.types.ExternalFunction``), which keeps them cacheable on disk.

Compiled code reads a few struct fields directly (:func:`offsets`: the model's custom
numeric data, the data's time and two warning counters), whose byte offsets are found once
per process by looking for known values in probes (each checked on a second probe with other
values); everything else it reads
(``qpos``, ``qvel``, the force arrays) it gets as addresses from a per-simulation context
array (:mod:`auv_mj.native.hydro`). No offsets are hard-coded, so a MuJoCo release that moves
the fields still works, and one that the probe cannot read makes :func:`problem` say so.
"""

from __future__ import annotations

import contextlib
import functools
import hashlib
import os
import sys
import tempfile
import threading
from collections.abc import Iterator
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


_PROBE = """<mujoco><custom><numeric name="probe" size="{n}"/></custom><worldbody><body>
<joint type="slide"/><geom size="0.1" mass="1"/></body></worldbody></mujoco>"""
_SCAN_DATA = 1 << 20  # bytes: mjData's fixed part (solver statistics, timers) is ~170 KB
_SCAN_MODEL = 1 << 15  # bytes: mjModel's fixed part is a few KB
_PAGE = 4096


def _memory(address: int, nbytes: int) -> np.ndarray:
    """Up to ``nbytes`` of this process's memory from ``address``, as bytes, stopping at the
    first page that is not mapped. Read through ``/proc/self/mem``, which reports an unmapped
    page as an error where a plain read would crash the process: the probes scan past the end
    of a struct whose size they do not know (an allocation that large may be its own mapping)."""
    chunks = []
    with open("/proc/self/mem", "rb", buffering=0) as mem:
        start = address
        end = address + nbytes
        while start < end:
            stop = min(end, (start // _PAGE + 1) * _PAGE)
            try:
                chunk = os.pread(mem.fileno(), stop - start, start)
            except OSError:
                break
            if not chunk:
                break
            chunks.append(chunk)
            start += len(chunk)
    data = b"".join(chunks)
    return np.frombuffer(data[: len(data) // 8 * 8], dtype=np.uint8)


def _probe(n: int, time_value: float, warnings: tuple[int, int]):
    model = mujoco.MjModel.from_xml_string(_PROBE.format(n=n))
    data = mujoco.MjData(model)
    data.time = time_value
    bad_pos, bad_acc = mujoco.mjtWarning.mjWARN_BADQPOS, mujoco.mjtWarning.mjWARN_BADQACC
    data.warning[int(bad_pos)].number = warnings[0]
    data.warning[int(bad_acc)].number = warnings[1]
    m = _memory(model._address, _SCAN_MODEL)
    d = _memory(data._address, _SCAN_DATA)
    m32, m64 = m.view(np.int32), m.view(np.int64)
    d32, d64 = d.view(np.int32), d.view(np.float64)

    def where(words, value, size):
        return {size * int(i) for i in np.flatnonzero(words == value)}

    return {
        "nnumericdata": where(m32, n, 4),
        "numeric_data": where(m64, model.numeric_data.ctypes.data, 8),
        "time": where(d64, time_value, 8),
        "bad_qpos": where(d32, warnings[0], 4),
        "bad_qacc": where(d32, warnings[1], 4),
    }


@functools.cache
def offsets() -> dict[str, int]:
    """Byte offsets of the fields compiled code reads: ``mjModel.nnumericdata`` and
    ``mjModel.numeric_data`` (the pointer), ``mjData.time`` and the counts of MuJoCo's
    bad-position and bad-acceleration warnings. Each is the one offset two probes with
    different, unusual values agree on; OSError if any is not found exactly once."""
    first = _probe(1237, 1234.5678125, (918273645, 987654321))
    second = _probe(2741, 8765.4321875, (192837465, 123456789))
    found = {}
    for name in first:
        hits = first[name] & second[name]
        if len(hits) != 1:
            raise OSError(
                f"could not locate {name} in MuJoCo {mujoco.__version__}'s structs "
                f"(candidates {sorted(hits)})"
            )
        found[name] = hits.pop()
    return found


COMPILE_NOTICE_AFTER = 2.0
"""s a :func:`compile_lock` block may take before :func:`compile_notice` says the compiled code
is being built: loading it from numba's cache takes well under a second, building it 10 to 30 s."""
_NOTICED = threading.Event()  # said once per process


COMPILE_NOTICE = (
    "auv-mj: building the compiled code (the first run after installing, of a new controller "
    "or after a change to its sources; up to about half a minute, once)"
)
"""The line a long compile prints on stderr (an informational line, not an error)."""


def compile_notice(after: float | None = None) -> threading.Timer:
    """A started timer that, unless cancelled within ``after`` s (default
    :data:`COMPILE_NOTICE_AFTER`), prints one line on stderr saying the compiled code is being
    built (once per process)."""

    def say() -> None:
        if not _NOTICED.is_set():
            _NOTICED.set()
            with contextlib.suppress(OSError, ValueError):
                print(COMPILE_NOTICE, file=sys.stderr, flush=True)

    timer = threading.Timer(COMPILE_NOTICE_AFTER if after is None else after, say)
    timer.daemon = True
    timer.start()
    return timer


@contextlib.contextmanager
def compile_lock() -> Iterator[None]:
    """Hold an exclusive inter-process lock while numba compiles or loads its on-disk cache.

    numba's cache is not safe when several processes write it at once (numba issues #4807,
    #10128: a process may load another's half-written entry and crash), which is exactly what
    the first run after installing does in a sweep on processes or a Dask cluster. One process
    compiles and writes; the others wait, then load the finished entries. A lock file per user
    and installation in the temporary folder; where ``fcntl`` does not exist (Windows) there is
    no lock. A block that lasts longer than a cache load says so on stderr
    (:func:`compile_notice`)."""
    notice = compile_notice()
    try:
        with _file_lock():
            yield
    finally:
        notice.cancel()


@contextlib.contextmanager
def _file_lock() -> Iterator[None]:
    try:
        import fcntl
    except ImportError:  # pragma: no cover - not on the platforms CI runs
        yield
        return
    here = str(Path(__file__).resolve().parent).encode()
    name = f"auv_mj_native_{os.getuid()}_{hashlib.sha256(here).hexdigest()[:12]}.lock"
    with open(Path(tempfile.gettempdir()) / name, "a") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(lock, fcntl.LOCK_UN)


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
    if not Path("/proc/self/mem").exists():
        return "the struct probes read /proc/self/mem, which this system does not have"
    try:
        load_library()
        offsets()
    except OSError as exc:
        return str(exc)
    return None
