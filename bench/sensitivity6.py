"""How much the 6-DOF REMUS 100's doubtful coefficients matter: the standard manoeuvres and the
sway-yaw eigenvalue against each, one at a time, over its documented range (not a test;
docs/6dof.md, "Sensitivity to the doubtful coefficients", shows its output; not the paper).

    python bench/sensitivity6.py [--markdown FILE] [--figure FILE] [--json FILE]

Every row is today's ``remus100_6dof`` with one coefficient changed (the value in the row),
flown through :mod:`auv_mj.manoeuvres` with its defaults (1500 rpm, 10 m depth held, RK4 at
10 ms, native engine where it runs):

- the turning circle at full rudder (20 deg, or the fin limit when it is below 20 deg):
  tactical and steady diameter, time to 90 deg of heading change;
- the turning circle at 4 deg of rudder: the steady turn rate (one public transcription cites
  REMUS 100 sea trials turning at about 10 deg/s with 4 deg of fin at 1.54 m/s, Prestero's
  Sec. 8.3, Fig. 7-7: **unverified**, the thesis was not readable here);
- the 20/20 zigzag (rudder min(20 deg, fin limit)): first and second overshoot angles;
- the sway-yaw eigenvalue at 1.5 m/s (:func:`auv_mj.linear.sway_yaw6`: > 0 unstable).

The ranges, each end a documented value (docs/6dof.md cites them):

- Y_vv: -132 (Prestero's cross-flow formula on the hull, :mod:`auv_mj.crossflow`) to -1310
  (Hall & Anstee's transcription);
- N_rr: -8.47 (the formula) to -188 (the seed paper's N_|r|r, Hall & Anstee's M_qq);
- M_qq: the same range (pitch: seen through the depth hold only);
- X_uu: -1.62 (the transcription) to -2.94 (the same file's -1/2 rho c_d A_f);
- fin_max: 13.6 deg (a transcription's "Prestero Table 2.2") to 20 deg (MSS);
- rudder_lift: 4.28 (Prestero's / 2.25: the rudder moment of Fossen's remus100) through 6.11
  (Fodrea's, Hall & Anstee's file) to 9.64 (Prestero's Y_uudr).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

from auv_mj import crossflow, linear, vehicles
from auv_mj import manoeuvres as man

BASE = "remus100_6dof"
SEA_TRIAL_RATE = 10.0  # deg/s at 4 deg of fin, 1.54 m/s: unverified (module docstring)


def sweeps() -> dict[str, list[float]]:
    """Coefficient -> the values flown (today's included), SI units (fin_max in rad)."""
    formula = crossflow.coefficients()
    return {
        "Y_vv": [round(formula["Y_vv"], 2), -300.0, -655.0, -1310.0],
        "N_rr": [round(formula["N_rr"], 2), -30.0, -94.0, -188.0],
        "M_qq": [round(formula["M_qq"], 2), -94.0, -188.0],
        "X_uu": [-1.62, -2.2, -2.94],
        "fin_max": [math.radians(13.6), math.radians(15.0), math.radians(20.0)],
        "rudder_lift": [round(9.64 / 2.25, 2), 6.11, 9.64],
    }


def fly(name: str, six, **params) -> man.Result:
    p = man.resolve(name, {"vehicle": BASE, **params})
    return man.run(name, p, vehicle=man.PlantVehicle(p, "native", hydrodynamics=six))


def measure(six) -> dict[str, float | None]:
    """The row's metrics for the coefficients ``six``."""
    full = min(20.0, round(math.degrees(six.fin_max), 6))
    turn = fly("turning_circle", six, rudder_deg=full).metrics
    slow = fly("turning_circle", six, rudder_deg=4.0, duration=150.0).metrics
    zig = fly("zigzag", six, rudder_deg=full).metrics
    eig = linear.sway_yaw6(six, 1.5).unstable
    rate = slow["steady_turn_rate_deg_s"]
    return {
        "rudder_deg": full,
        "tactical_diameter": turn["tactical_diameter"],
        "steady_diameter": turn["steady_diameter"],
        "time_to_90": turn["time_to_90"],
        "turn_rate_4deg": None if rate is None else abs(rate),
        "speed_4deg": slow["steady_speed"],
        "first_overshoot_deg": zig["first_overshoot_deg"],
        "second_overshoot_deg": zig["second_overshoot_deg"],
        "sway_yaw_eigenvalue": eig,
    }


VARIANTS = ("remus100_6dof", "remus100_6dof_crossflow", "remus100_6dof_fodrea",
            "remus100_6dof_fin136")  # fmt: skip


def study() -> dict:
    base = vehicles.get(BASE).hydrodynamics
    out = {"base": measure(base), "rows": [], "variants": {}}
    for name in VARIANTS:
        six = vehicles.get(name).hydrodynamics
        out["variants"][name] = out["base"] if six == base else measure(six)
    for key, values in sweeps().items():
        for value in values:
            six = base.replace(**{key: value})
            row = out["base"] if six == base else measure(six)
            out["rows"].append({"coefficient": key, "value": value, **row})
            print(f"{key} = {value:g}: {row}", file=sys.stderr)
    return out


def _fmt(x, spec: str = ".2f") -> str:
    return "n/a" if x is None else format(x, spec)


_HEADER = (
    "| tactical diameter (m) | steady diameter (m) | time to 90 deg (s) "
    "| turn rate at 4 deg (deg/s) | zigzag overshoots (deg) | sway-yaw eigenvalue (1/s) |"
)


def _cells(r: dict) -> str:
    return (
        f"| {_fmt(r['tactical_diameter'])} | {_fmt(r['steady_diameter'])} "
        f"| {_fmt(r['time_to_90'])} | {_fmt(r['turn_rate_4deg'])} "
        f"| {_fmt(r['first_overshoot_deg'], '.1f')} / {_fmt(r['second_overshoot_deg'], '.1f')} "
        f"| {_fmt(r['sway_yaw_eigenvalue'], '+.3f')} |"
    )


def markdown(result: dict) -> str:
    today = vehicles.get(BASE).hydrodynamics
    lines = ["| vehicle | full rudder (deg) " + _HEADER, "|---|---|---|---|---|---|---|---|"]
    for name, r in result["variants"].items():
        lines.append(f"| `{name}` | {r['rudder_deg']:g} " + _cells(r))
    lines += ["", "| coefficient | value " + _HEADER, "|---|---|---|---|---|---|---|---|"]
    for r in result["rows"]:
        value = r["value"]
        shown = f"{math.degrees(value):.1f} deg" if r["coefficient"] == "fin_max" else f"{value:g}"
        if value == getattr(today, r["coefficient"]):
            shown = f"**{shown}** (today)"
        lines.append(f"| {r['coefficient']} | {shown} " + _cells(r))
    return "\n".join(lines) + "\n"


def figure(result: dict, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    metrics = (
        ("tactical_diameter", "tactical diameter (m)"),
        ("turn_rate_4deg", "turn rate at 4 deg (deg/s)"),
        ("first_overshoot_deg", "first 20/20 overshoot (deg)"),
        ("sway_yaw_eigenvalue", "sway-yaw eigenvalue (1/s)"),
    )
    keys = list(sweeps())
    fig, axes = plt.subplots(
        len(metrics), len(keys), figsize=(3.0 * len(keys), 2.4 * len(metrics)), sharey="row"
    )  # one scale a row: the coefficients' effects compare at a glance
    today = vehicles.get(BASE).hydrodynamics
    for j, key in enumerate(keys):
        rows = [r for r in result["rows"] if r["coefficient"] == key]
        scale = math.degrees if key == "fin_max" else float
        xs = [scale(r["value"]) for r in rows]
        for i, (metric, label) in enumerate(metrics):
            ax = axes[i][j]
            ys = [math.nan if r[metric] is None else r[metric] for r in rows]
            ax.plot(xs, ys, "o-")
            ax.axvline(scale(getattr(today, key)), color="0.6", lw=0.8, ls="--")
            if metric == "turn_rate_4deg":
                ax.axhline(SEA_TRIAL_RATE, color="C3", lw=0.8, ls=":")
            if i == len(metrics) - 1:
                ax.set_xlabel(f"{key} (deg)" if key == "fin_max" else key)
            if j == 0:
                ax.set_ylabel(label, fontsize=8)
            ax.tick_params(labelsize=7)
    axes[1][0].annotate(
        "sea trials, unverified", (0.02, 0.05), xycoords="axes fraction", color="C3", fontsize=7
    )
    fig.suptitle(
        "remus100_6dof: one coefficient at a time (dashed: today's value; not the paper)",
        fontsize=10,
    )
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--markdown", type=Path, help="write the table here")
    parser.add_argument("--figure", type=Path, help="write the figure here (PNG)")
    parser.add_argument("--json", type=Path, help="write every number here")
    args = parser.parse_args(argv)
    result = study()
    table = markdown(result)
    print(table)
    if args.markdown:
        args.markdown.write_text(table)
    if args.json:
        args.json.write_text(json.dumps(result, indent=1) + "\n")
    if args.figure:
        figure(result, args.figure)
    return 0


if __name__ == "__main__":
    sys.exit(main())
