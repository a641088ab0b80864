"""Where the time of a whole ``auv-mj run case1`` goes, start-up and exit included (not a test).

    python bench/whole_run.py [--reps N] [--against OTHER_CHECKOUT ...]
                              [--variant LABEL:NAME=VALUE[@TREE] ...] [--nice N]

Each repetition measures the bare ``mj_step`` floor for Case 1's steps in this process, then
runs ``python -m auv_mj run case1 --out DIR --quiet`` in a fresh interpreter with
``PYTHONPATH`` set to the checkout (this one, then each ``--against`` tree and each
``--variant``, this checkout (or TREE) with an environment variable set, e.g.
``here:AUV_MJ_FIGURES=here``; alternated so that load elsewhere on the machine hits them
alike) twice: plainly, for its wall time, its CPU time (user + system of the command and the
processes it started, from ``wait4``) and its ``metrics.json`` ``wall_time`` (the loop with
its sinks, also as a ratio to the floor of the same repetition), and under ``-X importtime``
for what its imports cost, grouped by what pulls them in (that run's wall is shown too: the
import timer slows what it times). ``--nice N`` runs every command under ``nice -n N`` (a
negative N, as root, lets the machine's other jobs yield to it: an approximation of an idle
machine). Then runs of this
checkout's pipeline in this process (``measure.outputs_breakdown``: the same ``simulate_into``
as the command, its figures drawn in this process) time its parts: the closed loop, the CSV,
the recording, the figures, the metrics (``--reps`` times after a warm-up run). Prints medians
over the repetitions as Markdown tables (``docs/performance.md``, "The whole command"). No
test depends on these timings.
"""

from __future__ import annotations

import argparse
import json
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


def one_run(tree: Path, extra_env: dict[str, str], nice: int | None, importtime: bool) -> dict:
    """Wall, CPU and ``metrics.json``'s ``wall_time`` of one ``python -m auv_mj run case1``
    from ``tree``; under ``-X importtime`` (which slows the imports it times) also what the
    imports cost, by :data:`GROUPS`."""
    env = {**os.environ, "PYTHONPATH": str(tree), **extra_env}
    with tempfile.TemporaryDirectory(prefix="auv_mj_whole_") as tmp:
        out = Path(tmp) / "out"
        cmd = [sys.executable, *(["-X", "importtime"] if importtime else []), "-m", "auv_mj",
               "run", "case1", "--out", str(out), "--quiet"]  # fmt: skip
        if nice is not None:
            cmd = ["nice", "-n", str(nice), *cmd]
        before, t0 = os.times(), time.perf_counter()
        done = subprocess.run(cmd, cwd=tmp, env=env, capture_output=True, text=True)
        wall, after = time.perf_counter() - t0, os.times()
        if done.returncode != 0:
            raise RuntimeError(f"{' '.join(cmd)} exited {done.returncode}: {done.stderr[-2000:]}")
        loop = json.loads((out / "metrics.json").read_text())["wall_time"]
    cpu = (after.children_user - before.children_user) + (
        after.children_system - before.children_system
    )
    if importtime:
        return {"wall_importtime": wall, **import_groups(done.stderr)}
    return {"wall": wall, "cpu": cpu, "wall_time": loop}


ROWS = {
    "wall": "whole command, wall",
    "cpu": "whole command, CPU (user + system)",
    "wall_time": "metrics.json wall_time (the loop with its sinks)",
    "x_floor": "wall_time / bare mj_step floor (same repetition)",
    "wall_importtime": "whole command under -X importtime, wall",
    **{g: f"imports: {g}" for g in [*(g for g, _ in GROUPS), OTHER]},
}


def table(results: dict[str, list[dict[str, float]]]) -> str:
    names = list(results)
    lines = ["| s, median | " + " | ".join(names) + " |", "|---" * (len(names) + 1) + "|"]
    for key, label in ROWS.items():
        cells = [f"{statistics.median(r[key] for r in results[n]):.2f}" for n in names]
        lines.append(f"| {label} | " + " | ".join(cells) + " |")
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
    sys.path.insert(0, str(ROOT / "bench"))
    import measure
    from one_source import floor as floor_per_step

    from auv_mj.scenario import load

    scenario = load("case1")
    steps = round(scenario.t_end / scenario.timestep)
    for tree, env in trees.values():
        one_run(tree, env, args.nice, False)  # warm-up: the numba cache and the file cache
    load_before = os.getloadavg()
    results: dict[str, list[dict[str, float]]] = {n: [] for n in trees}
    for _ in range(args.reps):
        floor = floor_per_step(scenario, steps) * steps  # bare mj_step, in this process
        for name, (tree, env) in trees.items():
            row = one_run(tree, env, args.nice, False)
            row["x_floor"] = row["wall_time"] / floor
            results[name].append({**row, **one_run(tree, env, args.nice, True)})
    loads = " / ".join(f"{x:.1f}" for x in (*load_before, *os.getloadavg()))
    print(f"load average {loads} (1, 5, 15 min, before and after), {args.reps} reps")
    print(table(results))

    measure.outputs_breakdown(scenario)  # warm-up: the first run in a process loads more
    runs = [measure.outputs_breakdown(scenario) for _ in range(args.reps)]
    print("\n| part of simulate_into (in process), s, median | s |\n|---|---|")
    for key in runs[0]:
        value = statistics.median(r[key] for r in runs)
        print(f"| {measure.OUTPUT_PARTS.get(key, key)} | {value:.2f} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
