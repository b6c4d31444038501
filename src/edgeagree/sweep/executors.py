"""What runs the chunks of a sweep: this process, or Dask (a local cluster or a remote one).

One interface ([Executor][edgeagree.sweep.Executor]: ``run(tasks, runner)`` yields each
chunk's output as it finishes), two engines (``Synchronous``: one after another in this
process, for debugging and baselines; ``DaskExecutor``: futures on a Dask client), one
dispatcher ([open_executor][edgeagree.sweep.open_executor]).
"""

from __future__ import annotations

import contextlib
import importlib.util
import logging
import os
from collections.abc import Iterator, Sequence
from typing import Any

from .._validate import positive_int
from ..errors import ConfigError
from .chunk import ChunkOutput, Runner, compute_chunk
from .plan import ChunkTask

__all__ = [
    "DaskExecutor",
    "Executor",
    "Synchronous",
    "default_workers",
    "numba_threads",
    "open_executor",
]


class Executor:
    """Runs chunk tasks and yields their outputs as they finish."""

    dashboard: str | None = None
    description: str = ""

    def run(self, tasks: Sequence[ChunkTask], runner: Runner | None) -> Iterator[ChunkOutput]:
        """Yield the output of each task, in the order they finish."""
        raise NotImplementedError


class Synchronous(Executor):
    """No Dask: the chunks run one after another in this process."""

    description = "synchronous (no Dask, this process)"

    def run(self, tasks: Sequence[ChunkTask], runner: Runner | None) -> Iterator[ChunkOutput]:
        """Yield the output of each task, in order."""
        for task in tasks:
            yield compute_chunk(task, runner)


class DaskExecutor(Executor):
    """The chunks as futures of a Dask ``distributed.Client``."""

    def __init__(self, client: Any, description: str):
        self.client = client
        self.description = description
        self.dashboard = _dashboard_link(client)

    def run(self, tasks: Sequence[ChunkTask], runner: Runner | None) -> Iterator[ChunkOutput]:
        """Submit every task; yield each output as its future completes."""
        from distributed import as_completed

        futures = [
            self.client.submit(compute_chunk, t, runner, key=f"edgeagree-chunk-{t.key}", pure=False)
            for t in tasks
        ]
        with self.client.as_current():  # as_completed looks up the current client
            pending = as_completed(futures)
        for future in pending:
            output = future.result()
            future.release()
            yield output


def _dashboard_link(client: Any) -> str | None:
    if importlib.util.find_spec("bokeh") is None:  # the dashboard needs bokeh
        return None
    with contextlib.suppress(Exception):
        return str(client.dashboard_link)
    return None


def _check_address(address: str) -> str:
    scheme, sep, rest = address.partition("://")
    if not sep or scheme not in ("tcp", "tls", "inproc", "ucx", "ws", "wss") or not rest:
        raise ConfigError(
            f"expected a Dask scheduler address such as 'tcp://127.0.0.1:8786', got {address!r}",
            field="scheduler",
        )
    if scheme == "inproc":
        _check_inproc(address)
    elif scheme != "ucx":
        host, colon, port = rest.rstrip("/").rpartition(":")
        if not colon or not host or not port.isdigit():
            raise ConfigError(
                f"expected HOST:PORT after {scheme}://, such as 'tcp://127.0.0.1:8786', got "
                f"{address!r} (no port)",
                field="scheduler",
            )
    return address


def _check_inproc(address: str) -> None:
    """An ``inproc://`` scheduler lives in this process: refuse at once one that is not here
    (Dask would wait for it until its timeout)."""
    from distributed.comm.inproc import global_manager

    try:
        listener = global_manager.get_listener_for(address.partition("://")[2])
    except ValueError:
        listener = None
    if listener is None:
        raise ConfigError(
            f"no Dask scheduler at {address!r} in this process; an inproc:// address names a "
            "scheduler started in the same Python process. Give tcp://HOST:PORT, or leave out "
            "the scheduler for a local cluster",
            field="scheduler",
        )


def default_workers() -> int:
    """Workers of the default local cluster: the CPU cores this process may use."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # pragma: no cover - not on Linux
        return max(1, os.cpu_count() or 1)


def numba_threads(workers: int) -> int:
    """Threads of the numba kernel in each of ``workers`` local workers: the cores shared."""
    return max(1, default_workers() // max(1, int(workers)))


@contextlib.contextmanager
def open_executor(
    scheduler: str | None = None,
    workers: int | None = None,
    *,
    processes: bool = True,
    connect_timeout: float = 10.0,
) -> Iterator[Executor]:
    """Connect to (or start) what runs the chunks; raise before anything runs if it cannot.

    Parameters
    ----------
    scheduler : str, optional
        ``"tcp://host:port"`` of a running Dask scheduler; ``"synchronous"`` for no Dask;
        ``None`` for a new in-process ``LocalCluster``.
    workers : int, optional
        Workers of the local cluster (default:
        [default_workers][edgeagree.sweep.default_workers]), one thread each.
    processes : bool
        Local workers as processes (default) or threads of this process.
    connect_timeout : float
        Seconds to wait for the scheduler and for its first worker.

    Raises
    ------
    ConfigError
        Unreachable scheduler, a scheduler without workers, a bad address or worker count.
    """
    if scheduler == "synchronous":
        yield Synchronous()
        return
    if workers is not None:
        workers = positive_int("workers", workers)
    if scheduler is not None:
        with _remote_client(_check_address(scheduler), connect_timeout) as client:
            n = len(client.scheduler_info().get("workers", {}))
            yield DaskExecutor(client, f"Dask scheduler {scheduler} ({n} workers)")
        return
    with _local_client(workers or default_workers(), processes) as (client, n):
        kind = "processes" if processes else "threads"
        yield DaskExecutor(client, f"local Dask cluster ({n} worker {kind}, 1 thread each)")


@contextlib.contextmanager
def _remote_client(address: str, timeout: float) -> Iterator[Any]:
    from distributed import Client

    try:
        client = Client(address, timeout=f"{timeout}s", set_as_default=False)
    except (OSError, TimeoutError) as exc:
        raise ConfigError(
            f"cannot reach the Dask scheduler at {address!r} ({_one_line(exc)}); start one with "
            "'dask scheduler' and 'dask worker ADDRESS', or leave out --scheduler for a local "
            "cluster",
            field="scheduler",
        ) from None
    try:
        try:
            client.wait_for_workers(1, timeout=timeout)
        except (TimeoutError, OSError):
            raise ConfigError(
                f"the Dask scheduler at {address!r} has no workers after {timeout:g} s; start "
                "some with 'dask worker " + address + "'",
                field="scheduler",
            ) from None
        yield client
    finally:
        client.close()


def dask_setup(worker: Any) -> None:
    """Run by Dask in each worker process of the local cluster (its ``preload``): ignore
    SIGINT.

    A Ctrl-C in a terminal (or ``timeout -s INT``) goes to the whole process group, worker
    processes included; each would print the tracebacks of its interrupted event loop
    (``KeyboardInterrupt``, ``CancelledError``). Only the driver handles it: it stops the
    sweep and closes the cluster, which ends the workers.
    """
    import signal

    signal.signal(signal.SIGINT, signal.SIG_IGN)


#: The module whose ``dask_setup`` the local worker processes run (see `dask_setup`).
_WORKER_PRELOAD = __name__


@contextlib.contextmanager
def _local_client(workers: int, processes: bool) -> Iterator[tuple[Any, int]]:
    import dask
    from distributed import Client, LocalCluster

    dashboard = ":0"  # a free port: never the 'port 8787 in use' warning of a second cluster
    # the kernel is parallel over runs (numba prange): share the cores between the workers
    # instead of running workers x cores threads; the workers ignore Ctrl-C (dask_setup)
    extra: dict[str, Any] = {}
    if processes:
        preload = [*(dask.config.get("distributed.worker.preload") or []), _WORKER_PRELOAD]
        extra = {"env": {"NUMBA_NUM_THREADS": str(numba_threads(workers))}, "preload": preload}
    # CRITICAL: a chunk's error is raised again in the driver and printed there in one line;
    # the worker's own ERROR log ("Compute Failed") would add its traceback to stderr
    cluster = LocalCluster(
        n_workers=int(workers), threads_per_worker=1, processes=processes,
        dashboard_address=dashboard, silence_logs=logging.CRITICAL, **extra,
    )  # fmt: skip
    client = Client(cluster, set_as_default=False)
    try:
        yield client, int(workers)
    finally:
        client.close()
        cluster.close()


def _one_line(exc: BaseException) -> str:
    return " ".join(str(exc).split()) or type(exc).__name__
