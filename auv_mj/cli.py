"""``auv-mj``: run the paper's experiments headless, compare them, replay recordings.

    auv-mj run [SCENARIO] [--out DIR] [--set KEY=VALUE ...] [--engine E] [--force] [--quiet]
               [--no-record]                  (SCENARIO defaults to case1)
    auv-mj compare A B [...] [--out DIR] [--set KEY=VALUE ...] [--engine E] [--force] [--quiet]
    auv-mj analyze RUN_DIR [--no-figures] [--record] [--no-resimulate]
    auv-mj replay DIR_OR_FILE [--json]
    auv-mj scenarios
    auv-mj controllers
    auv-mj sweep SPEC [--out DIR] [--workers N] [--scheduler ADDRESS] [--force] [--quiet]
                 [--dry-run];  auv-mj sweep --list
    auv-mj manoeuvre NAME [--out DIR] [--set KEY=VALUE ...] [--engine E] [--force] [--quiet]
    auv-mj --version

The flags shared by several subcommands have one name and one meaning
(:mod:`auv_mj.cli_shared`), and every error is one line ``auv-mj: error: ...``.

Exit status: 0 done; 1 the simulation or writing failed (one-line error; what was simulated
is kept with status "error", files whose writing failed stay ``*.partial``); 2 bad input
(nothing written, not even the folder); 3 the run diverged (what was simulated is kept,
status "diverged"); 130/143 interrupted by SIGINT/SIGTERM (files finished, status
"interrupted").

Outputs are written under temporary names (``*.partial``, ``figures.partial/``), created
exclusively, and renamed when complete; ``metrics.json`` is written after the data and the
recording. A rerun of the same command into its folder first deletes the outputs the previous
one listed in its manifest, so everything of its names comes from the new run; other files are
left alone. ``--force`` does the same in a folder another command (or no auv-mj) wrote.

Nothing here opens a network connection; ``replay`` starts the Rerun viewer only when asked
and a display is present. Set ``AUV_MJ_DEBUG=1`` to get the traceback of an internal error.
"""

from __future__ import annotations

import json
import os
import shutil
import sys
from collections.abc import Sequence
from pathlib import Path

from auv_mj import __version__, outdir
from auv_mj.cli_shared import (
    PROG,
    Parser,
    add_engine_flag,
    add_output_flags,
    columns,
    end_program,
    engine_override,
    without_rendering,
)
from auv_mj.errors import (
    EXIT_DIVERGED,
    EXIT_ERROR,
    EXIT_INTERRUPTED,
    EXIT_OK,
    InputError,
    guarded,
    program_signals,
    quieten_libraries,
    signal_flag,
    stopped,
    warn,
    warnings_as_lines,
)
from auv_mj.runner import RUN_OUTPUTS, figures_alongside, publish_dir, run_info, simulate_into
from auv_mj.textio import fresh_dir, partial_path, reserve
from auv_mj.usercode import check_contract


def _version() -> str:
    from importlib.metadata import PackageNotFoundError, version

    try:
        mujoco = version("mujoco")
    except PackageNotFoundError:  # pragma: no cover - mujoco is a dependency
        mujoco = "not installed"
    return f"{PROG} {__version__} (MuJoCo {mujoco}, Python {sys.version.split()[0]})"


def _parser() -> Parser:
    p = Parser(prog=PROG, description=__doc__.split("\n\n")[0])
    p.add_argument("--version", action="version", version=_version())
    sub = p.add_subparsers(dest="command", required=True)

    def common(sp: Parser, default_out: str) -> None:
        sp.add_argument(
            "--set",
            dest="overrides",
            action="append",
            default=[],
            metavar="KEY=VALUE",
            help="override a scenario field by its dotted key, e.g. controller.mu=0.02 "
            "(repeatable; keys in docs/scenarios.md)",
        )
        add_engine_flag(sp)
        add_output_flags(sp, default_out)
        sp.add_argument("--no-record", action="store_true", help="do not write recording.rrd")

    run = sub.add_parser(
        "run",
        help="simulate one scenario headless and write its outputs (default: case1)",
        description="Simulate one scenario headless and write its outputs into runs/<name>/.",
    )
    run.add_argument(
        "scenario",
        nargs="?",
        default="case1",
        help="built-in name (auv-mj scenarios) or TOML path (default: case1)",
    )
    run.add_argument(
        "--analyze",
        action="store_true",
        help="then analyze the run against the paper's bounds (auv-mj analyze; CT runs only)",
    )
    common(run, "runs/<name>")
    _add_analyze(sub)
    cmp_ = sub.add_parser("compare", help="run or load several scenarios and overlay them")
    cmp_.add_argument("scenarios", nargs="+", help="built-in names, TOML paths or run folders")
    common(cmp_, "runs/compare-<names>")
    rep = sub.add_parser("replay", help="open a recording (headless: verify and summarise it)")
    rep.add_argument("path", type=Path, help="a run folder or a .rrd file")
    rep.add_argument(
        "--json",
        action="store_true",
        help="without a display: everything the file holds, as JSON (entities, rows, "
        "components, properties)",
    )
    sub.add_parser("scenarios", help="list the built-in scenarios")
    sub.add_parser(
        "controllers",
        help="list the registered controllers and their keys: default, unit, allowed values, "
        "meaning",
    )
    # listed in --help only; `auv-mj sweep ...` is parsed by auv_mj.sweep (see main)
    sub.add_parser(
        "sweep",
        add_help=False,
        help="run a scenario over axes of --set keys, resumably, on local processes or Dask "
        "(docs/sweeps.md; auv-mj sweep --list, auv-mj sweep --help)",
    )
    # listed in --help only; `auv-mj manoeuvre ...` is parsed by auv_mj.manoeuvre_cli (see main)
    sub.add_parser(
        "manoeuvre",
        add_help=False,
        help="fly a standard manoeuvre of the 6-DOF vehicle (turning_circle, zigzag, "
        "depth_step) and measure it: NAME.csv, NAME.png, metrics.json (docs/6dof.md)",
    )
    return p


def _add_analyze(sub) -> None:
    """``auv-mj analyze``'s parser."""
    ana = sub.add_parser(
        "analyze",
        help="check a CT run against the paper's theory, eqs. (17)-(35): analysis.json, "
        "analysis/*.png (docs/theory.md)",
    )
    ana.add_argument("run_dir", type=Path, help="a run folder (auv-mj run's --out)")
    ana.add_argument("--no-figures", action="store_true", help="write analysis.json only")
    ana.add_argument(
        "--record", action="store_true", help="also write the analysis' signals to analysis.rrd"
    )
    ana.add_argument(
        "--no-resimulate",
        action="store_true",
        help="estimate and check (17) on the logged samples only, without simulating the run "
        "again at every physics step",
    )


def _resolve(source: str, overrides: Sequence[str]):
    from auv_mj.scenario import ScenarioError, load, parse_assignment

    try:
        return load(source, [parse_assignment(o) for o in overrides])
    except ScenarioError as exc:
        message = str(exc)
        if not message.startswith(str(source)):  # file errors already start with the path
            message = f"{source}: {message}"
        raise InputError(f"scenario {message}") from None


def _summary(values: dict, out: Path, settling: str = "eta_e2_settling_time") -> str:
    """The run's headline numbers; ``settling`` is the controller's settling metric (the
    tracked point: eta_e2 for CT's reference point, eta_e1 for the vehicle itself)."""

    def f(x, fmt="{:.3f}"):
        return "n/a" if x is None else fmt.format(x)

    tracked, settled = settling.removesuffix("_settling_time"), values[settling]
    if settled is None:  # outputs.settling_time: still at or above the threshold at the end
        settles = f"{tracked} never stayed below 0.1 m (above it at the end)"
    else:
        settles = f"{tracked} < 0.1 m after {settled:.1f} s"
    lines = [
        f"{values['scenario']} ({values['controller'].upper()}): {values['status']}"
        + _tracking(values)
        + (f" - {values['message']}" if values["message"] else ""),
        f"  simulated {values['sim_time']:.1f} s in {values['steps']} steps, "
        f"wall {values['wall_time']:.2f} s ({f(values['realtime_factor'], '{:.0f}')}x real time, "
        f"{_engine(values)})",
        f"  last 100 s: eta_e1 mean {f(values['eta_e1']['mean'])} m, "
        f"eta_e2 mean {f(values['eta_e2']['mean'])} m, |psi_e| mean "
        f"{f(values['abs_psi_e']['mean'])} rad",
        f"  {settles}; max |tau_u| {f(values['max_abs_tau_u'], '{:.1f}')} N, "
        f"max |tau_r| {f(values['max_abs_tau_r'], '{:.1f}')} N m",
        f"  outputs in {out}/",
    ]
    why = (values.get("engine") or {}).get("why_python")
    if why:
        lines.insert(2, f"  python loop: {why}")
    return "\n".join(lines)


def _tracking(values: dict) -> str:
    """ ", tracking: lost (...)" for a run that ended far off its path (outputs.tracking)."""
    if values.get("tracking") != "lost":
        return ""
    return (
        f", tracking: lost (eta_e1 mean {values['eta_e1']['mean']:.1f} m over the last 100 s, "
        f"> {values['tracking_lost_above']:g} m)"
    )


def _engine(values: dict) -> str:
    engine = values.get("engine") or {}
    loop, hydro = engine.get("loop"), engine.get("hydrodynamics")
    if loop == hydro:
        return f"{loop} engine"
    return f"{loop} loop, {hydro} hydrodynamics"


def _exit_status(values: dict) -> int:
    return {
        "ok": EXIT_OK,
        "error": EXIT_ERROR,
        "diverged": EXIT_DIVERGED,
        "interrupted": EXIT_INTERRUPTED,
    }[values["status"]]


def _report(values: dict, out: Path) -> None:
    """One line on stderr for a run that did not finish normally."""
    status = values["status"]
    if status in ("diverged", "error"):
        what = "diverged" if status == "diverged" else "failed"
        message = " ".join(str(values["message"]).split())
        print(
            f"auv-mj: {values['scenario']} {what}: {message}; what was simulated "
            f'is kept in {out}/ (metrics.json status "{status}")',
            file=sys.stderr,
        )


def _check_user_parts(scenario) -> None:
    """What a scenario brings of its own, checked before any output (exit 2): its controller
    against its declaration (a probe call), its vehicle folder's MJCF against its type."""
    from auv_mj import vehicle_check  # deferred as the commands' other heavy imports (numpy)

    check_contract(scenario)
    vehicle_check.check(scenario.vehicle_model)


def cmd_run(args) -> int:
    scenario = _resolve(args.scenario, engine_override(args.engine, args.overrides))
    _check_user_parts(scenario)
    names = RUN_OUTPUTS
    if args.analyze:
        from auv_mj.analysis import OUTPUTS, check_ct

        check_ct(scenario, f"run --analyze: scenario {scenario.name}")
        names += OUTPUTS
    out = args.out or Path("runs") / scenario.name
    alongside = figures_alongside()  # an environment variable, checked before any output
    report = None
    with outdir.owned(out, "run", force=args.force, outputs=names) as own:
        if stopped():
            raise KeyboardInterrupt
        values = simulate_into(
            scenario, out, record=not args.no_record, quiet=args.quiet, stop=stopped, own=own,
            alongside=alongside,
        )  # fmt: skip
        if args.analyze and not stopped():
            from auv_mj.analysis import analyze_folder

            report = analyze_folder(out, record=not args.no_record, own=own, stop=stopped)
    print(_summary(values, out, scenario.controller_class.settling_metric))
    if report is not None:
        print("  analysis (analysis.json, analysis/):")
        print("\n".join(f"    {line}" for line in report["summary"]))
    _report(values, out)
    return _exit_status(values)


def cmd_analyze(args) -> int:
    from auv_mj.analysis import OUTPUTS, analyze_folder, load_run

    folder = args.run_dir
    load_run(folder)  # bad input is refused before the folder is touched
    with outdir.owned(
        folder, "analyze", force=False, resume=True, outputs=OUTPUTS, kind="run",
        label="run folder",
    ) as own:  # fmt: skip
        old = [f for f in own.previous if f.split("/")[0] in OUTPUTS]
        own.files = [f for f in own.previous if f not in old]
        outdir.remove_listed(folder, old)  # a previous analysis' outputs: replaced, not stale
        report = analyze_folder(  # a signal at any point: analysis.json says "interrupted"
            folder,
            figures=not args.no_figures,
            record=args.record,
            resimulate=not args.no_resimulate,
            own=own,
            stop=stopped,
        )
    print(f"{report['scenario']} ({report['controller'].upper()}), run status {report['status']}")
    print("\n".join(f"  {line}" for line in report["summary"]))
    interrupted = report["analysis"] == "interrupted"
    figures = "" if args.no_figures or interrupted else ", analysis/"
    print(f"  outputs in {folder}/analysis.json" + figures)
    return EXIT_INTERRUPTED if interrupted else EXIT_OK


def _load_run(folder: Path):
    """(scenario, samples, metrics) of a finished run folder; InputError if it is not one."""
    from auv_mj import inputs, outputs

    try:
        values = inputs.load_json(folder / "metrics.json", "run folder")
        if not isinstance(values, dict) or "status" not in values:
            raise ValueError("metrics.json is not a run's metrics")
        scenario = _resolve(str(folder / "scenario.toml"), [])
        inputs.check_file(folder / "timeseries.csv", "run folder", inputs.MAX_CSV_BYTES)
        series = outputs.read_csv(folder / "timeseries.csv")
    except InputError:
        raise
    except (OSError, ValueError) as exc:
        raise InputError(f"compare: {folder} is not a readable run folder: {exc}") from None
    return scenario, series, values


def cmd_compare(args) -> int:
    from auv_mj import outputs

    resolved = []  # everything is read and validated before the output folder is touched
    overrides = engine_override(args.engine, args.overrides)
    for source in args.scenarios:
        folder = Path(source)
        if folder.is_dir() and (folder / "metrics.json").exists():
            resolved.append(("load", _load_run(folder)))
        else:
            resolved.append(("run", _resolve(source, overrides)))
            _check_user_parts(resolved[-1][1])
    alongside = figures_alongside()  # an environment variable, checked before any output
    names = [item[0].name if how == "load" else item.name for how, item in resolved]
    out = args.out or Path("runs") / ("compare-" + "-".join(names))
    runs, table = [], []
    status = EXIT_OK
    subfolders = [f"{name}/{n}" for (how, _), name in zip(resolved, names, strict=True)
                  if how == "run" for n in RUN_OUTPUTS]  # fmt: skip
    written = (".compare", "comparison.md", "recording.rrd", *subfolders)
    with outdir.owned(out, "compare", force=args.force, outputs=written) as own:
        for how, item in resolved:
            if stopped():
                break  # interrupted: compare what has run, start nothing new
            if how == "load":
                scenario, series, values = item
            else:
                sub = out / item.name
                sub.mkdir(exist_ok=True)
                values = simulate_into(
                    item, sub, record=False, quiet=args.quiet, stop=stopped, own=own,
                    alongside=alongside,
                )  # fmt: skip
                _report(values, sub)
                scenario, series, values = _load_run(sub)
            runs.append((series, run_info(scenario)))
            table.append(values)
            status = max(status, _exit_status(values))
        from auv_mj.viz.figures import compare_figures

        figures = fresh_dir(out / ".compare.partial")
        own.plan(out / ".compare", out / "comparison.md", out / "recording.rrd")
        with warnings_as_lines():
            compare_figures(runs, figures)
        own.add(*publish_dir(figures, out))
        text = comparison_table(table)
        outputs.write_atomic(out / "comparison.md", text)
        own.add(out / "comparison.md")
        if not args.no_record and runs:
            from auv_mj.viz.recording import write_comparison

            rrd = out / "recording.rrd"
            partial = partial_path(rrd)
            write_comparison(reserve(partial), runs, table)
            os.replace(partial, rrd)
            own.add(rrd)
    print(text)
    print(f"outputs in {out}/")
    if stopped():
        status = max(status, EXIT_INTERRUPTED)
    return status


def comparison_table(rows: Sequence[dict]) -> str:
    """A markdown table of the headline metrics, one column per run."""

    def cell(v, fmt="{:.3f}"):
        return "n/a" if v is None else fmt.format(v)

    def settled(v):  # None: above 0.1 m at the end (outputs.settling_time)
        return "never" if v is None else f"{v:.1f}"

    spec = [
        ("status", lambda m: m["status"]),
        ("eta_e1 mean, last 100 s (m)", lambda m: cell(m["eta_e1"]["mean"])),
        ("eta_e1 max, last 100 s (m)", lambda m: cell(m["eta_e1"]["max"])),
        ("eta_e2 mean, last 100 s (m)", lambda m: cell(m["eta_e2"]["mean"])),
        ("|psi_e| mean, last 100 s (rad)", lambda m: cell(m["abs_psi_e"]["mean"])),
        ("eta_e2 < 0.1 m after (s)", lambda m: settled(m["eta_e2_settling_time"])),
        ("max |tau_u| (N)", lambda m: cell(m["max_abs_tau_u"], "{:.1f}")),
        ("max |tau_r| (N m)", lambda m: cell(m["max_abs_tau_r"], "{:.1f}")),
        ("time above tau_u limit (s)", lambda m: cell(m["time_above_limit_u"], "{:.2f}")),
        ("time above tau_r limit (s)", lambda m: cell(m["time_above_limit_r"], "{:.2f}")),
        ("TV(tau_u) per s (N/s)", lambda m: cell(m["total_variation_per_s_u"], "{:.1f}")),
        ("TV(tau_r) per s (N m/s)", lambda m: cell(m["total_variation_per_s_r"], "{:.1f}")),
    ]

    def md(text: str) -> str:  # a literal | would end the Markdown cell
        return text.replace("|", "\\|")

    head = "| metric | " + " | ".join(
        md(f"{m['scenario']} ({m['controller'].upper()})") for m in rows
    )
    lines = [head + " |", "|---|" + "---|" * len(rows)]
    for name, get in spec:
        lines.append(f"| {md(name)} | " + " | ".join(md(get(m)) for m in rows) + " |")
    return "\n".join(lines) + "\n"


def cmd_replay(args) -> int:
    from auv_mj import inputs

    path = args.path / "recording.rrd" if args.path.is_dir() else args.path
    if not path.exists():
        raise InputError(f"replay: no recording at {path}")
    try:  # a FIFO or a device would block the reader or never end
        inputs.check_file(path, "replay", limit=inputs.MAX_RECORDING_BYTES)
    except inputs.InputFileError as exc:
        raise InputError(str(exc)) from None
    from auv_mj.viz.recording import describe, summarize

    if os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"):
        viewer = shutil.which("rerun")
        if viewer:
            import subprocess

            return subprocess.call([viewer, str(path)])  # the viewer the user asked for
    try:
        summary = summarize(path)
    except (RuntimeError, OSError, ValueError) as exc:  # rerun's reader on a damaged file
        raise InputError(f"replay {path}: not a readable Rerun recording: {exc}") from None
    if args.json:
        print(json.dumps(summary, indent=2))
    else:
        print(f"{path}: no display; verified and summarised instead (--json for everything)")
        print(describe(summary))
    return EXIT_OK


def cmd_scenarios(args) -> int:
    from auv_mj.scenario import builtin_names, load_table

    rows = [(name, load_table(name)[0].get("description", "")) for name in builtin_names()]
    print(columns(rows))
    return EXIT_OK


def cmd_controllers(args) -> int:
    from auv_mj import controllers
    from auv_mj.doctables import CONTROLLER_HEADER, controller_rows

    blocks = []
    for kind in controllers.kinds():
        try:  # a broken plug-in is named; the others are still listed
            cls = controllers.get(kind)
            rows = controller_rows(kind)  # the table of docs/scenarios.md
        except (controllers.ControllerError, TypeError) as exc:
            blocks.append(f"{kind}: cannot be used (see the warning)")
            warn("auv-mj", str(exc))
            continue
        table = columns([CONTROLLER_HEADER, *rows[1:]]).splitlines()
        head = f"{kind}: {cls.description}"
        blocks.append("\n".join([head, *("  " + line for line in table)]))
    print("\n\n".join(blocks))
    return EXIT_OK


def main(argv: Sequence[str] | None = None) -> int:
    with signal_flag():  # first: a signal during the imports below only sets a flag
        quieten_libraries()
        argv = list(sys.argv[1:] if argv is None else argv)
        if argv[:1] == ["sweep"]:  # its own parser and exit statuses (auv_mj/sweep/cli.py)
            from auv_mj.sweep import main as sweep_main

            return sweep_main(argv[1:])
        if argv[:1] == ["manoeuvre"]:  # its own parser (auv_mj/manoeuvre_cli.py)
            from auv_mj.manoeuvre_cli import main as manoeuvre_main

            return manoeuvre_main(argv[1:])
        args = _parser().parse_args(argv)
        handler = {
            "run": cmd_run,
            "analyze": cmd_analyze,
            "compare": cmd_compare,
            "replay": cmd_replay,
            "scenarios": cmd_scenarios,
            "controllers": cmd_controllers,
        }[args.command]
        return guarded(lambda: handler(args), "auv-mj")


def entry() -> None:
    """The ``auv-mj`` program: :func:`main`, then exit with its status
    (:func:`auv_mj.cli_shared.end_program`). No command renders with MuJoCo, so its OpenGL
    platform is not loaded (:func:`auv_mj.cli_shared.without_rendering`)."""
    program_signals()
    without_rendering()
    end_program(main())


if __name__ == "__main__":
    entry()
