"""The table of docs/6dof.md's "Controllers that fly it on the fins", from the run folders
docs/reproduce_6dof.sh writes (not the paper).

    python docs/fins_table.py OUT      (OUT: the script's output folder, default runs/6dof)

Per run: status and tracking verdict, eta_e1 mean over the last 100 s (m), the rudder
command's roughness (total variation of delta_r_cmd per second, deg/s, from the 20 Hz log)
and the time the rudder spent at its limit (share of the logged samples with |delta_r| within
1e-6 rad of fin_max, of the run); for the direct allocation the rudder is unused and the
roughness is that of tau_r (N m/s, every step, metrics.json).
"""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path

import numpy as np

from auv_mj import vehicles
from auv_mj.outputs import read_csv

CONTROLLERS = (
    ("ct", "CT (paper)"),
    ("ctfins", "CT, bounds from the actuators (`ct_fins`, not the paper)"),
    ("smc", "SMC (paper)"),
    ("lospid", "LOS + PID for fins (`examples/los_pid_6dof.toml`)"),
)
ALLOCATIONS = ("fins", "direct")
DISTURBANCES = (
    ("printed", "eq. (40) as printed"),
    ("scaled", "eq. (40) scaled"),
    ("none", "none"),
)
FIN_MAX = vehicles.get("remus100_6dof").hydrodynamics.fin_max


def row(folder: Path) -> list[str] | None:
    if not (folder / "metrics.json").is_file():
        return None
    m = json.loads((folder / "metrics.json").read_text())
    verdict = m["status"] if m.get("tracking") is None else f"{m['status']}, {m['tracking']}"
    e1 = m["eta_e1"]["mean"]
    cells = [verdict, "n/a" if e1 is None else f"{e1:.3f}"]
    series = read_csv(folder / "timeseries.csv")
    if "delta_r_cmd" in series and np.any(series["delta_r_cmd"] != 0):
        cmd = np.degrees(series["delta_r_cmd"])
        rough = float(np.sum(np.abs(np.diff(cmd))) / (series["t"][-1] - series["t"][0]))
        at_limit = float(np.mean(np.abs(series["delta_r"]) >= FIN_MAX - 1e-6))
        cells += [f"{rough:.2f} deg/s", f"{100 * at_limit:.1f} %"]
    else:
        tv = m["total_variation_per_s_r"]
        cells += ["n/a" if tv is None or not math.isfinite(tv) else f"{tv:.1f} N m/s (tau_r)", ""]
    return cells


def table(out: Path) -> str:
    lines = [
        "| trajectory | controller | allocation | disturbance | status | eta_e1 mean, last 100 s "
        "(m) | rudder roughness | time at the fin limit |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for traj in ("1", "2"):
        for key, controller in CONTROLLERS:
            for allocation in ALLOCATIONS:
                for dist, dist_label in DISTURBANCES:
                    cells = row(out / f"t{traj}_{key}_{allocation}_{dist}")
                    if cells is not None:
                        lines.append(
                            f"| {traj} | {controller} | `{allocation}` | {dist_label} | "
                            + " | ".join(cells) + " |"
                        )  # fmt: skip
    return "\n".join(lines) + "\n"


if __name__ == "__main__":
    print(table(Path(sys.argv[1] if len(sys.argv) > 1 else "runs/6dof")), end="")
