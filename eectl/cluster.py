"""Work that outgrows one process, on Dask (`dask.distributed`): a local cluster of worker
processes by default, or a user's cluster by its scheduler's address.

`run` maps a function over items with one shared argument, sent to every worker once; the
results come back in the order of the items, whatever order the workers finish in.  What is
shipped must pickle as numbers and code (`eectl.numeric.Compiled`): never a sympy object.
"""

from __future__ import annotations

from eectl.errors import OptionError

#: Seconds a scheduler given by its address has to answer.
CONNECT_TIMEOUT = "5s"


def run(function, shared, items, *, scheduler=None, workers=2, label="tasks", progress=lambda m, done=None: None):
    """``[function(shared, item) for item in items]`` on the workers (``scheduler``: an address,
    ``"inprocess"`` for threads in this process, as the tests use, or None for a local cluster)."""
    from distributed import Client, LocalCluster, as_completed

    items = list(items)
    cluster = None
    try:
        if scheduler is None or scheduler == "inprocess":
            cluster = LocalCluster(
                n_workers=workers,
                threads_per_worker=1,
                processes=scheduler is None,
                dashboard_address=None,
                silence_logs=50,
            )
            client = Client(cluster)
        else:
            try:
                client = Client(scheduler, timeout=CONNECT_TIMEOUT)
            except (OSError, TimeoutError, ValueError) as error:
                raise OptionError("scheduler", f"cannot reach the Dask scheduler at {scheduler} ({error})") from None
        with client:
            remote = client.scatter(shared, broadcast=True)
            futures = client.map(function, [remote] * len(items), items, pure=False)
            index = {future.key: i for i, future in enumerate(futures)}
            results = [None] * len(items)
            message = f"{len(items)} {label} on {len(client.scheduler_info()['workers'])} workers"
            progress(message, 0)
            for done, future in enumerate(as_completed(futures), 1):
                results[index[future.key]] = future.result()
                progress(message, done / len(items))
            return results
    finally:
        if cluster is not None:
            cluster.close()
