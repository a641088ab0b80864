"""A user's vehicle folder, broken in each way a user can break it, is refused before any
output is written: exit 2, one line naming the file and the field (``auv_mj.vehicle_check``
for the MJCF against its type, ``auv_mj.vehicles`` for the declaration, ``SixDofParams`` for
the signs of the coefficients). In this process: the folders are registered through the API
(``auv_mj.vehicles.register``), then run through ``auv_mj.cli.main``."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest
from helpers import one_line, run_cli

from auv_mj import vehicles
from auv_mj.paths import models_dir


def _copy(tmp_path: Path, name: str) -> tuple[Path, Path]:
    """Copies of the planar folder (``<name>_planar``) and the 6-DOF one (``<name>``, its
    nominal the copy), renamed so that they register beside the built-ins."""
    planar, six = tmp_path / "remus100", tmp_path / "six"
    shutil.copytree(models_dir() / "remus100", planar)
    shutil.copytree(models_dir() / "remus100_6dof", six)
    for folder, old, new in ((planar, "remus100", f"{name}_planar"), (six, "remus100_6dof", name)):
        toml = folder / "vehicle.toml"
        toml.write_text(toml.read_text().replace(f'name = "{old}"', f'name = "{new}"', 1))
    return planar, six


def _edit(path: Path, old: str, new: str) -> None:
    text = path.read_text()
    assert old in text, old
    path.write_text(text.replace(old, new, 1))


BODY = '<body name="hull" childclass="remus100">'
HULL_JOINTS = '<joint name="x" type="slide" axis="1 0 0"/>'

# (which folder, how it is broken, words of the one line)
BROKEN = {
    "garbage": ("planar", lambda p: (p / "remus100.xml").write_bytes(b"\x00\xff garbage"),
                ["mjcf remus100.xml does not compile"]),
    "html": ("planar", lambda p: (p / "remus100.xml").write_text("<html><body>hi</body></html>"),
             ["does not compile"]),
    "missing mesh": ("planar", lambda p: _edit(p / "remus100.xml", 'file="remus100_hull.obj"',
                                               'file="missing.obj"'),
                     ["does not compile", "missing.obj"]),
    "include": ("planar", lambda p: _edit(p / "remus100.xml", "<worldbody>",
                                          '<include file="nowhere.xml"/><worldbody>'),
                ["does not compile"]),
    "hinge for the free joint": ("six", lambda p: _edit(
        p / "remus100_6dof.xml", '<freejoint name="root"/>', '<joint name="root" type="hinge"/>'),
        ["a 6-DOF vehicle needs one free joint", "root (hinge)"]),
    "missing actuator": ("planar", lambda p: _edit(p / "remus100.xml", '<motor name="surge"',
                                                   '<!-- --><motor name="other"'),
                         ["actuators: declared ['surge', 'yaw']"]),
    "extra body": ("planar", lambda p: _edit(p / "remus100.xml", "</worldbody>",
                                             '<body name="extra"/></worldbody>'),
                   ["must hold one body, 'hull'", "'extra'"]),
    "not planar": ("planar", lambda p: _edit(p / "remus100.xml", HULL_JOINTS,
                                             '<joint name="x" type="slide" axis="1 1 0"/>'),
                   ["a planar vehicle needs slide x, slide y and hinge z"]),
}  # fmt: skip


@pytest.mark.parametrize("case", list(BROKEN))
def test_a_broken_vehicle_folder_is_exit_2_naming_it_before_any_output(tmp_path, case):
    which, breaks, words = BROKEN[case]
    name = "v" + str(abs(hash((case, str(tmp_path)))))[:8]
    planar, six = _copy(tmp_path, name)
    breaks(planar if which == "planar" else six)
    registered = []
    try:
        for folder in (planar, six):
            registered.append(vehicles.register(folder).name)
        target = f"{name}_planar" if which == "planar" else name
        scenario = "case1" if which == "planar" else "case1_6dof"
        out = tmp_path / "out"
        status, _, stderr = run_cli(
            ["run", scenario, "--set", f"vehicle.model={target}", "--set", "t_end=0.5",
             "--quiet", "--no-record", "--out", str(out)]
        )  # fmt: skip
        assert status == 2, stderr
        line = one_line(stderr)
        assert f"vehicle {target}" in line and all(w in line for w in words), line
        assert not out.exists()
    finally:
        for n in registered:
            vehicles.unregister(n)


def test_nominal_folders_pointing_at_each_other_are_one_error_not_a_recursion(tmp_path):
    planar, six = _copy(tmp_path, "loop")
    head, tables = (planar / "vehicle.toml").read_text().split("[[actuators]]", 1)
    tables = tables[: tables.index("[coefficients]")]  # the planar one now names the 6-DOF one
    (planar / "vehicle.toml").write_text(f'{head}nominal = "../six"\n[[actuators]]{tables}')
    with pytest.raises(ValueError, match="form a loop or a chain") as info:
        vehicles.from_folder(six)
    assert "\n" not in str(info.value)


@pytest.mark.parametrize(
    ("key", "value", "words"),
    [
        ("k_thrust", -1, "hydrodynamics.k_thrust must be >= 0"),
        ("rudder_lift", -9.64, "hydrodynamics.rudder_lift must be >= 0"),
        ("X_uu", 1.62, "hydrodynamics.X_uu must be <= 0 (damping dissipates energy)"),
        ("N_r", 3.0, "hydrodynamics.N_r must be <= 0"),
    ],
)
def test_a_coefficient_of_the_wrong_physical_sign_is_refused(tmp_path, key, value, words):
    out = tmp_path / "out"
    status, _, stderr = run_cli(
        ["run", "case1_6dof", "--set", f"hydrodynamics.{key}={value}", "--out", str(out)]
    )
    assert status == 2 and words in one_line(stderr)
    assert not out.exists()


def test_a_vehicle_toml_naming_a_missing_file_is_one_error_at_registration(tmp_path):
    planar, _ = _copy(tmp_path, "nomesh")
    (planar / "assets" / "remus100_hull.obj").unlink()
    with pytest.raises(ValueError, match=r"vehicle.toml: hull_mesh = .*: no such file") as info:
        vehicles.register(planar)
    assert "\n" not in str(info.value)
