"""The ``executor=`` convention: map chunks of a batch over any concurrent.futures.Executor.

Used by every heavy function (sensitivity surfaces, crane batches, schedule tables, fleets,
Monte Carlo studies); ``inputshaping.study.executor`` re-exports it.

Every heavy function of the package takes ``executor=`` and ``chunk=`` and hands its work to
:func:`map_chunks`: the batch of ``n`` items is cut into consecutive index ranges of ``chunk``
items, ``fn(start, stop, *args)`` is called once per range, and the results come back in index
order. The caller's ``fn`` must compute item ``i`` from ``i`` alone (never from the chunk it
lands in), which is what makes results independent of the executor and of the chunk size.

Where the chunks run:

- ``executor=None`` (and ``workers=None``): in this process, one chunk after the other;
- ``workers=N``: a local :class:`concurrent.futures.ProcessPoolExecutor` of N processes, made
  for this call and shut down at its end;
- any :class:`concurrent.futures.Executor` the caller owns, including a Dask
  ``distributed.Client`` (its ``get_executor()`` is used) or that executor itself. The library
  never starts a cluster: a user starts one and hands it in.

Every chunk runs with one BLAS thread, wherever it runs: a BLAS product rounds differently with
the number of threads it splits over, and a Dask worker runs one thread where this process may
run several, so without the limit a result would depend on where its chunk ran.
"""

from __future__ import annotations

import concurrent.futures as cf
import copyreg
import io
import math
import os
import pickle
from collections.abc import Callable, Iterator
from types import MappingProxyType
from typing import Any

from inputshaping import _validation as check
from inputshaping._threads import one_blas_thread

# most chunks one call submits: beyond this the scheduler's bookkeeping outweighs the work
MAX_CHUNKS = 100_000
# tasks per worker a caller that groups its chunks aims at: enough to balance the load
TASKS_PER_WORKER = 4


def chunk_ranges(n: int, chunk: int) -> list[tuple[int, int]]:
    """Consecutive ``(start, stop)`` ranges of at most `chunk` items covering ``range(n)``.

    Parameters
    ----------
    n : int
        Number of items, >= 1.
    chunk : int
        Items per range, >= 1.

    Returns
    -------
    list of tuple of int
        The ranges in index order.

    Examples
    --------
    >>> chunk_ranges(10, 4)
    [(0, 4), (4, 8), (8, 10)]
    """
    n = check.integer("n", n, 1)
    chunk = check.integer("chunk", chunk, 1)
    if math.ceil(n / chunk) > MAX_CHUNKS:
        raise check.ParameterError(
            f"chunk must be >= {math.ceil(n / MAX_CHUNKS)} for n = {n} (at most {MAX_CHUNKS} "
            f"chunks), got {chunk}")
    return [(a, min(a + chunk, n)) for a in range(0, n, chunk)]


def resolve_executor(executor: Any) -> Any:
    """The :class:`concurrent.futures.Executor` behind `executor` (a Dask client's included).

    Parameters
    ----------
    executor : Executor, distributed.Client or None
        What the user handed in.

    Returns
    -------
    Executor or None
        `executor` itself, or ``executor.get_executor()`` for a Dask client.
    """
    if executor is None or isinstance(executor, cf.Executor):
        return executor
    get = getattr(executor, "get_executor", None)
    if callable(get):
        return get()
    raise check.ParameterError(
        f"executor must be a concurrent.futures.Executor or a distributed.Client, got "
        f"{type(executor).__name__}")


def worker_count(executor: Any = None, workers: int | None = None) -> int:
    """How many calls `executor` (or `workers`, as in :func:`map_chunks`) runs at once.

    Parameters
    ----------
    executor : Executor, distributed.Client or None
        What the user handed in: None is this process (1), a Dask client counts its workers'
        threads, a ``concurrent.futures`` pool its workers; any other executor counts as
        ``os.cpu_count()``.
    workers : int, optional
        A local pool's size (then `executor` is None).

    Returns
    -------
    int
        At least 1.
    """
    if workers is not None:
        return max(1, int(workers))
    if executor is None:
        return 1
    client = getattr(executor, "_client", executor)     # a Dask client or its executor
    nthreads = getattr(client, "nthreads", None)
    if callable(nthreads):
        return max(1, sum(nthreads().values()))
    count = getattr(executor, "_max_workers", None)
    return count if isinstance(count, int) and count >= 1 else (os.cpu_count() or 1)


ChunkArgs = tuple[Any, ...] | Callable[[int, int], tuple[Any, ...]]


def map_chunks(fn: Callable[..., Any], n: int, *, chunk: int, args: ChunkArgs = (),
               executor: Any = None, workers: int | None = None,
               progress: Callable[[int, int], None] | None = None,
               count: Callable[[int, int], int] | None = None) -> list[Any]:
    """Call `fn` on every chunk of ``range(n)``; the results in index order.

    Parameters
    ----------
    fn : callable
        A module-level function (it is pickled by name for other processes) that computes the
        items ``start .. stop - 1``.
    n : int
        Number of items, >= 1.
    chunk : int
        Items per call, >= 1 (at most ``MAX_CHUNKS`` calls): ``fn(start, stop, *args)``.
    args : tuple or callable, optional
        Further arguments of `fn` (picklable): a tuple, the same for every chunk, or
        ``args(start, stop) -> tuple``, called here for each chunk, to send a chunk only its
        slice of a large input (per-scenario arrays, cranes, commands).
    executor : Executor or distributed.Client, optional
        Where to run (module docstring); default in this process.
    workers : int, optional
        Run on a local process pool of this many processes (not with `executor`).
    progress : callable, optional
        ``progress(done, total)`` after each completed chunk, in completion order.
    count : callable, optional
        ``count(start, stop)``: what a completed chunk adds to `done` (default 1), for a
        caller whose calls each run several of its own units.

    Returns
    -------
    list
        ``fn``'s results, one per chunk, in index order.

    Raises
    ------
    ParameterError
        For a bad `n`, `chunk`, `workers` or `executor`.

    Notes
    -----
    On any exception, ``KeyboardInterrupt`` included, the chunks not yet started are cancelled
    before the exception propagates; the workers of a pool of its own (`workers`) are stopped
    at once, while on the caller's `executor` a chunk already running finishes there (its
    result is dropped).

    Examples
    --------
    >>> map_chunks(divmod, 10, chunk=4)
    [(0, 0), (0, 4), (0, 8)]
    """
    ranges = chunk_ranges(n, chunk)
    if workers is not None:
        workers = check.integer("workers", workers, 1, 1024)
        if executor is not None:
            raise check.ParameterError("give executor or workers, not both")
    pool = resolve_executor(executor)
    def call(a: int, b: int) -> tuple[Any, ...]:
        return (a, b, *(args(a, b) if callable(args) else args))

    weights = [1 if count is None else count(a, b) for a, b in ranges]
    fn = _OneBlasThread(fn)
    if pool is None and workers is None:
        with one_blas_thread():     # set once for all the chunks, not per chunk
            return list(_serial(fn, [call(a, b) for a, b in ranges], weights, progress))
    owned = pool is None
    if owned or isinstance(pool, cf.ProcessPoolExecutor):
        # a pool whose feeder thread fails to pickle a task can hang instead of raising:
        # pickle one chunk's call here first so that the error surfaces
        pickle.dumps((fn, call(*ranges[0])))
    if owned:
        pool = cf.ProcessPoolExecutor(max_workers=workers)
    futures: list[cf.Future[Any]] = []
    try:
        futures = [pool.submit(fn, *call(a, b)) for a, b in ranges]
        weight = dict(zip(futures, weights, strict=True))
        done, total = 0, sum(weights)
        for future in cf.as_completed(futures):
            future.result()  # a failed chunk stops the whole map at once
            done += weight[future]
            if progress is not None:
                progress(done, total)
        return [f.result() for f in futures]
    except BaseException:
        for f in futures:
            f.cancel()
        if owned:
            _stop_workers(pool)
        raise
    finally:
        if owned:
            pool.shutdown(wait=True, cancel_futures=True)


def _stop_workers(pool: cf.ProcessPoolExecutor) -> None:
    """Stop the workers of a pool of our own at once: their running and queued chunks are dropped.

    Cancelling futures leaves the chunks a worker has already taken (one running, one queued
    per worker): a Ctrl-C would wait for them.
    """
    stop = getattr(pool, "terminate_workers", None)     # Python >= 3.14
    if stop is not None:
        stop()
        return
    for proc in list((getattr(pool, "_processes", None) or {}).values()):
        proc.terminate()


class _OneBlasThread:
    """`fn` run with one BLAS thread (module docstring); picklable when `fn` is."""

    def __init__(self, fn: Callable[..., Any]) -> None:
        self.fn = fn

    def __call__(self, *args: Any) -> Any:
        with one_blas_thread():
            return self.fn(*args)


def _serial(fn: Callable[..., Any], calls: list[tuple[Any, ...]], weights: list[int],
            progress: Callable[[int, int], None] | None) -> Iterator[Any]:
    done, total = 0, sum(weights)
    for call, weight in zip(calls, weights, strict=True):
        yield fn(*call)
        done += weight
        if progress is not None:
            progress(done, total)


class _Portable:
    """An object carried to other processes with its read-only mappings (see portable)."""

    __slots__ = ("obj",)

    def __init__(self, obj: Any) -> None:
        self.obj = obj

    def __reduce__(self) -> tuple[Any, ...]:
        buf = io.BytesIO()
        pickler = pickle.Pickler(buf, protocol=pickle.HIGHEST_PROTOCOL)
        pickler.dispatch_table = {**copyreg.dispatch_table, MappingProxyType: _proxy}
        pickler.dump(self.obj)
        return (pickle.loads, (buf.getvalue(),))


def _proxy(m: MappingProxyType[Any, Any]) -> tuple[Any, ...]:
    return (_mapping, (dict(m),))


def _mapping(d: dict[Any, Any]) -> MappingProxyType[Any, Any]:
    return MappingProxyType(d)


def portable(obj: Any) -> Any:
    """`obj` wrapped so that it pickles although it holds a ``MappingProxyType`` field.

    The shapers keep their design details in read-only mappings, which pickle refuses. The
    wrapper pickles the object as pickle does, each such mapping as a dict rebuilt into a
    mapping, and unpickles to the object itself (its constructor is not run again, so no value
    is re-rounded).
    A chunk function receives either the object (in another process) or the wrapper (in this
    one): :func:`unwrap` gives the object in both cases.

    Parameters
    ----------
    obj : object
        Anything pickle takes but for its ``MappingProxyType`` values (a shaper).

    Returns
    -------
    object
        The wrapper.
    """
    return _Portable(obj)


def unwrap(obj: Any) -> Any:
    """The object behind :func:`portable`'s wrapper (or `obj` itself).

    Parameters
    ----------
    obj : object
        What a chunk function received.

    Returns
    -------
    object
        The wrapped object.
    """
    return obj.obj if isinstance(obj, _Portable) else obj
