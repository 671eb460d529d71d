"""Independent pieces of work spread over forked worker processes, or over a Dask cluster's workers, the
results in input order."""

from __future__ import annotations

import os
from collections.abc import Callable, Iterable, Iterator, Sequence
from concurrent.futures import ProcessPoolExecutor
from multiprocessing import get_context
from typing import Any, TypeVar

from movingmass_ros.errors import ConfigError

T = TypeVar('T')
R = TypeVar('R')

_ITEMS: Sequence[Any] = ()
"""The items of the running map: the forked workers inherit them."""


def default_jobs() -> int:
    """One worker per core."""
    return os.cpu_count() or 1


def _call(task: tuple[Callable[[Any], Any], int]) -> Any:
    fn, index = task
    return fn(_ITEMS[index])


def parallel_map(fn: Callable[[T], R], items: Iterable[T], jobs: int) -> Iterator[R]:
    """``fn`` of every item on ``jobs`` processes (1, or a single item: in this process), yielded in the
    items' order as each becomes available.

    The workers are forked: they start at once with what this process has imported (a spawned worker
    would import numpy, scipy and matplotlib again, about a second each) and inherit the items, which
    therefore need not pickle and are not copied through a pipe. ``fn`` must be a module-level function
    and its results must pickle. Not reentrant: a worker runs its items here.
    """
    global _ITEMS
    work = list(items)
    if jobs <= 1 or len(work) <= 1:
        yield from map(fn, work)
        return
    _ITEMS = work
    try:
        with ProcessPoolExecutor(max_workers=min(jobs, len(work)), mp_context=get_context('fork')) as pool:
            yield from pool.map(_call, [(fn, i) for i in range(len(work))])
    finally:
        _ITEMS = ()


def cluster_map(fn: Callable[[T], R], items: Iterable[T], scheduler: str) -> Iterator[R]:
    """``fn`` of every item on the workers of the Dask cluster whose scheduler is at ``scheduler``
    (``tcp://host:port``), yielded in the items' order as each becomes available. Each item is a task; a worker
    that is lost has its tasks run again on the others (the scheduler's rule, up to its ``allowed-failures``).
    ``fn`` must be importable on the workers (the package installed there) and the items and results must
    pickle.

    Raises:
        ConfigError: dask.distributed is not installed, or no scheduler answers at ``scheduler`` (named).
    """
    try:
        from distributed import Client
    except ImportError:
        raise ConfigError(f'--scheduler {scheduler}: dask.distributed is not installed '
                          '(pip install "dask[distributed]")') from None
    try:
        client = Client(scheduler, timeout='10s', set_as_default=False)     # a lab's network answers in far less
    except (OSError, TimeoutError) as err:
        raise ConfigError(f'--scheduler {scheduler}: no Dask scheduler answers there ({err})') from None
    with client:
        futures = client.map(fn, list(items), pure=False)
        for future in futures:
            yield future.result()
