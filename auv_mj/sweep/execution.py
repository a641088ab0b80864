"""Running a plan: the executors, progress on stderr, signals, and :func:`sweep` (run or resume
into a folder).

Runs go to a local pool of threads when every run takes the compiled loop (it releases the
GIL and shares nothing), else to a local process pool (spawned: each process starts clean),
to a Dask cluster
(``--scheduler``: the only module that imports Dask's client) or, with ``--workers 0``, run
one at a time in this process. SIGINT/SIGTERM stop the sweep cleanly; a rerun resumes from
the journal.
"""

from __future__ import annotations

import concurrent.futures as cf
import contextlib
import multiprocessing
import os
import signal
import sys
import threading
import time
from collections.abc import Callable, Iterator, Sequence
from pathlib import Path

from auv_mj import outdir
from auv_mj.errors import GRACE, interrupted_status, request_stop, stopped
from auv_mj.sweep import worker
from auv_mj.sweep.planning import Run, plan
from auv_mj.sweep.report import write_report
from auv_mj.sweep.spec import OUTCOMES, InputError, Spec
from auv_mj.sweep.store import JOURNAL, OUTPUT_NAMES, Journal, read_journal, write_tables
from auv_mj.sweep.table import column_order, table_rows
from auv_mj.textio import write_atomic

EXIT_OK, EXIT_INCOMPLETE, EXIT_INPUT, EXIT_INTERRUPTED = 0, 1, 2, 130
POOLS = ("auto", "threads", "processes")


class Progress:
    """``sweep NAME: 37/120 runs, 2 failed, 6.1 runs/min, ETA 13m20s`` on stderr."""

    def __init__(self, name: str, total: int, done: int, failed: int, quiet: bool):
        self.name, self.total, self.done, self.failed = name, total, done, failed
        self.start_done = done
        self.quiet = quiet
        self.t0 = time.perf_counter()
        self.last = 0.0
        self.tty = sys.stderr.isatty()

    def line(self) -> str:
        elapsed = time.perf_counter() - self.t0
        new = self.done - self.start_done
        text = f"sweep {self.name}: {self.done}/{self.total} runs, {self.failed} failed"
        if self.start_done:
            text += f" ({self.start_done} from before)"
        if new and elapsed > 0:
            rate = new / elapsed
            eta = (self.total - self.done) / rate
            text += f", {60 * rate:.1f} runs/min, ETA {_duration(eta)}"
        return text

    def update(self, force: bool = False) -> None:
        if self.quiet:
            return
        now = time.perf_counter()
        if self.tty:
            print("\r" + self.line() + "\x1b[K", end="", file=sys.stderr, flush=True)
        elif force or now - self.last >= 10.0 or self.done == self.total:
            print(self.line(), file=sys.stderr, flush=True)
            self.last = now

    def finish(self) -> None:
        if not self.quiet and self.tty:
            print(file=sys.stderr, flush=True)


def _duration(s: float) -> str:
    s = round(s)
    if s >= 3600:
        return f"{s // 3600}h{s % 3600 // 60:02d}m"
    return f"{s // 60}m{s % 60:02d}s" if s >= 60 else f"{s}s"


class InlineExecutor(cf.Executor):
    """Runs each submitted call at once in this process (``--workers 0``: debugging,
    profiling; the same rows as the pools)."""

    def submit(self, fn, /, *args, **kwargs) -> cf.Future:
        future: cf.Future = cf.Future()
        try:
            future.set_result(fn(*args, **kwargs))
        except Exception as exc:
            future.set_exception(exc)
        return future


def _check_scheduler(address: str, timeout: float = 3.0) -> None:
    """Fail within ``timeout`` s, naming the address, when no scheduler listens there."""
    import re
    import socket  # noqa: TID251  (the one network use: probing the scheduler the user named)

    match = re.fullmatch(r"(?:(?:tcp|tls)://)?\[?([\w.:-]+?)\]?:(\d{1,5})/?", address.strip())
    if match is None:
        raise InputError(
            f"--scheduler {address!r}: not an address; give tcp://HOST:PORT (e.g. "
            "tcp://127.0.0.1:8786)"
        )
    host, port = match.group(1), int(match.group(2))
    try:
        socket.create_connection((host, port), timeout=timeout).close()
    except OSError as exc:
        raise InputError(
            f"--scheduler {address}: no Dask scheduler reachable within {timeout:g} s "
            f"({exc.strerror or exc}); nothing was written"
        ) from None


def _import_client():
    try:
        from distributed import Client
    except ImportError:
        raise InputError(
            "--scheduler needs Dask distributed: pip install auv-mj[cluster]"
        ) from None
    return Client


def on_threads(runs: Sequence[Run]) -> bool:
    """True when every run takes the compiled loop (:func:`auv_mj.simulation.loop_engine`):
    those release the GIL while they step and share nothing, so a pool of threads runs them
    with no process start-up or per-worker import. What decides it is the engine, the
    controller kind, the trajectory and the vehicle: one scenario of each combination is
    resolved to find out."""
    from auv_mj import simulation
    from auv_mj.scenario import resolve

    seen: dict[tuple, bool] = {}
    for run in runs:
        t = run.table
        key = tuple(
            repr(t.get(a, {}).get(b) if b else t.get(a))
            for a, b in (
                ("simulation", "engine"),
                ("controller", "kind"),
                ("trajectory", None),
                ("vehicle", "model"),
            )
        )
        if key not in seen:
            try:
                seen[key] = simulation.loop_engine(resolve(t)) == "native"
            except Exception:
                seen[key] = False  # the run itself will report what is wrong
        if not seen[key]:
            return False
    return True


@contextlib.contextmanager
def _executor(
    workers: int, scheduler: str | None, threads: bool = False
) -> Iterator[tuple[cf.Executor, int]]:
    """(executor, how many runs to keep in flight)."""
    if scheduler:
        Client = _import_client()
        try:
            client = Client(scheduler, timeout=30)
        except (OSError, TimeoutError) as exc:
            raise InputError(f"--scheduler {scheduler}: cannot connect: {exc}") from None
        try:
            threads = sum(client.nthreads().values()) or 1
            yield client.get_executor(), max(2 * threads, 4)
        finally:
            client.close()
        return
    if workers == 0:
        yield InlineExecutor(), 1
        return
    if threads:
        pool = cf.ThreadPoolExecutor(max_workers=workers, thread_name_prefix="auv-mj-run")
        try:
            yield pool, 2 * workers
        finally:
            pool.shutdown(wait=True, cancel_futures=True)
        return
    ctx = multiprocessing.get_context("spawn")  # each process starts clean: own MuJoCo callbacks
    pool = cf.ProcessPoolExecutor(
        max_workers=workers, mp_context=ctx, initializer=worker.worker_init, initargs=(os.getpid(),)
    )
    try:
        yield pool, 2 * workers
    finally:
        pool.shutdown(wait=True, cancel_futures=True)


@contextlib.contextmanager
def _stop_flag() -> Iterator[list[int]]:
    """SIGINT/SIGTERM ask the sweep to stop: nothing new starts, the runs already running
    finish and are recorded (a SIGKILL loses only those)."""
    flag = [int(stopped())]  # a signal already during start-up or planning counts

    def handler(signum, frame):
        flag[0] = 1
        request_stop(signum)  # the exit status says which signal (130, 143)

    if threading.current_thread() is not threading.main_thread():
        yield flag
        return
    old = {s: signal.signal(s, handler) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield flag
    finally:
        for s, h in old.items():
            signal.signal(s, h)


def _run_all(
    todo: Sequence[Run],
    executor: cf.Executor,
    window: int,
    on_row: Callable[[dict], None],
    flag: list[int],
) -> list[str]:
    """Submit runs in index order, at most ``window`` in flight; returns the ids that were
    lost (a worker died or the cluster failed) and not recorded."""
    pending = list(reversed(todo))
    inflight: dict[cf.Future, Run] = {}
    lost: list[str] = []
    stop_at = None  # when the stop request was first seen here
    while pending or inflight:
        while pending and len(inflight) < window and not flag[0]:
            run = pending.pop()
            task = {"run_id": run.run_id, "scenario": run.table}
            inflight[executor.submit(worker.execute, task)] = run  # shipped by module path
        if flag[0]:
            for fut in list(inflight):
                if fut.cancel():
                    del inflight[fut]
            stop_at = stop_at or time.perf_counter()
            if inflight and time.perf_counter() - stop_at > GRACE:
                # runs still going a GRACE after the stop request (a controller that sleeps or
                # loops never returns): their worker processes are ended, the runs are not
                # recorded, and a resumed sweep runs them again
                for child in multiprocessing.active_children():
                    child.terminate()
                break
        if not inflight:
            break
        done, _ = cf.wait(list(inflight), timeout=0.2, return_when=cf.FIRST_COMPLETED)
        for fut in done:
            run = inflight.pop(fut)
            if fut.cancelled():
                continue
            exc = fut.exception()
            if exc is not None:  # infrastructure, not the simulation (execute catches that)
                lost.append(run.run_id)
                print(
                    f"sweep: run {run.index} lost ({type(exc).__name__}: {exc}); "
                    "rerun the command to retry it",
                    file=sys.stderr,
                )
                continue
            on_row(fut.result())
    for fut in inflight:
        fut.cancel()
    return lost


def sweep(
    spec: Spec,
    out: Path,
    *,
    workers: int | None = None,
    scheduler: str | None = None,
    quiet: bool = False,
    figures: bool = True,
    runs: Sequence[Run] | None = None,
    force: bool = False,
    pool: str = "auto",
) -> int:
    """Run (or resume) ``spec`` into ``out``; returns the exit status (EXIT_*,
    :mod:`auv_mj.sweep` says when).

    ``runs`` is ``plan(spec)`` if the caller already has it. The folder is owned by this
    sweep (:mod:`auv_mj.outdir`: one writer, a manifest); a folder holding files of the
    sweep's output names that no sweep wrote is refused unless ``force``. ``pool``: local
    workers as ``threads``, ``processes``, or ``auto`` (threads when :func:`on_threads`).
    """
    if pool not in POOLS:
        raise InputError(f"pool must be one of {list(POOLS)}, got {pool!r}")
    runs = plan(spec) if runs is None else runs
    if scheduler:
        _import_client()  # before anything is written
        _check_scheduler(scheduler)
    with outdir.owned(out, "sweep", force=force, resume=True, outputs=OUTPUT_NAMES) as own:
        return _sweep_into(spec, out, own, runs, workers, scheduler, quiet, figures, force, pool)


def _sweep_into(spec, out, own, runs, workers, scheduler, quiet, figures, force, pool) -> int:
    """:func:`sweep` in the folder ``out`` it owns (``own``): what the journal lacks is run,
    then the tables and the report are written; returns the exit status."""
    _claim_outputs(spec, out, own, force)
    journal_path = out / JOURNAL
    results = read_journal(journal_path)
    unique: dict[str, Run] = {}
    for r in runs:
        unique.setdefault(r.run_id, r)
    todo = [r for rid, r in unique.items() if rid not in results]
    _warn_stale(spec, unique, results, journal_path)
    axis_keys = list(dict.fromkeys(a.key for g in spec.groups for a in g.axes))

    def rebuild() -> list[dict]:
        rows = table_rows(runs, results, spec)
        own.add(*write_tables(rows, column_order(rows, axis_keys), out))
        return rows

    finished = [rid for rid in unique if rid in results]
    failed = sum(results[rid].get("status") != "ok" for rid in finished)
    progress = Progress(spec.name, len(unique), len(finished), failed, quiet)
    if not quiet:
        print(
            f"sweep {spec.name}: {len(runs)} runs ({len(unique)} distinct), "
            f"{len(finished)} already done, writing into {out}/",
            file=sys.stderr,
        )
    lost: list[str] = []
    interrupted = False
    if todo:
        try:
            lost, interrupted = _run_todo(
                spec, todo, results, progress, rebuild, journal_path, workers, scheduler,
                quiet, pool,
            )  # fmt: skip
        finally:
            rows = rebuild()
    else:
        rows = rebuild()
    own.add(*write_report(rows, spec, out, figures=figures and not interrupted))
    own.add(*(p for p in (out / "spec.toml", out / JOURNAL) if p.exists()))
    missing = len(unique) - sum(rid in results for rid in unique)
    if not quiet:
        counts = ", ".join(f"{o} {sum(r['outcome'] == o for r in rows)}" for o in OUTCOMES)
        print(
            f"sweep {spec.name}: {len(rows)}/{len(runs)} rows ({counts}); {out}/",
            file=sys.stderr,
        )
    if interrupted:
        return interrupted_status()
    if lost or missing:
        return EXIT_INCOMPLETE
    return EXIT_OK


def _claim_outputs(spec: Spec, out: Path, own, force: bool) -> None:
    """Refuse a folder holding files of the sweep's output names that no sweep wrote (unless
    ``force``), record what a resumed sweep keeps and plans in the manifest, and write the
    spec beside the results."""
    foreign = outdir.foreign(out, OUTPUT_NAMES)
    if foreign and not force:
        raise InputError(
            f"output folder {out} holds files of a sweep's output names that no auv-mj sweep "
            f"wrote ({', '.join(foreign)}); pass --force to overwrite them or --out to choose "
            "another folder"
        )
    own.files = [f for f in own.previous if (out / f).exists()]  # a resumed sweep keeps them
    own.plan(*(out / n for n in OUTPUT_NAMES))
    if spec.text:
        write_atomic(out / "spec.toml", spec.text)


def _warn_stale(spec: Spec, unique: dict[str, Run], results: dict, journal_path: Path) -> None:
    """One warning on stderr when finished rows of the journal were computed by other code
    than this (their ``code_version``)."""
    stale = sum(
        results[rid].get("code_version") != worker.code_version()
        for rid in unique
        if rid in results
    )
    if stale:
        print(
            f"sweep {spec.name}: warning: {stale} finished rows were computed by other (or "
            "unrecorded) code "
            f"(column code_version, now {worker.code_version()}); they are kept. Delete "
            f"{journal_path} to recompute everything.",
            file=sys.stderr,
        )


def _run_todo(
    spec, todo, results, progress, rebuild, journal_path, workers, scheduler, quiet, pool
) -> tuple[list[str], bool]:
    """Run ``todo`` on the chosen workers, each finished row journalled, counted and (every
    10 s) the tables rebuilt; returns (the ids lost, whether a signal interrupted it)."""
    n = (os.cpu_count() or 1) if workers is None else workers
    n = min(n, len(todo))
    journal = Journal(journal_path)
    last_rebuild = [time.perf_counter()]

    def on_row(row: dict) -> None:
        journal.append(row)
        results[row["run_id"]] = row
        progress.done += 1
        progress.failed += row.get("status") != "ok"
        progress.update()
        if time.perf_counter() - last_rebuild[0] > 10.0:
            rebuild()
            last_rebuild[0] = time.perf_counter()

    threads = scheduler is None and n > 0 and pool != "processes"
    threads = threads and (pool == "threads" or on_threads(todo))
    if not quiet and scheduler is None and n > 0:
        how = "threads (compiled loop)" if threads else "processes"
        print(f"sweep {spec.name}: {n} worker {how}", file=sys.stderr)
    progress.update(force=True)
    try:
        with _stop_flag() as flag, _executor(n, scheduler, threads) as (executor, window):
            lost = _run_all(todo, executor, window, on_row, flag)
            interrupted = bool(flag[0])
    finally:
        journal.close()
        progress.finish()
    return lost, interrupted
