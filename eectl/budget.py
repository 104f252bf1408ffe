"""Resource budgets: the limits eectl accepts up front, and a deadline for long computations.

The limits are checked before any computation (exit status 2 past them, with
the reason); the deadline ends a computation that runs too long (exit status 1,
naming the step it was on).  The README's "Limits" section lists the same numbers.
"""

from __future__ import annotations

import contextlib
import math
import signal
import threading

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


@contextlib.contextmanager
def deadline(seconds: float | None, step=lambda: "computing"):
    """Raise :class:`DeadlineExceeded` in the body once ``seconds`` have passed.

    ``step()`` names what was being done, for the message.  The timer fires
    again every second after the first expiry, so that a handler somewhere
    below that swallows the exception does not let the computation run on.
    Outside the main thread, or with ``seconds`` None or 0, there is no deadline.
    """
    if not seconds or threading.current_thread() is not threading.main_thread():
        yield
        return

    def expire(signum, frame):
        raise DeadlineExceeded(f"the time limit of {seconds:g} s was reached (at: {step()}); raise {{time_limit}}")

    previous = signal.signal(signal.SIGALRM, expire)
    signal.setitimer(signal.ITIMER_REAL, seconds, 1.0)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, previous)
