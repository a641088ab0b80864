"""Peak memory of ``auv-mj run case1`` at 1x and 10x its length, with and without a recording,
each in a fresh process (not a test).

    python bench/soak.py

The outputs are streamed (``auv_mj.runner``), so the peak RSS must not grow with ``t_end``;
``tests/test_simulation.py`` holds that for a streamed run at two lengths, this script prints
the numbers of the whole command.
"""

from __future__ import annotations

import math
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from auv_mj import outputs


def soak() -> None:
    """Peak RSS of ``auv-mj run case1`` at 1x and 10x its length, each in a fresh process."""
    code = (
        "import resource, sys\n"
        "from auv_mj.cli import main\n"
        "status = main(sys.argv[1:])\n"
        "print('PEAK_KB', resource.getrusage(resource.RUSAGE_SELF).ru_maxrss)\n"
        "sys.exit(0 if status == 0 else status)\n"
    )
    with tempfile.TemporaryDirectory() as tmp:
        for factor in (1, 10):
            for record in (False, True):
                out = Path(tmp) / f"{factor}x_{record}"
                args = ["run", "case1", "--out", str(out), "--quiet"]
                args += ["--set", f"t_end={factor * 200.0 * math.pi!r}"]
                args += [] if record else ["--no-record"]
                t0 = time.perf_counter()
                proc = subprocess.run(
                    [sys.executable, "-c", code, *args], capture_output=True, text=True, check=True
                )
                wall = time.perf_counter() - t0
                peak = int(proc.stdout.split("PEAK_KB")[-1].split()[0]) / 1024
                rows = outputs.read_csv(out / "timeseries.csv")["t"].size
                print(
                    f"{factor:2d}x Case 1 ({factor * 200 * math.pi:7.1f} s, {rows} rows), "
                    f"{'with' if record else 'without'} recording: peak RSS {peak:6.1f} MB, "
                    f"wall {wall:5.1f} s"
                )


if __name__ == "__main__":
    soak()
