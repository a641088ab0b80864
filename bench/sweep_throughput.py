"""Sweep throughput with 1 and 2 local workers, measured in one script run (not a test).

    python bench/sweep_throughput.py [--runs 24] [--t-end 200] [--workers 1 2] [--repeat 3]

Runs the same sweep (Case 1, ``--runs`` noise seeds, ``--t-end`` s each) once per worker
count, ``--repeat`` times alternating the worker counts, each time into a fresh temporary
folder, and reports runs per minute over the whole sweep (process start-up included) and the
speed-up over one worker, per repetition and for the best repetition of each worker count
(the least disturbed by other users of the machine). The target is 2 workers >= 1.8 x one
worker. On a shared machine other processes take CPU from the workers: the share of the
CPUs the workers actually got (their CPU time / (workers x wall time)) and the load average
are printed beside, so a low speed-up can be told from a starved one.
"""

from __future__ import annotations

import argparse
import os
import resource
import tempfile
import time
from pathlib import Path

from auv_mj import sweep


def measure(workers: int, runs: int, t_end: float) -> tuple[float, float, float]:
    """(wall time of the sweep, mean run wall time, CPU time of the worker processes), s."""
    spec = sweep.parse_spec(
        {
            "name": f"throughput_w{workers}",
            "base": "case1",
            "set": {"t_end": t_end},
            "axes": [{"seeds": runs}],
        }
    )
    with tempfile.TemporaryDirectory() as tmp:
        cpu0 = _children_cpu()
        t0 = time.perf_counter()
        status = sweep.sweep(spec, Path(tmp), workers=workers, quiet=True, figures=False)
        wall = time.perf_counter() - t0
        cpu = _children_cpu() - cpu0  # the pool has joined its workers: their time is in
        rows = sweep.read_csv_rows(Path(tmp) / sweep.RESULTS_CSV)
    assert status == 0 and len(rows) == runs and all(r["status"] == "ok" for r in rows)
    return wall, sum(float(r["wall_time"]) for r in rows) / runs, cpu


def _children_cpu() -> float:
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--runs", type=int, default=24)
    p.add_argument("--t-end", type=float, default=200.0)
    p.add_argument("--workers", type=int, nargs="+", default=[1, 2])
    p.add_argument("--repeat", type=int, default=3)
    args = p.parse_args()
    print(
        f"{args.runs} runs of Case 1, t_end = {args.t_end} s each; {os.cpu_count()} CPUs; "
        f"code {sweep.code_version()}"
    )
    best: dict[int, float] = {}
    for rep in range(1, args.repeat + 1):
        rates = {}
        for w in args.workers:
            load0 = os.getloadavg()[0]
            wall, per_run, cpu = measure(w, args.runs, args.t_end)
            rates[w] = 60.0 * args.runs / wall
            best[w] = max(best.get(w, 0.0), rates[w])
            print(
                f"  repeat {rep}, workers {w}: {wall:5.1f} s, {rates[w]:6.1f} runs/min, "
                f"speed-up {rates[w] / rates[args.workers[0]]:4.2f}x; mean run {per_run:.2f} s; "
                f"workers had {cpu / (w * wall):.0%} of {w} CPU(s) ({cpu / args.runs:.2f} CPU s "
                f"per run); load average {load0:.2f} before, {os.getloadavg()[0]:.2f} after",
                flush=True,
            )
    base = best[args.workers[0]]
    for w in args.workers:
        print(f"best of {args.repeat}, workers {w}: {best[w]:6.1f} runs/min, {best[w] / base:.2f}x")


if __name__ == "__main__":
    main()
