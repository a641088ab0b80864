"""Ocean currents (not the paper): the physics of nu_r = nu - nu_c, the kinds, the scenario
table, the Python-loop fallback and what the outputs show.

The physics tests fail if the model is wrong: Galilean invariance in a uniform current (the
relative motion is the still-water motion, the earth path shifted by c t), a hull at rest
drifting up to the water's velocity, MuJoCo against SciPy on the analytic model with a
time-varying and a spatial current (errors and orders), the planar and general handlers
against each other, and a zero current against still water bit for bit.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest
from helpers import FREE_HULL

from auv_mj import currents, simulation
from auv_mj.currents import ConstantCurrent, GaussMarkovCurrent, GridCurrent, ShearCurrent
from auv_mj.dynamics import derivative, kinetic_energy
from auv_mj.params import REMUS100
from auv_mj.plant import Plant
from auv_mj.reference import open_loop
from auv_mj.scenario import ScenarioError, load

GM = {
    **currents.get("gauss_markov").keys,
    "speed": 0.3, "direction": 1.0, "sigma_speed": 0.05, "sigma_direction": 0.1,
    "speed_max": 0.8, "mu_speed": 0.1, "mu_direction": 0.1,
}  # fmt: skip


def gm_field(t_end: float = 60.0) -> GaussMarkovCurrent:
    return GaussMarkovCurrent(GM, t_end)


def shear_field() -> ShearCurrent:
    return ShearCurrent(0.25, 0.6, 0.02, (1.0, -3.0))


def grid_file(tmp_path, rows=None, header="x,y,u_c,v_c"):
    path = tmp_path / "grid.csv"
    if rows is None:
        rows = [
            (x, y, 0.2 + 0.01 * y, 0.05 * math.sin(0.1 * x))
            for y in np.linspace(-30.0, 30.0, 7)
            for x in np.linspace(-20.0, 60.0, 9)
        ]
    path.write_text(header + "\n" + "\n".join(",".join(repr(float(q)) for q in r) for r in rows))
    return path


def run_open(plant: Plant, field, x0, inputs, dt, t_end, general=False):
    """Step ``plant`` with ``field``; returns (t, states (n+1, 6))."""
    plant.model.opt.timestep = dt
    if general:
        plant.hydro.handler = plant.hydro.general
    plant.set_current_field(field)
    plant.set_disturbance(None)
    plant.reset(x0[:3], x0[3:])
    plant.set_input(*inputs)
    n = round(t_end / dt)
    out = np.empty((n + 1, 6))
    out[0] = plant.state
    with plant:
        for k in range(n):
            if field is not None:
                field.hold(k * dt)  # as the closed loop does at every step
            plant.step()
            out[k + 1] = plant.state
    return np.arange(n + 1) * dt, out


# --- Galilean invariance -------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("integrator", "general"), [("rk4", False), ("euler", False), ("rk4", True)]
)
def test_uniform_current_is_galilean_relative_motion_is_still_water_motion(integrator, general):
    """Uncontrolled (constant inputs) in a uniform constant current: nu_r(t) equals the
    still-water nu(t) and the earth path is the still-water path shifted by V_c t, to 1e-9."""
    field = ConstantCurrent(0.35, 2.2)
    vx, vy = field.sample(0.0, 0.0, 0.0)[:2]
    x0 = (3.0, -1.0, 0.4, 0.8, 0.1, 0.05)
    c, s = math.cos(x0[2]), math.sin(x0[2])
    moving = (*x0[:3], x0[3] + c * vx + s * vy, x0[4] - s * vx + c * vy, x0[5])
    t, still = run_open(
        Plant.load(integrator=integrator), None, x0, (12.0, 1.5), 0.01, 30.0, general
    )
    _, cur = run_open(Plant.load(integrator=integrator), field, moving, (12.0, 1.5), 0.01, 30.0,
                      general)  # fmt: skip
    np.testing.assert_allclose(cur[:, 0] - vx * t, still[:, 0], rtol=0, atol=1e-9)
    np.testing.assert_allclose(cur[:, 1] - vy * t, still[:, 1], rtol=0, atol=1e-9)
    np.testing.assert_allclose(cur[:, 2], still[:, 2], rtol=0, atol=1e-9)
    cp, sp = np.cos(cur[:, 2]), np.sin(cur[:, 2])
    np.testing.assert_allclose(cur[:, 3] - (cp * vx + sp * vy), still[:, 3], rtol=0, atol=1e-9)
    np.testing.assert_allclose(cur[:, 4] - (-sp * vx + cp * vy), still[:, 4], rtol=0, atol=1e-9)
    np.testing.assert_allclose(cur[:, 5], still[:, 5], rtol=0, atol=1e-9)
    assert np.ptp(still[:, 2]) > 1.0  # it turned: the body frame rotated through the current


def test_the_analytic_model_is_galilean_in_a_uniform_current():
    field = ConstantCurrent(0.4, -0.7)
    vx, vy = field.sample(0.0, 0.0, 0.0)[:2]
    rng = np.random.default_rng(3)
    for _ in range(20):
        x, y, psi, u, v, r = rng.normal(size=6) * (10, 10, 3, 1, 0.3, 0.2)
        c, s = math.cos(psi), math.sin(psi)
        shifted = (x, y, psi, u + c * vx + s * vy, v - s * vx + c * vy, r)
        still = derivative((x, y, psi, u, v, r), 10.0, 2.0, (1.0, -2.0, 0.5), REMUS100)
        moved = derivative(shifted, 10.0, 2.0, (1.0, -2.0, 0.5), REMUS100, field, 3.0)
        # earth velocity shifted by V_c; the body-frame rate of nu = nu_r_dot + nu_c_dot
        assert moved[:2] - still[:2] == pytest.approx((vx, vy), abs=1e-14)
        rot = (r * (-s * vx + c * vy), -r * (c * vx + s * vy))  # nu_c_dot = -S(r) nu_c
        assert moved[3:5] - still[3:5] == pytest.approx(rot, abs=1e-12)
        assert moved[5] == pytest.approx(still[5], abs=1e-13)


# --- a hull at rest drifts with the water ---------------------------------------------------------


@pytest.mark.parametrize("general", [False, True])
def test_a_hull_at_rest_with_no_thrust_drifts_up_to_the_current(general):
    field = ConstantCurrent(0.3, 0.9)
    vx, vy = field.sample(0.0, 0.0, 0.0)[:2]
    plant = Plant.load(integrator="rk4")
    _, states = run_open(plant, field, (0.0, 0.0, 0.2, 0.0, 0.0, 0.0), (0.0, 0.0), 0.02, 60.0,
                         general)  # fmt: skip
    psi, u, v, r = states[:, 2], states[:, 3], states[:, 4], states[:, 5]
    c, s = np.cos(psi), np.sin(psi)
    ground = np.column_stack((c * u - s * v, s * u + c * v))
    ur, vr = u - (c * vx + s * vy), v - (-s * vx + c * vy)
    energy = kinetic_energy(ur, vr, r, REMUS100)  # relative kinetic energy: dissipated only
    assert np.all(np.diff(energy) <= 1e-12)
    assert energy[0] > 1.0 and energy[-1] < 1e-10
    np.testing.assert_allclose(ground[-1], (vx, vy), atol=1e-5)
    assert np.all(np.hypot(*ground.T) <= 0.3 + 1e-9)  # never faster than the water


# --- MuJoCo against SciPy ------------------------------------------------------------------------

X0 = (0.0, -2.0, 0.3, 0.6, 0.05, 0.02)
INPUTS = (15.0, 1.0)


def _error(field, dt, t_end=40.0):
    plant = Plant.load(integrator="rk4")
    t, mj = run_open(plant, field, X0, INPUTS, dt, t_end)
    _, ref = open_loop(REMUS100, X0, [(0.0, *INPUTS)], t_end, None, t_eval=t, current=field)
    return float(np.max(np.hypot(mj[:, 0] - ref[:, 0], mj[:, 1] - ref[:, 1])))


@pytest.mark.parametrize("make", [gm_field, shear_field], ids=["gauss_markov", "shear"])
def test_mujoco_matches_the_analytic_model_in_a_varying_current_at_fourth_order(make):
    field = make()
    errors = [_error(field, dt) for dt in (0.2, 0.1, 0.05)]
    orders = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    assert np.all((orders > 3.6) & (orders < 4.8)), (errors, orders)
    assert _error(field, 0.01) < 1e-7
    # the current matters: without it the same history ends metres away
    plant = Plant.load(integrator="rk4")
    _, with_it = run_open(plant, field, X0, INPUTS, 0.05, 40.0)
    _, without = run_open(plant, None, X0, INPUTS, 0.05, 40.0)
    assert np.hypot(*(with_it[-1, :2] - without[-1, :2])) > 2.0


def test_mujoco_matches_the_analytic_model_in_a_gridded_field(tmp_path):
    field = GridCurrent(*currents.read_grid(grid_file(tmp_path)))
    # bilinear: the gradient jumps at cell edges, where a step's local error is O(dt^2) with a
    # constant set by where the edge falls in the step, so halving ratios scatter (measured
    # 7.1e-6, 3.6e-5, 2.8e-5, 4.8e-6 m at dt = 40, 20, 10, 5 ms); the error stays small
    assert _error(field, 0.01) < 1e-4


# --- the planar and general handlers ------------------------------------------------------------


def test_planar_and_general_handlers_agree_with_currents_on(tmp_path):
    rng = np.random.default_rng(11)
    plant = Plant.load(input_limits=None)
    fields = [gm_field(100.0), shear_field(), GridCurrent(*currents.read_grid(grid_file(tmp_path)))]
    from auv_mj.disturbances import Disturbance, DisturbanceParams

    for k in range(24):
        x = rng.normal(size=6) * (20, 20, 3, 1, 0.5, 0.5)
        plant.reset(x[:3], x[3:], time=float(rng.uniform(0, 90)))
        plant.set_current_field(fields[k % 3])
        # eq. (40) through its of_f shortcut (planar) and through tau_d(t, nu) (general)
        plant.set_disturbance(Disturbance(DisturbanceParams(seed=k), plant.params, 100.0))
        plant.set_input(*rng.normal(size=2) * 20)
        out = []
        for handler in (plant.hydro.handler, plant.hydro.general):
            mujoco.mj_forward(plant.model, plant.data)
            handler(plant.model, plant.data)
            out.append(plant.data.qfrc_passive.copy())
        np.testing.assert_allclose(out[0], out[1], rtol=1e-10, atol=1e-10)


def test_a_free_joint_hull_in_a_shear_current_follows_the_planar_model(tmp_path):
    path = tmp_path / "free.xml"
    path.write_text(FREE_HULL.format(x=0, y=-2, psi=0.3))
    plant = Plant.load(path=path)
    assert not plant.hydro.planar
    field = shear_field()
    plant.set_current_field(field)
    plant.reset(velocity=(X0[3], X0[4], 0.0, 0.0, 0.0, X0[5]))
    plant.set_input(*INPUTS)
    plant.step(2000)
    _, ref = open_loop(REMUS100, X0, [(0.0, *INPUTS)], 20.0, None, current=field)
    qpos = plant.data.qpos
    np.testing.assert_allclose(qpos[:2], ref[-1, :2], atol=1e-6)
    assert abs(math.remainder(2.0 * math.atan2(qpos[6], qpos[3]) - ref[-1, 2], 2 * math.pi)) < 1e-6


# --- a zero current is still water, bit for bit -------------------------------------------------


def _case(overrides, t_end=25.0):
    return load("case1", [("t_end", t_end), *overrides])


@pytest.mark.parametrize(
    "zero",
    [
        [("current.kind", "constant"), ("current.speed", 0.0)],
        [("current.kind", "shear"), ("current.speed", 0.0), ("current.shear", 0.0)],
    ],
    ids=["constant", "shear"],
)
def test_a_zero_current_reproduces_still_water_bit_for_bit(zero):
    still = simulation.run(_case([]))
    calm = simulation.run(_case(zero))
    assert still.engine == calm.engine == ("native", "native")
    names = simulation.columns_for("ct")
    assert simulation.columns_for(_case(zero))[: len(names)] == names
    for name in names:
        assert still.columns[name].tobytes() == calm.columns[name].tobytes(), name
    assert not np.any(calm.columns["u_c"]) and not np.any(calm.columns["tau_c2"])


def test_runs_without_a_current_keep_their_columns_and_engines():
    scenario = _case([])
    assert not scenario.has_current and scenario.table["current"] == {"kind": "none"}
    assert simulation.columns_for(scenario) == simulation.columns_for("ct")
    assert simulation.loop_engine(scenario) == "native"
    cur = _case([("current.kind", "constant")])
    assert simulation.loop_engine(cur) == "native" and simulation.hydro_engine(cur) == "native"
    assert simulation.columns_for(cur)[-6:] == ("u_c", "v_c", "tau_c1", "tau_c2", "tau_c3", "crab")


def test_the_logged_current_force_is_what_the_plant_applies():
    """The body-frame tau_c logged = M (nu_dot in the current - nu_dot in still water) at the
    same state, and CT's true Delta includes it (the DO's target)."""
    scenario = _case([("current.kind", "constant"), ("current.speed", 0.2),
                      ("current.direction", math.pi / 2)], t_end=10.0)  # fmt: skip
    res = simulation.run(scenario)
    col = res.columns
    field = scenario.current_field()
    k = len(col["t"]) // 2
    state = [col[n][k] for n in ("x", "y", "psi", "u", "v", "r")]
    tau = (col["tau_u"][k], col["tau_r"][k])
    tau_d = (col["tau_d1"][k], col["tau_d2"][k], col["tau_d3"][k])
    with_c = derivative(state, *tau, tau_d, REMUS100, field, col["t"][k])
    without = derivative(state, *tau, tau_d, REMUS100)
    m = (REMUS100.m11, REMUS100.m22, REMUS100.m33)
    expected = [mi * (a - b) for mi, a, b in zip(m, with_c[3:], without[3:], strict=True)]
    got = [col[n][k] for n in ("tau_c1", "tau_c2", "tau_c3")]
    np.testing.assert_allclose(got, expected, rtol=1e-9, atol=1e-9)
    assert abs(col["v_c"][k]) > 0.1  # a cross-current in the body frame


# --- the kinds ---------------------------------------------------------------------------------


def test_every_kind_is_registered_and_the_registry_takes_new_ones():
    assert set(currents.KINDS) >= {"none", "constant", "gauss_markov", "shear", "grid"}
    kind = currents.CurrentKind(
        "test_tide", {"speed": 0.1}, "test", lambda t, b: t,
        lambda t, t_end: ConstantCurrent(float(t["speed"]), 0.0),
    )  # fmt: skip
    currents.register_current(kind)
    try:
        scenario = _case([("current.kind", "test_tide"), ("current.speed", 0.3)])
        assert scenario.current_field().sample(0, 0, 0)[0] == 0.3
    finally:
        del currents.KINDS["test_tide"]


def test_gauss_markov_is_seeded_bounded_and_continuous():
    a, b = gm_field(500.0), gm_field(500.0)
    assert np.array_equal(a.speeds, b.speeds)
    other = GaussMarkovCurrent({**GM, "seed": 2}, 500.0)
    assert not np.array_equal(a.speeds, other.speeds)
    assert a.speeds.min() >= GM["speed_min"] and a.speeds.max() <= GM["speed_max"]
    assert np.abs(a.directions - GM["direction"]).max() <= GM["direction_span"]
    assert np.ptp(a.speeds) > 0.05  # it does vary
    # continuous in t, and its rate is the derivative of its value
    for t in (0.5, 7.3, 250.4):
        s0, s1 = a.sample(t - 1e-6, 0, 0), a.sample(t + 1e-6, 0, 0)
        assert (s1[0] - s0[0]) / 2e-6 == pytest.approx(a.sample(t, 0, 0)[2], rel=1e-4, abs=1e-9)
    k = 12.0  # a knot: value continuous across it
    assert a.sample(k - 1e-9, 0, 0)[0] == pytest.approx(a.sample(k + 1e-9, 0, 0)[0], abs=1e-9)


@pytest.mark.parametrize("make", [shear_field, "grid"])
def test_spatial_gradients_are_the_derivatives_of_the_field(make, tmp_path):
    field = GridCurrent(*currents.read_grid(grid_file(tmp_path))) if make == "grid" else make()
    for x, y in ((3.3, 4.1), (-7.2, 12.9), (41.0, -22.5)):
        s = field.sample(0.0, x, y)
        h = 1e-6
        dx = [
            (a - b) / (2 * h)
            for a, b in zip(field.sample(0, x + h, y), field.sample(0, x - h, y), strict=True)
        ]
        dy = [
            (a - b) / (2 * h)
            for a, b in zip(field.sample(0, x, y + h), field.sample(0, x, y - h), strict=True)
        ]
        assert (s[4], s[6]) == pytest.approx((dx[0], dx[1]), abs=1e-6)
        assert (s[5], s[7]) == pytest.approx((dy[0], dy[1]), abs=1e-6)
        vx, vy = field.velocity(0.0, np.array([x]), np.array([y]))
        assert (vx[0], vy[0]) == pytest.approx(s[:2], abs=1e-12)


def test_a_grid_interpolates_bilinearly_and_follows_its_rule_outside(tmp_path):
    rows = [
        (0.0, 0.0, 0.0, 1.0),
        (10.0, 0.0, 1.0, 1.0),
        (0.0, 5.0, 2.0, 1.0),
        (10.0, 5.0, 5.0, 1.0),
    ]
    path = grid_file(tmp_path, rows)
    field = GridCurrent(*currents.read_grid(path))
    assert field.sample(0, 5.0, 2.5)[0] == pytest.approx(2.0)  # the mean of the corners
    assert field.sample(0, 10.0, 5.0)[0] == 5.0
    # clamp (default): the nearest edge value, outward gradient zero
    assert field.sample(0, 30.0, 2.5)[:2] == pytest.approx(field.sample(0, 10.0, 2.5)[:2])
    assert field.sample(0, 30.0, 2.5)[4] == 0.0 and field.sample(0, 30.0, 2.5)[5] != 0.0
    zero = GridCurrent(*currents.read_grid(path), outside="zero")
    assert zero.sample(0, -1.0, 2.0) == (0.0,) * 8
    assert zero.sample(0, 1.0, 2.0)[1] == pytest.approx(1.0)


# --- scenario input ---------------------------------------------------------------------------


def test_current_scenarios_resolve_and_a_grid_path_is_made_absolute(tmp_path):
    path = grid_file(tmp_path)
    toml = tmp_path / "s.toml"
    toml.write_text('name = "g"\nt_end = 10.0\n[current]\nkind = "grid"\nfile = "grid.csv"\n')
    scenario = load(toml)
    assert scenario.table["current"]["file"] == str(path.resolve())
    assert isinstance(scenario.current_field(), GridCurrent)
    again = load(tmp_path / "s.toml")
    assert again.to_toml() == scenario.to_toml()
    for name in ("case1_current", "case2_current"):
        s = load(name)
        assert s.has_current and "not the paper" in s.table["description"]


BAD = [
    ([("current.kind", "tidal")], "'current.kind' must be one of constant, gauss_markov, grid"),
    ([("current.kind", "constant"), ("current.speed", -0.1)], "'current.speed' must be a speed in"),
    ([("current.kind", "constant"), ("current.speed", math.nan)],
     "'current.speed' must be a finite"),
    ([("current.kind", "constant"), ("current.speed", 100.0)], "'current.speed' must be a speed"),
    ([("current.speed", 0.2)], "'current.speed' is a key of current kind constant"),
    ([("current.kind", "shear"), ("current.shear", 3.0)], "'current.shear' must be a finite"),
    ([("current.kind", "gauss_markov"), ("current.speed", 0.9)],
     r"'current.speed' must lie within \[current.speed_min, current.speed_max\]"),
    ([("current.kind", "gauss_markov"), ("current.sample_time", 0.0)], "'current.sample_time'"),
    ([("current.kind", "gauss_markov"), ("current.seed", -1)], "'current.seed' must be"),
    ([("current.kind", "grid")], "'current.file' must name a CSV"),
    ([("current.kind", "grid"), ("current.file", "/nonexistent.csv")], "'current.file': .*no such"),
    ([("current.kind", "grid"), ("current.outside", "wrap")], "'current.outside' must be one of"),
]  # fmt: skip


@pytest.mark.parametrize(("overrides", "message"), BAD)
def test_bad_current_input_is_one_line_naming_the_field(overrides, message):
    with pytest.raises(ScenarioError, match=message) as info:
        _case(overrides)
    assert "\n" not in str(info.value)


def _grid_rows():
    return [(x, y, 0.1, 0.0) for y in (0.0, 1.0, 2.0) for x in (0.0, 1.0, 2.0)]


@pytest.mark.parametrize(
    ("rows", "header", "message"),
    [
        (_grid_rows()[:-1], "x,y,u_c,v_c", r"not a grid \(a hole\): 1 of the 3 x 3 points"),
        ([*_grid_rows(), (1.0, 1.0, 0.0, 0.0)], "x,y,u_c,v_c", "appears 2 times"),
        ([(0.0, 0.0, 0.1, 0.0), (1.0, 0.0, 0.1, 0.0)], "x,y,u_c,v_c", "at least 2 distinct"),
        ([*_grid_rows()[:-1], (2.0, 2.0, math.nan, 0.0)], "x,y,u_c,v_c", "non-finite"),
        (_grid_rows(), "a,b,c,d", "the header must name the columns"),
        ([(0.0, 0.0, "fast", 0.0)], "x,y,u_c,v_c", "is not 4 numbers"),
    ],
    ids=["hole", "duplicate", "line", "nan", "header", "text"],
)
def test_a_file_that_is_not_a_grid_exits_with_one_line(tmp_path, rows, header, message):
    path = tmp_path / "grid.csv"
    path.write_text(header + "\n" + "\n".join(",".join(str(q) for q in r) for r in rows))
    with pytest.raises(ScenarioError, match=message) as info:
        _case([("current.kind", "grid"), ("current.file", str(path))])
    assert "\n" not in str(info.value) and "'current.file'" in str(info.value)


def test_the_cli_exits_2_on_a_bad_current(capsys):
    from auv_mj.cli import main

    code = main(["run", "case1", "--set", "current.kind=constant", "--set", "current.speed=-1",
                 "--quiet"])  # fmt: skip
    assert code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "'current.speed'" in err[0], err


# --- visible -----------------------------------------------------------------------------------


def test_a_run_with_a_current_draws_it_and_records_it(tmp_path):
    from auv_mj.viz.recording import summarize

    from auv_mj.runner import simulate_into

    scenario = load("case1_current", [("t_end", 20.0), ("current.kind", "shear")])
    simulate_into(scenario, tmp_path, record=True, quiet=True)
    header = (tmp_path / "timeseries.csv").read_text().splitlines()[0].split(",")
    assert header[-6:] == ["u_c", "v_c", "tau_c1", "tau_c2", "tau_c3", "crab"]
    figures = {p.name for p in (tmp_path / "figures").iterdir()}
    assert {"trajectory.png", "current.png", "disturbance.png"} <= figures
    entities = summarize(tmp_path / "recording.rrd")["entities"]
    assert entities["/world/auv/current"]["rows"] > 0
    assert entities["/world/current_field"]["static_rows"] == 1
    assert "/plots/current/velocity/u_c" in entities
