"""When each phase of one ``auv-mj run case1`` starts and ends, measured from its own
start (not a test).

    python bench/run_phases.py [--reps N] [--figures auto|alongside|here]

Runs ``auv-mj run case1 --out DIR --quiet`` in a fresh interpreter ``--reps`` times (default
5), through a driver that wraps the pipeline's functions with a stopwatch (the command is the
same: ``auv_mj.cli.main`` then ``auv_mj.cli_shared.end_program``), and prints the median of
each phase's end and length, from the interpreter's start (``time.perf_counter`` at the
driver's first line; Python's own start-up before it is in "exit and the rest"):

- imports and checks: the CLI, the scenario, its controller and vehicle checked (MuJoCo's
  import), the output folder, the figures' child started;
- the plant: numba's import and its cached code loaded, the model compiled;
- the closed loop (``metrics.json``'s ``wall_time`` is this, less the plant's set-up);
- the writing thread's tail: the CSV's last blocks and the recording (Rerun imported now);
- the figures: what is left of drawing them (in the child or here) after that;
- exit and the rest: the summary, the exit handlers, Python's start-up.

No test depends on these timings.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

DRIVER = r"""
import os, sys, time, functools
T0 = time.perf_counter()
marks = {}
def wrap(owner, name):
    f = getattr(owner, name)
    @functools.wraps(f)
    def timed(*a, **k):
        marks.setdefault(name + ">", time.perf_counter() - T0)
        try:
            return f(*a, **k)
        finally:
            marks[name + "<"] = time.perf_counter() - T0
    setattr(owner, name, timed)
from auv_mj import cli, runner, simulation
from auv_mj.cli_shared import end_program
wrap(runner, "_simulate"); wrap(runner, "_figures"); wrap(runner.RunSinks, "close")
wrap(simulation, "components")
status = cli.main(sys.argv[1:])
marks["main<"] = time.perf_counter() - T0
os.write(int(os.environ["AUV_MJ_PHASES_FD"]), json.dumps(marks).encode())
end_program(status)
"""

PHASES = (
    ("imports and checks", None, "components>"),
    ("the plant (numba, its cached code, the model)", "components>", "components<"),
    ("the closed loop", "components<", "_simulate<"),
    ("the writing thread's tail (CSV, recording)", "close>", "close<"),
    ("the figures, after that", "close<", "_figures<"),
)


def one(figures: str) -> dict[str, float]:
    read, write = os.pipe()
    env = {**os.environ, "PYTHONPATH": str(ROOT), "AUV_MJ_FIGURES": figures,
           "AUV_MJ_PHASES_FD": str(write)}  # fmt: skip
    with tempfile.TemporaryDirectory(prefix="auv_mj_phases_") as tmp:
        cmd = [sys.executable, "-c", "import json\n" + DRIVER, "run", "case1", "--out",
               str(Path(tmp) / "out"), "--quiet"]  # fmt: skip
        t0 = time.perf_counter()
        proc = subprocess.Popen(cmd, cwd=tmp, env=env, pass_fds=(write,), stdout=subprocess.DEVNULL)
        os.close(write)
        with os.fdopen(read, "rb") as pipe:
            data = pipe.read()
        code = proc.wait()
        wall = time.perf_counter() - t0
    if code != 0 or not data:
        raise RuntimeError(f"auv-mj run case1 exited {code}")
    marks = json.loads(data)
    row = {label: marks[end] - (marks[start] if start else 0.0) for label, start, end in PHASES}
    row["exit and the rest"] = wall - marks["_figures<"]
    row["whole command"] = wall
    return row


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--reps", type=int, default=5)
    ap.add_argument("--figures", default="auto", choices=("auto", "alongside", "here"))
    args = ap.parse_args(argv)
    one(args.figures)  # warm-up: the numba cache and the file cache
    load = os.getloadavg()
    rows = [one(args.figures) for _ in range(args.reps)]
    loads = " / ".join(f"{x:.1f}" for x in (*load, *os.getloadavg()))
    print(f"load average {loads} (1, 5, 15 min, before and after), {args.reps} reps, "
          f"AUV_MJ_FIGURES={args.figures}")  # fmt: skip
    print("| phase of `auv-mj run case1` | s, median | min-max |\n|---|---|---|")
    for key in rows[0]:
        values = [r[key] for r in rows]
        print(f"| {key} | {statistics.median(values):.2f} | {min(values):.2f}-{max(values):.2f} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
