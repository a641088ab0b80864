"""Where the time of a whole ``auv-mj run case1`` goes, start-up and exit included (not a test).

    python bench/whole_run.py [--reps N] [--against OTHER_CHECKOUT ...]
                              [--variant LABEL:NAME=VALUE[@TREE] ...] [--nice N]

Each repetition runs ``python -m auv_mj run case1 --out DIR --quiet`` in a fresh interpreter
under ``-X importtime`` with ``PYTHONPATH`` set to the checkout (this one, then each
``--against`` tree and each ``--variant``, this checkout (or TREE) with an environment variable
set, e.g. ``here:AUV_MJ_FIGURES=here``; alternated so that load elsewhere on the machine hits them
alike) and records its wall time, its CPU time (user + system of the command and the
processes it started, from ``wait4``) and what its imports cost, grouped by what pulls them
in. ``--nice N`` runs every command under ``nice -n N`` (a negative N, as root, lets the
machine's other jobs yield to it: an approximation of an idle machine). Then runs of this
checkout's pipeline in this process (``measure.outputs_breakdown``: the same ``simulate_into``
as the command, its figures drawn in this process) time its parts: the closed loop, the CSV,
the recording, the figures, the metrics (``--reps`` times after a warm-up run). Prints medians
over the repetitions as Markdown tables (``docs/performance.md``, "The whole command"). No
test depends on these timings.
"""

from __future__ import annotations

import argparse
import os
import re
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

# top-level imports of `auv-mj run`, by what needs them (the first matching prefix wins)
GROUPS = (
    ("figures (matplotlib)", ("auv_mj.viz.figures", "matplotlib")),
    ("recording (rerun, pyarrow)", ("auv_mj.viz.recording", "rerun", "pyarrow")),
    ("native engine (numba, compiled code's modules)", ("auv_mj.native", "numba", "llvmlite")),
    ("simulation (MuJoCo, the plant, the loop)", ("auv_mj.simulation", "auv_mj.plant", "mujoco")),
    ("scenario, controllers, numpy", ("auv_mj.scenario", "auv_mj.controllers", "numpy")),
)
OTHER = "everything else (the CLI, the standard library)"
_LINE = re.compile(r"import time:\s+\d+ \|\s+(\d+) \| (\S.*)")


def import_groups(stderr: str) -> dict[str, float]:
    """Seconds of the top-level imports in ``-X importtime`` output, by :data:`GROUPS`."""
    spent = dict.fromkeys([g for g, _ in GROUPS] + [OTHER], 0.0)
    for line in stderr.splitlines():
        m = _LINE.match(line)
        if not m:
            continue  # a nested import (indented) is in its parent's cumulative time
        name = m.group(2)
        group = next((g for g, prefixes in GROUPS if name.startswith(prefixes)), OTHER)
        spent[group] += int(m.group(1)) * 1e-6
    return spent


def one_run(tree: Path, extra_env: dict[str, str], nice: int | None) -> dict[str, float]:
    """Wall, CPU and import seconds of one ``python -m auv_mj run case1`` from ``tree``."""
    env = {**os.environ, "PYTHONPATH": str(tree), **extra_env}
    with tempfile.TemporaryDirectory(prefix="auv_mj_whole_") as tmp:
        cmd = [sys.executable, "-X", "importtime", "-m", "auv_mj", "run", "case1", "--out",
               str(Path(tmp) / "out"), "--quiet"]  # fmt: skip
        if nice is not None:
            cmd = ["nice", "-n", str(nice), *cmd]
        before, t0 = os.times(), time.perf_counter()
        done = subprocess.run(cmd, cwd=tmp, env=env, capture_output=True, text=True)
        wall, after = time.perf_counter() - t0, os.times()
    if done.returncode != 0:
        raise RuntimeError(f"{' '.join(cmd)} exited {done.returncode}: {done.stderr[-2000:]}")
    cpu = (after.children_user - before.children_user) + (
        after.children_system - before.children_system
    )
    return {"wall": wall, "cpu": cpu, **import_groups(done.stderr)}


def table(results: dict[str, list[dict[str, float]]]) -> str:
    names = list(results)
    lines = ["| s, median | " + " | ".join(names) + " |", "|---" * (len(names) + 1) + "|"]
    keys = ["wall", *[g for g, _ in GROUPS], OTHER]
    for key in keys:
        label = "whole command, wall" if key == "wall" else f"imports: {key}"
        cells = [f"{statistics.median(r[key] for r in results[n]):.2f}" for n in names]
        lines.append(f"| {label} | " + " | ".join(cells) + " |")
    cells = [f"{statistics.median(r['cpu'] for r in results[n]):.2f}" for n in names]
    lines.append("| whole command, CPU (user + system) | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--reps", type=int, default=5)
    ap.add_argument("--against", type=Path, action="append", default=[])
    ap.add_argument("--variant", action="append", default=[], metavar="LABEL:NAME=VALUE[@TREE]")
    ap.add_argument("--nice", type=int, default=None)
    args = ap.parse_args(argv)
    trees = {"this checkout": (ROOT, {}), **{str(t): (t.resolve(), {}) for t in args.against}}
    for text in args.variant:
        label, _, assignment = text.partition(":")
        assignment, _, tree = assignment.partition("@")
        name, _, value = assignment.partition("=")
        trees[label] = (Path(tree).resolve() if tree else ROOT, {name: value})
    for tree, env in trees.values():
        one_run(tree, env, args.nice)  # warm-up: the numba cache and the file cache
    load = os.getloadavg()
    results: dict[str, list[dict[str, float]]] = {n: [] for n in trees}
    for _ in range(args.reps):
        for name, (tree, env) in trees.items():
            results[name].append(one_run(tree, env, args.nice))
    loads = " / ".join(f"{x:.1f}" for x in (*load, *os.getloadavg()))
    print(f"load average {loads} (1, 5, 15 min, before and after), {args.reps} reps")
    print(table(results))

    sys.path.insert(0, str(ROOT / "bench"))
    import measure

    from auv_mj.scenario import load

    scenario = load("case1")
    measure.outputs_breakdown(scenario)  # warm-up: the first run in a process loads more
    runs = [measure.outputs_breakdown(scenario) for _ in range(args.reps)]
    print("\n| part of simulate_into (in process), s, median | s |\n|---|---|")
    for key in runs[0]:
        value = statistics.median(r[key] for r in runs)
        print(f"| {measure.OUTPUT_PARTS.get(key, key)} | {value:.2f} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
