"""Caps wherever input sets a size or a depth, the same rules for a scenario file, ``--set``,
manoeuvre keys and the files ``analyze``/``compare`` read back: each case is one line naming
the field, exit 2, nothing written. In this process (``auv_mj.cli.main``)."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest
from helpers import one_line, run_cli

from auv_mj import inputs

DIGITS = "1" + "0" * 5000
DEEP = "[" * 2000


CASES = [
    (["run", "case1", "--set", f"controller.mu={DIGITS}"], "--set controller.mu: a number with"),
    (["run", "case1", "--set", f"initial.pose={DEEP}"], "--set initial.pose: nested deeper than 8"),
    (["run", "case1", "--set", "simulation.log_interval=1e300"], "'simulation.log_interval'"),
    (["run", "case1", "--set", "simulation.timestep=1e-300", "--set",
      "simulation.log_interval=1e300"], "'simulation.timestep' = "),
    (["run", "case1", "--set", 'controller.kind="ct\\u0000"'], "'controller.kind' must not hold"),
    (["run", "case1", "--set", 'vehicle.model="x\\u0000"'], "'vehicle.model' must not hold a NUL"),
    (["run", "GRID", "--set", 'current.file="a\\u0000b"'], "'current.file' must not hold a NUL"),
    (["run", "GRID", "--set", 'current.file="/proc/self/environ"'], "pseudo-file of the kernel"),
    (["manoeuvre", "zigzag", "--set", "duration=1e12"], "at most 1e+08 are allowed"),
    (["manoeuvre", "zigzag", "--set", "duration=200000"], "recorded samples; at most 2e+06"),
    (["manoeuvre", "zigzag", "--set", f"rpm={DIGITS}"], "--set rpm: a number with more than 30"),
]


@pytest.mark.parametrize(("args", "words"), CASES, ids=[w for _, w in CASES])
def test_a_size_or_depth_beyond_its_cap_is_one_line_exit_2_nothing_written(tmp_path, args, words):
    grid = tmp_path / "grid.toml"  # a gridded current, its file set by the case
    grid.write_text('name = "grid"\nt_end = 1.0\n[current]\nkind = "grid"\n')
    args = [str(grid) if a == "GRID" else a for a in args]
    out = tmp_path / "out"
    status, _, stderr = run_cli([*args, "--out", str(out)])
    assert status == 2, stderr
    assert words in one_line(stderr)
    assert not out.exists()
    assert "environ" not in words or "SHELL=" not in stderr  # nothing of the file is echoed


def test_a_name_too_long_for_the_file_system_is_refused_naming_the_limit(tmp_path):
    out = tmp_path / ("a" * 300)
    status, _, stderr = run_cli(["run", "case1", "--set", "t_end=0.1", "--out", str(out)])
    assert status == 2 and "at most 255 are allowed" in one_line(stderr)
    deep = tmp_path.joinpath(*(["d" * 200] * 21))  # each name fine, the whole path too long
    status, _, stderr = run_cli(["run", "case1", "--set", "t_end=0.1", "--out", str(deep)])
    assert status == 2 and "at most 4095 are allowed" in one_line(stderr)


@pytest.fixture(scope="module")
def a_run(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("caps") / "run"
    args = ["run", "case1", "--quiet", "--no-record", "--set", "t_end=2", "--out", str(out)]
    assert run_cli(args)[0] == 0
    return out


@pytest.mark.parametrize(
    "metrics",
    [
        '{"status": ' + "[" * 100_000 + "]" * 100_000 + "}",
        '{"status": "ok", "steps": ' + DIGITS + "}",
        "[" * 100_000,
    ],
    ids=["nested", "digits", "unclosed"],
)
@pytest.mark.parametrize("command", ["analyze", "compare"])
def test_a_metrics_file_nested_or_long_beyond_the_caps_is_refused_by_its_readers(
    tmp_path, a_run, metrics, command
):
    bad = tmp_path / "bad"
    shutil.copytree(a_run, bad)
    (bad / "metrics.json").write_text(metrics)
    args = (
        ["analyze", str(bad), "--no-resimulate"]
        if command == "analyze"
        else ["compare", str(bad), str(a_run), "--out", str(tmp_path / "cmp")]
    )
    status, _, stderr = run_cli(args)
    assert status == 2, stderr
    assert "metrics.json" in one_line(stderr)
    assert not (tmp_path / "cmp").exists() and not (bad / "analysis.json").exists()


def test_load_json_bounds_what_json_may_hold(tmp_path):
    path = tmp_path / "m.json"
    path.write_text('{"a": [1, 2, {"b": 3}]}')
    assert inputs.load_json(path, "run folder") == {"a": [1, 2, {"b": 3}]}
    path.write_text('{"a": "[[[[[[[[[[ in a string is text"}')
    assert inputs.load_json(path, "run folder")["a"].startswith("[[[")


def test_analyze_of_a_csv_with_nan_is_one_line_exit_2_not_warnings_and_ok(tmp_path, a_run):
    bad = tmp_path / "bad"
    shutil.copytree(a_run, bad)
    lines = (bad / "timeseries.csv").read_text().splitlines()
    header = lines[0].split(",")
    row = lines[5].split(",")
    row[header.index("psi")] = "nan"
    lines[5] = ",".join(row)
    (bad / "timeseries.csv").write_text("\n".join(lines) + "\n")
    status, _, stderr = run_cli(["analyze", str(bad), "--no-resimulate"])
    assert status == 2
    assert "column psi holds 1 non-finite values (the first at data row 5)" in one_line(stderr)
    assert not (bad / "analysis.json").exists()
