"""A sweep's folder on disk: the journal, the tables rebuilt from it, the lock.

The journal (``journal.jsonl``) is append-only, one complete JSON line per finished run,
flushed and fsynced; a torn last line is dropped when it is read back. ``results.csv`` (and
``results.parquet`` when pyarrow imports) are rebuilt from it by write-then-rename. The lock
keeps two sweeps from writing into one folder.
"""

from __future__ import annotations

import csv
import io
import json
import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from auv_mj.outputs import TIMING
from auv_mj.sweep.planning import override_text
from auv_mj.textio import create_exclusive, partial_path, write_atomic

JOURNAL = "journal.jsonl"
RESULTS_CSV = "results.csv"
RESULTS_PARQUET = "results.parquet"
OUTPUT_NAMES = (
    "spec.toml", JOURNAL, RESULTS_CSV, RESULTS_PARQUET, "summary.md", "layout.json", "figures",
)  # fmt: skip
"""What a sweep writes into its folder (``figures/`` holds its PNGs)."""

TIMING_COLUMNS = (*TIMING, "engine_loop", "engine_hydrodynamics")
"""Columns that may differ between two executions of the same sweep: how long a run took and
which engine ran it (the engines give the same numbers); everything else is equal."""


def read_journal(path: Path) -> dict[str, dict]:
    """Rows by run id. A torn last line (the process died mid-write) is dropped, and the file
    is rewritten without it so later appends start on a fresh line."""
    if not path.exists():
        return {}
    rows: dict[str, dict] = {}
    good: list[str] = []
    torn = False
    with path.open("r", encoding="utf-8") as f:
        for line in f:
            if not line.endswith("\n"):
                torn = True
                break
            try:
                row = json.loads(line)
                rid = row["run_id"]
            except (ValueError, RecursionError, KeyError, TypeError):
                torn = True
                continue
            good.append(line)
            rows.setdefault(rid, row)
    if torn:
        write_atomic(path, "".join(good))
    return rows


class Journal:
    """Append-only: one complete JSON line per finished run, flushed and fsynced."""

    def __init__(self, path: Path):
        # appended to across resumes: opened by name, never through a link (O_NOFOLLOW)
        fd = os.open(path, os.O_WRONLY | os.O_APPEND | os.O_CREAT | os.O_NOFOLLOW, 0o644)
        self._file = os.fdopen(fd, "a", encoding="utf-8")

    def append(self, row: Mapping[str, Any]) -> None:
        self._file.write(json.dumps(row, allow_nan=False, separators=(",", ":")) + "\n")
        self._file.flush()
        os.fsync(self._file.fileno())

    def close(self) -> None:
        self._file.close()


def _csv_cell(value: Any) -> str:
    if value is None:
        return ""
    if isinstance(value, float):
        return repr(value)
    if isinstance(value, list):
        return override_text(value)
    return str(value)


def write_tables(rows: Sequence[Mapping], columns: Sequence[str], out: Path) -> list[Path]:
    """results.csv (always) and results.parquet (if pyarrow imports), each written to a
    temporary name and renamed into place."""
    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator="\n")
    writer.writerow(columns)
    for row in rows:
        writer.writerow([_csv_cell(row.get(c)) for c in columns])
    write_atomic(out / RESULTS_CSV, buf.getvalue())
    written = [out / RESULTS_CSV]
    try:
        import pyarrow as pa
        import pyarrow.parquet as pq
    except ImportError:
        return written
    arrays = {}
    for c in columns:
        values = [row.get(c) for row in rows]
        present = [v for v in values if v is not None]
        if present and all(isinstance(v, int | float) and not isinstance(v, bool) for v in present):
            if any(isinstance(v, float) for v in present):
                values = [None if v is None else float(v) for v in values]
        try:
            arrays[c] = pa.array(values)
        except (pa.ArrowInvalid, pa.ArrowTypeError):
            arrays[c] = pa.array([None if v is None else str(v) for v in values])
    tmp = partial_path(out / RESULTS_PARQUET)
    with create_exclusive(tmp, "wb") as f:
        pq.write_table(pa.table(arrays), f)
    os.replace(tmp, out / RESULTS_PARQUET)
    written.append(out / RESULTS_PARQUET)
    return written


def read_csv_rows(path: Path) -> list[dict[str, str]]:
    """results.csv as rows of strings (tests and scripts)."""
    with path.open(newline="") as f:
        return list(csv.DictReader(f))
