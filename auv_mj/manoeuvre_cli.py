"""``auv-mj manoeuvre``: fly a standard manoeuvre of the 6-DOF vehicle and measure it.

    auv-mj manoeuvre NAME [--vehicle V] [--out DIR] [--set KEY=VALUE ...]
                          [--engine python|native] [--force] [--quiet]
    auv-mj manoeuvre --list

NAME is a registered manoeuvre (:mod:`auv_mj.manoeuvres`: ``turning_circle``, ``zigzag``);
``--set`` overrides one of its parameters (``--list`` shows them with their defaults and
units), e.g. ``--set rudder_deg=30 --set rpm=1200``; ``--vehicle V`` flies a registered 6-DOF
vehicle other than ``remus100_6dof`` (the same as ``--set vehicle=V``; e.g. the variants
``remus100_6dof_crossflow``, ``remus100_6dof_fodrea``, ``remus100_6dof_fin136``). Writes into
DIR (default ``runs/manoeuvre_<NAME>``): ``<NAME>.csv`` (the time series,
:data:`auv_mj.manoeuvres.COLUMNS`, SI units, angles in rad, t = 0 at the execute),
``<NAME>.png`` (the path in the horizontal plane with the metrics marked, heading and rudder
against time, depth, pitch and roll) and, last, ``metrics.json`` (the ITTC metrics, the
resolved parameters, how it ran); prints the metrics.

Every file is written under a temporary name and renamed when complete; the folder is owned
as by ``auv-mj run`` (:mod:`auv_mj.outdir`: one writer, ``--force`` replaces what a previous
auv-mj write left there). Exit status: 0 done; 1 the simulation or writing failed; 2 bad
input (an unknown manoeuvre, key or value: the message names the field and what it allows;
nothing written); 3 the run diverged (what was simulated is kept, status "diverged"); 130 or
143 interrupted by SIGINT or SIGTERM (outputs of what was simulated, status "interrupted").
"""

from __future__ import annotations

import math
import os
import sys
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from auv_mj import manoeuvres, outdir, vehicle_check, vehicles
from auv_mj.cli_shared import PROG, Parser, add_engine_flag, add_output_flags
from auv_mj.errors import (
    EXIT_DIVERGED,
    EXIT_INPUT,
    EXIT_INTERRUPTED,
    EXIT_OK,
    InputError,
    final_write,
    guarded,
    quieten_libraries,
    signal_flag,
    stopped,
    warnings_as_lines,
)
from auv_mj.outputs import write_metrics
from auv_mj.textio import create_exclusive, partial_path, write_atomic


def _parser() -> Parser:
    p = Parser(prog=f"{PROG} manoeuvre", description=__doc__.split("\n\n")[0].replace("``", ""))
    p.add_argument("name", nargs="?", help="the manoeuvre: " + ", ".join(manoeuvres.names()))
    p.add_argument(
        "--vehicle", help="a registered 6-DOF vehicle (default remus100_6dof; = --set vehicle=V)"
    )
    p.add_argument(
        "--set",
        dest="overrides",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="override a parameter, e.g. rudder_deg=30 (repeatable; --list shows the keys)",
    )
    add_engine_flag(p, default="native")
    add_output_flags(p, "runs/manoeuvre_<NAME>")
    p.add_argument("--list", action="store_true", help="list the manoeuvres and their keys")
    return p


def main(argv: Sequence[str] | None = None) -> int:
    """``auv-mj manoeuvre ...`` (``argv`` without the ``manoeuvre`` word); the exit status."""
    with signal_flag():
        quieten_libraries()
        try:
            args = _parser().parse_args(argv)
        except SystemExit as exc:  # --help (0) or a bad option (2, argparse's message)
            return exc.code if isinstance(exc.code, int) else EXIT_INPUT
        return guarded(lambda: _main(args), PROG)


def _main(args) -> int:
    if args.list:
        print(listing())
        return EXIT_OK
    if not args.name:
        raise InputError(
            "give the manoeuvre to fly: " + ", ".join(manoeuvres.names()) + " (--list shows "
            "their keys)"
        )
    try:  # everything is validated before the output folder is touched
        chosen = [("vehicle", args.vehicle)] if args.vehicle is not None else []
        params = manoeuvres.resolve(args.name, [*chosen, *args.overrides])
        manoeuvres.check_limits(params, *manoeuvres.vehicle_limits(params.vehicle))
        vehicle_check.check(vehicles.get(params.vehicle))  # its MJCF, before any output
    except manoeuvres.ManoeuvreError as exc:
        raise InputError(str(exc)) from None
    name = args.name
    out = args.out or Path("runs") / f"manoeuvre_{name}"
    names = (f"{name}.csv", f"{name}.png", "metrics.json")
    with outdir.owned(out, "manoeuvre", force=args.force, outputs=names) as own:
        if stopped():
            raise KeyboardInterrupt
        result = manoeuvres.run(name, params, engine=args.engine, stop=stopped)
        csv, png, metrics = out / f"{name}.csv", out / f"{name}.png", out / "metrics.json"
        own.plan(csv, png, metrics)
        write_atomic(csv, csv_text(result.series))
        own.add(csv)
        with warnings_as_lines():
            figure(result, png)
        own.add(png)
        with final_write():
            write_metrics(metrics, metrics_table(result))
            own.add(metrics)
    print(summary(result, out))
    status = result.info["status"]
    if status == "diverged":
        print(
            f"{PROG}: manoeuvre {name} diverged; what was simulated is kept in {out}/",
            file=sys.stderr,
        )
        return EXIT_DIVERGED
    return EXIT_INTERRUPTED if status == "interrupted" else EXIT_OK


def listing() -> str:
    lines = []
    for name in manoeuvres.names():
        lines.append(f"{name}: {manoeuvres.get(name).description}")
        for key, default, unit, help in manoeuvres.keys(name):
            unit = f" {unit}" if unit else ""
            lines.append(f"    {key} = {default!r}{unit}  ({help})")
    return "\n".join(lines)


def csv_text(series: dict[str, np.ndarray]) -> str:
    """The series as CSV: a header, then one row per sample, shortest round-trip floats."""
    names = manoeuvres.COLUMNS
    rows = np.column_stack([series[n] for n in names]).tolist()
    return ",".join(names) + "\n" + "".join(",".join(map(repr, row)) + "\n" for row in rows)


def metrics_table(result: manoeuvres.Result) -> dict:
    return {
        **result.info,
        "metrics": _plain(result.metrics),
        "params": result.params.table(),
    }


def _plain(value):
    """numpy scalars as Python numbers, for JSON."""
    if isinstance(value, dict):
        return {k: _plain(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_plain(v) for v in value]
    if isinstance(value, np.generic):
        return value.item()
    return value


def _fmt(value, spec: str = "{:.2f}") -> str:
    return "n/a" if value is None else spec.format(value)


SUMMARY = {
    "turning_circle": [
        ("advance", "advance", "m"),
        ("transfer", "transfer", "m"),
        ("tactical diameter", "tactical_diameter", "m"),
        ("steady diameter", "steady_diameter", "m"),
        ("time to 90 deg", "time_to_90", "s"),
        ("time to 180 deg", "time_to_180", "s"),
        ("steady speed", "steady_speed", "m/s"),
        ("steady turn rate", "steady_turn_rate_deg_s", "deg/s"),
    ],
    "zigzag": [
        ("initial turning time", "initial_turning_time", "s"),
        ("first overshoot", "first_overshoot_deg", "deg"),
        ("second overshoot", "second_overshoot_deg", "deg"),
        ("time to check yaw", "time_to_check_yaw", "s"),
        ("period", "period", "s"),
    ],
    "depth_step": [
        ("rise time (10-90 %)", "rise_time", "s"),
        ("overshoot", "overshoot", "m"),
        ("settling time", "settling_time", "s"),
        ("steady error", "steady_error", "m"),
        ("max |pitch|", "max_abs_pitch_deg", "deg"),
        ("max |stern plane|", "max_abs_stern_deg", "deg"),
    ],
}


def summary(result: manoeuvres.Result, out: Path) -> str:
    m, info, p = result.metrics, result.info, result.params
    lines = [
        f"{result.name} on {info['vehicle']}: {info['status']} ({info['engine']} engine, "
        f"{info['sim_time']:.1f} s simulated in {info['wall_time']:.1f} s)",
        f"  {p.label()}, approach speed {_fmt(m.get('approach_speed'), '{:.3f}')} m/s",
    ]
    for label, key, unit in SUMMARY.get(result.name, []):
        lines.append(f"  {label:22s} {_fmt(m.get(key))} {unit}")
    if "max_depth_error" in m:
        roll = f"mean roll {_fmt(m['mean_roll_deg'], '{:.1f}')} deg"
        if p.depth_hold:
            lines.append(f"  depth held within {_fmt(m['max_depth_error'], '{:.3f}')} m; {roll}, "
                         f"mean pitch {_fmt(m['mean_pitch_deg'], '{:.1f}')} deg")  # fmt: skip
        else:
            lines.append(f"  stern planes fixed at {p.stern_deg:g} deg: depth change "
                         f"{_fmt(m['depth_change'])} m; {roll}")  # fmt: skip
    lines.append(f"  outputs in {out}/")
    return "\n".join(lines)


def figure(result: manoeuvres.Result, path: Path) -> None:
    """The manoeuvre's figure: the path (east right, north up) with the metrics
    (:func:`_path_panel`), heading change and rudder against time (:func:`_heading_panel`),
    depth, pitch and roll against time (:func:`_vertical_panel`); written to ``path``
    through its temporary name."""
    import matplotlib

    matplotlib.use("Agg")  # files only, never a display
    import matplotlib.pyplot as plt

    fig = plt.figure(figsize=(12, 7.5), layout="constrained")
    grid = fig.add_gridspec(2, 2, width_ratios=(1.1, 1))
    ax_path = fig.add_subplot(grid[:, 0])
    ax_head = fig.add_subplot(grid[0, 1])
    ax_vert = fig.add_subplot(grid[1, 1], sharex=ax_head)
    _path_panel(ax_path, result)
    _heading_panel(ax_head, result)
    _vertical_panel(ax_vert, result)
    tmp = partial_path(path)
    with create_exclusive(tmp, "wb") as f:
        fig.savefig(f, dpi=110, format="png")
    plt.close(fig)
    os.replace(tmp, path)


def _execute_index(t: np.ndarray) -> int:
    """The first sample at or after the execute (t = 0)."""
    after = t >= 0
    return int(np.argmax(after)) if after.any() else 0


def _path_panel(ax, result: manoeuvres.Result) -> None:
    """The path in the horizontal plane, the approach's last 10 s grey, the execute marked,
    a turning circle's metrics drawn, and the summary's metrics in a box."""
    s, m, p = result.series, result.metrics, result.params
    t = s["t"]
    after = t >= 0
    k0 = _execute_index(t)
    shown = (t >= -10.0) & ~after  # the approach's last 10 s
    ax.plot(s["y"][shown], s["x"][shown], color="0.6", lw=1, label="approach (last 10 s)")
    ax.plot(s["y"][after], s["x"][after], color="C0", lw=1.5, label="manoeuvre")
    x0, y0 = s["x"][k0], s["y"][k0]
    ax.plot(y0, x0, "ko", ms=5, label="execute")
    if result.name == "turning_circle" and m:  # no metrics: interrupted before the execute
        _mark_turn(ax, s, m, k0)
    ax.set_xlabel("east y (m)")
    ax.set_ylabel("north x (m)")
    ax.set_aspect("equal", adjustable="datalim")
    ax.grid(alpha=0.3)
    ax.legend(loc="lower right", fontsize=8)
    rows = SUMMARY.get(result.name, [])
    text = "\n".join(f"{label}: {_fmt(m.get(key))} {unit}" for label, key, unit in rows)
    ax.text(0.02, 0.02, text, transform=ax.transAxes, fontsize=8, va="bottom",
            bbox={"boxstyle": "round", "fc": "white", "alpha": 0.85})  # fmt: skip
    ax.set_title(f"{result.name}: {p.label()} ({result.info['vehicle']})")


def _heading_panel(ax_head, result: manoeuvres.Result) -> None:
    """Heading change since the execute and the rudder (angle and command) against time;
    the zigzag's switching headings, a turn's 90/180/360 deg levels."""
    s, p = result.series, result.params
    t = s["t"]
    k0 = _execute_index(t)
    heading = np.degrees(np.unwrap(s["psi"]) - np.unwrap(s["psi"])[k0])
    ax_head.plot(t, heading, color="C0", label="heading change (deg)")
    # the zigzag's heading and rudder share a scale; a turn's heading runs to many turns
    ax_rud = ax_head if result.name == "zigzag" else ax_head.twinx()
    ax_rud.plot(t, np.degrees(s["delta_r"]), color="C3", label="rudder (deg)")
    ax_rud.plot(t, np.degrees(s["delta_r_cmd"]), color="C3", lw=0.8, ls=":",
                label="rudder command (deg)")  # fmt: skip
    if result.name == "zigzag":
        for sign in (-1, 1):
            ax_head.axhline(sign * p.heading_deg, color="0.5", lw=0.8, ls="--")  # type: ignore[attr-defined]
    else:
        ax_rud.set_ylabel("rudder (deg)")
    if result.name == "turning_circle":
        for level in (90, 180, 360):
            ax_head.axhline(math.copysign(level, heading[-1]), color="0.8", lw=0.8)
    ax_head.axvline(0, color="k", lw=0.8)
    ax_head.set_ylabel("heading change (deg)" if ax_rud is not ax_head else "deg")
    ax_head.grid(alpha=0.3)
    handles = ax_head.get_legend_handles_labels()[0]
    if ax_rud is not ax_head:
        handles += ax_rud.get_legend_handles_labels()[0]
    ax_head.legend(handles=handles, loc="center left", fontsize=8)
    ax_head.set_title("heading and rudder")


def _vertical_panel(ax_vert, result: manoeuvres.Result) -> None:
    """Depth, pitch, roll and the stern planes against time."""
    s, p = result.series, result.params
    t = s["t"]
    ax_vert.plot(t, s["z"], color="C0", label="depth z (m)")
    ax_vert.set_ylabel("depth z (m)")
    ax_vert.invert_yaxis()
    ax_vert.set_xlabel("t (s), 0 at the execute")
    ax_vert.grid(alpha=0.3)
    ax_ang = ax_vert.twinx()
    ax_ang.plot(t, np.degrees(s["theta"]), color="C1", lw=1, label="pitch (deg)")
    ax_ang.plot(t, np.degrees(s["phi"]), color="C2", lw=1, label="roll (deg)")
    ax_ang.plot(t, np.degrees(s["delta_s"]), color="C4", lw=0.8, label="stern plane (deg)")
    ax_ang.set_ylabel("deg")
    handles = ax_vert.get_legend_handles_labels()[0] + ax_ang.get_legend_handles_labels()[0]
    ax_ang.legend(handles=handles, loc="lower right", fontsize=8)
    ax_vert.set_title(
        "depth held by the stern planes" if p.depth_hold
        else f"stern planes fixed at {p.stern_deg:g} deg"
    )  # fmt: skip


def _mark_turn(ax, s, m, k0: int) -> None:
    """Advance, transfer and tactical diameter on the path, and the fitted steady circle."""
    x0, y0 = s["x"][k0], s["y"][k0]
    psi0 = float(np.unwrap(s["psi"])[k0])
    ahead = np.array((math.cos(psi0), math.sin(psi0)))  # (north, east)
    turn = 1.0 if m["direction"] == "starboard" else -1.0
    side = turn * np.array((-math.sin(psi0), math.cos(psi0)))
    origin = np.array((x0, y0))
    if m.get("advance") is not None:
        a = origin + m["advance"] * ahead
        b = a + m["transfer"] * side
        ax.plot([origin[1], a[1]], [origin[0], a[0]], color="C1", lw=1.2,
                label=f"advance {m['advance']:.2f} m")  # fmt: skip
        ax.plot([a[1], b[1]], [a[0], b[0]], color="C2", lw=1.2,
                label=f"transfer {m['transfer']:.2f} m")  # fmt: skip
    if m.get("tactical_diameter") is not None:
        i = int(np.argmax(np.abs(np.unwrap(s["psi"])[k0:] - psi0) >= math.pi)) + k0
        c = origin + m["tactical_diameter"] * side
        along = (s["x"][i] - x0) * ahead[0] + (s["y"][i] - y0) * ahead[1]
        c = c + along * ahead
        start = origin + along * ahead
        ax.plot([start[1], c[1]], [start[0], c[0]], color="C4", lw=1.2,
                label=f"tactical diameter {m['tactical_diameter']:.2f} m")  # fmt: skip
    if m.get("steady_centre") is not None:
        xc, yc = m["steady_centre"]
        angle = np.linspace(0, 2 * math.pi, 200)
        radius = m["steady_diameter"] / 2
        ax.plot(yc + radius * np.sin(angle), xc + radius * np.cos(angle), color="k", lw=0.8,
                ls="--", label=f"steady circle, D = {m['steady_diameter']:.2f} m")  # fmt: skip


if __name__ == "__main__":
    from auv_mj.errors import exit_program, program_signals

    program_signals()
    exit_program(main())
