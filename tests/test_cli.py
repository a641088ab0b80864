"""`auv-mj run`, `compare`, `scenarios`: outputs, overrides, errors (as a user meets them)."""

from __future__ import annotations

import json
import math
import subprocess
import sys

import numpy as np
import pytest

from auv_mj import outputs
from auv_mj.cli import main
from auv_mj.scenario import DEFAULTS, builtin_names

SHORT = ["--set", "t_end=20.0", "--quiet", "--no-record"]


def test_run_writes_every_output_and_a_reproducible_scenario(tmp_path, capsys):
    out = tmp_path / "a"
    assert main(["run", "case1", "--out", str(out), *SHORT]) == 0
    for name in ("scenario.toml", "timeseries.csv", "metrics.json"):
        assert (out / name).is_file()
    for fig in ("trajectory", "errors", "inputs", "disturbance", "velocities"):
        assert (out / "figures" / f"{fig}.png").stat().st_size > 10_000
    assert not list(out.glob("*.partial"))
    assert str(out) in capsys.readouterr().out  # where the outputs are

    series = outputs.read_csv(out / "timeseries.csv")
    required = "t x y psi u v r x_d y_d psi_d x_r y_r tau_u tau_r eta_e1 eta_e2 psi_e".split()
    required += "tau_cu tau_cr dhat_x dhat_y delta_x delta_y".split()
    assert set(required) <= set(series)
    assert np.allclose(np.diff(series["t"]), 0.05)  # documented logging rate: 20 Hz
    assert np.all(np.abs(series["psi_e"]) <= math.pi)
    # eta_e1, eta_e2 as the paper defines them
    assert np.allclose(
        series["eta_e1"], np.hypot(series["x"] - series["x_d"], series["y"] - series["y_d"])
    )
    assert np.allclose(
        series["eta_e2"], np.hypot(series["x_r"] - series["x_d"], series["y_r"] - series["y_d"])
    )
    assert np.allclose(series["x_r"], series["x"] + 0.35 * np.cos(series["psi"]))

    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["status"] == "ok" and metrics["steps"] == round(
        20.0 / DEFAULTS["simulation"]["timestep"]
    )
    for key in (
        "eta_e1",
        "eta_e2",
        "abs_psi_e",
        "eta_e2_settling_time",
        "max_abs_tau_u",
        "time_above_limit_u",
        "total_variation_per_s_r",
        "do_rms_error",
        "wall_time",
    ):
        assert key in metrics

    # the resolved scenario reproduces the run exactly
    again = tmp_path / "b"
    assert (
        main(["run", str(out / "scenario.toml"), "--out", str(again), "--quiet", "--no-record"])
        == 0
    )
    assert (again / "timeseries.csv").read_bytes() == (out / "timeseries.csv").read_bytes()


def test_set_overrides_a_field_and_is_recorded(tmp_path):
    out = tmp_path / "mu"
    assert main(["run", "--out", str(out), *SHORT, "--set", "controller.mu=0.02"]) == 0
    assert "mu = 0.02" in (out / "scenario.toml").read_text()


def test_existing_output_folder_is_not_overwritten_without_force(tmp_path, capsys):
    out = tmp_path / "keep"
    out.mkdir()
    (out / "precious.txt").write_text("last week's results")
    assert main(["run", "--out", str(out), *SHORT]) == 2
    assert "--force" in capsys.readouterr().err
    assert [p.name for p in out.iterdir()] == ["precious.txt"]
    assert main(["run", "--out", str(out), *SHORT, "--force"]) == 0


@pytest.mark.parametrize(
    "args, message",
    [
        (["run", "case9"], "neither a built-in"),
        (["run", "--set", "controller.muu=0.1"], "did you mean 'mu'"),
        (["run", "--set", "controller.mu=-1"], "'controller.mu' must be > 0, got -1"),
        (["run", "--set", "simulation.integrator=rk45"], "must be one of"),
        (["run", "--set", "t_end=-5"], "'t_end' must be > 0"),
        (["run", "--set", "simulation.timestep=abc"], "must be a number"),
        (["run", "--set", "mu"], "KEY=VALUE"),
    ],
)
def test_bad_input_is_one_line_exit_2_and_writes_nothing(tmp_path, capsys, args, message):
    out = tmp_path / "never"
    assert main([*args, "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert message in err and "\n" not in err and "Traceback" not in err
    assert not out.exists()


def test_compare_overlays_runs_and_prints_a_table(tmp_path, capsys):
    out = tmp_path / "cmp"
    assert main(["compare", "case1", "case2", "--out", str(out), *SHORT]) == 0
    text = capsys.readouterr().out
    assert "| metric | case1 (CT) | case2 (SMC) |" in text
    assert (out / "comparison.md").read_text() in text
    for fig in ("compare_trajectory", "compare_errors", "compare_inputs"):
        assert (out / f"{fig}.png").is_file()
    assert (out / "case1" / "timeseries.csv").is_file()
    # run folders can be compared again without re-simulating
    again = tmp_path / "cmp2"
    assert (
        main(
            [
                "compare",
                str(out / "case1"),
                str(out / "case2"),
                "--out",
                str(again),
                "--quiet",
                "--no-record",
            ]
        )
        == 0
    )


def test_scenarios_lists_the_built_ins(capsys):
    assert main(["scenarios"]) == 0
    text = capsys.readouterr().out
    for name in builtin_names():
        assert name in text
    assert {"case1", "case2", "case3", "case4"} <= set(builtin_names())


@pytest.mark.slow
def test_console_script_entry_point_runs(tmp_path):
    proc = subprocess.run(
        [sys.executable, "-m", "auv_mj", "run", "--out", str(tmp_path / "m"), *SHORT],
        capture_output=True,
        text=True,
        check=False,
    )
    assert proc.returncode == 0, proc.stderr
    assert (tmp_path / "m" / "metrics.json").is_file()


def test_sweep_is_a_subcommand(capsys):
    assert main(["sweep", "roa", "--dry-run"]) == 0
    assert "300 runs" in capsys.readouterr().out


def test_a_run_that_ends_far_off_its_path_says_so(tmp_path, capsys):
    # case1_6dof: the paper's CT on the fins loses trajectory 1 (docs/6dof.md); the exit
    # status stays 0 (the run itself succeeded)
    out = tmp_path / "lost"
    argv = ["run", "case1_6dof", "--out", str(out), "--set", "t_end=200.0", "--quiet"]
    assert main([*argv, "--no-record"]) == 0
    first = capsys.readouterr().out.splitlines()[0]
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["eta_e1"]["mean"] > outputs.TRACKING_LOST_ABOVE
    assert metrics["tracking"] == "lost" and metrics["status"] == "ok"
    assert first.startswith("case1_6dof (CT): ok, tracking: lost (eta_e1 mean")


def test_tracking_is_judged_on_the_last_window_of_a_long_enough_run():
    assert outputs.tracking(0.02, 628.0) == "tracking"
    assert outputs.tracking(outputs.TRACKING_LOST_ABOVE + 0.1, 628.0) == "lost"
    assert outputs.tracking(outputs.TRACKING_LOST_ABOVE, 628.0) == "tracking"
    assert outputs.tracking(50.0, 2 * outputs.METRICS_WINDOW - 1) is None  # still converging
    assert outputs.tracking(None, 628.0) is None and outputs.tracking(math.nan, 628.0) is None


def test_the_program_leaves_mujocos_opengl_platform_out_unless_the_user_set_one(monkeypatch):
    import os

    from auv_mj.cli_shared import without_rendering

    code = (
        "import sys; from auv_mj.cli_shared import without_rendering; without_rendering()\n"
        "import mujoco; print('glfw' in sys.modules)"
    )
    env = {k: v for k, v in os.environ.items() if k != "MUJOCO_GL"}
    done = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True)
    assert done.returncode == 0 and done.stdout.split() == ["False"], done.stderr
    monkeypatch.setenv("MUJOCO_GL", "egl")  # the user's choice is kept
    without_rendering()
    assert os.environ["MUJOCO_GL"] == "egl"


def test_figures_drawn_alongside_or_here_and_a_threaded_writer_give_the_same_files(tmp_path):
    from auv_mj.runner import simulate_into
    from auv_mj.scenario import load

    scenario = load("case1", [("t_end", 30.0)])
    folders = {how: tmp_path / how for how in ("alongside", "here")}
    values = {}
    for how, out in folders.items():
        out.mkdir()
        values[how] = simulate_into(
            scenario, out, record=True, quiet=True, alongside=how == "alongside"
        )
    assert values["alongside"]["status"] == values["here"]["status"] == "ok"
    files = {how: sorted(p.relative_to(f) for p in f.rglob("*") if p.is_file())
             for how, f in folders.items()}  # fmt: skip
    assert files["alongside"] == files["here"] and len(files["here"]) == 9
    for name in files["here"]:
        if name.suffix in (".png", ".csv", ".toml"):
            a, b = (f / name for f in folders.values())
            assert a.read_bytes() == b.read_bytes(), name
