"""REMUS 100 hull mesh, generated deterministically from the Myring profile.

Profile (Myring 1976, "A theoretical study of body drag in subcritical axisymmetric flow",
Aeronautical Quarterly 27(3); in the truncated form and with the REMUS 100 numbers of
Prestero 2001, "Verification of a six-degree of freedom simulation model for the REMUS
autonomous underwater vehicle", MIT/WHOI MSc thesis, Sec. 2, eqs. (2.1)/(2.2)), with ``x``
the axial distance aft of the (truncated) nose tip, in metres:

- nose, ``0 <= x <= a - a_offset``:
  ``r = (d/2) (1 - ((x + a_offset - a)/a)^2)^(1/n)``  (2.1)
- mid-body, ``a - a_offset <= x <= l_f``: ``r = d/2``, with ``l_f = a + b - a_offset``
- tail, ``l_f <= x <= L``:
  ``r = d/2 - (3d/(2c^2) - tan(theta)/c)(x - l_f)^2 + (d/c^3 - tan(theta)/c^2)(x - l_f)^3``  (2.2)

``L = a + b + c - a_offset - c_offset``. The untruncated tail (2.2) closes to a point at
``x = l_f + c`` with half-angle ``theta``; the offsets cut both ends flat, leaving discs of
radius about 0.039 m (nose) and 0.016 m (tail, where the propeller sits).
The form above is cross-checked against a public re-implementation of the Myring profile in
Prestero's notation (the thesis text itself is not quoted here); b, c and theta are
secondary-source values, and they reproduce Prestero's l_f = 0.828 m and L = 1.33 m.

The mesh is the profile revolved about the body x axis, nose at +x, origin at the volume
centroid (the centre of buoyancy, which the planar model puts at the CG). Vertices are
rounded to 1e-6 m and written by :func:`obj_text` with fixed formatting, so the committed
OBJ does not depend on trimesh's exporter and regenerates byte for byte.

``python -m auv_mj.hull`` rewrites the asset; ``python -m auv_mj.hull --check`` exits 1 if
the committed file differs from a fresh regeneration.
"""

from __future__ import annotations

import argparse
import math
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:  # trimesh (and the SciPy it imports) loads in 1.2 s: only to build the mesh
    import trimesh

from auv_mj import vehicles
from auv_mj.params import SEAWATER_DENSITY

ASSET_PATH = vehicles.get("remus100").hull_mesh
"""The committed hull mesh (Wavefront OBJ, metres, body frame): the ``hull_mesh`` of the
remus100 vehicle (``models/remus100/vehicle.toml``)."""

VERTEX_DECIMALS = 6  # vertices rounded to 1e-6 m before writing

# revolve() puts the profile's axial coordinate on z, nose tip at z = 0, tail toward +z.
# This proper rotation (det +1) maps z -> -x, so the nose points +x: x' = -z, y' = y, z' = x.
_REVOLVE_Z_TO_BODY_X = np.array(
    [
        [0.0, 0.0, -1.0, 0.0],
        [0.0, 1.0, 0.0, 0.0],
        [1.0, 0.0, 0.0, 0.0],
        [0.0, 0.0, 0.0, 1.0],
    ]
)


@dataclass(frozen=True)
class HullProfile:
    """Myring profile parameters of the REMUS 100 (Prestero 2001, Sec. 2; lengths in m).

    Attributes:
        a: nose length of the untruncated Myring body, m.
        a_offset: length cut off the nose tip, m.
        b: mid-body (cylinder) length, m.
        c: tail length of the untruncated Myring body, m.
        c_offset: length cut off the tail tip, m.
        n: nose shape exponent (2: elliptical nose).
        theta: tail half-angle at the untruncated tip, rad.
        d: maximum (mid-body) diameter, m.
    """

    a: float = 0.191
    a_offset: float = 0.0165
    b: float = 0.654
    c: float = 0.541
    c_offset: float = 0.0368
    n: float = 2.0
    theta: float = 0.436
    d: float = 0.191

    @property
    def nose_end(self) -> float:
        """Axial position of the nose/mid-body junction, m aft of the nose tip."""
        return self.a - self.a_offset

    @property
    def tail_start(self) -> float:
        """Axial position ``l_f`` of the mid-body/tail junction, m aft of the nose tip."""
        return self.a + self.b - self.a_offset

    @property
    def length(self) -> float:
        """Overall length ``L``, m."""
        return self.a + self.b + self.c - self.a_offset - self.c_offset

    def radius(self, x: np.ndarray) -> np.ndarray:
        """Hull radius (m) at axial positions ``x`` (m aft of the nose tip, in [0, L])."""
        x = np.asarray(x, dtype=np.float64)
        if np.any(x < 0.0) or np.any(x > self.length):
            raise ValueError(f"axial position outside [0, {self.length}] m")
        r = np.full_like(x, self.d / 2.0)
        nose = x < self.nose_end
        tail = x > self.tail_start
        r[nose] = self._nose_radius(x[nose])
        r[tail] = self._tail_radius(x[tail])
        return r

    def _nose_radius(self, x: np.ndarray) -> np.ndarray:
        """Prestero eq. (2.1), m."""
        u = (x + self.a_offset - self.a) / self.a
        return (self.d / 2.0) * (1.0 - u**2) ** (1.0 / self.n)

    def _tail_radius(self, x: np.ndarray) -> np.ndarray:
        """Prestero eq. (2.2), m."""
        s = x - self.tail_start
        tan_t = math.tan(self.theta)
        quadratic = 3.0 * self.d / (2.0 * self.c**2) - tan_t / self.c
        cubic = self.d / self.c**3 - tan_t / self.c**2
        return self.d / 2.0 - quadratic * s**2 + cubic * s**3


REMUS100_HULL = HullProfile()
"""The REMUS 100 hull (Prestero 2001)."""


def profile_points(profile: HullProfile, n_nose: int, n_tail: int) -> np.ndarray:
    """Closed half-outline of the hull as (radius, axial) rows, both in m.

    Runs from the nose tip on the axis (0, 0) along the hull surface to the tail on the
    axis (0, L): ``n_nose`` equal segments over the nose, one straight segment over the
    mid-body, ``n_tail`` equal segments over the tail. Axial is measured aft of the nose tip.
    """
    x_nose = np.linspace(0.0, profile.nose_end, n_nose + 1)
    x_tail = np.linspace(profile.tail_start, profile.length, n_tail + 1)
    x = np.concatenate([x_nose, x_tail])
    surface = np.column_stack([profile.radius(x), x])
    return np.vstack([[0.0, 0.0], surface, [0.0, profile.length]])


def build_mesh(
    profile: HullProfile = REMUS100_HULL,
    sections: int = 64,
    n_nose: int = 32,
    n_tail: int = 48,
) -> trimesh.Trimesh:
    """Watertight hull mesh in the body frame, m: x forward (nose +x), origin at the CB.

    ``sections`` is the number of facets around the axis (a multiple of 4 keeps the full
    diameter on both y and z); ``n_nose``, ``n_tail`` as in :func:`profile_points`.
    Vertices are rounded to ``VERTEX_DECIMALS`` so the mesh equals its OBJ file.
    """
    import trimesh  # deferred: only building the mesh needs trimesh (0.3 s to import)

    outline = profile_points(profile, n_nose, n_tail)
    mesh = trimesh.creation.revolve(outline, sections=sections, transform=_REVOLVE_Z_TO_BODY_X)
    mesh.apply_translation(-mesh.center_mass)
    vertices = np.round(mesh.vertices, VERTEX_DECIMALS) + 0.0  # + 0.0 turns -0.0 into 0.0
    return trimesh.Trimesh(vertices=vertices, faces=mesh.faces, process=False)


def obj_text(mesh: trimesh.Trimesh) -> str:
    """Wavefront OBJ text of ``mesh`` with fixed number formatting (vertices in m)."""
    header = (
        "# REMUS 100 hull: Myring profile (Prestero 2001), revolved.\n"
        "# Generated by `python -m auv_mj.hull`; do not edit.\n"
        "# Units m; body frame x forward (nose +x); origin at the centre of buoyancy.\n"
        f"# {len(mesh.vertices)} vertices, {len(mesh.faces)} triangles\n"
        "o remus100_hull\n"
    )
    k = VERTEX_DECIMALS
    vertex_lines = "".join(
        f"v {x:.{k}f} {y:.{k}f} {z:.{k}f}\n" for x, y, z in mesh.vertices.tolist()
    )
    face_lines = "".join(f"f {i} {j} {m}\n" for i, j, m in (mesh.faces + 1).tolist())
    return header + vertex_lines + face_lines


def write_asset(path: Path = ASSET_PATH) -> trimesh.Trimesh:
    """Regenerate the hull and write it to ``path`` as OBJ; return the mesh."""
    mesh = build_mesh()
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_bytes(obj_text(mesh).encode("ascii"))
    return mesh


def asset_is_current(path: Path = ASSET_PATH) -> bool:
    """True if ``path`` holds exactly the bytes a fresh regeneration would write."""
    return path.is_file() and path.read_bytes() == obj_text(build_mesh()).encode("ascii")


def _summary(path: Path, mesh: trimesh.Trimesh) -> str:
    volume = float(mesh.volume)
    return (
        f"{path}\n"
        f"  {len(mesh.vertices)} vertices, {len(mesh.faces)} triangles\n"
        f"  volume {volume:.6f} m^3, displaced mass {volume * SEAWATER_DENSITY:.3f} kg "
        f"at {SEAWATER_DENSITY:g} kg/m^3\n"
        f"  length {mesh.extents[0]:.6f} m, max diameter {mesh.extents[1]:.6f} m"
    )


def main(argv: list[str] | None = None) -> int:
    """Command line: regenerate the asset, or with ``--check`` verify it is current."""
    parser = argparse.ArgumentParser(
        prog="python -m auv_mj.hull", description=__doc__.split("\n")[0]
    )
    parser.add_argument(
        "--check",
        action="store_true",
        help="exit 1 if the committed asset differs from a fresh regeneration",
    )
    args = parser.parse_args(argv)
    if args.check:
        if not asset_is_current(ASSET_PATH):
            print(
                f"{ASSET_PATH} is missing or differs from a fresh regeneration; "
                "run `python -m auv_mj.hull` to rewrite it",
                file=sys.stderr,
            )
            return 1
        print(f"{ASSET_PATH} is up to date")
        return 0
    mesh = write_asset(ASSET_PATH)
    print(_summary(ASSET_PATH, mesh))
    return 0


if __name__ == "__main__":
    sys.exit(main())
