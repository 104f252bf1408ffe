"""Resource budgets: the limits eectl accepts up front, and a deadline for long computations.

The limits are checked before any computation (exit status 2 past them, with
the reason); the deadline ends a computation that runs too long (exit status 1,
naming the step it was on).  The README's "Limits" section lists the same numbers.
"""

from __future__ import annotations

import contextlib
import importlib._bootstrap
import importlib._bootstrap_external
import logging
import math
import signal
import threading
import types

from eectl.errors import DeadlineExceeded

#: Largest robot file read, in bytes.
MAX_FILE_BYTES = 1_000_000
#: Most joints (or explicit coordinates) of a robot.
MAX_JOINTS = 8
#: Largest size of a number given as an option (positions, velocities, bounds, times), and the
#: problem a larger or non-finite one is refused with, on the command line and in Python.
MAX_OPTION_VALUE = 1e6
OPTION_VALUE_PROBLEM = "values must be finite numbers of at most 1e6 in size"


def option_values_ok(numbers) -> bool:
    return all(math.isfinite(x) and abs(x) <= MAX_OPTION_VALUE for x in numbers)


#: Most rows of trajectory.csv (samples of the whole motion at --dt).
MAX_SAMPLES = 200_000
#: Default time limit of one command (one robot), in seconds.
DEFAULT_TIME_LIMIT = 600.0


#: Seconds after which a deadline that came at a moment it may not interrupt tries again.
RETRY_S = 0.05

#: The code the deadline never interrupts, a frame of which on the stack defers it: Python's import
#: machinery (a module left half imported), and logging's (its module lock taken and never released,
#: between an acquire and its try: every other thread that logs then waits forever, as Dask's IO loops
#: starting a cluster did, on a busy machine, 2026-12-25).
_NOT_INTERRUPTED = {
    function.__code__.co_filename
    for module in (importlib._bootstrap, importlib._bootstrap_external)
    for function in vars(module).values()
    if isinstance(function, types.FunctionType)
} | {logging.__file__}
_uninterrupted = 0  # how many `uninterrupted` blocks the main thread is in


@contextlib.contextmanager
def deadline(seconds: float | None, step=lambda: "computing"):
    """Raise :class:`DeadlineExceeded` in the body once ``seconds`` have passed.

    ``step()`` names what was being done, for the message.  The timer fires
    again every second after the first expiry, so that a handler somewhere
    below that swallows the exception does not let the computation run on.
    It never interrupts an import (a module left half imported breaks every
    later import of it), logging (a lock left taken), nor an `uninterrupted` block: it waits for their end,
    trying again every `RETRY_S` seconds.  Once it has fired, another error
    out of the body (a library's, for the exception that interrupted it) is
    reported as the deadline.
    Outside the main thread, or with ``seconds`` None or 0, there is no deadline.
    """
    if not seconds or threading.current_thread() is not threading.main_thread():
        yield
        return

    message = []  # the message, from the first expiry: the step the time ran out in

    def expire(signum, frame):
        if _uninterrupted or _not_interruptible(frame):
            signal.setitimer(signal.ITIMER_REAL, RETRY_S, 1.0)
            return
        message[:] = message or [f"the time limit of {seconds:g} s was reached (at: {step()}); raise {{time_limit}}"]
        raise DeadlineExceeded(message[0])

    previous = signal.signal(signal.SIGALRM, expire)
    signal.setitimer(signal.ITIMER_REAL, seconds, 1.0)
    try:
        yield
    except DeadlineExceeded:
        raise
    except Exception as error:  # a library's own error for the interruption (Dask's): still the deadline
        if message:
            raise DeadlineExceeded(message[0]) from error
        raise
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, previous)


@contextlib.contextmanager
def uninterrupted():
    """A block the deadline does not interrupt (the clean-up of work it stopped, a step that cannot
    be undone half done): it comes after the block.  In the main thread only, as the deadline."""
    global _uninterrupted
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    _uninterrupted += 1
    try:
        yield
    finally:
        _uninterrupted -= 1


def _not_interruptible(frame) -> bool:
    while frame is not None:
        if frame.f_code.co_filename in _NOT_INTERRUPTED:
            return True
        frame = frame.f_back
    return False
