"""``auv-mj sweep`` (and ``python -m auv_mj.sweep``): the argument parser and the exit
statuses (:mod:`auv_mj.sweep` lists them)."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

from auv_mj.cli_shared import PROG, Parser, add_output_flags, columns
from auv_mj.errors import guarded, quieten_libraries, signal_flag
from auv_mj.sweep.execution import EXIT_OK, POOLS, sweep
from auv_mj.sweep.planning import override_text, plan
from auv_mj.sweep.spec import InputError, SpecError, builtin_sweeps, load_spec


def _parser() -> Parser:
    p = Parser(
        prog=f"{PROG} sweep",
        description="Run a scenario over axes of --set keys (docs/sweeps.md), resumably.",
    )
    p.add_argument("spec", nargs="?", help="a sweep spec (TOML) or a shipped sweep's name")
    p.add_argument(
        "--list", action="store_true", help="list the shipped sweeps: name, runs, description"
    )
    add_output_flags(
        p,
        "runs/sweeps/<name>",
        force_help="write into a folder holding files of a sweep's output names that no sweep "
        "wrote (they are overwritten), or take over a stale lock; other files are kept",
    )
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
    p.add_argument("--dry-run", action="store_true", help="validate and list the runs, run none")
    p.add_argument("--no-figures", action="store_true", help="do not draw figures")
    return p


def main(argv: Sequence[str] | None = None) -> int:
    with signal_flag():
        quieten_libraries()
        args = _parser().parse_args(argv)
        return guarded(lambda: _main(args), PROG)


def listing() -> str:
    """The shipped sweeps: name, number of runs, description."""
    rows = [("name", "runs", "description")]
    for name in builtin_sweeps():
        spec = load_spec(name)
        rows.append((name, str(len(plan(spec))), " ".join(spec.description.split())))
    return columns(rows)


def _main(args) -> int:
    if args.list:
        print(listing())
        return EXIT_OK
    if not args.spec:
        raise InputError(
            "give a sweep spec (a TOML file) or a shipped sweep's name: "
            + ", ".join(builtin_sweeps())
            + " (auv-mj sweep --list describes them)"
        )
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
