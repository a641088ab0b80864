"""Scenario validation (auv_mj.scenario) as a user meets it: a bad ``--set``, a bad scenario
file, a folder or an unreadable file, a name that would place outputs elsewhere: one line
naming the field and what is allowed, exit 2, nothing written (not even the default output
folder). Property-based too: random and mutated scenario tables never give a traceback, and a
valid table's ``scenario.toml`` reproduces it. In this process (``auv_mj.cli.main``).
"""

from __future__ import annotations

import copy
import datetime
import json
import math
import os
import time
import tomllib
from pathlib import Path

import pytest
from helpers import QUIET, builtin, metrics_of, one_line, run_cli
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

from auv_mj import outdir
from auv_mj.cli import main
from auv_mj.scenario import DEFAULTS, ScenarioError, defaults_for, load_table, resolve

BAD_SETS = [
    (["controller.muu=0.1"], ["'controller.muu'", "did you mean 'mu'", "allowed here"]),
    (["t_ned=5"], ["'t_ned'", "did you mean 't_end'"]),
    (['controller.mu="abc"'], ["'controller.mu'", "must be a number"]),
    (["actuators.clamp=1"], ["'actuators.clamp'", "true or false"]),
    (["disturbance.seed=1.5"], ["'disturbance.seed'", "integer"]),
    (["disturbance.seed=-1"], ["'disturbance.seed'", ">= 0"]),
    (["initial.pose=[1.0, 2.0]"], ["'initial.pose'", "list of 3 numbers"]),
    (["controller=5"], ["'controller'", "table"]),
    (["controller.mu=0"], ["'controller.mu'", "> 0"]),
    (["controller.mu=-0.01"], ["'controller.mu'", "> 0"]),
    (["controller.l=0"], ["'controller.l'", "> 0"]),
    (["controller.l=-0.35"], ["'controller.l'", "> 0"]),
    # case1's file holds CT gains: switching the kind alone names the first stray key
    (["controller.kind=smc", "controller.k1=0"], ["'controller.l'", "kind ct", "'smc'"]),
    (["controller.k1=0"], ["'controller.k1'", "kind smc", "'ct'"]),  # not silently dropped
    (["actuators.tau_u_max=0"], ["'actuators.tau_u_max'", "> 0"]),
    (["actuators.tau_r_max=-30"], ["'actuators.tau_r_max'", "> 0"]),
    (["simulation.timestep=0"], ["'simulation.timestep'", "> 0"]),
    (["simulation.timestep=-0.01"], ["'simulation.timestep'", "> 0"]),
    (["simulation.timestep=1e-12"], ["'simulation.timestep'", "steps", "at most"]),
    (["controller.mu=nan"], ["'controller.mu'", "finite"]),
    (["t_end=inf"], ["'t_end'", "finite"]),
    (["vehicle.m=-inf"], ["'vehicle.m'", "finite"]),
    (["initial.pose=[0.0, nan, 0.0]"], ["'initial.pose[1]'", "finite"]),
    (["t_end=" + "9" * 400], ["--set t_end", "more than 30 digits"]),  # as in a file
    (["initial.pose=[1e300, 0.0, 0.0]"], ["'initial.pose'", "within"]),
    (["t_end=0"], ["'t_end'", "> 0", "starts at 0"]),
    (["t_end=-5"], ["'t_end'", "> 0", "starts at 0"]),
    ([f'name="{os.pardir}/elsewhere"'], ["'name'", "letters, digits"]),  # a path outside
    (["controller.mu"], ["KEY=VALUE"]),
]


@pytest.mark.parametrize("sets, expected", BAD_SETS, ids=[" ".join(s) for s, _ in BAD_SETS])
def test_bad_set_is_one_line_naming_the_field_exit_2_and_writes_nothing(tmp_path, sets, expected):
    out = tmp_path / "never"
    args = ["run", "case1", "--out", str(out)]
    for s in sets:
        args += ["--set", s]
    status, stdout, stderr = run_cli(args)
    assert status == 2
    line = one_line(stderr)
    for text in expected:
        assert text in line, line
    assert stdout == ""
    assert not out.exists()


BAD_FILES = {
    "malformed TOML": (b'name = "x"\nt_end = = 3\n', ["malformed TOML", "line 2"]),
    "nan in TOML": (b"[controller]\nmu = nan\n", ["'controller.mu'", "finite"]),
    "inf in TOML": (b"t_end = inf\n", ["'t_end'", "finite"]),
    "unknown section": (b"[controler]\nmu = 0.1\n", ["did you mean 'controller'"]),
    "unknown key": (b"[controller]\nK4 = 0.1\n", ["'controller.K4'", "allowed here"]),
    "string for a number": (b't_end = "long"\n', ["'t_end'", "must be a number"]),
    "date for a number": (b"t_end = 1979-05-27\n", ["'t_end'", "must be a number"]),
    "end before start": (b"t_end = -1.0\n", ["'t_end'", "> 0"]),
    "timestep beyond the end": (b"t_end = 0.5\n[simulation]\ntimestep = 1.0\n", ["exceed"]),
    "not UTF-8": (b'name = "\xff\xfe"\n', ["not UTF-8"]),
}


@pytest.mark.parametrize("content, expected", BAD_FILES.values(), ids=BAD_FILES.keys())
def test_bad_scenario_file_is_one_line_exit_2_and_writes_nothing(tmp_path, content, expected):
    path = tmp_path / "bad.toml"
    path.write_bytes(content)
    out = tmp_path / "never"
    status, _, stderr = run_cli(["run", str(path), "--out", str(out)])
    assert status == 2
    line = one_line(stderr)
    for text in expected:
        assert text in line, line
    assert not out.exists()


def test_a_folder_or_an_unreadable_file_as_scenario_is_exit_2(tmp_path, monkeypatch):
    out = tmp_path / "never"
    status, _, stderr = run_cli(["run", str(tmp_path), "--out", str(out)])
    assert status == 2 and "is a folder, not a TOML file" in one_line(stderr)
    # a run folder: the message says which file reproduces it
    run_folder = tmp_path / "old_run"
    run_folder.mkdir()
    (run_folder / "scenario.toml").write_text('name = "x"\n')
    status, _, stderr = run_cli(["run", str(run_folder), "--out", str(out)])
    assert status == 2 and str(run_folder / "scenario.toml") in one_line(stderr)
    # unreadable (simulated: the tests may run as root, which chmod does not stop)
    locked = tmp_path / "locked.toml"
    locked.write_text('name = "x"\n')
    real_open = os.open

    def guarded_open(path, *args, **kwargs):
        if Path(path) == locked:
            raise PermissionError(13, "Permission denied", str(path))
        return real_open(path, *args, **kwargs)

    monkeypatch.setattr(os, "open", guarded_open)
    status, _, stderr = run_cli(["run", str(locked), "--out", str(out)])
    assert status == 2 and "cannot read" in one_line(stderr)
    assert "Permission denied" in stderr
    assert not out.exists()


def test_bad_input_creates_not_even_the_default_output_folder(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    status, _, _ = run_cli(["run", "case1", "--set", "controller.mu=0"])
    assert status == 2
    assert list(tmp_path.iterdir()) == []  # no runs/, no runs/case1/


def _full_case1() -> dict:
    """The real Case 1 table with every key (the resolved scenario.toml's content)."""
    return tomllib.loads(builtin("case1").to_toml())


CASE1 = _full_case1()


LEAVES = [(k,) for k, v in CASE1.items() if not isinstance(v, dict)] + [
    (section, k) for section, v in CASE1.items() if isinstance(v, dict) for k in v
]


SECTIONS = [(k,) for k, v in CASE1.items() if isinstance(v, dict)]


ALL_KEYS = sorted(
    {k for k in DEFAULTS} | {k for v in DEFAULTS.values() if isinstance(v, dict) for k in v}
)


EDGE_FLOATS = [0.0, -0.0, -1.0, 1.0, math.nan, math.inf, -math.inf, 1e300, -1e300, 1e-300]


EDGE_INTS = [0, -1, 1, 7, 2**63 - 1, -(2**63)]


EDGE_STRINGS = ["", "ct", "smc", "rk4", "euler", "trajectory2", "a/b", "..", "x" * 300, "\x00\r"]


FACTORS = [0.1, 0.5, 2.0, 10.0, -1.0]


toml_scalars = st.one_of(
    st.booleans(),
    st.integers(),
    st.floats(),
    st.text(max_size=12),
    st.dates(),
    st.datetimes(),
    st.times(),
)


toml_values = st.recursive(
    toml_scalars,
    lambda inner: (
        st.lists(inner, max_size=4) | st.dictionaries(st.text(max_size=8), inner, max_size=4)
    ),
    max_leaves=8,
)


# values the CLI test may run with: curated, so that no valid draw makes a long run
curated_values = st.one_of(
    st.sampled_from(EDGE_FLOATS + EDGE_INTS + EDGE_STRINGS + [True, False]),
    st.sampled_from([[], [1.0], [1.0, 2.0, 3.0], [math.nan, 0.0, 0.0], {}, {"a": 1}]),
    st.just(datetime.date(2020, 1, 1)),
)


def _like(draw, value, values):
    """A value of the same kind as ``value``, at an edge, scaled, or of another type."""
    if isinstance(value, bool):
        return draw(st.sampled_from([not value, 0, 1, "true"]))
    if isinstance(value, float):
        return draw(st.sampled_from(EDGE_FLOATS + [value * f for f in FACTORS]))
    if isinstance(value, int):
        return draw(st.sampled_from([*EDGE_INTS, value * 3, 1.5]))
    if isinstance(value, str):
        return draw(st.sampled_from(EDGE_STRINGS))
    if isinstance(value, list):
        n = draw(st.sampled_from([len(value), len(value) - 1, len(value) + 1]))
        return [draw(st.sampled_from(EDGE_FLOATS + value)) for _ in range(max(n, 0))]
    return draw(values)


def _typo(draw, key: str) -> str:
    i = draw(st.integers(0, max(len(key) - 1, 0)))
    kind = draw(st.sampled_from(["drop", "double", "case", "swap"]))
    if kind == "drop" and len(key) > 1:
        return key[:i] + key[i + 1 :]
    if kind == "double":
        return key[:i] + key[i : i + 1] * 2 + key[i + 1 :]
    if kind == "case":
        return key.swapcase()
    return key[::-1] if len(key) > 1 else key + "_"


@st.composite
def mutated_case1(draw, values=toml_values):
    """The full Case 1 table with one to three mutations of keys, values and types."""
    table = copy.deepcopy(CASE1)
    for _ in range(draw(st.integers(1, 3))):
        op = draw(st.sampled_from(["delete", "rename", "retype", "revalue", "add", "section"]))
        path = draw(st.sampled_from(SECTIONS if op == "section" else LEAVES))
        parent = table if len(path) == 1 else table.get(path[0])
        if not isinstance(parent, dict) or path[-1] not in parent:
            continue
        key = path[-1]
        if op == "delete":
            del parent[key]
        elif op == "rename":
            parent[_typo(draw, key)] = parent.pop(key)
        elif op == "retype":
            parent[key] = draw(values)
        elif op == "revalue":
            parent[key] = _like(draw, parent[key], values)
        elif op == "add":
            parent[draw(st.sampled_from(ALL_KEYS) | st.text(max_size=8))] = draw(values)
        else:  # a whole section replaced by a scalar or another table
            parent[key] = draw(values)
    return table


def _toml(value) -> str:
    """Any value the strategies draw as a TOML literal (inline tables for nested dicts)."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int | float):
        return repr(value)  # nan, inf, -inf are TOML too
    if isinstance(value, str):
        return json.dumps(value)  # a JSON string is a TOML basic string
    if isinstance(value, datetime.date | datetime.time):
        return value.isoformat()
    if isinstance(value, list):
        return "[" + ", ".join(_toml(v) for v in value) + "]"
    return "{" + ", ".join(f"{json.dumps(k)} = {_toml(v)}" for k, v in value.items()) + "}"


def _toml_table(table: dict) -> str:
    lines = [f"{json.dumps(k)} = {_toml(v)}" for k, v in table.items() if not isinstance(v, dict)]
    for key, value in table.items():
        if isinstance(value, dict):
            lines.append(f"[{json.dumps(key)}]")
            lines += [f"{json.dumps(k)} = {_toml(v)}" for k, v in value.items()]
    return "\n".join(lines) + "\n"


random_tables = st.dictionaries(
    st.sampled_from(ALL_KEYS) | st.text(max_size=10), toml_values, max_size=6
)


def _case1_with(*changes) -> dict:
    """CASE1 with ``(section, key), value`` pairs set."""
    table = copy.deepcopy(CASE1)
    for (section, key), value in zip(changes[::2], changes[1::2], strict=True):
        table[section][key] = value
    return table


def _resolve_or_scenario_error(table: dict):
    try:
        scenario = resolve(table)
    except ScenarioError as exc:
        assert str(exc) and "\n" not in str(exc), repr(str(exc))
        return None
    # a valid table gives a usable scenario whose scenario.toml reproduces it exactly
    scenario.vehicle, scenario.disturbance, scenario.controller_params()
    assert scenario.log_every >= 1
    assert resolve(tomllib.loads(scenario.to_toml())).table == scenario.table
    return scenario


@settings(max_examples=300, deadline=None)
@given(table=st.one_of(random_tables, mutated_case1()))
def test_resolve_never_raises_anything_but_scenario_error(table):
    _resolve_or_scenario_error(table)


@settings(max_examples=150, deadline=None)
@given(text=st.text(max_size=80))
def test_any_text_as_a_scenario_file_is_a_scenario_or_a_scenario_error(text, tmp_path_factory):
    path = tmp_path_factory.mktemp("text") / "s.toml"
    path.write_text(text, encoding="utf-8", errors="surrogatepass")
    try:
        table, _ = load_table(str(path))
    except ScenarioError:
        return
    _resolve_or_scenario_error(table)


@pytest.mark.slow  # 24 whole `auv-mj run`s, each writing figures
@settings(
    max_examples=24,
    deadline=None,
    suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow],
)
@given(table=mutated_case1(values=curated_values))
# found by this test (exit 1: the compiled loop's "Int value is too large"), now refused
@example(table=_case1_with(("simulation", "log_interval"), 1e300))
@example(
    table=_case1_with(("simulation", "log_interval"), 1e300, ("simulation", "timestep"), 1e-300)
)
def test_cli_run_of_a_mutated_case1_is_a_run_or_exit_2_never_a_traceback(table, tmp_path):
    # a short run: a valid end time is capped at 0.05 s (5 steps at the default timestep)
    end = table.get("t_end")
    if isinstance(end, int | float) and not isinstance(end, bool) and end > 0.05:
        table["t_end"] = 0.05
    elif "t_end" not in table:
        table["t_end"] = 0.05
    folder = tmp_path / f"ex{time.monotonic_ns()}"
    folder.mkdir()
    path = folder / "s.toml"
    path.write_text(_toml_table(table))
    out = folder / "out"
    status, _, stderr = run_cli(["run", str(path), "--out", str(out), *QUIET])
    assert "Traceback" not in stderr
    if status == 2:
        one_line(stderr)
        assert not out.exists()
        return
    assert status in (0, 3), stderr
    m = metrics_of(out)
    assert m["status"] == ("ok" if status == 0 else "diverged")
    assert {p.name for p in out.iterdir()} - set(outdir.OWN) == {
        "scenario.toml",
        "timeseries.csv",
        "metrics.json",
        "figures",
    }
    # the written scenario reproduces the table the run used
    assert resolve(tomllib.loads((out / "scenario.toml").read_text())).table == resolve(table).table


@pytest.mark.parametrize("name", ["../..", "/etc", ".hidden", "a/b", "-x", "a" * 101])
def test_no_name_places_outputs_outside_their_root(tmp_path, name, capsys):
    spec = tmp_path / "s.toml"
    spec.write_text(
        f'name = {json.dumps(name)}\nbase = "case1"\n[[axes]]\nkey = "controller.l"\n'
        "values = [0.3]\n"
    )
    assert main(["sweep", str(spec), "--dry-run"]) == 2
    assert "'name'" in one_line(capsys.readouterr().err)
    scen = tmp_path / "c.toml"
    scen.write_text(f"name = {json.dumps(name)}\n")
    assert main(["run", str(scen), "--quiet"]) == 2
    assert "'name'" in one_line(capsys.readouterr().err)


@pytest.mark.parametrize(
    "kind, model, current", [("ct", "remus100", "none"), ("smc", "remus100_6dof", "grid")]
)
def test_defaults_for_gives_a_table_of_its_own_each_time(kind, model, current):
    """Every table and array of ``defaults_for``'s result is new: a caller changing one (a
    scenario's merge does) changes neither the next result nor DEFAULTS."""
    before = copy.deepcopy(DEFAULTS)
    first = defaults_for(kind, None, model, current)
    again = copy.deepcopy(first)

    def spoil(value):
        if isinstance(value, dict):
            for v in value.values():
                spoil(v)
            value["spoiled"] = True
        elif isinstance(value, list):
            for v in value:
                spoil(v)
            value.append("spoiled")

    spoil(first)
    assert defaults_for(kind, None, model, current) == again
    assert DEFAULTS == before
