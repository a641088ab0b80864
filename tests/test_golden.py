"""Refactors keep numbers: the built-in cases write byte-identical outputs to the ones stored
in ``tests/data/golden_runs.json`` (made on main before the registry refactor).

A change that is meant to move a number (a physics fix, a new default) updates the stored
checksums in the same commit and says why in its message; everything else must leave them.
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

import pytest

GOLDEN = json.loads((Path(__file__).parent / "data" / "golden_runs.json").read_text())["runs"]
TIMINGS = ("wall_time", "realtime_factor", "engine")  # how it ran, not what it computed
VERDICTS = ("tracking", "tracking_lost_above")  # a reading of eta_e1's mean, checksummed itself


def checksums(folder: Path) -> dict[str, str]:
    metrics = json.loads((folder / "metrics.json").read_text())
    for key in TIMINGS:
        metrics.pop(key)
    for key in VERDICTS:
        metrics.pop(key, None)
    return {
        "timeseries.csv": hashlib.sha256((folder / "timeseries.csv").read_bytes()).hexdigest(),
        "metrics.json": hashlib.sha256(json.dumps(metrics, sort_keys=True).encode()).hexdigest(),
    }


@pytest.mark.slow
@pytest.mark.parametrize("case", sorted(GOLDEN))
def test_builtin_case_outputs_are_byte_identical(case: str, case_run) -> None:
    # `auv-mj run CASE --quiet`, once per session (conftest.py); the recording is another
    # sink of the same samples and changes neither file
    assert checksums(case_run(case)) == GOLDEN[case]


@pytest.mark.slow
@pytest.mark.parametrize(
    "case, verdict",
    [("case1", "tracking"), ("case2", "tracking"), ("case3", "lost"), ("case4", "tracking")],
)
def test_the_tracking_verdict_of_the_paper_cases(case: str, verdict: str, case_run) -> None:
    # Case 3 as printed never converges (docs/reproduction.md: 5.8 m mean over the last 100 s)
    metrics = json.loads((case_run(case) / "metrics.json").read_text())
    assert metrics["tracking"] == verdict
