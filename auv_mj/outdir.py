"""An output folder is owned by one writer at a time, and auv-mj deletes only what it wrote.

:func:`owned` takes a folder for one command (``run``, ``compare``, ``sweep``):

- **one writer**: it creates ``.auv-mj.lock`` with ``O_EXCL`` (the writer's pid, its process
  start time, the command, the wall-clock time). A second writer finds the lock and stops at
  once with an :class:`OutputError` naming the owner. A lock whose process is gone (its pid
  is dead, or reused by a process that started later) is *stale*: it is named in the error,
  never silently taken over; ``force`` takes it over.
- **a manifest of what was written**: ``.auv-mj-manifest.json`` lists every file the
  previous auv-mj write put there (paths relative to the folder). With ``force``, exactly
  those files (and their ``.partial`` leftovers) are deleted before the new write, and
  nothing else: a user's own files in the folder, in ``figures/`` too, are kept. Without
  ``force`` a folder holding anything is refused.
- the new manifest is written when the command ends (also when it fails: then it lists
  what it wrote so far, so a later ``--force`` cleans that up), and the lock is released.

Errors say what to do; the error boundary (:mod:`auv_mj.errors`) turns :class:`OutputError`, an
:class:`~auv_mj.errors.InputError`, into one line and exit status 2.
"""

from __future__ import annotations

import contextlib
import json
import os
import shutil
import stat
import sys
import time
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path

from auv_mj.errors import InputError
from auv_mj.textio import PARTIAL, write_atomic

LOCK = ".auv-mj.lock"
MANIFEST = ".auv-mj-manifest.json"
OWN = (LOCK, MANIFEST, MANIFEST + PARTIAL)  # auv-mj's own bookkeeping, never "foreign"


class OutputError(InputError):
    """The output folder cannot be used (another writer, a stale lock, foreign files): bad
    input, exit 2, raised before anything is written."""


def _start_time(pid: int) -> str | None:
    """The process's start time (clock ticks since boot, /proc/<pid>/stat field 22), or
    None where there is no /proc (the check then relies on the pid alone)."""
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return None
    return stat.rsplit(")", 1)[1].split()[19]


def _alive(pid: int, start: str | None) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        pass  # someone else's process: it exists
    now = _start_time(pid)
    return start is None or now is None or now == start


def _describe(owner: dict) -> str:
    def short(value) -> str:
        return " ".join(str(value).split())[:40]

    return (
        f"pid {owner.get('pid')}, `auv-mj {short(owner.get('command', '?'))}`, "
        f"since {short(owner.get('time', '?'))}"
    )


MAX_LOCK_BYTES = 4096  # a lock auv-mj writes is about 100 bytes


def _read_lock(path: Path) -> dict:
    """The lock's owner (``{}`` if the lock is gone); an unreadable or malformed lock (not
    JSON, not a table, a pid that is not a plausible one) reads as a dead owner, ``pid -1``;
    a lock that is not a regular file (a folder, a link) is refused: auv-mj did not write it."""
    for _ in range(50):  # a lock being created right now may still be empty
        try:
            st = os.lstat(path)
        except FileNotFoundError:
            return {}
        if not stat.S_ISREG(st.st_mode):
            raise OutputError(
                f"{path} is not a lock auv-mj wrote (a folder, a link or a device); remove "
                "it or choose another folder"
            )
        try:
            with path.open("rb") as f:
                text = f.read(MAX_LOCK_BYTES + 1)
        except FileNotFoundError:
            return {}
        try:
            owner = json.loads(text) if len(text) <= MAX_LOCK_BYTES else None
        except ValueError:  # also an integer of more digits than Python converts
            time.sleep(0.01)
            continue
        if not isinstance(owner, dict):
            return {"pid": -1}
        pid = owner.get("pid")
        if not (isinstance(pid, int) and 0 < pid < 2**31):
            owner["pid"] = -1
        return {k: owner.get(k) for k in ("pid", "start", "command", "time") if k in owner}
    return {"pid": -1}


def _acquire(folder: Path, command: str, force: bool, resume: bool = False) -> Path:
    lock = folder / LOCK
    me = {
        "pid": os.getpid(),
        "start": _start_time(os.getpid()),
        "command": command,
        "time": time.strftime("%Y-%m-%d %H:%M:%S"),
    }
    for _ in range(3):
        try:
            fd = os.open(lock, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o644)
        except FileExistsError:
            owner = _read_lock(lock)
            if not owner:
                continue  # released meanwhile: try again
            pid = owner.get("pid")
            if isinstance(pid, int) and pid > 0 and _alive(pid, owner.get("start")):
                raise OutputError(
                    f"output folder {folder} is being written by another auv-mj "
                    f"({_describe(owner)}); wait for it to finish or choose another --out"
                ) from None
            if resume:  # a sweep resumes from its journal: say so, then take the folder
                print(
                    f"auv-mj {command}: warning: taking over the stale lock of a killed write "
                    f"({_describe(owner)}) in {folder}",
                    file=sys.stderr,
                )
            elif not force:
                raise OutputError(
                    f"output folder {folder} holds a stale lock {lock} from an auv-mj that is "
                    f"no longer running ({_describe(owner)}): its write was killed and may be "
                    "incomplete; pass --force to take the folder over (it replaces that "
                    "write's outputs) or choose another --out"
                ) from None
            with contextlib.suppress(FileNotFoundError):  # two takers: one rename wins
                os.rename(lock, lock.with_name(f"{LOCK}.stale-{os.getpid()}"))
                os.unlink(lock.with_name(f"{LOCK}.stale-{os.getpid()}"))
            continue
        with os.fdopen(fd, "w") as f:
            f.write(json.dumps(me))
        return lock
    raise OutputError(f"output folder {folder}: could not take its lock {lock}")


def _release(lock: Path) -> None:
    owner = _read_lock(lock)
    if owner.get("pid") == os.getpid():
        with contextlib.suppress(FileNotFoundError):
            lock.unlink()


@dataclass
class Owned:
    """A folder this process owns. :meth:`plan` what is about to be written and :meth:`add`
    what was written (paths inside the folder): the manifest on disk is kept current after
    each call, so a write killed at any moment leaves a manifest that covers its leftovers
    (``*.partial`` included) for the next ``--force``."""

    folder: Path
    command: str
    files: list[str] = field(default_factory=list)
    pending: list[str] = field(default_factory=list)
    previous: list[str] = field(default_factory=list)  # what the last write listed

    def _rel(self, path: str | Path) -> str:
        return str(Path(path).resolve().relative_to(self.folder.resolve()))

    def plan(self, *paths: str | Path) -> None:
        """About to write these (they may be left as ``*.partial``)."""
        for rel in map(self._rel, paths):
            if rel not in self.pending and rel not in self.files:
                self.pending.append(rel)
        self.write_manifest(final=False)

    def add(self, *paths: str | Path) -> None:
        """Written, complete, under their final names."""
        for rel in map(self._rel, paths):
            if rel not in self.files:
                self.files.append(rel)
        self.write_manifest(final=False)

    def write_manifest(self, final: bool = True) -> None:
        files = (
            self.files
            if final
            else [*self.files, *(p for p in self.pending if p not in self.files)]
        )
        text = json.dumps({"command": self.command, "files": sorted(files)}, indent=1)
        write_atomic(self.folder / MANIFEST, text + "\n")


def read_manifest(folder: Path) -> list[str]:
    """The files the last auv-mj write into ``folder`` listed (empty if none)."""
    try:
        data = json.loads((folder / MANIFEST).read_text())
        files = data["files"]
    except (OSError, ValueError, KeyError, TypeError):
        return []
    return [f for f in files if isinstance(f, str) and _inside(folder, f)]


def _inside(folder: Path, rel: str) -> bool:
    path = (folder / rel).resolve()
    return path != folder.resolve() and folder.resolve() in path.parents


def remove_listed(folder: Path, files: list[str]) -> None:
    """Delete exactly ``files`` and their ``.partial`` leftovers (a ``<name>.partial`` folder
    is auv-mj's own temporary one: removed whole), then the folders they leave empty;
    nothing else."""
    dirs = set()
    for rel in files:
        path = folder / rel
        if path.is_file() or path.is_symlink():
            path.unlink()
        leftover = folder / (rel + PARTIAL)
        if leftover.is_dir() and not leftover.is_symlink():
            shutil.rmtree(leftover, ignore_errors=True)
        elif leftover.exists() or leftover.is_symlink():
            leftover.unlink()
        parent = path.parent
        while parent != folder and folder in parent.parents:
            dirs.add(parent)
            parent = parent.parent
    for d in sorted(dirs, key=lambda p: len(p.parts), reverse=True):
        with contextlib.suppress(OSError):  # a folder holding other files stays
            d.rmdir()


def manifest_command(folder: Path) -> str | None:
    """The command whose write the folder's manifest lists (``run``, ``compare``, ...), or
    None when there is no readable manifest."""
    try:
        data = json.loads((folder / MANIFEST).read_text())
    except (OSError, ValueError):
        return None
    command = data.get("command") if isinstance(data, dict) else None
    return command if isinstance(command, str) else None


NAME_MAX, PATH_MAX = 255, 4095  # bytes: Linux's limits of one name and of a whole path


def _check_length(folder: Path, names, label: str) -> None:
    """Refuse a folder whose path, or the path of one of its outputs (with the temporary
    suffix), is longer than the file system allows (before the OS says ENAMETOOLONG)."""
    longest = max([0, *(len(n) for n in names)]) + len(PARTIAL) + 1
    parts = [os.fsencode(part) for part in folder.parts]
    too_long = next((p for p in parts if len(p) > NAME_MAX), None)
    if too_long is not None:
        raise OutputError(
            f"{label} {str(folder)[:60]}...: a name of {len(too_long)} bytes; at most "
            f"{NAME_MAX} are allowed"
        )
    total = len(os.fsencode(os.path.abspath(folder))) + longest
    if total > PATH_MAX:
        raise OutputError(
            f"{label} {str(folder)[:60]}...: its outputs' paths would be {total} bytes long; "
            f"at most {PATH_MAX} are allowed"
        )


def check_links(folder: Path, names, label: str = "--out") -> None:
    """Refuse (:class:`OutputError`, before anything is written or deleted) when a path auv-mj
    would write or delete in ``folder`` leads through a symbolic link: any component of
    ``names`` (paths relative to the folder) or of their temporary names (``.partial``)."""
    for rel in names:
        for candidate in (rel, rel + PARTIAL):
            path = folder
            for part in Path(candidate).parts:
                path = path / part
                if path.is_symlink():
                    raise OutputError(
                        f"{label} {folder}: {path} is a symbolic link (to "
                        f"{os.readlink(path)!r:.120}); auv-mj never writes or deletes through "
                        "a link: remove it or choose another folder"
                    )
                if not path.exists():
                    break


def foreign(folder: Path, names: list[str] | tuple[str, ...]) -> list[str]:
    """The files of ``names`` in ``folder`` that the last auv-mj write did not list (a
    folder among them, figures/, is not foreign itself: its files are moved in one by one)."""
    listed = set(read_manifest(folder)) | set(OWN)
    return [n for n in names if (folder / n).is_file() and n not in listed]


@contextlib.contextmanager
def owned(
    folder: Path,
    command: str,
    *,
    force: bool,
    outputs: tuple[str, ...] | list[str] = (),
    resume: bool = False,
    kind: str | None = None,
    label: str = "--out",
) -> Iterator[Owned]:
    """Own ``folder`` for ``command`` (see the module docstring).

    ``outputs``: the paths (relative to the folder) the command writes; with their temporary
    names, auv-mj's own files and what the manifest lists they are checked for links
    (:func:`check_links`) before anything is written or deleted. ``kind``: the command whose
    manifest the folder keeps (default ``command``; ``analyze`` writes into a ``run``'s).

    Rerunning replaces: a folder whose manifest was written by the same ``kind`` of command
    has the outputs it lists replaced (deleted, then written anew), and everything else in it
    is kept, as with ``force``; only files of ``outputs``' names that no auv-mj write listed
    are refused (with ``resume`` too). A folder holding files of another kind of write, or
    with no manifest, needs ``force``. With ``resume`` (a sweep, which resumes from its
    journal; ``analyze``) the caller deletes what it replaces, a stale lock is taken over
    with a warning naming it, and a folder another kind of write made still needs ``force``.
    ``label`` names the folder in the messages (``--out``, or ``run folder`` for analyze)."""
    folder = Path(folder)
    kind = kind or command
    _check_length(folder, outputs, label)
    if folder.exists() and not folder.is_dir():
        raise OutputError(f"{label} {folder}: exists and is not a folder")
    check_links(folder, OWN, label)
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise OutputError(f"{label} {folder}: cannot create the folder: {exc}") from None
    if not os.access(folder, os.W_OK | os.X_OK):
        raise OutputError(f"{label} {folder}: not writable")
    lock = _acquire(folder, command, force, resume)
    try:
        with contextlib.suppress(FileNotFoundError):  # a manifest whose write was cut short
            (folder / (MANIFEST + PARTIAL)).unlink()
        previous = read_manifest(folder)
        check_links(folder, [*outputs, *previous], label)
        wrote = manifest_command(folder)
        others = [p.name for p in folder.iterdir() if p.name not in OWN]
        if others and not force and wrote is not None and wrote != kind:
            raise OutputError(
                f"output folder {folder} holds the outputs of `auv-mj {wrote}`, not of "
                f"`auv-mj {kind}`; pass --force to write into it anyway (it replaces the "
                "outputs listed in its manifest, other files are kept) or choose another "
                "folder"
            )
        rerun = wrote == kind and not resume
        if others and not resume and not force and not rerun:
            raise OutputError(
                f"output folder {folder} already holds files that no auv-mj {kind} wrote "
                "(it has no manifest); pass --force to write into it (other files are kept) "
                "or --out to choose another folder"
            )
        unlisted = foreign(folder, outputs) if (rerun or resume) and not force else []
        if unlisted:
            how = "pass --force to replace them, " if label == "--out" else ""
            raise OutputError(
                f"output folder {folder} holds {', '.join(unlisted)}, of the names auv-mj "
                f"{command} writes, which no auv-mj write listed; move them away, {how}or "
                "choose another folder"
            )
        state = Owned(folder, kind, previous=previous)
        if force or rerun:
            remove_listed(folder, previous)
        try:
            yield state
        finally:
            if state.files or state.pending:  # a write refused before it began leaves none
                with contextlib.suppress(OSError):
                    state.write_manifest()
    finally:
        _release(lock)
