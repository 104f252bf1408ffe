"""Work on Dask (`eectl.studies.cluster`): schedulers that are not Dask's refused, saying what answered;
the deadline stops the workers; a run leaves the process as it found it and Dask silent.

Every server here is started by the test on 127.0.0.1."""

import contextlib
import copy
import http.server
import logging
import multiprocessing
import os
import signal
import socket
import threading
import time
import warnings
from pathlib import Path

import pytest
from click.testing import CliRunner

from eectl import limits
from eectl.cli import main
from eectl.errors import DeadlineExceeded, OptionError
from eectl.reporting.terminal import Progress
from eectl.studies import cluster

ROBOTS = Path(__file__).resolve().parent.parent / "robots"
#: The timeouts of `eectl.studies.cluster`, shortened so that a silent server costs 1.5 s, not 5.
CONNECT, HTTP = 1.5, 0.5


@pytest.fixture
def short_timeouts(monkeypatch):
    monkeypatch.setattr(cluster, "CONNECT_TIMEOUT", CONNECT)
    monkeypatch.setattr(cluster, "HTTP_TIMEOUT", HTTP, raising=False)


def refusal(address) -> OptionError:
    """The refusal of running at ``address``, within the deadline it would otherwise hang till."""
    with limits.deadline(CONNECT + 10), pytest.raises(OptionError) as raised:
        cluster.run(pow, 2, [1], scheduler=address)
    assert raised.value.option == "scheduler"
    return raised.value


@contextlib.contextmanager
def server(answer):
    """A TCP server on 127.0.0.1 that accepts every connection and calls ``answer(connection)``."""
    listening = socket.create_server(("127.0.0.1", 0))
    accepted = []

    def serve():
        with contextlib.suppress(OSError):
            while True:
                connection, _ = listening.accept()
                accepted.append(connection)
                answer(connection)

    threading.Thread(target=serve, daemon=True).start()
    try:
        yield f"tcp://127.0.0.1:{listening.getsockname()[1]}"
    finally:
        listening.close()
        for connection in accepted:
            connection.close()


@contextlib.contextmanager
def http_server():
    httpd = http.server.ThreadingHTTPServer(("127.0.0.1", 0), http.server.SimpleHTTPRequestHandler)
    httpd.RequestHandlerClass.log_message = lambda *args: None
    threading.Thread(target=httpd.serve_forever, daemon=True).start()
    try:
        yield f"tcp://127.0.0.1:{httpd.server_address[1]}"
    finally:
        httpd.shutdown()
        httpd.server_close()


def closed_port() -> str:
    with socket.create_server(("127.0.0.1", 0)) as s:
        return f"tcp://127.0.0.1:{s.getsockname()[1]}"


SERVERS = {
    "silent": lambda: server(lambda connection: None),
    "http": http_server,
    "ssh": lambda: server(lambda connection: connection.sendall(b"SSH-2.0-OpenSSH_9.6\r\n")),
    "hangs up": lambda: server(lambda connection: connection.close()),
    "closed port": lambda: contextlib.nullcontext(closed_port()),
}


@pytest.mark.parametrize(
    "kind, said",
    [
        ("silent", f"accepted the connection but did not answer as a Dask scheduler within {CONNECT:g} s"),
        ("http", "answered as an HTTP server, not as a Dask scheduler"),
        ("ssh", "answered, but not as a Dask scheduler (it sent b'SSH-2.0-')"),
        ("hangs up", "closed the connection without answering as a Dask scheduler"),
        ("closed port", "nothing listens at tcp://127.0.0.1:"),
    ],
)
def test_a_service_that_is_not_a_dask_scheduler_is_refused_saying_what_answered(short_timeouts, kind, said):
    with SERVERS[kind]() as address:
        start = time.monotonic()
        assert said in refusal(address).problem
        assert time.monotonic() - start < CONNECT + 1


@pytest.mark.parametrize(
    "address, said",
    [
        ("tls://127.0.0.1:8786", "tls:// needs a security configuration (certificates) eectl does not take"),
        ("wss://127.0.0.1:8786", "wss:// needs a security configuration"),
        ("ucx://127.0.0.1:8786", "ucx:// is not supported: give a tcp:// address"),
        ("inproc://10.0.0.1/1/2", "inproc:// is not supported"),
        ("tcp://127.0.0.1", "'tcp://127.0.0.1' is not a tcp://HOST:PORT address"),
        ("tcp://127.0.0.1:99999", "is not a tcp://HOST:PORT address"),
        ("tcp://127.0.0.1:8786/path", "is not a tcp://HOST:PORT address"),
    ],
)
def test_an_address_eectl_cannot_use_is_refused_without_connecting(address, said):
    assert said in refusal(address).problem


def test_a_dask_scheduler_is_recognised_and_runs_the_work():
    """A real scheduler (in this process, its workers threads) by its address: the same results."""
    from distributed import LocalCluster

    with LocalCluster(
        n_workers=1, processes=False, protocol="tcp://", host="127.0.0.1", dashboard_address="127.0.0.1:0"
    ) as local:
        address = local.scheduler_address
        assert cluster.check(address) == address
        assert cluster.run(pow, 2, [1, 2, 3, 10], scheduler=address) == [2, 4, 8, 1024]


@pytest.mark.parametrize("command", ["robustness", "sweep"])
def test_the_cli_refuses_a_silent_scheduler_before_computing(short_timeouts, tmp_path, command):
    """Before: a silent scheduler hung until the time limit (here 30 s, exit 1), after planning."""
    args = {"robustness": ["--perturb", "0.1", "--trials", "2"], "sweep": ["--param", "I2=0.25:1:2"]}[command]
    robot = ROBOTS / ("ppr.toml" if command == "robustness" else "prr.toml")
    with SERVERS["silent"]() as address:
        result = CliRunner().invoke(
            main,
            [command, str(robot), *args, "--scheduler", address, "--time-limit", "30", "--out", str(tmp_path / "o")],
        )
    assert result.exit_code == 2, result.output
    assert result.output.strip().splitlines() == [
        f"eectl: error: --scheduler: {address} accepted the connection but did not answer as a Dask scheduler "
        f"within {CONNECT:g} s"
    ]
    assert not (tmp_path / "o").exists() and not (tmp_path / "cache").exists()  # nothing computed, nothing cached


RELEASE = threading.Event()


def slow(seconds, i):
    """A task of ``seconds`` (in a thread of this process, until RELEASE is set)."""
    RELEASE.wait(seconds)
    return i


def soon_into(step, progress=lambda message, done=None: None):
    """A progress that brings the deadline in force (its timer) to 0.3 s after ``step`` begins."""

    def report(message, done=None):
        progress(message, done)
        if message == step and done is None:
            signal.setitimer(signal.ITIMER_REAL, 0.3, 1.0)

    return report


def test_the_deadline_names_the_step_on_the_workers():
    """Before: the message named the step before the work went to the workers."""
    progress = Progress()
    progress("the step before")
    RELEASE.clear()
    try:
        with pytest.raises(DeadlineExceeded, match=r"\(at: 4 tasks on 2 workers\)"):
            with limits.deadline(600, lambda: progress.step):
                work = soon_into("4 tasks on 2 workers", progress)
                cluster.run(slow, 60, range(4), scheduler="inprocess", workers=2, progress=work)
    finally:
        RELEASE.set()  # threads cannot be stopped: their tasks end here


def state():
    """What Dask could leave changed in this process."""
    import dask

    loggers = [lg for lg in logging.root.manager.loggerDict.values() if isinstance(lg, logging.Logger)]
    return {
        "environ": dict(os.environ),
        "config": copy.deepcopy(dask.config.config),
        "loggers": {lg.name: (lg.level, lg.propagate, lg.disabled, list(lg.handlers)) for lg in loggers},
        "warnings": list(warnings.filters),
        "signals": {
            number: signal.getsignal(number) for number in signal.valid_signals() - {signal.SIGKILL, signal.SIGSTOP}
        },
        "children": multiprocessing.active_children(),
    }


def test_local_workers_leave_the_process_as_they_found_it_and_stderr_silent(capfd):
    """Worker processes: the results, nothing of Dask's on stderr, though its default dashboard port
    8787 is taken (before: a 4-line warning), and the process as before (before: OMP_NUM_THREADS,
    PYTHONHASHSEED ... set, handlers left on Dask's loggers)."""
    import distributed  # noqa: F401  (what its import sets up is the state to come back to)

    with contextlib.ExitStack() as stack:
        with contextlib.suppress(OSError):  # taken already, by another Dask: as good
            stack.enter_context(socket.create_server(("0.0.0.0", 8787)))
        before, threads = state(), set(threading.enumerate())
        assert cluster.run(pow, 3, [0, 1, 2, 5], workers=2) == [1, 3, 9, 243]
        after = state()
    assert after == before and set(threading.enumerate()) <= threads
    assert capfd.readouterr().err == ""


def test_the_deadline_kills_the_local_workers_at_once():
    """Before: the workers ran on while the cluster closed (a sweep with a 20 s limit stopped at 41 s).
    The deadline comes 0.3 s into the work (60 s tasks); all is over a second or two later."""
    before, threads = state(), set(threading.enumerate())
    started = []
    with pytest.raises(DeadlineExceeded, match=r"\(at: 4 tasks on 2 workers\)"):
        progress = Progress()
        with limits.deadline(600, lambda: progress.step):
            work = soon_into(
                "4 tasks on 2 workers", lambda m, done=None: started.append(time.monotonic()) or progress(m, done)
            )
            cluster.run(slow, 60, range(4), workers=2, progress=work)
    stopped = time.monotonic() - started[-1] - 0.3
    assert state() == before and not multiprocessing.active_children()
    assert set(threading.enumerate()) <= threads
    assert stopped < 2, stopped  # measured: 0.3 s on 2 busy cores
