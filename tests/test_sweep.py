"""`auv-mj sweep`: deterministic tables, resume after a kill, Dask = local processes, failed
runs recorded, bad specs refused (small grids of short runs; the shipped sweeps are not run)."""

from __future__ import annotations

import json
import math
import os
import signal
import subprocess
import sys
import textwrap
import time
import uuid
from pathlib import Path

import pytest

from auv_mj import sweep
from auv_mj.scenario import DEFAULTS
from auv_mj.sweep import TIMING_COLUMNS, main, read_csv_rows

DT = DEFAULTS["simulation"]["timestep"]

ROOT = Path(__file__).resolve().parents[1]

GRID = """
name = "grid"
base = "case1"
[set]
t_end = 12.0
[[axes]]
key = "controller.l"
values = [0.3, 0.35]
[[axes]]
seeds = 2
"""


def _spec(tmp_path: Path, text: str, name: str = "spec.toml") -> Path:
    path = tmp_path / name
    path.write_text(textwrap.dedent(text))
    return path


def _table(out: Path) -> list[dict[str, str]]:
    """results.csv without the columns that measure time (they differ run to run)."""
    return [
        {k: v for k, v in row.items() if k not in TIMING_COLUMNS}
        for row in read_csv_rows(out / "results.csv")
    ]


def _journal_ids(out: Path) -> list[str]:
    return [json.loads(line)["run_id"] for line in (out / "journal.jsonl").read_text().splitlines()]


@pytest.mark.slow  # a pool of worker processes
def test_small_grid_twice_gives_identical_tables_and_a_rerun_skips(tmp_path, capsys):
    spec = _spec(tmp_path, GRID)
    a, b = tmp_path / "a", tmp_path / "b"
    assert main([str(spec), "--out", str(a), "--workers", "2", "--quiet"]) == 0
    assert main([str(spec), "--out", str(b), "--workers", "2", "--quiet"]) == 0
    rows = _table(a)
    assert rows == _table(b)
    assert [int(r["run_index"]) for r in rows] == [0, 1, 2, 3]
    assert [(r["controller.l"], r["disturbance.seed"]) for r in rows] == [
        ("0.3", "1"), ("0.3", "2"), ("0.35", "1"), ("0.35", "2"),
    ]  # fmt: skip
    assert len({r["run_id"] for r in rows}) == 4
    assert all(r["status"] == "ok" and r["steps"] == str(round(12.0 / DT)) for r in rows)
    # every metric of metrics.json, flattened; the noise seed changes the result
    columns = read_csv_rows(a / "results.csv")[0]
    for col in ("eta_e1_mean", "eta_e2_max", "do_rms_error_x_last", "window_1", "wall_time"):
        assert col in columns
    assert rows[0]["eta_e1_mean"] != rows[1]["eta_e1_mean"]
    assert (a / "figures" / "grid.png").is_file()

    try:
        import pyarrow.parquet as pq
    except ImportError:  # Parquet is written only when pyarrow imports (it comes with rerun-sdk)
        pq = None
    if pq is not None:
        parquet = pq.read_table(a / "results.parquet").to_pylist()
        assert [r["run_id"] for r in parquet] == [r["run_id"] for r in rows]
        assert math.isclose(parquet[2]["eta_e1_mean"], float(rows[2]["eta_e1_mean"]))

    journal = (a / "journal.jsonl").read_bytes()
    assert main([str(spec), "--out", str(a), "--workers", "2"]) == 0
    assert (a / "journal.jsonl").read_bytes() == journal  # nothing ran again
    assert _table(a) == rows


@pytest.mark.slow  # a pool of worker processes beside the threads
def test_threads_processes_and_one_at_a_time_give_identical_tables(tmp_path, capsys):
    spec = _spec(tmp_path, GRID)
    tables = {}
    for pool, workers in (("auto", "2"), ("processes", "2"), ("threads", "0")):
        out = tmp_path / pool
        assert main([str(spec), "--out", str(out), "--workers", workers, "--pool", pool]) == 0
        tables[pool] = _table(out)
        err = capsys.readouterr().err
        if pool == "auto":  # every run takes the compiled loop: threads
            assert "2 worker threads (compiled loop)" in err
        if pool == "processes":
            assert "2 worker processes" in err
    assert tables["auto"] == tables["processes"] == tables["threads"]
    # Python-engine runs share MuJoCo's one callback: auto gives them processes
    text = GRID.replace("[set]", '[set]\n"simulation.engine" = "python"')
    python = _spec(tmp_path, text, "py.toml")
    assert main([str(python), "--out", str(tmp_path / "py"), "--workers", "2"]) == 0
    assert "2 worker processes" in capsys.readouterr().err

    def results(rows):  # the run ids and override texts name the engine; nothing else may
        return [{k: v for k, v in r.items() if k not in ("run_id", "overrides")} for r in rows]

    assert results(_table(tmp_path / "py")) == results(tables["auto"])


KILLABLE = """
name = "killable"
base = "case1"
[[axes]]
key = "t_end"
values = [4.0, 5.0, 90.0, 91.0]
[[axes]]
seeds = 2
"""


@pytest.mark.slow
def test_killed_midway_and_resumed_has_every_row_exactly_once(tmp_path):
    spec = _spec(tmp_path, KILLABLE)
    out = tmp_path / "k"
    cmd = [sys.executable, "-m", "auv_mj.sweep", str(spec), "--out", str(out), "--workers", "1"]
    token = uuid.uuid4().hex  # marks the sweep's processes, to find its workers afterwards
    env = {**os.environ, "AUV_MJ_SWEEP_TEST_TOKEN": token}
    proc = subprocess.Popen([*cmd, "--quiet", "--no-figures"], cwd=ROOT, env=env)
    journal = out / "journal.jsonl"
    deadline = time.monotonic() + 60
    try:
        while time.monotonic() < deadline and proc.poll() is None:
            if journal.exists() and len(journal.read_text().splitlines()) >= 2:
                break
            time.sleep(0.02)
        assert proc.poll() is None, "the sweep finished before it could be killed"
        os.kill(proc.pid, signal.SIGKILL)
    finally:
        proc.wait(timeout=30)
    done = _journal_ids(out)
    assert 2 <= len(done) < 8  # killed midway (the later runs take about a second each)
    _assert_workers_exit(token)
    with journal.open("a") as f:  # and as if it died in the middle of writing a row
        f.write('{"run_id": "0123456789abcdef", "status": "o')

    assert main([str(spec), "--out", str(out), "--workers", "2", "--quiet", "--no-figures"]) == 0
    rows = read_csv_rows(out / "results.csv")
    assert [int(r["run_index"]) for r in rows] == list(range(8))
    assert len({r["run_id"] for r in rows}) == 8
    ids = _journal_ids(out)  # the torn line is gone; every run recorded once
    assert sorted(ids) == sorted(r["run_id"] for r in rows)
    assert ids[: len(done)] == done  # the rows finished before the kill were kept, not rerun
    assert all(r["status"] == "ok" for r in rows)


def _assert_workers_exit(token: str, timeout: float = 10.0) -> None:
    """The killed sweep's worker processes notice and exit (no orphans left behind)."""
    if not Path("/proc/self/environ").exists():
        return  # not Linux: nothing to look at
    marker = f"AUV_MJ_SWEEP_TEST_TOKEN={token}".encode()
    deadline = time.monotonic() + timeout
    orphans: list[str] = []
    while time.monotonic() < deadline:
        orphans = []
        for proc in Path("/proc").iterdir():
            if not proc.name.isdigit():
                continue
            try:
                environ = (proc / "environ").read_bytes()
                cmdline = (proc / "cmdline").read_bytes()
            except OSError:
                continue
            if b"spawn_main" in cmdline and marker in environ:
                orphans.append(proc.name)
        if not orphans:
            return
        time.sleep(0.2)
    raise AssertionError(f"worker processes {orphans} outlived their killed sweep")


@pytest.mark.slow
def test_dask_local_cluster_gives_the_same_results_as_local_processes(tmp_path):
    distributed = pytest.importorskip(
        "distributed", reason="Dask distributed is not installed (pip install auv-mj[cluster])"
    )
    spec = _spec(tmp_path, GRID)
    local, dask = tmp_path / "local", tmp_path / "dask"
    assert main([str(spec), "--out", str(local), "--workers", "2", "--quiet", "--no-figures"]) == 0
    with distributed.LocalCluster(
        n_workers=2,
        processes=True,
        threads_per_worker=1,
        host="127.0.0.1",
        dashboard_address=None,
    ) as cluster:
        assert cluster.scheduler_address.startswith("tcp://127.0.0.1:")
        argv = [str(spec), "--out", str(dask), "--scheduler", cluster.scheduler_address]
        assert main([*argv, "--quiet", "--no-figures"]) == 0
    assert _table(dask) == _table(local)


def test_missing_dask_is_a_clear_error(tmp_path, monkeypatch, capsys):
    monkeypatch.setitem(sys.modules, "distributed", None)  # import fails
    spec = _spec(tmp_path, GRID)
    argv = [str(spec), "--out", str(tmp_path / "o"), "--scheduler", "tcp://127.0.0.1:1"]
    assert main([*argv, "--quiet"]) == 2
    assert "pip install auv-mj[cluster]" in capsys.readouterr().err
    assert not (tmp_path / "o").exists()  # refused before anything was written


FAILING = """
name = "failing"
base = "case2"
[set]
t_end = 10.0
[[axes]]
key = "controller.k1"
values = [1.0, 1000.0, 2.0]
"""


@pytest.mark.slow  # a pool of worker processes
def test_a_run_that_diverges_is_recorded_and_the_sweep_goes_on(tmp_path):
    spec = _spec(tmp_path, FAILING)
    out = tmp_path / "f"
    assert main([str(spec), "--out", str(out), "--workers", "2", "--quiet"]) == 0
    rows = read_csv_rows(out / "results.csv")
    assert [r["status"] for r in rows] == ["ok", "diverged", "ok"]
    assert "ran away" in rows[1]["message"] and rows[1]["outcome"] == "diverged"
    assert float(rows[1]["sim_time"]) < 1.0 and rows[2]["steps"] == str(round(10.0 / DT))


def test_a_run_that_raises_is_recorded_and_the_sweep_goes_on(tmp_path, monkeypatch):
    from auv_mj import simulation

    real_run = simulation.run

    def flaky(scenario, **kwargs):
        if scenario.table["controller"]["k1"] == 1000.0:
            raise RuntimeError("injected failure")
        return real_run(scenario, **kwargs)

    monkeypatch.setattr(simulation, "run", flaky)
    spec = _spec(tmp_path, FAILING)
    out = tmp_path / "e"
    # --workers 0 runs in this process, where the patched simulation.run is seen
    assert main([str(spec), "--out", str(out), "--workers", "0", "--quiet"]) == 0
    rows = read_csv_rows(out / "results.csv")
    assert [r["status"] for r in rows] == ["ok", "error", "ok"]
    assert rows[1]["message"] == "RuntimeError: injected failure"
    assert rows[1]["wall_time"] and rows[1]["eta_e1_mean"] == ""
    # an error is a result: a rerun does not retry it
    monkeypatch.setattr(simulation, "run", real_run)
    assert main([str(spec), "--out", str(out), "--workers", "0", "--quiet"]) == 0
    assert [r["status"] for r in read_csv_rows(out / "results.csv")] == ["ok", "error", "ok"]


@pytest.mark.parametrize(
    ("text", "named"),
    [
        (
            'base = "case1"\n[[axis]]\nkey = "t_end"\nvalues = [1.0]\n',
            "'axis' (did you mean 'axes'?)",
        ),
        (
            'base = "case1"\n[[axes]]\nkey = "controller.mux"\nvalues = [1.0]\n',
            "did you mean 'mu'?",
        ),
        (
            'base = "case1"\n[[axes]]\nkey = "controller.l"\nstart = 0.1\nstop = 1.0\n',
            "axes[0].num",
        ),
        ('base = "case1"\n[[axes]]\nkey = "controller.l"\nvalues = [0.1, -1.0]\n', "run 1"),
        ('base = "case2"\n[[axes]]\nkey = "controller.l"\nvalues = [0.1]\n', "kind ct"),
        ('base = "case9"\n', "'base': scenario 'case9'"),
        ('base = "case1"\n[set]\n"controller.K9" = 1.0\n', "'controller.K9'"),
        ('base = "case1"\n[figures]\nmetrics = ["eta_e1_meen"]\n', "did you mean 'eta_e1_mean'?"),
        (
            'base = "case1"\n[[axes]]\nkey = "initial.pose[3]"\nvalues = [1.0]\n',
            "index out of range",
        ),
    ],
)
def test_a_bad_spec_exits_2_naming_the_field_and_runs_nothing(tmp_path, capsys, text, named):
    spec = _spec(tmp_path, text)
    out = tmp_path / "never"
    assert main([str(spec), "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and named in err, err
    assert not out.exists()


def test_axes_grids_random_samples_offsets_and_groups_expand_as_documented(tmp_path):
    spec = sweep.load_spec(
        _spec(
            tmp_path,
            """
            name = "plan"
            base = "case1"
            [[axes]]
            key = "controller.mu"
            start = 0.001
            stop = 0.1
            num = 3
            scale = "log"
            [[groups]]
            name = "offsets"
            set = { "initial.pose" = [0.0, 20.0, 0.0] }
            [[groups.axes]]
            key = "initial.pose[1]"
            values = [-5, 5]
            relative = true
            [[groups]]
            name = "random"
            base = "case3_y18"
            [[groups.axes]]
            key = "controller.K3"
            samples = 2
            low = 100.0
            high = 1000.0
            distribution = "log-uniform"
            seed = 7
            """,
        )
    )
    runs = sweep.plan(spec)
    assert len(runs) == 2 * 3 + 2 * 3
    assert [r.table["controller"]["mu"] for r in runs[:3]] == [0.001, 0.01, 0.1]
    assert [r.table["initial"]["pose"] for r in runs[::3][:2]] == [
        [0.0, 15.0, 0.0],
        [0.0, 25.0, 0.0],
    ]
    assert dict(runs[0].values) == {"initial.pose[1]": -5.0, "controller.mu": 0.001}
    k3 = [r.table["controller"]["K3"] for r in runs[6:]]
    assert all(100.0 <= k <= 1000.0 for k in k3) and k3[0] == k3[1] != k3[3]
    assert runs[6].table["trajectory"] == "trajectory2"
    # the same scenario has the same id wherever it appears
    again = sweep.plan(spec)
    assert [r.run_id for r in again] == [r.run_id for r in runs]
    assert len({r.run_id for r in runs}) == len(runs)


def test_known_metrics_are_what_a_run_reports():
    """figures.metrics is validated against KNOWN_METRICS: keep it true to metrics.json."""
    from auv_mj.scenario import load_table, resolve

    seen: set[str] = set()
    for base in ("case1", "case2"):
        table, _ = load_table(base)
        row = sweep.execute({"run_id": "x", "scenario": resolve(table, [("t_end", 2.0)]).table})
        assert row["status"] == "ok", row
        json.dumps(row, allow_nan=False)  # plain values only
        seen |= {k for k, v in row.items() if isinstance(v, int | float) or v is None}
    assert set(sweep.KNOWN_METRICS) <= seen


def test_outcome_classes():
    base = {"status": "ok", "controller": "ct", "sim_time": 300.0, "tau_u_max": 30.0}
    base |= {"tau_r_max": 30.0, "time_above_limit_u": 0.0, "time_above_limit_r": 0.0}
    base |= {"max_abs_tau_cu": 40.0, "max_abs_tau_cr": 100.0}
    assert sweep.outcome(base | {"settling_time": 200.0}) == "converged"
    assert sweep.outcome(base | {"settling_time": 260.0}) == "not_converged"
    assert sweep.outcome(base | {"settling_time": None}) == "not_converged"
    wound = base | {"settling_time": 100.0, "max_abs_tau_cr": 301.0}
    assert sweep.outcome(wound) == "saturated"
    smc = base | {"controller": "smc", "settling_time": 30.0, "time_above_limit_r": 1.0}
    assert sweep.outcome(smc | {"max_abs_tau_cu": None, "max_abs_tau_cr": None}) == "saturated"
    assert sweep.outcome({"status": "diverged"}) == "diverged"


def test_shipped_specs_are_valid():
    names = sweep.builtin_sweeps()
    assert {"sensitivity_case1", "montecarlo_cases12", "roa"} <= set(names)
    for name in names:
        runs = sweep.plan(sweep.load_spec(name))
        assert runs, name


@pytest.mark.slow
def test_figures_draw_curves_heatmaps_outcome_maps_and_spreads_without_mujoco(tmp_path):
    """viz.sweep_figures reads rows only: every figure kind from a synthetic table, and the
    module imports no MuJoCo."""
    code = "import sys, auv_mj.viz.sweep_figures; print('mujoco' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT)
    assert out.stdout.strip() == "False", out.stderr

    from auv_mj.viz.sweep_figures import sweep_figures

    def row(group, status="ok", **values):
        settle = None if status != "ok" else 10.0 + values.get("a", 0.0)
        outcome = "converged" if settle else status
        return {
            "group": group,
            "status": status,
            "outcome": outcome,
            "controller": "ct",
            "eta_e2_settling_time": settle,
            "eta_e1_mean": 0.3,
            **values,
        }

    axis = {"label": "", "scale": "linear", "kind": "values", "spread": False}
    seeds = {"key": "disturbance.seed", "label": "seed", "scale": "linear", "kind": "seeds"}
    seeds["spread"] = True
    rows = [row("one", a=a, s=s) for a in (1.0, 2.0) for s in (1, 2)] + [
        row("one", "diverged", a=3.0)
    ]
    rows += [row("two", a=a, b=b) for a in (1.0, 2.0) for b in (0.0, 5.0)]
    rows += [row("map", a=a, b=b, c=c) for a in (1.0, 2.0) for b in (0.0, 5.0) for c in (0, 1)]
    rows += [row("mc", s=s) for s in range(5)]
    layout = {
        "metrics": ["eta_e2_settling_time", "eta_e1_mean"],
        "map": "metrics",
        "groups": [
            {"name": "one", "axes": [{**axis, "key": "a", "nominal": 2.0}, {**seeds, "key": "s"}]},
            {"name": "two", "axes": [{**axis, "key": "a"}, {**axis, "key": "b"}]},
            {"name": "mc", "axes": [{**seeds, "key": "s"}]},
        ],
    }
    names = {p.name for p in sweep_figures(rows, layout, tmp_path / "f")}
    assert names == {"one.png", "two_heatmap.png", "spread.png"}
    layout = {
        **layout,
        "map": "outcome",
        "groups": [
            {"name": "map", "axes": [{**axis, "key": k} for k in "abc"]},
        ],
    }
    assert [p.name for p in sweep_figures(rows, layout, tmp_path / "g")] == ["outcome_map.png"]
    for p in (tmp_path / "f").iterdir():
        assert p.stat().st_size > 10_000
