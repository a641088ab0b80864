"""The REMUS 100 hull mesh: committed asset, geometry, displaced volume, MuJoCo loading."""

from __future__ import annotations

from pathlib import Path

import mujoco
import numpy as np
import pytest
import trimesh

from auv_mj import hull
from auv_mj.params import REMUS100, SEAWATER_DENSITY

LENGTH = 1.3327  # m, a + b + c - a_offset - c_offset (Prestero 2001)
DIAMETER = 0.191  # m


@pytest.fixture(scope="module")
def mesh() -> trimesh.Trimesh:
    return hull.build_mesh()


@pytest.fixture(scope="module")
def asset() -> trimesh.Trimesh:
    return trimesh.load(hull.ASSET_PATH, force="mesh")


def test_committed_asset_matches_regeneration() -> None:
    fresh = hull.obj_text(hull.build_mesh()).encode("ascii")
    assert hull.ASSET_PATH.read_bytes() == fresh
    assert len(fresh) < 1_000_000


def test_check_flags_a_stale_asset(tmp_path: Path) -> None:
    stale = tmp_path / "hull.obj"
    stale.write_bytes(hull.ASSET_PATH.read_bytes().replace(b"v 0.6", b"v 0.7", 1))
    assert not hull.asset_is_current(stale)
    assert not hull.asset_is_current(tmp_path / "missing.obj")
    assert hull.main(["--check"]) == 0


def test_asset_loads_as_the_built_mesh(mesh: trimesh.Trimesh, asset: trimesh.Trimesh) -> None:
    assert len(asset.faces) == len(mesh.faces)
    assert asset.volume == pytest.approx(mesh.volume, rel=1e-9)


@pytest.mark.parametrize("which", ["mesh", "asset"])
def test_watertight(which: str, request: pytest.FixtureRequest) -> None:
    m = request.getfixturevalue(which)
    assert m.is_watertight
    assert m.is_winding_consistent
    assert m.volume > 0.0  # outward normals


def test_dimensions_and_orientation(mesh: trimesh.Trimesh) -> None:
    length, width, height = mesh.extents
    assert length == pytest.approx(LENGTH, abs=1e-3)
    assert width == pytest.approx(DIAMETER, abs=1e-3)
    assert height == pytest.approx(DIAMETER, abs=1e-3)
    # the blunt nose (radius 0.039 m) points +x, the narrower tail (0.016 m) -x
    nose = mesh.vertices[mesh.vertices[:, 0] == mesh.bounds[1, 0]]
    tail = mesh.vertices[mesh.vertices[:, 0] == mesh.bounds[0, 0]]
    assert np.abs(nose[:, 1]).max() == pytest.approx(0.0388, abs=1e-3)
    assert np.abs(tail[:, 1]).max() == pytest.approx(0.0162, abs=1e-3)


def test_origin_at_centre_of_buoyancy(mesh: trimesh.Trimesh, asset: trimesh.Trimesh) -> None:
    np.testing.assert_allclose(mesh.center_mass, 0.0, atol=1e-6)
    np.testing.assert_allclose(asset.center_mass, 0.0, atol=1e-6)


def test_displaced_mass_near_rigid_mass(mesh: trimesh.Trimesh) -> None:
    displaced = mesh.volume * SEAWATER_DENSITY  # 32.39 kg with the default mesh
    assert displaced == pytest.approx(REMUS100.m, rel=0.10)


def test_volume_matches_profile_integral(mesh: trimesh.Trimesh) -> None:
    profile = hull.REMUS100_HULL
    x = np.linspace(0.0, profile.length, 200_001)
    volume = np.trapezoid(np.pi * profile.radius(x) ** 2, x)
    assert mesh.volume == pytest.approx(volume, rel=5e-3)


def test_profile_is_continuous_at_the_junctions() -> None:
    p = hull.REMUS100_HULL
    eps = 1e-9
    for x in (p.nose_end, p.tail_start):
        r_before, r_after = p.radius(np.array([x - eps, x + eps]))
        assert r_before == pytest.approx(p.d / 2, abs=1e-6)
        assert r_after == pytest.approx(p.d / 2, abs=1e-6)
    with pytest.raises(ValueError):
        p.radius(np.array([p.length + 1e-3]))


def test_mujoco_loads_the_mesh(mesh: trimesh.Trimesh) -> None:
    density = 1000.0  # kg/m^3
    xml = f"""
    <mujoco>
      <asset><mesh name="hull" file="{hull.ASSET_PATH}" inertia="exact"/></asset>
      <worldbody>
        <body name="hull">
          <freejoint/>
          <geom type="mesh" mesh="hull" density="{density}"/>
        </body>
      </worldbody>
    </mujoco>
    """
    model = mujoco.MjModel.from_xml_string(xml)
    body = model.body("hull")
    assert body.mass[0] / density == pytest.approx(mesh.volume, rel=1e-2)
    np.testing.assert_allclose(body.ipos, 0.0, atol=1e-5)
