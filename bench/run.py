"""auv-mj's speed beside the physics floor and its peers, measured in one run.

    python bench/run.py [--write] [--reps N] [--quick] [--doc PATH]
    python bench/run.py --six-dof [--write] [--reps N] [--quick] [--doc PATH]
    python bench/run.py --shell [--reps N] [--quick] [--against OTHER_CHECKOUT ...]

The first form times every row of the table (``measure.py``) and the 6-DOF vehicle's rows
(its open-loop plant on both engines against bare ``mj_step``, and its closed loop), runs the
accuracy-versus-cost study and the fast-mode map (``study.py``) and prints them. ``--write``
then puts the numbers into the hand-written ``docs/performance.md`` between its markers
(``report.py``) and redraws ``docs/figures/accuracy_vs_cost.png``; with ``--doc PATH`` it
fills PATH (starting from docs/performance.md if PATH does not exist yet) and draws the plot
beside it. ``--quick`` runs a 20 s Case 1 with one repetition and a small study, to check
that the script works (its numbers mean little). No test depends on these timings.

The second form runs the 6-DOF vehicle's rows only (about 2 minutes) and, with ``--write``,
fills only their markers (the ``six_dof`` table and the ``six_*`` numbers), leaving the rest
of the page as it is.

The third form only times ``auv-mj run case1`` in a subprocess, start-up included, ``--reps``
times (default 5); ``--against`` adds other checkouts (their ``auv_mj`` imported through
``PYTHONPATH``), alternated with this one, to compare a change's before and after.
"""

from __future__ import annotations

import argparse
import os
import platform
import sys
import time
from pathlib import Path

import measure
import mujoco
import numpy as np
import report
import scipy
import study

DOC = measure.ROOT / "docs" / "performance.md"
FIGURE_NAME = "accuracy_vs_cost.png"


def load() -> str:
    return " / ".join(f"{x:.1f}" for x in os.getloadavg())


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--write", action="store_true", help="write docs/performance.md and its plot")
    ap.add_argument("--reps", type=int, default=None, help="repetitions per row (default 5)")
    ap.add_argument("--quick", action="store_true", help="a 20 s Case 1 and a small study")
    ap.add_argument("--doc", type=Path, default=DOC, help="the page --write fills")
    ap.add_argument(
        "--shell", action="store_true", help="only time `auv-mj run case1` in a subprocess"
    )
    ap.add_argument(
        "--six-dof", action="store_true", help="only the 6-DOF vehicle's rows (its section)"
    )
    ap.add_argument(
        "--pvs",
        type=Path,
        required=False,
        metavar="CHECKOUT",
        help="a checkout (or bare git directory) of Fossen's Python Vehicle Simulator, run "
        "side by side (needed by --write: the page reports it)",
    )
    ap.add_argument(
        "--against",
        type=Path,
        action="append",
        default=[],
        metavar="CHECKOUT",
        help="with --shell: also time another checkout's auv_mj (repeatable)",
    )
    args = ap.parse_args(argv)
    reps = args.reps or (1 if args.quick else 5)
    if args.against and not args.shell:
        ap.error("--against needs --shell")
    if args.shell:
        return measure.compare_shell(
            reps, ["--set", "t_end=20.0"] if args.quick else [], args.against
        )
    if args.six_dof:
        return six_dof_only(args, reps)

    start = time.perf_counter()
    load0 = load()
    sc = measure.case1(("t_end", 20.0)) if args.quick else measure.case1()
    n = round(sc.t_end / sc.timestep)
    sim_time = n * sc.timestep
    print(f"Case 1: {sc.t_end:.1f} s, {n} steps; {reps} repetitions per row")

    if args.write and args.pvs is None:
        print("bench: no --pvs CHECKOUT: Fossen's simulator is not run; its numbers read nan")
    first_run, cached_load = measure.compile_costs()
    print(f"native engine: first run {first_run:.1f} s (compiling), then {cached_load:.2f} s")
    refs: dict = {}
    rows = measure.measure_table(sc, reps, args.quick, refs)
    print("the 6-DOF vehicle: open-loop plant on both engines, bare mj_step, closed loop")
    six_rows = measure.measure_six_dof(reps, 20.0 if args.quick else measure.SIX_DOF_SECONDS)
    pvs = None
    if args.pvs is not None:
        print("Fossen's Python Vehicle Simulator, REMUS 100, side by side")
        pvs = measure.time_pvs(args.pvs, sim_time)
        print(f"  {pvs[0]:.1f} s for {pvs[1]} steps")
    print("outputs of one simulate_into run, part by part")
    breakdown = measure.outputs_breakdown(sc)
    for key, wall in breakdown.items():
        print(f"  {measure.OUTPUT_PARTS.get(key, key)}: {wall:.2f} s")

    print("converged run (SciPy, tight tolerance)")
    t_grid = measure.log_times(sc, study.STUDY_LOG)
    reference = study.converged(sc, t_grid)
    print("accuracy against cost")
    grid = study.QUICK_STUDY if args.quick else study.STUDY
    points = study.study(sc, study.with_named(grid), reference, t_grid)
    t0 = time.process_time()
    measure.time_reference(sc, measure.SCIPY_TOL)
    ref_cpu = time.process_time() - t0
    print(f"  SciPy reference, rtol {measure.SCIPY_TOL:g}: {ref_cpu:.2f} s CPU")
    print("fast-mode map (noise off)")
    mode_grid = study.QUICK_MODE_MAP if args.quick else study.MODE_MAP
    modes = study.mode_map(sc, study.with_named(mode_grid))
    errors = study.row_errors(sc, points, refs, t_grid, reference)

    native = {
        **measure.native_values(rows, pvs, sim_time),
        "first_run_s": first_run,
        "cached_load_s": cached_load,
    }
    tables = {
        "rows": report.rows_table(rows, sim_time, errors),
        "targets": report.targets_table(native),
        "outputs": report.outputs_table(breakdown, measure.OUTPUT_PARTS),
        "study": study.study_table(points),
        "modes": study.modes_table(modes),
        "six_dof": report.six_dof_table(six_rows),
    }
    values = {
        **measure.table_values(rows, breakdown, sim_time),
        **study.study_values(points, modes),
        **native,
        **measure.six_dof_values(six_rows),
        "reference_rms_m": errors["reference"],
        "closed_rms_m": errors["closed"],
        "scipy_cpu_s": ref_cpu,
        "reps": reps,
        "cpus": os.cpu_count(),
        "load_start": load0,
        "load_end": load(),
        "python": platform.python_version(),
        "mujoco": mujoco.__version__,
        "numpy": np.__version__,
        "scipy": scipy.__version__,
        "elapsed_s": time.perf_counter() - start,
    }
    print()
    for name, table in tables.items():
        print(f"{name}:\n{table}\n")
    width = max(map(len, values))
    for key, value in values.items():
        print(f"  {key:{width}s}  {report.FORMATS.get(key, '{}').format(value)}")
    if args.write:
        doc = args.doc
        source = doc if doc.exists() else DOC
        figure = doc.parent / "figures" / FIGURE_NAME
        ref_label = f"SciPy reference, rtol {measure.SCIPY_TOL:g}"
        study.plot(points, modes, [(ref_label, ref_cpu, errors["reference"])], figure)
        try:
            filled = report.write_page(source, doc, values, tables)
        except report.ReportError as exc:
            print(f"bench: {source}: {exc}", file=sys.stderr)
            return 1
        print(f"wrote {doc} (prose from {source}) and {figure}")
        if filled.unused:
            print(f"measured but marked nowhere on the page: {', '.join(filled.unused)}")
        for change in filled.changed:
            print(f"changed, reread the sentence around it: {change}")
    print(f"{time.perf_counter() - start:.0f} s in all")
    return 0


def six_dof_only(args: argparse.Namespace, reps: int) -> int:
    """``--six-dof``: measure the 6-DOF section, print it, and with ``--write`` fill only its
    markers."""
    start = time.perf_counter()
    print("the 6-DOF vehicle: open-loop plant on both engines, bare mj_step, closed loop")
    six_rows = measure.measure_six_dof(reps, 20.0 if args.quick else measure.SIX_DOF_SECONDS)
    table = report.six_dof_table(six_rows)
    values = measure.six_dof_values(six_rows)
    print(f"\nsix_dof:\n{table}")
    width = max(map(len, values))
    for key, value in values.items():
        print(f"  {key:{width}s}  {report.FORMATS.get(key, '{}').format(value)}")
    if args.write:
        source = args.doc if args.doc.exists() else DOC
        try:
            filled = report.write_page(source, args.doc, values, {"six_dof": table}, partial=True)
        except report.ReportError as exc:
            print(f"bench: {source}: {exc}", file=sys.stderr)
            return 1
        print(f"wrote the 6-DOF section of {args.doc} (prose from {source})")
        if filled.unused:
            print(f"measured but marked nowhere on the page: {', '.join(filled.unused)}")
    print(f"{time.perf_counter() - start:.0f} s in all")
    return 0


if __name__ == "__main__":
    sys.exit(main())
