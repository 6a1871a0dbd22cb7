"""Where a sweep's batches run: in this process, on a local process pool, or on a Dask cluster.

Each engine calls ``function(batch)`` for every batch and hands back every item the calls
returned, in completion order (callers order them and drop an item collected twice).
Ctrl-C stops cleanly: batches not yet started are cancelled, running ones return what they
finished (the pool's workers stop between two cells), and ``interrupted`` is set. A batch
whose call raises (a worker that died, say) gives ``on_error(batch, error)``'s items
instead, so no batch is lost silently.
"""

from __future__ import annotations

import multiprocessing
import os
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from contextlib import contextmanager
from dataclasses import dataclass
from typing import Any, Protocol

from adaptive_force_control.sweeps.cells import init_pool_worker

Batch = Sequence[Any]
DISTRIBUTED_PACKAGE = "distributed"


@dataclass
class Collected:
    """What the batches returned, and whether Ctrl-C stopped them first."""

    items: list[Any]
    interrupted: bool = False


class Engine(Protocol):
    description: str
    workers: int

    def map_batches(
        self,
        function: Callable[[Batch], list[Any]],
        batches: list[Batch],
        on_done: Callable[[int], None],
        on_error: Callable[[Batch, BaseException], list[Any]],
    ) -> Collected: ...


class SerialEngine:
    """Every batch in this process, one after the other (``--workers 1``)."""

    description = "this process"
    workers = 1

    def map_batches(self, function, batches, on_done, on_error) -> Collected:
        collected = Collected([])
        try:
            for batch in batches:
                collected.items.extend(function(batch))
                on_done(len(batch))
        except KeyboardInterrupt:
            collected.interrupted = True
        return collected


class ProcessPoolEngine:
    """concurrent.futures.ProcessPoolExecutor with ``workers`` processes."""

    def __init__(self, executor: ProcessPoolExecutor, stop_event: Any, workers: int) -> None:
        self._executor, self._stop_event, self.workers = executor, stop_event, workers
        self.description = f"process pool, {workers} workers"

    def map_batches(self, function, batches, on_done, on_error) -> Collected:
        collected = Collected([])
        pending: dict[Future, Batch] = {self._executor.submit(function, batch): batch for batch in batches}

        def take(done: set[Future]) -> None:
            for future in done:
                if future.cancelled():
                    del pending[future]
                    continue
                error = future.exception()
                items = on_error(pending[future], error) if error is not None else future.result()
                collected.items.extend(items)
                del pending[future]  # only now: a Ctrl-C before this collects the batch again, never loses it
                on_done(len(items))

        try:
            while pending:
                done, _ = wait(pending, return_when=FIRST_COMPLETED)
                take(done)
        except KeyboardInterrupt:
            collected.interrupted = True
            self._stop_event.set()
            for future in pending:
                future.cancel()
            take(wait(pending).done)
        return collected


class DaskEngine:
    """A Dask distributed cluster (``distributed.Client(address)``); its workers need this package importable."""

    def __init__(self, client: Any, address: str) -> None:
        self._client = client
        self.workers = sum(client.nthreads().values()) or 1
        self.description = f"Dask cluster at {address}, {self.workers} worker threads"

    def map_batches(self, function, batches, on_done, on_error) -> Collected:
        from distributed import as_completed

        collected = Collected([])
        futures = self._client.map(function, batches, pure=False)
        batch_of = {future.key: batch for future, batch in zip(futures, batches, strict=True)}
        remaining = set(futures)
        try:
            for future in as_completed(futures):
                remaining.discard(future)
                batch = batch_of[future.key]
                try:
                    items = future.result()
                except Exception as error:
                    items = on_error(batch, error)
                collected.items.extend(items)
                on_done(len(items))
        except KeyboardInterrupt:
            collected.interrupted = True
            self._client.cancel(list(remaining))
        return collected


class ClusterUnavailableError(RuntimeError):
    """--cluster cannot be used here: Dask's distributed package is not installed."""


def connect_dask(address: str) -> Any:
    """distributed.Client(address), or ClusterUnavailableError naming the package to install."""
    try:
        import distributed
    except ImportError:
        raise ClusterUnavailableError(
            f"--cluster needs Dask's distributed scheduler: pip install {DISTRIBUTED_PACKAGE} "
            "(into the venv; requirements.txt pins it)"
        ) from None
    return distributed.Client(address)


@contextmanager
def open_engine(workers: int | None = None, cluster: str | None = None) -> Iterator[Engine]:
    """The engine for a sweep: Dask at ``cluster``, else a pool of ``workers`` (default: every core)."""
    if cluster is not None:
        client = connect_dask(cluster)
        try:
            yield DaskEngine(client, cluster)
        finally:
            client.close()
        return
    workers = workers or os.cpu_count() or 1
    if workers == 1:
        yield SerialEngine()
        return
    stop_event = multiprocessing.get_context().Event()
    with ProcessPoolExecutor(max_workers=workers, initializer=init_pool_worker, initargs=(stop_event,)) as executor:
        yield ProcessPoolEngine(executor, stop_event, workers)
