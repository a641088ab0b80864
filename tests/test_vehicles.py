"""Every registered vehicle gets the same battery (Menagerie-style), and bad vehicle.toml
files give a clear error naming the file and the key.

The battery, per vehicle of :func:`auv_mj.vehicles.names`: its vehicle.toml validates, its
MJCF compiles with the declared body, joints and actuators, its inertial agrees with its
coefficients, it steps 1000 steps under random bounded inputs with no MuJoCo warning, and it
follows the analytic model (:func:`auv_mj.reference.open_loop`; a 6-DOF vehicle
:func:`auv_mj.dynamics6.open_loop6`) over a short open-loop run.
"""

from __future__ import annotations

import dataclasses
import math
import shutil
from pathlib import Path

import mujoco
import numpy as np
import pytest
from helpers import run_plant6

from auv_mj import callbacks, vehicles
from auv_mj.params import REMUS100, VehicleParams, read_toml
from auv_mj.plant import Plant, model_path
from auv_mj.reference import open_loop

NAMES = vehicles.names()
COEFFICIENTS = [f.name for f in dataclasses.fields(VehicleParams)]


def _raw_model(vehicle: vehicles.Vehicle) -> mujoco.MjModel:
    with callbacks.suspended():
        return mujoco.MjModel.from_xml_path(str(vehicle.mjcf))


# --- the battery, over every registered vehicle -------------------------------------------------


def test_remus100_is_registered_and_is_the_default():
    assert "remus100" in NAMES
    assert vehicles.get("remus100").params == REMUS100 == VehicleParams()
    assert model_path() == vehicles.get("remus100").mjcf
    assert Plant.load().vehicle is vehicles.get("remus100")


@pytest.mark.parametrize("name", NAMES)
def test_vehicle_toml_validates(name):
    v = vehicles.get(name)
    assert v.name == name and v.toml.is_file()
    assert vehicles.from_folder(v.folder) == v  # reads back identically
    assert v.description.strip() and "\n" not in v.description
    assert v.mjcf.is_file() and (v.hull_mesh is None or v.hull_mesh.is_file())
    assert sorted(v.sources) == sorted(COEFFICIENTS)
    assert all(s.strip() for s in v.sources.values())
    assert all(a.meaning.strip() and a.unit.strip() for a in v.actuators)


@pytest.mark.parametrize("name", NAMES)
def test_mjcf_loads_with_the_declared_body_joints_and_actuators(name):
    v = vehicles.get(name)
    raw = _raw_model(v)
    assert raw.body(v.body).id > 0
    assert tuple(raw.joint(i).name for i in range(raw.njnt)) == v.joints
    assert tuple(raw.actuator(i).name for i in range(raw.nu)) == v.actuator_names
    plant = Plant.load(vehicle=name)
    assert plant.vehicle is v and plant.params == v.params and plant.actuators == v.actuator_names
    scene = v.folder / "scene.xml"
    if scene.is_file():
        with callbacks.suspended():
            assert mujoco.MjModel.from_xml_path(str(scene)).body(v.body).id > 0


@pytest.mark.parametrize("name", NAMES)
def test_mjcf_inertial_agrees_with_the_coefficients(name):
    # The plant writes m and Iz into the compiled model anyway; the MJCF must not disagree,
    # so that the model opened bare in the viewer is the same vehicle.
    v = vehicles.get(name)
    raw = _raw_model(v)
    body = raw.body(v.body).id
    plant = Plant.load(vehicle=name)
    if v.six_dof:  # mass, centre of gravity and inertia about it from [hydrodynamics]
        six = v.hydrodynamics
        for model, rel in ((raw, 1e-5), (plant.model, 1e-12)):  # the MJCF rounds to 1e-5
            assert model.body_mass[body] == pytest.approx(six.m, rel=1e-12)
            assert model.body_ipos[body] == pytest.approx(six.r_g, abs=1e-12)
            assert np.allclose(model.body_iquat[body], (1, 0, 0, 0))
            assert model.body_inertia[body] == pytest.approx(np.diag(six.inertia_cg), rel=rel)
            assert model.opt.gravity == pytest.approx((0.0, 0.0, six.g))
        return
    assert raw.body_mass[body] == pytest.approx(v.params.m, rel=1e-12)
    assert raw.body_inertia[body, 2] == pytest.approx(v.params.Iz, rel=1e-12)
    assert plant.model.body_mass[body] == v.params.m
    assert plant.model.body_inertia[body, 2] == v.params.Iz


def _input_bounds(raw: mujoco.MjModel) -> np.ndarray:
    """(nu, 2) bounds: the MJCF's ctrlrange where limited, else +-10."""
    out = np.tile([-10.0, 10.0], (raw.nu, 1))
    limited = raw.actuator_ctrllimited.astype(bool)
    out[limited] = raw.actuator_ctrlrange[limited]
    return out


@pytest.mark.parametrize("name", NAMES)
def test_steps_1000_steps_under_random_bounded_inputs_without_warnings(name):
    v = vehicles.get(name)
    bounds = _input_bounds(_raw_model(v))
    plant = Plant.load(vehicle=name)
    rng = np.random.default_rng(3)
    plant.reset()
    with plant:
        for k in range(1000):
            if k % 50 == 0:
                plant.set_input(*rng.uniform(bounds[:, 0], bounds[:, 1]).tolist())
            plant.step()
    warnings = {
        mujoco.mjtWarning(i).name: w.number for i, w in enumerate(plant.data.warning) if w.number
    }
    assert warnings == {}
    assert np.all(np.isfinite(plant.data.qpos)) and np.all(np.isfinite(plant.data.qvel))
    assert np.any(plant.data.qvel != 0.0)  # the inputs did move it
    assert not callbacks.installed()


def _surge_yaw_map(raw: mujoco.MjModel, body: int) -> np.ndarray | None:
    """(nu, 2) B with (tau_u, tau_r) = ctrl @ B, if every actuator is a site motor at the body
    origin, aligned with the body, acting only in surge and yaw (what eqs. (1)-(3) take);
    else None."""
    rows = []
    for a in range(raw.nu):
        if raw.actuator_trntype[a] != mujoco.mjtTrn.mjTRN_SITE:
            return None
        site = raw.actuator_trnid[a, 0]
        aligned = np.allclose(raw.site_pos[site], 0) and np.allclose(
            raw.site_quat[site], (1, 0, 0, 0)
        )
        gear = raw.actuator_gear[a]
        if raw.site_bodyid[site] != body or not aligned or np.any(gear[[1, 2, 3, 4]] != 0):
            return None
        rows.append((gear[0], gear[5]))
    return np.array(rows)


@pytest.mark.parametrize("name", NAMES)
def test_follows_the_analytic_model_over_a_short_open_loop_run(name):
    v = vehicles.get(name)
    plant = Plant.load(vehicle=name, integrator="rk4", timestep=0.005, input_limits=None)
    gears = _surge_yaw_map(plant.model, plant.hydro.body)
    if not plant.hydro.planar or gears is None:
        pytest.skip("the analytic model of eqs. (1)-(3) is planar, with surge and yaw inputs")
    bounds = _input_bounds(_raw_model(v))
    rng = np.random.default_rng(11)
    dt, n, every = 0.005, 2000, 400  # 10 s, inputs switched every 2 s
    inputs = [rng.uniform(bounds[:, 0], bounds[:, 1]) * 0.5 for _ in range(n // every)]
    schedule = [(k * every * dt, *(u @ gears).tolist()) for k, u in enumerate(inputs)]

    def disturbance(t, nu):
        _, v_, r = nu
        return (1.0 + 0.5 * math.sin(0.3 * t), -2.0 * v_, 0.3 * math.cos(0.2 * t) - r)

    x0 = (0.5, -1.0, 0.3, 0.4, 0.05, -0.02)
    plant.reset(x0[:3], x0[3:])
    plant.set_disturbance(disturbance)
    states = np.empty((n + 1, 6))
    states[0] = plant.state
    with plant:
        for k in range(n):
            if k % every == 0:
                plant.set_input(*inputs[k // every].tolist())
            plant.step()
            states[k + 1] = plant.state
    t = np.arange(n + 1) * dt
    _, ref = open_loop(v.params, x0, schedule, n * dt, disturbance, t_eval=t)
    # RK4 at 5 ms: truncation error only (largest just after an input switch)
    assert np.max(np.hypot(*(states[:, :2] - ref[:, :2]).T)) < 1e-7  # m
    assert np.max(np.abs(states[:, 2:] - ref[:, 2:])) < 1e-7  # rad, m/s, rad/s


@pytest.mark.parametrize("name", [n for n in NAMES if vehicles.get(n).six_dof])
def test_six_dof_vehicle_follows_its_analytic_model_over_a_short_open_loop_run(name):
    """A 6-DOF vehicle against auv_mj.dynamics6 (Fossen's matrix form, SciPy) under random
    bounded inputs (rpm and fin commands switched every 2 s), from a moving, tilted state."""
    from auv_mj import dynamics6 as d6

    v = vehicles.get(name)
    c = v.hydrodynamics
    dt, n, every = 0.01, 1000, 200  # 10 s, RK4
    plant = Plant.load(vehicle=name, integrator="rk4", timestep=dt)
    rng = np.random.default_rng(5)
    limits = np.array((c.rpm_max, c.fin_max, c.fin_max))
    inputs = [rng.uniform(-1.0, 1.0, 3) * limits * (0.9, 0.5, 0.5) for _ in range(n // every)]
    inputs[0][0] = abs(inputs[0][0])  # start ahead
    schedule = [(k * every * dt, *u.tolist()) for k, u in enumerate(inputs)]
    x0 = dict(position=(1.0, -2.0, 10.0), attitude=(0.05, -0.1, 0.3),
              velocity=(1.2, 0.05, -0.02, 0.01, 0.02, -0.03), fins=(0.02, -0.01))  # fmt: skip
    t, states = run_plant6(plant, x0, schedule, dt, n * dt)
    _, ref = d6.open_loop6(c, d6.initial_state6(**x0), schedule, n * dt, t)
    # RK4 at 10 ms; the servo's rate limit switching inside a step dominates (remus100_6dof:
    # 3.8e-6 m and 1.2e-6 m/s measured)
    assert np.max(np.linalg.norm(states[:, :3] - ref[:, :3], axis=1)) < 1e-5  # m
    assert np.max(np.abs(states[:, d6.NU] - ref[:, d6.NU])) < 1e-5  # m/s, rad/s


# --- the registry ---------------------------------------------------------------------------


def test_unknown_name_lists_the_vehicles_and_suggests_one():
    with pytest.raises(
        ValueError, match=r"unknown vehicle 'remus10' \(did you mean 'remus100'\?\)"
    ):
        vehicles.get("remus10")
    with pytest.raises(ValueError, match=r"registered vehicles: .*remus100"):
        Plant.load(vehicle="nautilus")


@pytest.fixture
def own_copy(tmp_path):
    """A user's model folder: the REMUS 100 copied, renamed, with its sway added mass doubled."""
    folder = tmp_path / "my_auv"
    shutil.copytree(vehicles.get("remus100").folder, folder)
    toml = folder / "vehicle.toml"
    text = toml.read_text()
    text = text.replace('name = "remus100"', 'name = "my_auv"')
    text = text.replace("Y_vdot = { value = -35.5,", "Y_vdot = { value = -71.0,")
    toml.write_text(text)
    yield folder
    vehicles.unregister("my_auv")


def test_register_a_users_folder_and_run_it(own_copy):
    v = vehicles.register(own_copy)
    assert "my_auv" in vehicles.names() and vehicles.get("my_auv") is v
    assert v.params == REMUS100.replace(Y_vdot=-71.0) and v.folder == own_copy.resolve()
    assert vehicles.register(own_copy) == v  # the same again: no-op
    mine, ref = Plant.load(vehicle="my_auv"), Plant.load(REMUS100.replace(Y_vdot=-71.0))
    for p in (mine, ref):
        p.reset((0.0, 0.0, 0.3), (0.5, 0.1, 0.05))
        p.set_input(10.0, 1.0)
        p.step(300)
    assert mine.state == ref.state
    vehicles.unregister("my_auv")
    assert "my_auv" not in vehicles.names()


def test_a_taken_name_is_refused_unless_replaced(own_copy):
    toml = own_copy / "vehicle.toml"
    toml.write_text(toml.read_text().replace('name = "my_auv"', 'name = "remus100"'))
    with pytest.raises(ValueError, match="'remus100' is already registered"):
        vehicles.register(own_copy)
    assert vehicles.get("remus100").folder != own_copy.resolve()


def test_plant_refuses_an_mjcf_that_does_not_match_the_declaration(own_copy):
    toml = own_copy / "vehicle.toml"
    text = toml.read_text()
    (own_copy / "vehicle.toml").write_text(
        text.replace('joints = ["x", "y", "yaw"]', 'joints = ["x", "y", "psi"]')
    )
    with pytest.raises(ValueError, match=r"joints \['x', 'y', 'yaw'\] are not the joints"):
        Plant.load(vehicle=vehicles.from_folder(own_copy))
    toml.write_text(text.replace('body = "hull"', 'body = "fuselage"'))
    with pytest.raises(ValueError, match=r"declares body 'fuselage'.*does not have"):
        Plant.load(vehicle=vehicles.from_folder(own_copy))
    swapped = text.replace('name = "surge"', 'name = "TMP"').replace(
        'name = "yaw"', 'name = "surge"'
    )
    toml.write_text(swapped.replace('name = "TMP"', 'name = "yaw"'))
    with pytest.raises(ValueError, match=r"actuators \['surge', 'yaw'\] are not the actuators"):
        Plant.load(vehicle=vehicles.from_folder(own_copy))


# --- bad vehicle.toml files -------------------------------------------------------------------

GOOD = (vehicles.get("remus100").toml).read_text()


def _line(key: str) -> str:
    return next(line for line in GOOD.splitlines() if line.startswith(f"{key} ="))


def _set(key: str, line: str):
    """An edit of GOOD: the line of ``key`` replaced by ``line`` ("" drops it)."""
    return lambda s: s.replace(_line(key) + "\n", line + "\n" if line else "")


def _sub(old: str, new: str):
    return lambda s: s.replace(old, new)


BAD = [
    (_set("body", ""), r"missing key 'body'"),
    (_sub("body =", "bodyy ="), r"unknown key 'bodyy' \(did you mean 'body'\?\)"),
    (_set("joints", 'joints = "x"'), r"joints must be a list"),
    (_set("mjcf", "mjcf = 3"), r"mjcf must be a path"),
    (_set("mjcf", 'mjcf = "nope.xml"'), r"mjcf = 'nope.xml': no such file"),
    (_set("name", 'name = "my auv"'), r"name must be a string"),
    (_set("joints", 'joints = ["x", "x"]'), r"joints names 'x' twice"),
    (_set("joints", "joints = []"), r"joints must not be empty"),
    (_sub('unit = "N m"\n', ""), r"actuators\[1\] is missing 'unit'"),
    (_sub('unit = "N m"', 'units = "N m"'), r"actuators\[1\] has unknown key 'units'"),
    (_sub('unit = "N m"', "unit = 1"), r"actuators\[1\]\.unit must be a non-empty"),
    (_set("N_rr", ""), r"\[coefficients\] is missing N_rr"),
    (_sub("N_rr =", "Nrr ="), r"unknown coefficient 'Nrr' \(did you mean 'N_rr'\?\)"),
    (_set("m", "m = 30.58"), r"coefficients\.m must be a table \{ value"),
    (_set("m", "m = { value = 30.58 }"), r"coefficients\.m is missing 'source'"),
    (
        _set("m", 'm = { value = "30.58", source = "x" }'),
        r"coefficients\.m\.value must be a number",
    ),
    (_set("m", 'm = { value = true, source = "x" }'), r"coefficients\.m\.value must be a number"),
    (_set("m", 'm = { value = 1.0, source = "" }'), r"coefficients\.m\.source must be a non-empty"),
    (_set("m", 'm = { value = 1.0, source = "x", unit = "kg" }'), r"coefficients\.m has unknown"),
    (_set("m", 'm = { value = -1.0, source = "x" }'), r"\[coefficients\]: vehicle\.m and vehicle"),
    (_set("m", 'm = { value = nan, source = "x" }'), r"vehicle\.m must be a finite number"),
    (_sub("[coefficients]", "[coefficient]"), r"unknown key 'coefficient'"),
    (_set("m", "m = { value = 30.58, source = "), r"not valid TOML"),
]


@pytest.mark.parametrize("edit, match", BAD, ids=[m for _, m in BAD])
def test_a_bad_vehicle_toml_names_the_file_and_the_key(tmp_path, edit, match):
    folder = tmp_path / "bad"
    (folder / "assets").mkdir(parents=True)
    (folder / "remus100.xml").write_text("<mujoco/>")  # never compiled: reading is pure
    (folder / "assets" / "remus100_hull.obj").write_text("")
    text = edit(GOOD)
    assert text != GOOD
    (folder / "vehicle.toml").write_text(text)
    with pytest.raises(ValueError, match=match) as info:
        vehicles.from_folder(folder)
    assert str(folder / "vehicle.toml") in str(info.value)
    with pytest.raises(ValueError, match=match):
        vehicles.register(folder)
    assert "remus100" in vehicles.names() and len(vehicles.names()) == len(NAMES)


def test_a_folder_without_a_vehicle_toml_is_refused(tmp_path):
    with pytest.raises(ValueError, match=r"vehicle\.toml: no such file"):
        vehicles.from_folder(tmp_path)


def test_the_hull_mesh_is_optional(tmp_path):
    folder = tmp_path / "plain"
    folder.mkdir()
    (folder / "remus100.xml").write_text("<mujoco/>")
    (folder / "vehicle.toml").write_text(GOOD.replace(_line("hull_mesh"), ""))
    assert vehicles.from_folder(folder).hull_mesh is None


def test_the_defaults_of_vehicle_params_are_the_remus100_toml():
    # The one source of truth: VehicleParams() and fields(VehicleParams) read vehicle.toml.
    v = vehicles.get("remus100")
    defaults = {f.name: f.default for f in dataclasses.fields(VehicleParams)}
    assert defaults == dataclasses.asdict(v.params)
    assert all(type(x) is float for x in defaults.values())
    assert defaults["m"] == 30.58 and defaults["Y_vv"] == -131.0  # as the paper prints them
    assert Path(v.toml).read_text().count("source =") == len(COEFFICIENTS)


# --- variants (variant_of) ----------------------------------------------------------------------

VARIANTS = [n for n in NAMES if "variant_of" in read_toml(vehicles.get(n).toml)]


def test_the_six_dof_variants_are_registered():
    assert {"remus100_6dof_crossflow", "remus100_6dof_fodrea", "remus100_6dof_fin136"} <= set(
        VARIANTS
    )


@pytest.mark.parametrize("name", VARIANTS)
def test_a_variant_is_its_base_with_only_its_own_coefficients_changed(name):
    v = vehicles.get(name)
    base = vehicles.from_folder(v.folder / read_toml(v.toml)["variant_of"])
    own = read_toml(v.toml).get("hydrodynamics", {})
    assert own, f"{name} changes nothing"
    for key in ("mjcf", "hull_mesh", "body", "joints", "actuators", "params", "sources"):
        assert getattr(v, key) == getattr(base, key), key
    for f in dataclasses.fields(base.hydrodynamics):
        mine, theirs = getattr(v.hydrodynamics, f.name), getattr(base.hydrodynamics, f.name)
        if f.name in own:
            assert mine == own[f.name]["value"] and v.hydro_sources[f.name] == own[f.name]["source"]
        else:
            assert mine == theirs and v.hydro_sources[f.name] == base.hydro_sources[f.name]
    assert v.six_dof


def _variant(tmp_path, text: str) -> Path:
    folder = tmp_path / "variant"
    folder.mkdir()
    base = vehicles.get("remus100_6dof").folder
    (folder / "vehicle.toml").write_text(
        f'name = "v"\ndescription = "a variant"\nvariant_of = "{base}"\n' + text
    )
    return folder


def test_a_variant_changes_one_coefficient(tmp_path):
    folder = _variant(tmp_path, '[hydrodynamics]\nN_rr = { value = -10.0, source = "mine" }\n')
    v = vehicles.from_folder(folder)
    assert v.hydrodynamics == vehicles.get("remus100_6dof").hydrodynamics.replace(N_rr=-10.0)
    assert v.hydro_sources["N_rr"] == "mine" and v.folder == folder.resolve()


@pytest.mark.parametrize(
    "text, match",
    [
        ('body = "hull"\n', r"'body' is not allowed in a variant"),
        ('[hydrodynamics]\nNrr = { value = -1.0, source = "x" }\n', r"unknown coefficient 'Nrr'"),
        ("[hydrodynamics]\nN_rr = { value = -1.0 }\n", r"hydrodynamics\.N_rr is missing 'source'"),
        ('[hydrodynamics]\nm = { value = -1.0, source = "x" }\n', r"hydrodynamics\.m must be > 0"),
    ],
)
def test_a_bad_variant_names_the_file_and_the_key(tmp_path, text, match):
    folder = _variant(tmp_path, text)
    with pytest.raises(ValueError, match=match) as info:
        vehicles.from_folder(folder)
    assert str(folder / "vehicle.toml") in str(info.value)


def test_a_variant_of_a_planar_vehicle_is_refused(tmp_path):
    folder = tmp_path / "variant"
    folder.mkdir()
    (folder / "vehicle.toml").write_text(
        f'name = "v"\ndescription = "d"\nvariant_of = "{vehicles.get("remus100").folder}"\n'
    )
    with pytest.raises(ValueError, match="is not a 6-DOF vehicle"):
        vehicles.from_folder(folder)
