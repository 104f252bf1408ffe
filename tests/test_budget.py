"""The deadline of `--time-limit` (`eectl.limits.deadline`): never inside an import, nor inside a
block of clean-up, and reported as the deadline whatever the code it interrupted makes of it."""

import logging
import sys
import threading
import time

import pytest

from eectl import limits
from eectl.errors import DeadlineExceeded


def busy(seconds):
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        pass


def test_the_deadline_waits_for_an_import_to_end(tmp_path, monkeypatch):
    """A module that takes 0.4 s to import, under a deadline of 0.1 s: the deadline comes once it is
    imported, whole (interrupted, it would be missing or half made, as matplotlib was once)."""
    (tmp_path / "slow_module.py").write_text(
        "import time\nend = time.monotonic() + 0.4\nwhile time.monotonic() < end:\n    pass\nCOMPLETE = True\n"
    )
    monkeypatch.syspath_prepend(str(tmp_path))
    monkeypatch.delitem(sys.modules, "slow_module", raising=False)
    start = time.monotonic()
    with pytest.raises(DeadlineExceeded, match=r"the time limit of 0\.1 s was reached \(at: importing\)"):
        with limits.deadline(0.1, lambda: "importing"):
            import slow_module  # noqa: F401

            busy(5)
    assert sys.modules["slow_module"].COMPLETE
    assert 0.4 <= time.monotonic() - start < 0.4 + 0.5  # soon after the import: RETRY_S, on a busy machine


def test_the_deadline_waits_for_logging_to_end():
    """A handler that takes 0.4 s, under a deadline of 0.1 s: the deadline comes once logging has
    returned, its module lock released (interrupted between an acquire and its try, the lock stayed
    taken and every other thread that logged waited forever: Dask's IO loops, starting a cluster)."""

    class Slow(logging.Handler):
        def emit(self, record):
            busy(0.4)

    logger = logging.getLogger("eectl-test-slow-handler")
    logger.addHandler(Slow())
    logger.propagate = False
    start, logged = time.monotonic(), []
    with pytest.raises(DeadlineExceeded):
        with limits.deadline(0.1):
            logger.warning("slow")
            logged.append(time.monotonic() - start)
            busy(5)
    assert logged and logged[0] >= 0.4

    def take():
        if logging._lock.acquire(timeout=1):
            logging._lock.release()
            logged.append("taken")

    other = threading.Thread(target=take)  # the module lock is free for another thread
    other.start()
    other.join()
    assert logged[-1] == "taken"


def test_an_uninterrupted_block_ends_before_the_deadline_comes():
    done = []
    start = time.monotonic()
    with pytest.raises(DeadlineExceeded):
        with limits.deadline(0.1):
            with limits.uninterrupted():
                busy(0.4)
                done.append(time.monotonic() - start)
            busy(5)
    assert done and done[0] >= 0.4
    assert time.monotonic() - start < 0.4 + 0.5


def test_an_error_made_of_the_interruption_is_still_the_deadline():
    """A library that turns the exception into its own (as Dask's cluster start does, an
    AttributeError once) does not hide the deadline: its message, naming the step, comes out."""
    with pytest.raises(DeadlineExceeded, match=r"\(at: the step\)") as raised:
        with limits.deadline(0.1, lambda: "the step"):
            try:
                busy(5)
            except DeadlineExceeded:
                raise AttributeError("'NoneType' object has no attribute 'close'") from None
    assert isinstance(raised.value.__cause__, AttributeError)


def test_an_error_before_the_deadline_is_itself():
    with pytest.raises(KeyError):
        with limits.deadline(5):
            raise KeyError("x")
