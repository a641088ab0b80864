"""The error boundary (auv_mj.errors) as the real process meets it: bad input through the real
entry point, SIGINT/SIGTERM/SIGKILL during a long run and at random moments of a run's life,
a full disk at any point, a reader that closes the pipe, and a run's stderr. The commands run
as real processes (``python -m auv_mj``), so exit statuses, signals and stderr are what a user
sees; the recordings are checked with ``rerun rrd verify`` (its config and data folders in a
temporary folder, so it reads no user settings and records no usage data).
"""

from __future__ import annotations

import json
import random
import select
import signal
import subprocess
import time
from pathlib import Path

import pytest
from helpers import (
    AUV,
    CASE1_10X,
    LOG_EVERY,
    ROOT,
    listing,
    metrics_of,
    one_line,
    verify,
)

from auv_mj import outdir, outputs


@pytest.mark.slow
def test_bad_input_through_the_real_entry_point_has_no_traceback(tmp_path):
    path = tmp_path / "bad.toml"
    path.write_text("[controller]\nmu = nan\n")
    proc = subprocess.run(
        [*AUV, "run", str(path), "--out", str(tmp_path / "o")],
        capture_output=True,
        text=True,
        timeout=120,
        check=False,
    )
    assert proc.returncode == 2
    assert "'controller.mu' must be a finite number" in one_line(proc.stderr)
    assert not (tmp_path / "o").exists()


def _start_long_run(out: Path, *, record: bool) -> subprocess.Popen:
    args = [*AUV, "run", "case1", "--out", str(out)]
    args += ["--set", f"t_end={CASE1_10X!r}"] + ([] if record else ["--no-record"])
    return subprocess.Popen(args, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def _wait_until_simulating(proc: subprocess.Popen, timeout: float = 60.0) -> None:
    """Read the run's stderr until its first progress line ("  0%  t = ...")."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        ready, _, _ = select.select([proc.stderr], [], [], 0.5)
        if ready:
            line = proc.stderr.readline()
            if not line:
                break
            if "%  t =" in line:
                return
    raise AssertionError(f"no progress line; exit status {proc.poll()}")


SIGNALS = {"SIGINT": signal.SIGINT, "SIGTERM": signal.SIGTERM, "SIGKILL": signal.SIGKILL}


@pytest.fixture(scope="module")
def signalled_runs(tmp_path_factory):
    """Three long runs (10x Case 1, recorded) started at once, each sent one signal about a
    second after its first progress line: {name: (folder, exit status, stdout, stderr)}."""
    root = tmp_path_factory.mktemp("signals")
    procs = {name: _start_long_run(root / name, record=True) for name in SIGNALS}
    results = {}
    try:
        for proc in procs.values():
            _wait_until_simulating(proc)
        time.sleep(1.0)  # a few blocks into the runs
        for name, proc in procs.items():
            proc.send_signal(SIGNALS[name])
        for name, proc in procs.items():
            stdout, stderr = proc.communicate(timeout=120)
            results[name] = (root / name, proc.returncode, stdout, stderr)
    finally:
        for proc in procs.values():
            proc.kill()
            proc.communicate()
    return results


@pytest.mark.slow
@pytest.mark.parametrize("name", ["SIGINT", "SIGTERM"])
def test_a_signal_finishes_every_file_with_status_interrupted(signalled_runs, name, tmp_path):
    out, returncode, stdout, stderr = signalled_runs[name]
    assert returncode == 128 + int(SIGNALS[name]), stderr  # 130 for SIGINT, 143 for SIGTERM
    assert "interrupted" in stdout and "Traceback" not in stderr
    assert not list(out.glob("*.partial")) and not (out / "figures.partial").exists()
    m = metrics_of(out)
    assert m["status"] == "interrupted" and m["message"].startswith("interrupted at t = ")
    assert 0.0 < m["sim_time"] < CASE1_10X
    series = outputs.read_csv(out / "timeseries.csv")  # whole rows, up to the stop
    assert series["t"].size == m["steps"] // LOG_EVERY + 1 and series["t"][-1] == m["sim_time"]
    assert (out / "figures" / "trajectory.png").is_file()
    proc = verify(out / "recording.rrd", tmp_path)
    assert proc.returncode == 0, proc.stderr
    from auv_mj.viz.recording import summarize

    summary = summarize(out / "recording.rrd")
    assert summary["footer"] and summary["time_range"][1] == pytest.approx(m["sim_time"])


@pytest.mark.slow
def test_a_killed_run_leaves_no_complete_looking_file(signalled_runs):
    # SIGKILL cannot be caught: whatever was being written keeps its temporary name
    out, returncode, _, _ = signalled_runs["SIGKILL"]
    assert returncode == -signal.SIGKILL
    names = {p.name for p in out.iterdir()} - set(outdir.OWN)
    assert names == {"scenario.toml", "timeseries.csv.partial", "recording.rrd.partial"}


def cli(*args: str, timeout: float = 120, **kw) -> subprocess.CompletedProcess:
    return subprocess.run(
        [*AUV, *args], capture_output=True, text=True, timeout=timeout, cwd=ROOT, **kw
    )


@pytest.fixture
def tiny_disk(tmp_path, request):
    """A tmpfs of ``request.param`` KiB mounted at a temporary folder (skipped where the
    machine does not let the tests mount one)."""
    mount = tmp_path / "disk"
    mount.mkdir()
    size = request.param
    done = subprocess.run(
        ["mount", "-t", "tmpfs", "-o", f"size={size}k", "tmpfs", str(mount)], capture_output=True
    )
    if done.returncode != 0:
        pytest.skip(f"cannot mount a tmpfs here: {done.stderr.decode().strip()}")
    try:
        yield mount
    finally:
        subprocess.run(["umount", "-l", str(mount)], check=False)


# the sizes fall in the scenario, the CSV, the recording, the figures, and past the end
DISK_KIB = [8, 160, 600, 1000, 1400, 2000, 16384]


@pytest.mark.slow
@pytest.mark.parametrize("tiny_disk", DISK_KIB, indirect=True, ids=lambda k: f"{k}KiB")
def test_a_full_disk_at_any_point_is_exit_1_and_no_metrics_or_a_complete_run(tiny_disk):
    out = tiny_disk / "run"
    result = cli("run", "case1", "--out", str(out), "--quiet", "--set", "t_end=60")
    if result.returncode == 0:
        assert json.loads((out / "metrics.json").read_text())["status"] == "ok"
        assert {"timeseries.csv", "recording.rrd", "figures/inputs.png"} <= listing(out)
        return
    assert result.returncode == 1, result.stderr
    line = one_line(result.stderr)
    assert "disk is full" in line, line
    if out.exists():
        assert not (out / "metrics.json").exists()
        assert not (out / outdir.LOCK).exists()
        finished = {p.name for p in out.iterdir()} - {*outdir.OWN, "scenario.toml"}
        # what is under a final name was complete before the disk filled
        assert finished <= {"timeseries.csv", "figures", "figures.partial", "recording.rrd"} | {
            n for n in finished if n.endswith(".partial")
        }


@pytest.mark.slow
@pytest.mark.parametrize("tiny_disk", [8, 16384], indirect=True, ids=["full", "roomy"])
def test_the_disk_sizes_cover_both_outcomes(tiny_disk, request):
    out = tiny_disk / "run"
    code = cli("run", "case1", "--out", str(out), "--quiet", "--set", "t_end=60").returncode
    assert code == (1 if "full" in request.node.name else 0)


@pytest.mark.slow
def test_sigint_or_sigterm_at_random_moments_is_130_143_or_done_never_a_traceback(tmp_path):
    rng = random.Random(13)
    seen = set()
    for i in range(14):
        out = tmp_path / f"sig{i}"
        sig = (signal.SIGINT, signal.SIGTERM)[i % 2]
        delay = rng.uniform(0.0, 4.5)  # start-up ~1.5 s, simulation ~0.7 s, outputs ~1.5 s
        proc = subprocess.Popen(
            [*AUV, "run", "case1", "--out", str(out), "--quiet", "--set", "t_end=150"],
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
            cwd=ROOT,
        )
        time.sleep(delay)
        proc.send_signal(sig)
        _, err = proc.communicate(timeout=120)
        code = proc.returncode
        interrupted = 128 + int(sig)  # 130 for SIGINT, 143 for SIGTERM
        assert code in (0, interrupted), (delay, sig, code, err)
        assert "Traceback" not in err, err
        if out.exists():
            assert not (out / outdir.LOCK).exists()
            if (out / "metrics.json").exists():
                status = json.loads((out / "metrics.json").read_text())["status"]
                assert status == ("ok" if code == 0 else "interrupted"), (delay, status, code)
                seen.add(status)
            else:  # stopped before the run began: no data under a final name
                assert code == interrupted
                assert not (out / "timeseries.csv").exists()
                seen.add("before")
        else:
            assert code == interrupted
            seen.add("before")
    assert "interrupted" in seen  # the delays reach into the run's life, not only around it


@pytest.mark.parametrize(
    "args",
    [["sweep", "roa", "--dry-run"], ["scenarios"], ["controllers"]],
    ids=["sweep-dry-run", "scenarios", "controllers"],
)
def test_a_reader_that_goes_away_is_exit_141_and_no_traceback(args):
    proc = subprocess.Popen([*AUV, *args], stdout=subprocess.PIPE, stderr=subprocess.PIPE, cwd=ROOT)
    proc.stdout.readline()
    proc.stdout.close()  # like `| head -1`
    err = proc.stderr.read().decode()
    proc.wait(timeout=60)
    assert "Traceback" not in err and "Exception ignored" not in err, err
    assert proc.returncode in (0, 141)  # 0 if everything fitted the pipe before it closed


@pytest.mark.slow
def test_a_runs_stderr_holds_only_auv_mjs_own_lines(tmp_path):
    result = cli("run", "case1", "--out", str(tmp_path / "r"), "--set", "t_end=30")
    assert result.returncode == 0
    for line in result.stderr.splitlines():
        assert line.startswith(("  ", "auv-mj")), line  # progress lines and our own
    diverged = cli(
        "run", "case1", "--out", str(tmp_path / "d"), "--quiet", "--set", "vehicle.X_u=500"
    )
    assert diverged.returncode == 3
    assert one_line(diverged.stderr).startswith("auv-mj: case1 diverged")
