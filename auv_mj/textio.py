"""Small text helpers shared by the writers and the validators, written once.

- the one safe writer of every output: :func:`create_exclusive` opens a new file at a
  temporary name, created there by this call (``O_CREAT | O_EXCL | O_NOFOLLOW``: never opened
  through a link or a file someone else placed there); :func:`fresh_dir` makes a new
  temporary folder the same way; :func:`write_atomic` writes through them, so a file appears
  under its final name only when complete (written to ``<name>.partial``, flushed, fsynced,
  renamed; a rename replaces a link at the final name, never follows it). The output
  folder's names are checked for links before anything is written or deleted
  (:func:`auv_mj.outdir.owned`);
- :func:`toml_value`, :func:`dumps_toml`: the TOML writer for resolved tables (``tomllib``
  only reads);
- :func:`suggest`: the "did you mean" hint of a validation error;
- :func:`flatten`: a nested mapping to one level of joined keys.
"""

from __future__ import annotations

import difflib
import os
import re
import shutil
import stat
import tomllib
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

from auv_mj.inputs import check_shape

NAME = re.compile(r"[A-Za-z0-9_][A-Za-z0-9_.+-]*")
"""A name usable as one folder under an output root (a scenario's, a sweep's): no path
separator, not ``.``/``..``, not hidden, no option-like leading ``-``."""

PARTIAL = ".partial"
"""Suffix of a file while it is written (``timeseries.csv.partial``)."""


def partial_path(path: Path) -> Path:
    """The temporary name ``path`` is written under before it is renamed into place."""
    return path.with_name(path.name + PARTIAL)


_EXCLUSIVE = os.O_WRONLY | os.O_CREAT | os.O_EXCL | os.O_NOFOLLOW | os.O_CLOEXEC


def _clear(path: Path) -> None:
    """Remove a leftover at a temporary name: a file or a link is unlinked (a link itself,
    never its target), a real folder removed whole (``shutil.rmtree`` follows no link)."""
    try:
        st = os.lstat(path)
    except FileNotFoundError:
        return
    if stat.S_ISDIR(st.st_mode):
        shutil.rmtree(path)
    else:
        os.unlink(path)


def create_exclusive(path: Path, mode: str = "w", **kwargs):
    """A new file at ``path`` opened for writing (``open``'s ``mode`` and keywords), created
    by this call: a leftover there is removed first (:func:`_clear`), then the file is
    created with ``O_CREAT | O_EXCL | O_NOFOLLOW``, which fails rather than open anything
    that appeared at the name meanwhile."""
    _clear(path)
    fd = os.open(path, _EXCLUSIVE, 0o644)
    return os.fdopen(fd, mode, **kwargs)


def reserve(path: Path) -> Path:
    """Create ``path`` empty and exclusively (:func:`create_exclusive`) for a writer that
    opens it by name itself (Rerun's file sink, which truncates and writes the file it is
    given): returns ``path``."""
    create_exclusive(path, "wb").close()
    return path


def fresh_dir(path: Path) -> Path:
    """A new, empty temporary folder at ``path`` (a leftover removed first, :func:`_clear`;
    ``mkdir`` never follows a link); returns ``path``."""
    _clear(path)
    os.mkdir(path, 0o755)
    return path


def write_atomic(path: Path, text: str) -> None:
    """Write ``text`` (UTF-8, newlines as given) to ``path`` through ``<path>.partial``,
    created exclusively (:func:`create_exclusive`), flushed and fsynced before the rename, so
    neither a crash nor a full disk leaves a half-written file under the final name, and no
    link at either name is ever written through."""
    tmp = partial_path(path)
    with create_exclusive(tmp, "w", encoding="utf-8", newline="") as f:
        f.write(text)
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)


def split_assignment(text: str) -> tuple[str, Any] | None:
    """``"controller.mu=0.02"`` -> ``("controller.mu", 0.02)``: the value read as TOML
    (numbers, true/false, [lists], "strings"), a bare word as a string; None if ``text`` is
    not KEY=VALUE (the caller names what it expected). A value deeper, longer or with more
    digits than a scenario file may hold (:func:`auv_mj.inputs.check_shape`) is a
    ValueError."""
    key, sep, raw = text.partition("=")
    key = key.strip()
    if not sep or not key:
        return None
    # the bounds of a scenario file hold for a value given on the command line too: a
    # ValueError (inputs.InputFileError) naming the key
    check_shape(f"v = {raw.strip()}", f"--set {key}")
    try:
        value = tomllib.loads(f"v = {raw.strip()}")["v"]
    except tomllib.TOMLDecodeError:
        value = raw.strip()
    return key, value


def suggest(key: str, options: Iterable[str]) -> str:
    """``" (did you mean 'mu'?)"`` for the closest of ``options`` to ``key``, or ``""``."""
    close = difflib.get_close_matches(key, list(options), n=1, cutoff=0.5)
    return f" (did you mean '{close[0]}'?)" if close else ""


def toml_value(value: Any, list_sep: str = ", ") -> str:
    """One TOML value: booleans, integers, floats (shortest round-tripping repr), strings
    (escaped), lists of these."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        return repr(value)
    if isinstance(value, str):
        return '"' + "".join(_toml_char(c) for c in value) + '"'
    if isinstance(value, list | tuple):
        return "[" + list_sep.join(toml_value(v, list_sep) for v in value) + "]"
    raise TypeError(f"cannot write {value!r} as TOML")


def _toml_char(c: str) -> str:
    """One character inside a TOML basic string: escapes, control characters as \\uXXXX."""
    if c in ('"', "\\"):
        return "\\" + c
    if c == "\n":
        return "\\n"
    if c == "\t":
        return c
    if ord(c) < 0x20 or ord(c) == 0x7F:
        return f"\\u{ord(c):04x}"
    return c


def dumps_toml(table: Mapping[str, Any]) -> str:
    """A table of values and one level of sub-tables as TOML text (values first)."""
    lines = [f"{k} = {toml_value(v)}" for k, v in table.items() if not isinstance(v, Mapping)]
    for key, value in table.items():
        if isinstance(value, Mapping):
            lines += ["", f"[{key}]"]
            lines += [f"{k} = {toml_value(v)}" for k, v in value.items()]
    return "\n".join(lines) + "\n"


def flatten(values: Mapping, sep: str = ".", *, expand_lists: bool = False) -> dict[str, Any]:
    """``{"eta_e1": {"mean": 1}, "window": [0, 1]}`` -> ``{"eta_e1.mean": 1, "window": [0,
    1]}``; with ``sep="_", expand_lists=True`` -> ``{"eta_e1_mean": 1, "window_0": 0,
    "window_1": 1}``."""
    out: dict[str, Any] = {}
    for key, value in values.items():
        name = str(key)
        if isinstance(value, Mapping):
            out.update({f"{name}{sep}{k}": v for k, v in flatten(value, sep,
                        expand_lists=expand_lists).items()})  # fmt: skip
        elif expand_lists and isinstance(value, list | tuple):
            out.update({f"{name}{sep}{i}": item for i, item in enumerate(value)})
        else:
            out[name] = value
    return out
