"""The one safe writer and the rerun convention, as a hostile user meets them.

Every command writes through :mod:`auv_mj.textio`'s exclusive creation and owns its folder
through :func:`auv_mj.outdir.owned`: a link anywhere on a path a command would write or
delete (a temporary name, an output folder, the manifest) is refused with exit 2 before
anything is written or deleted, and the file it points to is never touched. Rerunning a
command replaces its previous outputs and keeps everything else; another command's folder
needs ``--force``. In this process (``auv_mj.cli.main``), short runs.
"""

from __future__ import annotations

import json
import os
import shutil
from pathlib import Path

import pytest
from helpers import one_line, run_cli

from auv_mj import outdir, textio

QUIET = ["--quiet", "--set", "t_end=1.0"]
SPEC = '''name = "tiny"
base = "case1"
[set]
t_end = 0.5
[[axes]]
key = "controller.mu"
values = [0.01, 0.02]
'''


def snapshot(folder: Path) -> dict[str, tuple]:
    """Every path under ``folder`` (links not followed) with its kind, size and mtime."""
    out = {}
    for p in sorted(folder.rglob("*")):
        st = p.lstat()
        out[str(p.relative_to(folder))] = (st.st_mode, st.st_size, st.st_mtime_ns)
    return out


@pytest.fixture(scope="module")
def made(tmp_path_factory) -> dict[str, Path]:
    """One folder of each command, written once: copy before changing."""
    root = tmp_path_factory.mktemp("made")
    spec = root / "tiny.toml"
    spec.write_text(SPEC)
    folders = {
        "run": (["run", "case1", *QUIET], root / "run"),
        "sweep": (["sweep", str(spec), "--workers", "0", "--quiet"], root / "sweep"),
        "compare": (["compare", "case1", "case2", *QUIET, "--no-record"], root / "compare"),
        "manoeuvre": (
            ["manoeuvre", "zigzag", "--set", "duration=5", "--set", "approach=1"],
            root / "manoeuvre",
        ),
    }
    for args, out in folders.values():
        status, _, stderr = run_cli([*args, "--out", str(out)])
        assert status == 0, stderr
    assert run_cli(["analyze", str(root / "run"), "--no-resimulate"])[0] == 0
    return {name: out for name, (_, out) in folders.items()} | {"spec": spec}


def command(kind: str, made: dict[str, Path], out: Path, force: bool) -> list[str]:
    args = {
        "run": ["run", "case1", *QUIET],
        "analyze": ["analyze", str(out), "--no-resimulate"],
        "sweep": ["sweep", str(made["spec"]), "--workers", "0", "--quiet"],
        "compare": ["compare", "case1", "case2", *QUIET, "--no-record"],
        "manoeuvre": ["manoeuvre", "zigzag", "--set", "duration=5", "--set", "approach=1"],
    }[kind]
    if kind != "analyze":
        args += ["--out", str(out)]
    return args + (["--force"] if force and kind != "analyze" else [])


# (command, the folder it writes into, the path in it made a link to outside)
LINKS = [
    ("run", "run", "timeseries.csv.partial"),
    ("run", "run", "recording.rrd.partial"),
    ("run", "run", "metrics.json.partial"),
    ("run", "run", "scenario.toml.partial"),
    ("run", "run", "figures.partial"),
    ("run", "run", "figures"),
    ("run", "run", ".auv-mj-manifest.json.partial"),
    ("analyze", "run", "analysis.json.partial"),
    ("analyze", "run", "analysis.partial"),
    ("analyze", "run", "analysis"),
    ("sweep", "sweep", "results.csv.partial"),
    ("sweep", "sweep", "journal.jsonl"),
    ("sweep", "sweep", "summary.md.partial"),
    ("compare", "compare", "comparison.md.partial"),
    ("compare", "compare", "case1"),
    ("manoeuvre", "manoeuvre", "zigzag.png.partial"),
    ("manoeuvre", "manoeuvre", "metrics.json.partial"),
]


FOLDERS = {"figures.partial", "figures", "analysis.partial", "analysis", "case1"}


@pytest.mark.parametrize("force", [False, True])
@pytest.mark.parametrize(("kind", "folder", "name"), LINKS)
def test_a_link_on_any_path_a_command_writes_is_refused_and_nothing_is_touched(
    tmp_path, made, kind, folder, name, force
):
    out = tmp_path / "out"
    shutil.copytree(made[folder], out, symlinks=True)
    outside = tmp_path / "outside"
    outside.mkdir()
    (outside / "precious.txt").write_text("precious")
    target = outside if name in FOLDERS else outside / "precious.txt"
    path = out / name
    if path.is_dir():
        shutil.rmtree(path)
    elif path.exists():
        path.unlink()
    path.symlink_to(target)
    before, outside_before = snapshot(out), snapshot(outside)
    status, _, stderr = run_cli(command(kind, made, out, force))
    assert status == 2, stderr
    line = one_line(stderr)
    assert "symbolic link" in line and name in line
    assert snapshot(out) == before  # nothing deleted, nothing written
    assert snapshot(outside) == outside_before
    assert (outside / "precious.txt").read_text() == "precious"


def test_create_exclusive_replaces_a_link_and_never_writes_through_it(tmp_path):
    target = tmp_path / "target"
    target.write_text("precious")
    tmp = tmp_path / "x.partial"
    tmp.symlink_to(target)
    with textio.create_exclusive(tmp) as f:
        f.write("new")
    assert not tmp.is_symlink() and tmp.read_text() == "new"
    assert target.read_text() == "precious"
    leftover = tmp_path / "d.partial"
    (leftover / "old").mkdir(parents=True)
    assert textio.fresh_dir(leftover) == leftover and list(leftover.iterdir()) == []
    textio.write_atomic(tmp_path / "final", "text")  # over the name a link held
    assert (tmp_path / "final").read_text() == "text" and target.read_text() == "precious"


# ------------------------------------------------------------------ rerunning, per command


@pytest.mark.parametrize("kind", ["run", "sweep", "compare", "manoeuvre", "analyze"])
def test_rerunning_a_command_replaces_its_outputs_and_keeps_other_files(tmp_path, made, kind):
    out = tmp_path / "out"
    shutil.copytree(made["run" if kind == "analyze" else kind], out, symlinks=True)
    (out / "notes.txt").write_text("mine")
    status, _, stderr = run_cli(command(kind, made, out, force=False))
    assert status == 0, stderr
    assert (out / "notes.txt").read_text() == "mine"
    listed = json.loads((out / outdir.MANIFEST).read_text())
    assert listed["command"] == ("run" if kind == "analyze" else kind)
    assert all((out / f).exists() for f in listed["files"])
    assert not list(out.rglob("*.partial"))


def test_analyze_without_figures_replaces_the_previous_analysis_and_leaves_no_empty_folder(
    tmp_path, made
):
    out = tmp_path / "run"
    shutil.copytree(made["run"], out, symlinks=True)
    assert (out / "analysis").is_dir()
    status, _, stderr = run_cli(["analyze", str(out), "--no-resimulate", "--no-figures"])
    assert status == 0, stderr
    assert not (out / "analysis").exists()  # its figures described the previous analysis
    assert json.loads((out / "analysis.json").read_text())["analysis"] == "complete"
    assert (out / "figures").is_dir() and (out / "metrics.json").is_file()  # the run's kept


@pytest.mark.parametrize(
    ("kind", "into"), [("sweep", "run"), ("run", "sweep"), ("manoeuvre", "run"), ("run", "compare")]
)
def test_another_commands_folder_needs_force(tmp_path, made, kind, into):
    out = tmp_path / "out"
    shutil.copytree(made[into], out, symlinks=True)
    before = snapshot(out)
    status, _, stderr = run_cli(command(kind, made, out, force=False))
    assert status == 2
    assert f"auv-mj {into}" in one_line(stderr) and "--force" in one_line(stderr)
    assert snapshot(out) == before


def test_analyze_of_another_commands_folder_is_refused(tmp_path, made):
    out = tmp_path / "out"
    shutil.copytree(made["run"], out, symlinks=True)
    (out / outdir.MANIFEST).write_text(json.dumps({"command": "sweep", "files": []}))
    status, _, stderr = run_cli(["analyze", str(out), "--no-resimulate"])
    assert status == 2 and "auv-mj sweep" in one_line(stderr)


# ------------------------------------------------------------------------------ lock files


@pytest.mark.parametrize(
    ("content", "force", "status", "words"),
    [
        ("[1, 2]", False, 2, "stale lock"),
        ("[1, 2]", True, 0, None),
        ('{"pid": ' + "9" * 5000 + "}", False, 2, "stale lock"),
        ('{"pid": ' + "9" * 5000 + "}", True, 0, None),
        ('{"pid": 99999999999999999999}', True, 0, None),
        ("x" * 100_000, True, 0, None),
        ("folder", True, 2, "not a lock auv-mj wrote"),
    ],
)
def test_any_lock_file_is_a_stale_lock_or_refused_in_one_line(
    tmp_path, made, content, force, status, words
):
    out = tmp_path / "out"
    shutil.copytree(made["run"], out, symlinks=True)
    lock = out / outdir.LOCK
    if content == "folder":
        lock.mkdir()
    else:
        lock.write_text(content)
    code, _, stderr = run_cli(command("run", made, out, force))
    assert code == status, stderr
    if words:
        assert words in one_line(stderr)


def test_a_second_analyze_is_told_the_first_is_analyze(tmp_path, made):
    out = tmp_path / "out"
    shutil.copytree(made["run"], out, symlinks=True)
    with outdir.owned(out, "analyze", force=False, resume=True, kind="run"):
        status, _, stderr = run_cli(["analyze", str(out), "--no-resimulate"])
    assert status == 2 and "`auv-mj analyze`" in one_line(stderr)
    assert "run folder" in one_line(stderr) or "being written" in one_line(stderr)


def test_a_read_only_run_folder_names_the_run_folder_not_out(tmp_path, made):
    if os.geteuid() == 0:
        pytest.skip("root writes into read-only folders")
    out = tmp_path / "out"
    shutil.copytree(made["run"], out, symlinks=True)
    out.chmod(0o555)
    try:
        status, _, stderr = run_cli(["analyze", str(out), "--no-resimulate"])
    finally:
        out.chmod(0o755)
    assert status == 2 and "run folder" in one_line(stderr) and "--out" not in stderr


@pytest.mark.parametrize("kind", ["run", "analyze", "sweep", "manoeuvre"])
def test_a_users_file_of_an_output_name_is_never_overwritten_without_force(tmp_path, made, kind):
    out = tmp_path / "out"
    shutil.copytree(made["run" if kind == "analyze" else kind], out, symlinks=True)
    name = {"run": "recording.rrd", "analyze": "analysis.rrd", "sweep": "results.parquet",
            "manoeuvre": "zigzag.csv"}[kind]  # fmt: skip
    listed = json.loads((out / outdir.MANIFEST).read_text())
    listed["files"] = [f for f in listed["files"] if f != name]  # the user's, not auv-mj's
    (out / outdir.MANIFEST).write_text(json.dumps(listed))
    (out / name).write_text("mine")
    status, _, stderr = run_cli(command(kind, made, out, force=False))
    assert status == 2 and name in one_line(stderr) and "no auv-mj write listed" in stderr
    assert (out / name).read_text() == "mine"
