"""``auv-mj sweep`` (and ``python -m auv_mj.sweep``): the argument parser and the exit
statuses (:mod:`auv_mj.sweep` lists them)."""

from __future__ import annotations

import argparse
from collections.abc import Sequence
from pathlib import Path

from auv_mj.errors import guarded, quieten_libraries, signal_flag
from auv_mj.sweep.execution import EXIT_OK, POOLS, sweep
from auv_mj.sweep.planning import override_text, plan
from auv_mj.sweep.spec import InputError, SpecError, load_spec


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="auv-mj sweep",
        description="Run a scenario over axes of --set keys (docs/sweeps.md), resumably.",
    )
    p.add_argument("spec", help="a sweep spec (TOML) or a shipped sweep's name")
    p.add_argument("--out", type=Path, help="output folder (default: runs/sweeps/<name>)")
    p.add_argument(
        "--workers",
        type=int,
        default=None,
        help="local workers (default: os.cpu_count(); 0: run in this process, one at a "
        "time); ignored with --scheduler",
    )
    p.add_argument(
        "--pool",
        choices=POOLS,
        default="auto",
        help="local workers as threads or processes (default auto: threads when every run "
        "takes the compiled loop, which releases the GIL, else processes)",
    )
    p.add_argument(
        "--scheduler",
        metavar="ADDRESS",
        help="run on a Dask distributed cluster, e.g. tcp://10.0.0.5:8786 "
        "(pip install auv-mj[cluster])",
    )
    p.add_argument("--quiet", action="store_true", help="no progress output")
    p.add_argument("--dry-run", action="store_true", help="validate and list the runs, run none")
    p.add_argument("--no-figures", action="store_true", help="do not draw figures")
    p.add_argument(
        "--force",
        action="store_true",
        help="write into a folder holding files of a sweep's output names that no sweep wrote "
        "(they are overwritten), or take over a stale lock; other files are kept",
    )
    return p


def main(argv: Sequence[str] | None = None) -> int:
    with signal_flag():
        quieten_libraries()
        args = _parser().parse_args(argv)
        return guarded(lambda: _main(args), "auv-mj sweep")


def _main(args) -> int:
    if args.workers is not None and args.workers < 0:
        raise InputError(f"--workers must be >= 0, got {args.workers}")
    try:
        spec = load_spec(args.spec)
        runs = plan(spec)
    except SpecError as exc:
        raise InputError(f"sweep spec {args.spec}: {exc}") from None
    if args.dry_run:
        for r in runs:
            values = ", ".join(f"{k}={override_text(v)}" for k, v in r.values)
            print(f"{r.index:5d} {r.run_id} {r.group}: {values}")
        print(f"{len(runs)} runs, {len({r.run_id for r in runs})} distinct")
        return EXIT_OK
    out = args.out or Path("runs") / "sweeps" / spec.name
    return sweep(
        spec,
        out,
        workers=args.workers,
        scheduler=args.scheduler,
        quiet=args.quiet,
        figures=not args.no_figures,
        runs=runs,
        force=args.force,
        pool=args.pool,
    )
