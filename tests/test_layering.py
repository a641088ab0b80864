"""Import and safety rules, held by ruff (configuration: pyproject.toml, controllers/ruff.toml).

- One-way imports: the controllers are pure (no MuJoCo, viewer, plotting, nor the project's
  plant, simulation or callbacks), so that the same controller could fly another simulator
  or a real vehicle, as plant, controller and observer are separate systems in Drake's
  systems framework. The bare names ``controllers`` and ``viz`` are never imported
  (``auv_mj.controllers``, ``auv_mj.viz``: see auv_mj/__init__.py).
- No network, unpickling, ``eval`` or ``exec`` in the package (auv_mj/, controllers/, viz/);
  Dask's client is imported only inside the function that needs it. At run time, a run and a
  replay open no network socket (traced with strace, where the machine has it).

ruff checks the source; a fresh interpreter checks what importing the controllers really
loads, which no linter sees (imports behind imports, dynamic imports).
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys

import pytest
from helpers import ROOT

CONTROLLERS = ROOT / "controllers"
RULES = "TID251,TID253,S102,S301,S307"  # banned-api, module-level bans, exec, pickle, eval

# what importing the controllers must not load: top-level packages and project modules
FORBIDDEN_TOP = {"mujoco", "dm_control", "rerun", "trimesh", "matplotlib", "pyarrow", "dask"}
FORBIDDEN_PROJECT = {
    "auv_mj.plant",
    "auv_mj.simulation",
    "auv_mj.callbacks",
    "auv_mj.runner",
    "auv_mj.cli",
    "auv_mj.viz",
}

PROBE = """\
import controllers.ct
import viz
import mujoco
from auv_mj import plant
from auv_mj.simulation import run
import auv_mj.callbacks
from auv_mj.viz import figures
import socket
import pickle
pickle.loads(b"")
eval("1")
exec("x = 1")
import dask
from auv_mj import dynamics


def lazy():
    import distributed
"""
# (line, rule) each probe file gets, by where it is said to be
EXPECTED = {
    "controllers": {
        (1, "TID251"), (2, "TID251"), (3, "TID251"), (4, "TID251"), (5, "TID251"),
        (6, "TID251"), (7, "TID251"), (8, "TID251"), (9, "TID251"), (10, "S301"),
        (11, "S307"), (12, "S102"), (13, "TID251"), (13, "TID253"), (18, "TID251"),
    },
    "auv_mj": {
        (1, "TID251"), (2, "TID251"), (8, "TID251"), (9, "TID251"), (10, "S301"),
        (11, "S307"), (12, "S102"), (13, "TID253"),
    },
    # tests and bench/ may eval or exec; the import bans hold everywhere
    "tests": {(1, "TID251"), (2, "TID251"), (8, "TID251"), (9, "TID251"), (13, "TID253")},
}  # fmt: skip


def _ruff(*args: str, stdin: str | None = None) -> subprocess.CompletedProcess:
    cmd = [sys.executable, "-m", "ruff", "check", "--no-cache", "--select", RULES, *args]
    return subprocess.run(
        cmd, input=stdin, capture_output=True, text=True, cwd=ROOT, timeout=120, check=False
    )


def test_controller_modules_exist() -> None:
    names = {p.name for p in CONTROLLERS.glob("*.py")}
    assert {"saturation.py", "transform.py", "observer.py", "ct.py", "smc.py"} <= names


@pytest.mark.slow
def test_ruff_import_and_safety_rules_pass_and_are_live(tmp_path) -> None:
    proc = _ruff("--output-format", "concise", ".")
    assert proc.returncode == 0, proc.stdout + proc.stderr
    # the same probe, as ruff sees it in each place: each rule fires where it should (a rule
    # that is off, or a config that is not picked up, shows here)
    probe = tmp_path / "probe.py"
    probe.write_text(PROBE)
    for where, expected in EXPECTED.items():
        name = ROOT / where / "_layering_probe.py"  # never written: names the file for ruff
        args = ("--output-format", "json", "--stdin-filename", str(name), "-")
        proc = _ruff(*args, stdin=probe.read_text())
        assert proc.returncode == 1, proc.stderr
        found = {(d["location"]["row"], d["code"]) for d in json.loads(proc.stdout)}
        assert found == expected, (where, sorted(found ^ expected))


def _forbidden_loaded(statements: str) -> set[str]:
    """The forbidden modules (simulator, viewers, plant) that ``statements`` load in a fresh
    interpreter."""
    code = (
        "import sys\n"
        + statements
        + f"top, project = {sorted(FORBIDDEN_TOP)!r}, {sorted(FORBIDDEN_PROJECT)!r}\n"
        "bad = sorted(m for m in sys.modules if m.split('.')[0] in top\n"
        "             or any(m == p or m.startswith(p + '.') for p in project))\n"
        "print(','.join(bad))\n"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT, check=True
    )
    return set(filter(None, out.stdout.strip().split(",")))


@pytest.mark.slow
def test_importing_controllers_loads_no_simulator_viewer_or_plant() -> None:
    """What no linter sees: import every controller module in a fresh interpreter."""
    mods = sorted(p.stem for p in CONTROLLERS.glob("*.py") if p.stem != "__init__")
    assert {"ct", "smc", "observer"} <= set(mods)
    assert _forbidden_loaded("".join(f"import auv_mj.controllers.{m}\n" for m in mods)) == set()
    # and the check can fire: importing the plant loads MuJoCo and a forbidden module
    assert {"mujoco", "auv_mj.plant"} <= _forbidden_loaded("import auv_mj.plant\n")


@pytest.mark.slow
def test_validating_a_scenario_loads_no_simulator_or_viewer() -> None:
    """Resolving and validating scenarios (both built-in controllers) imports no MuJoCo."""
    statements = "from auv_mj.scenario import load\nload('case1')\nload('case2')\n"
    assert _forbidden_loaded(statements) == set()


def _imports_of(path, package_root, modules):
    """The modules of ``modules`` that ``path`` imports anywhere (module level or inside
    functions): ``from a.b import c`` counts as a.b.c when that is a module, else a.b."""
    import ast

    tree = ast.parse(path.read_text())
    module = ".".join(path.relative_to(package_root).with_suffix("").parts)
    if module.endswith(".__init__"):
        module = module.removesuffix(".__init__")
    package = module if path.name == "__init__.py" else module.rpartition(".")[0]
    found = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            found |= {a.name for a in node.names}
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                parts = package.split(".")
                base = ".".join(parts[: len(parts) - node.level + 1] + ([base] if base else []))
            for a in node.names:
                sub = f"{base}.{a.name}"
                found.add(sub if sub in modules else base)
    return module, found


def test_no_import_circle_among_the_packages_modules():
    """Imports run one way: no module of auv_mj (controllers/ and viz/ as auv_mj.controllers
    and auv_mj.viz) imports, directly or through others, a module that imports it back,
    counting imports inside functions too (they hide a circle, they do not open it)."""
    from graphlib import CycleError, TopologicalSorter

    files = {}
    for folder, prefix in (("auv_mj", "auv_mj"), ("controllers", "auv_mj.controllers"),
                           ("viz", "auv_mj.viz")):  # fmt: skip
        for path in (ROOT / folder).rglob("*.py"):
            rel = path.relative_to(ROOT / folder).with_suffix("").parts
            name = ".".join((prefix, *rel)).removesuffix(".__init__")
            files[name] = path
    graph = {}
    for name, path in files.items():
        _, found = _imports_of(path, ROOT, files)
        graph[name] = {f for f in found if f in files and f != name}
    try:
        TopologicalSorter(graph).prepare()
    except CycleError as exc:
        pytest.fail(f"import circle: {' -> '.join(exc.args[1])}")


def test_the_package_is_the_same_in_a_checkout_as_in_a_wheel():
    """In a checkout, auv_mj.controllers and auv_mj.viz are the top-level folders (as a
    wheel carries them inside the package), and nothing else of the repository is part of
    the package: auv_mj.tests, auv_mj.bench, auv_mj.docs do not import."""
    code = (
        "import importlib, auv_mj.controllers, auv_mj.viz, auv_mj.controllers.ct as ct\n"
        "print(auv_mj.controllers.__file__); print(auv_mj.viz.__file__); print(ct.__name__)\n"
        "for name in ('tests', 'bench', 'docs', 'examples', 'models'):\n"
        "    try:\n"
        "        importlib.import_module('auv_mj.' + name)\n"
        "    except ModuleNotFoundError:\n"
        "        print('no', name)\n"
        "    else:\n"
        "        print('yes', name)\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         cwd=ROOT, check=True).stdout.split("\n")  # fmt: skip
    assert out[0] == str(ROOT / "controllers" / "__init__.py")
    assert out[1] == str(ROOT / "viz" / "__init__.py")
    assert out[2] == "auv_mj.controllers.ct"
    assert out[3:8] == ["no tests", "no bench", "no docs", "no examples", "no models"]


@pytest.mark.slow
@pytest.mark.skipif(shutil.which("strace") is None, reason="needs strace")
def test_run_and_replay_open_no_network_socket(tmp_path):
    trace = tmp_path / "trace"
    out = tmp_path / "run"
    py = sys.executable
    script = (
        f"{py} -m auv_mj run case1 --out {out} --quiet --set t_end=1 && {py} -m auv_mj replay {out}"
    )
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
    strace = ["strace", "-f", "--seccomp-bpf", "-qq", "-e", "trace=%network", "-e", "signal=none"]
    proc = subprocess.run(
        [*strace, "-o", str(trace), "sh", "-c", script],
        capture_output=True,
        text=True,
        env=env,
        timeout=180,
        check=False,
    )
    if proc.returncode != 0 and (not trace.exists() or "strace:" in proc.stderr):
        pytest.skip(f"strace cannot trace here: {proc.stderr.strip()[:200]}")
    assert proc.returncode == 0, proc.stderr
    # local AF_UNIX socket pairs (threads talking inside a process) are no network
    inet = [line for line in trace.read_text().splitlines() if "AF_INET" in line]
    assert not inet, inet[:5]
