"""What a new user meets first: listing what there is (`--version`, `controllers`,
`scenarios`, `sweep --list`), the flags shared by the subcommands, one error prefix, and
reading results (the run's summary, `comparison.md`, `replay` without a display)."""

from __future__ import annotations

import contextlib
import json
import re

import pytest

from auv_mj import __version__, controllers
from auv_mj.cli import _summary, comparison_table, main
from auv_mj.doctables import controller_rows
from auv_mj.scenario import builtin_names

SHORT = ["--set", "t_end=1.0", "--quiet"]


def test_version_names_the_package_and_mujoco(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["--version"])
    assert exc.value.code == 0
    out = capsys.readouterr().out
    assert out.startswith(f"auv-mj {__version__} (MuJoCo ")


def test_controllers_lists_every_declared_key_with_unit_range_and_meaning(capsys):
    assert main(["controllers"]) == 0
    lines = capsys.readouterr().out.splitlines()
    for kind in controllers.kinds():
        for key, default, unit, allowed, meaning in controller_rows(kind)[1:]:
            cells = [default, unit, allowed, meaning]
            row = [line for line in lines if line.split()[:1] == [key]]
            assert row, f"{kind}: {key} not listed"
            assert all(c in row[0] for c in cells), row[0]
    # one table per controller, the units of CT's gains among them
    ct = next(line for line in lines if line.split()[:1] == ["controller.K1"])
    assert ct.split()[1:4] == ["10.0", "1/s", ">"]


def _column_starts(lines: list[str], index: int) -> set[int]:
    return {[m.start() for m in re.finditer(r"(?<=  )\S", line)][index] for line in lines}


def test_scenarios_are_one_aligned_column_of_names_and_descriptions(capsys):
    assert main(["scenarios"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert [line.split()[0] for line in lines] == builtin_names()
    assert len(_column_starts(lines, 0)) == 1  # the descriptions start in one column


def test_sweep_list_gives_name_runs_and_description(capsys):
    from auv_mj.sweep.planning import plan
    from auv_mj.sweep.spec import builtin_sweeps, load_spec

    assert main(["sweep", "--list"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[0].split() == ["name", "runs", "description"]
    listed = {line.split()[0]: line.split()[1] for line in lines[1:]}
    assert list(listed) == builtin_sweeps()
    name = "theory_K1"
    assert listed[name] == str(len(plan(load_spec(name))))
    assert load_spec(name).description.split()[0] in lines[1 + builtin_sweeps().index(name)]


@pytest.mark.parametrize(
    "argv",
    [
        ["run", "--bogus"],
        ["run", "--engine", "fortran"],
        ["manoeuvre", "--bogus"],
        ["manoeuvre", "spiral"],
        ["sweep", "--bogus"],
        ["sweep"],
        ["compare"],
        ["run", "case1", "--engine", "python", "--set", "simulation.engine=native"],
    ],
)
def test_every_subcommand_errs_with_one_prefix_and_status_2(tmp_path, capsys, argv):
    try:
        status = main([*argv, "--out", str(tmp_path / "never")])
    except SystemExit as exc:  # argparse's errors in the main parser
        status = exc.code
    assert status == 2
    errors = [line for line in capsys.readouterr().err.splitlines() if "error" in line]
    assert len(errors) == 1 and errors[0].startswith("auv-mj: error: "), errors
    assert not (tmp_path / "never").exists()


def test_engine_flag_is_the_scenario_key(tmp_path):
    """``--engine python`` runs what ``--set simulation.engine=python`` runs, and says so."""
    metrics = []
    for flags in (["--engine", "python"], ["--set", "simulation.engine=python"]):
        out = tmp_path / flags[0].strip("-")
        assert main(["run", "case1", "--out", str(out), "--no-record", *SHORT, *flags]) == 0
        metrics.append(json.loads((out / "metrics.json").read_text()))
        assert "engine = \"python\"" in (out / "scenario.toml").read_text()
    assert metrics[0]["engine"] == metrics[1]["engine"] == {
        "loop": "python",
        "hydrodynamics": "python",
        "why_python": None,  # the scenario asked for the Python engine
    }
    assert metrics[0]["eta_e1"] == metrics[1]["eta_e1"]


def test_manoeuvre_takes_the_shared_quiet_flag():
    from auv_mj.manoeuvre_cli import _parser

    args = _parser().parse_args(["zigzag", "--quiet", "--engine", "python", "--force"])
    assert args.quiet and args.force and args.engine == "python"


METRICS = {
    "scenario": "case1",
    "controller": "ct",
    "status": "ok",
    "message": "",
    "sim_time": 10.0,
    "steps": 2000,
    "wall_time": 0.1,
    "realtime_factor": 100.0,
    "engine": {"loop": "native", "hydrodynamics": "native"},
    "eta_e1": {"mean": 0.5, "max": 1.0},
    "eta_e2": {"mean": 0.2, "max": 0.4},
    "abs_psi_e": {"mean": 0.1},
    "eta_e1_settling_time": None,
    "eta_e2_settling_time": 7.5,
    "max_abs_tau_u": 30.0,
    "max_abs_tau_r": 30.0,
    "time_above_limit_u": 0.0,
    "time_above_limit_r": 0.0,
    "total_variation_per_s_u": 1.0,
    "total_variation_per_s_r": 2.0,
}


def test_summary_says_when_the_error_never_settled(tmp_path):
    text = _summary(METRICS, tmp_path, "eta_e1_settling_time")
    assert "eta_e1 never stayed below 0.1 m" in text and "n/a s" not in text
    assert "eta_e2 < 0.1 m after 7.5 s" in _summary(METRICS, tmp_path)


def test_comparison_table_has_the_same_cells_on_every_row():
    """``|psi_e|`` and ``max |tau_u|`` are escaped: a Markdown reader sees one cell each."""
    text = comparison_table([METRICS, {**METRICS, "scenario": "case2", "controller": "smc"}])
    rows = text.strip().splitlines()
    cells = [len(re.split(r"(?<!\\)\|", row)) for row in rows]
    assert len(set(cells)) == 1, cells
    assert any(r"\|psi_e\|" in row for row in rows)
    settling = next(row for row in rows if row.startswith("| eta_e2 < 0.1 m after"))
    assert settling.endswith("| 7.5 | 7.5 |")
    text = comparison_table([{**METRICS, "eta_e2_settling_time": None}])
    assert "| eta_e2 < 0.1 m after (s) | never |" in text


def test_replay_without_a_display_prints_a_short_summary(tmp_path, capsys, monkeypatch):
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    out = tmp_path / "run"
    assert main(["run", "case1", "--out", str(out), *SHORT]) == 0
    capsys.readouterr()
    assert main(["replay", str(out)]) == 0
    text = capsys.readouterr().out
    assert len(text.splitlines()) < 40
    assert "sim_time: 0.00 to 0.95 s" in text  # 20 Hz samples over 1 s
    assert "plot errors/position: eta_e1, eta_e2, l" in text
    assert "status: ok" in text
    metrics = json.loads((out / "metrics.json").read_text())
    assert f"eta_e1 mean, last 100 s: {metrics['eta_e1']['mean']:.3f} m" in text
    assert main(["replay", str(out), "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["properties"]["metrics"]["status"] == "ok"
    assert summary["entities"]["/plots/errors/position/eta_e1"]["rows"] == 20


def test_a_compile_that_takes_long_says_so_once_and_a_cache_load_says_nothing(
    capsys, monkeypatch
):
    import threading
    import time

    from auv_mj.native import ffi

    monkeypatch.setattr(ffi, "COMPILE_NOTICE_AFTER", 0.05)
    monkeypatch.setattr(ffi, "_NOTICED", threading.Event())
    # the lock between processes is not what is timed here: another process of this checkout
    # (another test worker) holding it would make the quick block look like a compile
    monkeypatch.setattr(ffi, "_file_lock", contextlib.nullcontext)
    with ffi.compile_lock():
        pass  # a quick block (a cache load)
    time.sleep(0.15)
    assert capsys.readouterr().err == ""
    for _ in range(2):
        with ffi.compile_lock():
            time.sleep(0.3)  # as long as a compile, relative to the threshold
    err = capsys.readouterr().err.splitlines()
    assert err == [line for line in err if line.startswith("auv-mj: building the compiled code")]
    assert len(err) == 1


@pytest.mark.slow
@pytest.mark.parametrize("thread", [False, True])
def test_the_program_ends_after_its_exit_handlers_and_its_threads(thread):
    """``end_program`` runs the exit handlers and ends with the status, skipping the
    interpreter's teardown; with a non-daemon thread still running it takes the ordinary exit,
    which waits for the thread."""
    import subprocess
    import sys

    from helpers import ROOT

    code = (
        "import atexit, threading, time\n"
        "from auv_mj.cli_shared import end_program\n"
        "class Held:\n"
        "    def __del__(self):\n"
        "        print('teardown', flush=True)\n"
        "held = Held()\n"
        "atexit.register(lambda: print('handler ran', flush=True))\n"
        f"if {thread}:\n"
        "    threading.Thread(target=lambda: (time.sleep(0.3), print('thread done'))).start()\n"
        "print('body done', flush=True)\n"
        "end_program(3)\n"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT, timeout=60
    )
    assert out.returncode == 3, out.stderr
    lines = out.stdout.splitlines()
    assert lines[0] == "body done" and "handler ran" in lines
    if thread:  # the ordinary exit: the thread joined, then the handlers, then the teardown
        assert lines.index("thread done") < lines.index("handler ran") < lines.index("teardown")
    else:  # the handlers, and no teardown
        assert lines == ["body done", "handler ran"]
