"""Work that outgrows one process, on Dask (`dask.distributed`): a local cluster of worker
processes by default, or a user's cluster by its scheduler's address.

`run` maps a function over items with one shared argument, sent to every worker once; the
results come back in the order of the items, whatever order the workers finish in.  What is
shipped must pickle as numbers and code (`eectl.model.numeric.Compiled`): never a sympy object.

A scheduler's address is checked by connecting (`check`), with a short timeout, before the
work starts: a port where nothing listens, a service that is not a Dask scheduler (silent, an
HTTP server) or a scheme eectl cannot use is refused as a bad ``scheduler`` option.  A run that
ends early (the deadline of `eectl.limits`, an error, Ctrl-C) cancels its tasks and kills the
local workers at once.  Dask changes the process it runs in (the environment it passes to
its workers, its loggers, warnings); `run` leaves the process as it found it, and no line of
Dask's reaches stderr.
"""

from __future__ import annotations

import contextlib
import copy
import logging
import multiprocessing
import os
import socket
import struct
import time
import warnings
from concurrent.futures import ThreadPoolExecutor
from urllib.parse import urlsplit

from eectl import limits
from eectl.errors import OptionError

#: Seconds a scheduler given by its address has to accept the connection and greet eectl as a
#: Dask scheduler does, and then to have a worker.
CONNECT_TIMEOUT = 5.0
#: Seconds of CONNECT_TIMEOUT a silent service has, at the end, to answer an HTTP request (to
#: say what it is).
HTTP_TIMEOUT = 1.0
#: Seconds the workers of a run that ends early have to close before they are killed.
CLOSE_TIMEOUT = 1.0
#: Libraries whose loggers and warnings are kept off stderr while Dask runs.
QUIET = ("distributed", "dask", "tornado", "bokeh", "asyncio")


def run(function, shared, items, *, scheduler=None, workers=2, label="tasks", progress=lambda m, done=None: None):
    """``[function(shared, item) for item in items]`` on the workers (``scheduler``: an address,
    ``"inprocess"`` for threads in this process, as the tests use, or None for a local cluster)."""
    items = list(items)
    address = check(scheduler)
    with _as_found():
        # Dask: when a study runs, not when its options are checked
        from distributed import Client, LocalCluster, SpecCluster, as_completed

        before = (set(multiprocessing.active_children()), set(SpecCluster._instances))
        client = None
        try:
            with limits.uninterrupted():  # a cluster or a client stopped half made cannot be closed
                if address is None:
                    progress(f"starting {workers} local Dask workers")
                    cluster = LocalCluster(
                        n_workers=workers,
                        threads_per_worker=1,
                        processes=scheduler is None,
                        dashboard_address="127.0.0.1:0",  # no dashboard, and a free port for the HTTP server
                        scheduler_kwargs={"dashboard": False},
                        silence_logs=logging.CRITICAL,
                    )
                    client = Client(cluster, set_as_default=False)
                else:
                    progress(f"connecting to the Dask scheduler at {address}")
                    client = _client(Client, address)
            if address is not None:
                _wait_for_workers(client, address)
            remote = client.scatter(shared, broadcast=True)
            futures = client.map(function, [remote] * len(items), items, pure=False)
            index = {future.key: i for i, future in enumerate(futures)}
            results = [None] * len(items)
            message = f"{len(items)} {label} on {len(client.scheduler_info()['workers'])} workers"
            progress(message)
            progress(message, 0)
            for done, future in enumerate(as_completed(futures, loop=client.loop), 1):
                results[index[future.key]] = future.result()
                progress(message, done / len(items))
            client.close()
            if address is None:
                cluster.close()
        except BaseException:  # the deadline, an error, Ctrl-C: no work may go on
            with limits.uninterrupted():
                _stop(client, set(SpecCluster._instances) - before[1], before[0])
            raise
        return results


def check(scheduler) -> str | None:
    """The ``tcp://host:port`` address of ``scheduler`` once it has answered as a Dask scheduler;
    None for a local cluster (None or ``"inprocess"``).  Refuses (`OptionError`) an address
    eectl cannot use, saying what answered there, within about `CONNECT_TIMEOUT` seconds."""
    if scheduler is None or scheduler == "inprocess":
        return None
    host, port = _host_port(scheduler)
    address = f"tcp://{host}:{port}" if ":" not in host else f"tcp://[{host}]:{port}"
    _greeted(host, port, address)
    return address


def _host_port(scheduler: str) -> tuple[str, int]:
    scheme, sep, location = scheduler.partition("://")
    if not sep:
        scheme, location = "tcp", scheduler
    if scheme in ("tls", "wss"):
        raise OptionError("scheduler", f"{scheme}:// needs a security configuration (certificates) eectl does not take")
    if scheme != "tcp":
        raise OptionError("scheduler", f"{scheme}:// is not supported: give a tcp:// address (tcp://host:8786)")
    parts = urlsplit("//" + location)
    try:
        port = parts.port
    except ValueError:
        port = None
    if not parts.hostname or port is None or location != parts.netloc or "@" in location:
        raise OptionError("scheduler", f"{scheduler!r} is not a tcp://HOST:PORT address (tcp://host:8786)")
    return parts.hostname, port


def _greeted(host: str, port: int, address: str) -> None:
    """Refuse ``address`` unless a Dask scheduler listens there: one greets a connection with its
    handshake, a length-prefixed frame naming its pickle protocol, before it is sent anything."""
    end = time.monotonic() + CONNECT_TIMEOUT - HTTP_TIMEOUT  # the time to greet; the rest for HTTP
    try:
        connection = socket.create_connection((host, port), timeout=CONNECT_TIMEOUT)
    except socket.gaierror:
        raise OptionError("scheduler", f"{address}: the host {host} is not known") from None
    except ConnectionRefusedError:
        raise OptionError("scheduler", f"nothing listens at {address} (connection refused)") from None
    except TimeoutError:
        raise OptionError("scheduler", f"{address} did not accept a connection within {CONNECT_TIMEOUT:g} s") from None
    except OSError as error:
        raise OptionError("scheduler", f"cannot connect to {address} ({error.strerror or error})") from None
    with connection:
        head = _receive(connection, 8, end)
        if len(head) == 8 and (length := struct.unpack("<Q", head)[0]) <= 1 << 16:
            if b"pickle-protocol" in _receive(connection, length, end):
                return
        elif not head and time.monotonic() < end:
            raise OptionError("scheduler", f"{address} closed the connection without answering as a Dask scheduler")
        elif not head:  # silent: a server that waits for a request?
            with contextlib.suppress(OSError):
                connection.sendall(b"HEAD / HTTP/1.0\r\n\r\n")
            head = _receive(connection, 5, time.monotonic() + HTTP_TIMEOUT)
    if head.startswith(b"HTTP/"):
        raise OptionError(
            "scheduler", f"{address} answered as an HTTP server, not as a Dask scheduler (its dashboard's port?)"
        )
    if not head:
        raise OptionError(
            "scheduler",
            f"{address} accepted the connection but did not answer as a Dask scheduler within {CONNECT_TIMEOUT:g} s",
        )
    raise OptionError("scheduler", f"{address} answered, but not as a Dask scheduler (it sent {head[:16]!r})")


def _receive(connection, size: int, end: float) -> bytes:
    """Up to ``size`` bytes from ``connection``, fewer if it closes or ``end`` passes first."""
    data = b""
    while len(data) < size and (left := end - time.monotonic()) > 0:
        connection.settimeout(left)
        try:
            chunk = connection.recv(size - len(data))
        except (TimeoutError, OSError):
            break
        if not chunk:
            break
        data += chunk
    return data


def _client(Client, address):
    try:
        return Client(address, timeout=CONNECT_TIMEOUT, set_as_default=False)
    except (OSError, TimeoutError) as error:
        raise OptionError("scheduler", f"cannot connect to the Dask scheduler at {address} ({error})") from None


def _wait_for_workers(client, address) -> None:
    try:
        client.wait_for_workers(1, timeout=CONNECT_TIMEOUT)
    except TimeoutError:
        raise OptionError(
            "scheduler", f"the Dask scheduler at {address} has no workers (none joined in {CONNECT_TIMEOUT:g} s)"
        ) from None


def _stop(client, clusters, children) -> None:
    """End a run that stops early at once: kill the worker processes it started (those not among
    the ``children`` from before; their nannies told first not to start others in their place),
    then close its client (the scheduler then cancels its tasks) and the local ``clusters`` it
    started, even half started, within `CLOSE_TIMEOUT` each."""
    # Dask: when a study runs, not when its options are checked
    from distributed import Nanny

    for cluster in clusters:
        for worker in list(getattr(cluster, "workers", {}).values()):
            if isinstance(worker, Nanny):
                worker.close_gracefully()
            else:  # a thread of this process, which cannot be stopped: not waited for
                with contextlib.suppress(Exception):
                    cluster.sync(worker.close, executor_wait=False, callback_timeout=CLOSE_TIMEOUT)
    for process in set(multiprocessing.active_children()) - children:
        process.kill()
        process.join(CLOSE_TIMEOUT)
    for close in [client.close] * (client is not None) + [cluster.close for cluster in clusters]:
        with contextlib.suppress(Exception):
            close(timeout=CLOSE_TIMEOUT)


@contextlib.contextmanager
def _as_found():
    """Dask's loggers and warnings off stderr in the body; after it, the process as before: its
    environment (Dask sets OMP_NUM_THREADS, PYTHONHASHSEED ... for its workers), dask's
    configuration, the loggers' levels and handlers, the warnings filters, no thread of Dask's.
    What importing Dask sets up (its configuration, its loggers) is the state returned to."""
    environ = dict(os.environ)
    # Dask: when a study runs, not when its options are checked
    import dask
    import distributed  # noqa: F401

    config = copy.deepcopy(dask.config.config)
    tops = [logging.getLogger(name) for name in QUIET]
    loggers = {logger for logger in logging.root.manager.loggerDict.values() if isinstance(logger, logging.Logger)}
    saved = {
        lg: (lg.level, lg.propagate, lg.disabled, list(lg.handlers)) for lg in loggers if lg.name.split(".")[0] in QUIET
    }
    try:
        with warnings.catch_warnings():
            warnings.filterwarnings("ignore", module="|".join(rf"{name}(\.|$)" for name in QUIET))
            for logger in saved:
                logger.disabled = True
            for top in tops:  # the records of loggers created in the body stop here, unprinted
                top.handlers, top.propagate = [logging.NullHandler()], False
            yield
    finally:
        for name in set(os.environ) - set(environ):
            del os.environ[name]
        os.environ.update({name: value for name, value in environ.items() if os.environ.get(name) != value})
        dask.config.config.clear()
        dask.config.config.update(config)
        for logger, (level, propagate, disabled, handlers) in saved.items():
            logger.setLevel(level)
            logger.propagate, logger.disabled, logger.handlers = propagate, disabled, handlers
        _restart_offload_thread()


def _restart_offload_thread() -> None:
    """Dask runs some of its work on a thread of its own, started on first use and never
    stopped; a thread left running would keep `eectl.analysis.forked` from forking.  Stopped, with a
    fresh executor in its place (its thread starts when Dask next needs it)."""
    # Dask: when a study runs, not when its options are checked
    from distributed import utils

    executor = getattr(utils, "_offload_executor", None)
    if isinstance(executor, ThreadPoolExecutor):
        executor.shutdown(wait=True)
        utils._offload_executor = ThreadPoolExecutor(max_workers=1, thread_name_prefix="Dask-Offload")
