"""The one error boundary of every command: any exception becomes one line on stderr and a
documented exit status (the README's Troubleshooting table).

| status | meaning |
| --- | --- |
| 0 | done |
| 1 | internal error, or writing failed (disk full, ...) |
| 2 | bad input (a field, a file, an output folder owned by another writer); nothing written |
| 3 | the run diverged |
| 130, 143 | interrupted by SIGINT (130) or SIGTERM (143) |
| 141 | the reader of the output went away (``auv-mj ... | head``); nothing more is printed |

Signals: :func:`signal_flag` is entered first thing in ``main``. The first SIGINT or
SIGTERM only sets a flag (:func:`stopped`), which the run polls and every command checks
between its steps, so a signal during start-up (importing MuJoCo) or while outputs are
written is never half an import or half a file; a second one interrupts at once. Code that
may never reach a poll point (a user's controller that sleeps or loops, run inside
:func:`interruptible`) is interrupted anyway: the first signal also starts a timer, and if no
poll point has seen the flag within :data:`GRACE` seconds, the timer's handler raises
``KeyboardInterrupt`` in the main thread (Python runs handlers between bytecodes, which also
ends a ``time.sleep``). The exit status of an interrupted command is 128 + the signal's
number (:func:`interrupted_status`: 130 for SIGINT, 143 for SIGTERM).

Third-party output: Python warnings raised by a command are printed as one line each
(:func:`warnings_as_lines`); Rerun's and matplotlib's loggers are quietened to errors.
"""

from __future__ import annotations

import contextlib
import errno
import logging
import os
import signal
import sys
import threading
import warnings
from collections.abc import Callable, Iterator

EXIT_OK, EXIT_ERROR, EXIT_INPUT, EXIT_DIVERGED, EXIT_INTERRUPTED = 0, 1, 2, 3, 130
EXIT_TERMINATED = 143  # 128 + SIGTERM
EXIT_BROKEN_PIPE = 141  # 128 + SIGPIPE, as a shell reports a reader that went away
GRACE = 1.0  # s: a stop request no poll point has seen by then interrupts what runs

_STOP = [0]  # the number of the signal that asked to stop; 0: none
_SEEN = [False]  # a poll point has seen the stop request
_INTERRUPTIBLE = [0]  # depth of interruptible() blocks on the main thread
_FINAL = [False]  # the command's outputs are final: a later signal does not change its status


class InputError(Exception):
    """Bad input from the user: printed as one line, exit status 2."""


def _on_signal(signum, frame) -> None:
    if _STOP[0]:
        raise KeyboardInterrupt
    _STOP[0] = signum
    _arm_grace()


def _arm_grace() -> None:
    """Start the :data:`GRACE` timer (handlers run on the main thread, where it is set)."""
    if threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGALRM, _on_grace_over)
        signal.setitimer(signal.ITIMER_REAL, GRACE)


def _on_grace_over(signum, frame) -> None:
    """No poll point saw the stop request within :data:`GRACE`: inside an
    :func:`interruptible` block, interrupt what runs there."""
    if _STOP[0] and not _SEEN[0] and _INTERRUPTIBLE[0]:
        _SEEN[0] = True
        raise KeyboardInterrupt


@contextlib.contextmanager
def interruptible() -> Iterator[None]:
    """A block that may not reach a poll point for a long time (it runs user code: a
    controller, a trajectory): a stop request that no poll point has seen within
    :data:`GRACE` raises ``KeyboardInterrupt`` inside it. Outside such blocks the timer does
    nothing (auv-mj's own code polls between its steps, and its final writes are never cut
    short). Entering one with a stop request pending restarts the timer."""
    main = threading.current_thread() is threading.main_thread()
    if not main:
        yield
        return
    _INTERRUPTIBLE[0] += 1
    try:
        if _STOP[0] and not _SEEN[0]:
            _arm_grace()
        yield
    finally:
        _INTERRUPTIBLE[0] -= 1


def interrupted_status() -> int:
    """The exit status of an interrupted command: 128 + the signal (130 for SIGINT, also when
    no signal arrived, e.g. a KeyboardInterrupt; 143 for SIGTERM)."""
    return EXIT_TERMINATED if _STOP[0] == signal.SIGTERM else EXIT_INTERRUPTED


def request_stop(signum: int = signal.SIGINT) -> None:
    """What a command's own signal handler calls (the sweep's): the stop request as a
    signal makes it, without the second-signal interrupt."""
    if not _STOP[0]:
        _STOP[0] = signum
        _arm_grace()


_PROGRAM = [False]  # the handlers belong to the whole program (see program_signals)


def program_signals() -> None:
    """For the ``auv-mj`` program itself, first thing: the flag handlers for the whole life
    of the process (:func:`signal_flag` then leaves them alone), so no moment is left where a
    signal meets Python's default handler."""
    _PROGRAM[0] = True
    _reset()
    for s in (signal.SIGINT, signal.SIGTERM):
        signal.signal(s, _on_signal)


@contextlib.contextmanager
def signal_flag() -> Iterator[None]:
    """For the block: SIGINT and SIGTERM set the stop flag (a second one raises
    KeyboardInterrupt); the previous handlers come back after it. Inside the program
    (:func:`program_signals`) the handlers are already in place and stay."""
    if _PROGRAM[0]:
        yield
        return
    _reset()
    old = {s: signal.signal(s, _on_signal) for s in (signal.SIGINT, signal.SIGTERM)}
    old[signal.SIGALRM] = signal.getsignal(signal.SIGALRM)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        for s, h in old.items():
            signal.signal(s, h)


def _reset() -> None:
    _STOP[0], _SEEN[0], _FINAL[0] = 0, False, False


def stopped() -> bool:
    """True once SIGINT or SIGTERM arrived: a poll point (it stops the :data:`GRACE` timer
    from interrupting)."""
    if _STOP[0]:
        _SEEN[0] = True
        return True
    return False


@contextlib.contextmanager
def final_write() -> Iterator[None]:
    """The write that makes a command's outputs final (``metrics.json``): SIGINT and SIGTERM
    are held back during it, and once it is done a signal no longer turns the exit status
    into 130 (the files already say how the run ended)."""
    held = {signal.SIGINT, signal.SIGTERM}
    blocking = threading.current_thread() is threading.main_thread()
    if blocking:
        signal.pthread_sigmask(signal.SIG_BLOCK, held)
    try:
        yield
        _FINAL[0] = True
    finally:
        if blocking:
            signal.pthread_sigmask(signal.SIG_UNBLOCK, held)


def one_line(prog: str, message: str) -> None:
    """``prog: error: message`` on stderr, on one line whatever the message holds."""
    with contextlib.suppress(OSError):
        print(f"{prog}: error: " + " ".join(str(message).split()), file=sys.stderr, flush=True)


def _quiet_stdout() -> None:
    """After a broken pipe: send what Python still flushes at exit to /dev/null."""
    with contextlib.suppress(OSError, ValueError):
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())


def quieten_libraries() -> None:
    """Rerun's and matplotlib's loggers only speak on errors (their warnings are ours to
    report, as one line, where they matter)."""
    for name in ("rerun", "matplotlib", "distributed", "asyncio"):
        logging.getLogger(name).setLevel(logging.ERROR)
    # Rerun's native logger prints coloured lines of its own (e.g. when the disk fills while a
    # recording is written); what went wrong reaches the user as auv-mj's one line instead
    os.environ.setdefault("RUST_LOG", "off")


@contextlib.contextmanager
def warnings_as_lines(prog: str = "auv-mj") -> Iterator[None]:
    """Python warnings raised in the block (e.g. a figure with nothing to draw) as one line
    each on stderr, without the source line."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        yield
    for w in caught:
        warn(prog, str(w.message))


def warn(prog: str, message: str) -> None:
    """``prog: warning: message`` on stderr, on one line whatever the message holds."""
    with contextlib.suppress(OSError):
        print(f"{prog}: warning: {' '.join(str(message).split())}", file=sys.stderr)


def guarded(body: Callable[[], int], prog: str) -> int:
    """Run a command's ``body`` inside the boundary; returns its exit status."""
    try:
        status = body()
        if sys.stdout is not None:
            sys.stdout.flush()  # a reader gone away shows here, inside the boundary
    except InputError as exc:
        one_line(prog, str(exc))
        return EXIT_INPUT
    except KeyboardInterrupt:
        one_line(prog, "interrupted")
        return interrupted_status()
    except BrokenPipeError:
        _quiet_stdout()
        return EXIT_BROKEN_PIPE
    except Exception as exc:
        if os.environ.get("AUV_MJ_DEBUG"):
            raise
        if isinstance(exc, OSError) and exc.errno in (errno.ENOSPC, errno.EDQUOT):
            what = f"writing failed, the disk is full: {exc}"
        else:
            what = f"{type(exc).__name__}: {exc}"
        one_line(
            prog,
            f"{what} (files being written when it failed are left as *.partial; set "
            "AUV_MJ_DEBUG=1 for the traceback)",
        )
        return EXIT_ERROR
    if stopped() and status == EXIT_OK and not _FINAL[0]:
        one_line(prog, "interrupted")
        return interrupted_status()
    if status == EXIT_INTERRUPTED:
        return interrupted_status()
    return status


def exit_program(status: int) -> None:
    """End the program with ``status``. Normally ``sys.exit``; but if a Rerun file writer
    died (a full disk), Rerun would wait forever at interpreter exit, so the streams are
    flushed and the process ends at once: every output is final by then (the folder's lock
    released, its manifest written)."""
    # the command is over: a signal during the interpreter's teardown (up to a second, with
    # MuJoCo, Rerun and matplotlib loaded) changes nothing, so it must not kill the process
    # with another status than the one the outputs report
    signal.setitimer(signal.ITIMER_REAL, 0)
    for s in (signal.SIGINT, signal.SIGTERM):
        signal.signal(s, signal.SIG_IGN)
    recording = sys.modules.get("auv_mj.viz.recording")
    if recording is not None and recording.writer_stuck():
        for stream in (sys.stdout, sys.stderr):
            with contextlib.suppress(Exception):
                stream.flush()
        os._exit(status)
    sys.exit(status)
