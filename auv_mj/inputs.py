"""Reading what a user hands auv-mj, whatever its size and shape.

Every input file (a scenario, a sweep spec, a run folder's CSV and metrics) is read through
:func:`read_text`: only a regular file (a FIFO, a device, a socket or a folder is refused
before it is opened for reading, so nothing blocks or reads forever), at most a cap of bytes
(:data:`MAX_TEXT_BYTES` for TOML and JSON, :data:`MAX_CSV_BYTES` for a time series), as
UTF-8. :func:`parse_toml` then bounds what the parser sees: nesting depth, integer digits and
array lengths are checked on the text before ``tomllib`` builds anything from it.

Errors are :class:`InputFileError` (a ValueError): one line naming the file and the limit.
"""

from __future__ import annotations

import json
import os
import re
import stat
import tomllib
from pathlib import Path
from typing import Any

MAX_TEXT_BYTES = 10 * 1024 * 1024
"""Largest scenario, sweep spec, metrics.json or scenario.toml read: 10 MiB (the largest
shipped file is under 4 KiB)."""

MAX_CSV_BYTES = 2 * 1024**3
"""Largest timeseries.csv read back (``auv-mj compare`` of a run folder): 2 GiB."""

MAX_RECORDING_BYTES = 16 * 1024**3
"""Largest recording.rrd ``auv-mj replay`` reads: 16 GiB."""

MAX_DEPTH = 8
"""Deepest nesting of tables and arrays in a TOML input (a scenario needs 2)."""

MAX_ARRAY = 10_000
"""Most items in one TOML array (a sweep's explicit values; a scenario's lists hold 3)."""

MAX_DIGITS = 30
"""Most digits of one integer literal in a TOML input (a seed needs at most 20)."""


class InputFileError(ValueError):
    """An input file that is not a regular file, too large, not UTF-8, or too deep."""


def check_file(path: str | Path, what: str = "", limit: int = MAX_TEXT_BYTES) -> os.stat_result:
    """The stat of ``path`` if it is a regular file of at most ``limit`` bytes, else an
    :class:`InputFileError` saying what it is instead (errors start with the path)."""
    path = Path(path)
    what = f"{what} " if what else ""
    if "\0" in str(path):
        raise InputFileError(f"{what}{str(path)!r:.80}: a path cannot hold a NUL byte")
    try:
        info = os.stat(path)
    except FileNotFoundError:
        raise InputFileError(f"{what}{path}: no such file") from None
    except OSError as exc:
        raise InputFileError(f"{what}{path}: cannot read: {exc.strerror or exc}") from None
    if stat.S_ISDIR(info.st_mode):
        raise InputFileError(f"{what}{path}: is a folder, not a file")
    if not stat.S_ISREG(info.st_mode):
        kind = (
            "a FIFO" if stat.S_ISFIFO(info.st_mode)
            else "a device" if stat.S_ISCHR(info.st_mode) or stat.S_ISBLK(info.st_mode)
            else "a socket" if stat.S_ISSOCK(info.st_mode)
            else "not a regular file"
        )  # fmt: skip
        raise InputFileError(f"{what}{path}: is {kind}; give a regular file")
    if info.st_size > limit:
        raise InputFileError(
            f"{what}{path}: {info.st_size} bytes, more than the {limit} bytes allowed"
        )
    return info


def read_text(path: str | Path, what: str = "", limit: int = MAX_TEXT_BYTES) -> str:
    """The text of the regular file ``path`` (``what``, e.g. "scenario", names it in
    errors, which start with the path)."""
    check_file(path, what, limit)
    path = Path(path)
    what = f"{what} " if what else ""
    try:
        # O_NONBLOCK: should the path have been swapped for a FIFO since the stat, the open
        # does not wait for a writer
        fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK)
    except OSError as exc:
        raise InputFileError(f"{what}{path}: cannot read: {exc.strerror or exc}") from None
    with os.fdopen(fd, "rb") as f:
        info = os.fstat(f.fileno())
        if not stat.S_ISREG(info.st_mode):
            raise InputFileError(f"{what}{path}: is not a regular file")
        data = f.read(limit + 1)
    if data and info.st_size == 0:  # procfs and sysfs files report no size but have content
        raise InputFileError(
            f"{what}{path}: is a pseudo-file of the kernel (/proc, /sys), not a file on disk"
        )
    if len(data) > limit:
        raise InputFileError(f"{what}{path}: more than the {limit} bytes allowed")
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise InputFileError(
            f"{what}{path}: not UTF-8 text ({exc.reason} at byte {exc.start})"
        ) from None


_INT = re.compile(rf"(?<![\w.])[+-]?\d[\d_]{{{MAX_DIGITS},}}")


def check_shape(text: str, what: str) -> None:
    """Refuse TOML text nested deeper than :data:`MAX_DEPTH`, with an array of more than
    :data:`MAX_ARRAY` items or an integer of more than :data:`MAX_DIGITS` digits, by one
    linear scan outside strings and comments (before any parsing)."""
    depth = items = 0
    stack: list[int] = []  # item counts of the open arrays
    i, n = 0, len(text)
    while i < n:
        c = text[i]
        if c == "#":
            j = text.find("\n", i)
            i = n if j < 0 else j
            continue
        if c in "\"'":
            triple = text.startswith(c * 3, i)
            end = text.find(c * 3 if triple else c, i + (3 if triple else 1))
            while not triple and c == '"' and end > 0 and text[end - 1] == "\\":
                k = end - 1
                while k >= 0 and text[k] == "\\":
                    k -= 1
                if (end - 1 - k) % 2 == 0:
                    break
                end = text.find(c, end + 1)
            i = n if end < 0 else end + (3 if triple else 1)
            continue
        if c in "[{":
            depth += 1
            stack.append(0)
            if depth > MAX_DEPTH:
                raise InputFileError(f"{what}: nested deeper than {MAX_DEPTH} levels")
        elif c in "]}":
            depth = max(depth - 1, 0)
            if stack:
                stack.pop()
        elif c == "," and stack:
            stack[-1] += 1
            items = stack[-1]
            if items >= MAX_ARRAY:
                raise InputFileError(f"{what}: an array of more than {MAX_ARRAY} items")
        elif c == "\n":
            pass
        i += 1
    match = _INT.search(re.sub(r'"[^"\n]*"|\'[^\'\n]*\'|#[^\n]*', "", text))
    if match:
        raise InputFileError(f"{what}: a number with more than {MAX_DIGITS} digits")


def parse_toml(text: str, what: str) -> dict[str, Any]:
    """``tomllib.loads`` after :func:`check_shape`; malformed TOML is an InputFileError
    carrying tomllib's line and column."""
    check_shape(text, what)
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise InputFileError(f"{what}: malformed TOML: {exc}") from None
    except (RecursionError, ValueError) as exc:  # belt and braces behind check_shape
        raise InputFileError(f"{what}: cannot parse: {type(exc).__name__}") from None


def load_toml(path: str | Path, what: str) -> dict[str, Any]:
    """A TOML input file, read and parsed within the bounds above."""
    return parse_toml(read_text(path, what), f"{what}{path}")


def load_json(path: str | Path, what: str) -> Any:
    """A JSON input file (a run folder's metrics.json), read and parsed within the bounds of
    :func:`check_shape` (JSON's brackets and strings scan as TOML's do): a file nested
    100,000 deep is an InputFileError, not a RecursionError."""
    text = read_text(path, what)
    check_shape(text, f"{what} {path}".strip())
    try:
        return json.loads(text)
    except (RecursionError, ValueError) as exc:
        raise InputFileError(f"{what} {path}: not JSON: {exc}".strip()) from None
