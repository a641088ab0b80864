"""Headless Rerun recordings (``.rrd``) of simulation runs, and their read-back summary: the
names every caller imports, from the modules that hold them.

- :mod:`auv_mj.viz.recording_layout`: what a recording holds and the viewer's layout (entity
  names, palette, where each signal is plotted, the blueprint).
- :mod:`auv_mj.viz.recording_writer`: :class:`RunRecorder`, one run block by block.
- :mod:`auv_mj.viz.recording_comparison`: :func:`write_comparison`, several runs in one file.
- :mod:`auv_mj.viz.recording_reader`: :func:`summarize` and :func:`describe`, the file read
  back without a viewer.

A run streams blocks of samples (``Mapping[str, np.ndarray]`` of equal-length 1-D float
arrays, SI units and radians) to a :class:`RunRecorder`, which appends them to a Rerun
recording file with ``send_columns`` (one call per signal per block, never one per sample)
and flushes after every block, so a run that dies midway leaves a readable file holding every
block logged so far. :func:`write_comparison` puts several finished runs in one recording,
one vehicle each in its own colour, sharing the plots. :func:`summarize` reads a file back
(``rerun.chunk.RrdReader``) for ``auv-mj replay`` when there is no display.

Nothing here spawns a viewer or opens a socket: the stream's only sink is the file
(``RecordingStream.save``). Open a recording with ``rerun FILE.rrd``.

Entity layout (single run; a comparison puts each run under ``/<vehicle>/``), all temporal
data on the ``sim_time`` timeline (a duration, s):

- ``world``: view coordinates (right-handed, z up; the paper's x, y plane, psi about z; a
  6-DOF run's world is NED: x forward (north), y right (east), z down).
- ``world/auv``: the body pose at every sample, ``Transform3D`` (translation (x, y, 0),
  rotation psi about z); ``world/auv/hull``: the hull mesh (static, logged once).
- ``world/desired``, ``world/actual``, ``world/reference``: the paths of (x_d, y_d), (x, y)
  and the reference point (x_r, y_r) of eq. (6). Every ``PATH_SAMPLES_PER_ROW`` samples add
  one row: the strip from the previous row's last point through those samples, at the time
  of its last sample. A path thus grows at (almost) sample resolution, each block costs
  O(its samples), and nothing is ever re-logged. The 3D view's visible time range
  (-inf, cursor] shows every strip up to the time cursor, while transforms stay latest-at
  (rerun-io/rerun#723), so the hull sits at the cursor's pose.
- ``world/desired_path``: the whole desired path as one static strip, logged by ``finish``.
- With an ocean current (not the paper; the run logs ``u_c``, ``v_c``):
  ``world/auv/current``, an arrow at the vehicle along the water's velocity at every sample
  (body frame, under the hull's transform; :data:`CURRENT_ARROW_SECONDS` m per m/s), and for
  a spatial current (``info["current"]["spatial"]``) ``world/current_field``, static arrows
  on a grid over the run's paths, logged by ``finish``.
- ``plots/...``: one ``Scalars`` entity per sample key (styled by a static ``SeriesLines``):
  ``errors/position`` (eta_e1, eta_e2, and l for CT), ``errors/heading`` (psi_e),
  ``inputs/surge`` and ``inputs/yaw`` (tau_u, tau_r with the constant series +-tau_max),
  ``observer/x`` and ``observer/y`` (the true Delta of eq. (13) beside the DO estimate),
  ``velocities`` (u, v, r), ``disturbances`` (tau_d1..3 of eq. (40)), ``controller``
  (tau_cu, tau_cr or s1, s2), ``pose/x``, ``pose/y``, ``pose/heading``, ``other/<key>``.
- ``text/info``, ``text/scenario``, ``text/metrics``, ``text/status`` (``TextDocument``,
  markdown); the status reads "running" until ``finish`` replaces it.

The blueprint (sent only by the owner of the stream) lays the views out like the paper's
Figures 3-6: the 3D view large on the left; position and heading error, surge force and yaw
moment, the DO estimate (CT), and the body velocities stacked on the right; a "Details" tab
with the disturbances, controller internals and pose; a "Text" tab with the documents.
"""

from __future__ import annotations

from auv_mj.viz.recording_comparison import COMPARISON_BLOCK, write_comparison
from auv_mj.viz.recording_layout import (
    APPLICATION_ID,
    CURRENT_ARROW_SECONDS,
    CURRENT_GRID,
    PALETTE,
    PATH_ROWS_PER_CHUNK,
    PATH_SAMPLES_PER_ROW,
    SIGNALS,
    TIMELINE,
)
from auv_mj.viz.recording_writer import FLUSH_TIMEOUT, RunRecorder, read_obj, writer_stuck

__all__ = [
    "APPLICATION_ID",
    "COMPARISON_BLOCK",
    "CURRENT_ARROW_SECONDS",
    "CURRENT_GRID",
    "FLUSH_TIMEOUT",
    "PALETTE",
    "PATH_ROWS_PER_CHUNK",
    "PATH_SAMPLES_PER_ROW",
    "SIGNALS",
    "TIMELINE",
    "RunRecorder",
    "read_obj",
    "write_comparison",
    "writer_stuck",
]


def __getattr__(name: str):
    # the reader (rerun's RrdReader and pyarrow.compute, 0.06 s to import) only for those who
    # read: `auv-mj run` writes a recording through this module and never reads one back
    if name in ("describe", "summarize"):
        from auv_mj.viz import recording_reader

        return getattr(recording_reader, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
