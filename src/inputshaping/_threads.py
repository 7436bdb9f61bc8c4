"""Small linear algebra on one BLAS thread.

A matrix product of a few thousand entries is done before BLAS threads have woken up; on a busy
machine those threads then fight the other processes for the cores and the small product waits
for them (``cv(humps=4)`` with two busy processes beside it on two cores: 547 ms median with
OpenBLAS's threads, 142 ms on one). Small products therefore run on one BLAS thread; large
ones keep every thread. The limit is process-wide while it is held (BLAS has no per-thread
setting), so a large product running at the same moment in another thread may run on one thread
too: slower, never different.
"""

from __future__ import annotations

import functools
import threading
from contextlib import AbstractContextManager, ContextDecorator, nullcontext
from typing import Any, ClassVar

# products of up to this many matrix entries run on one BLAS thread
SMALL = 1 << 20


@functools.cache
def _blas() -> tuple[Any, ...]:
    """The threadpoolctl controllers of the BLAS libraries loaded in this process."""
    from threadpoolctl import ThreadpoolController

    return tuple(c for c in ThreadpoolController().lib_controllers if c.user_api == "blas")


class _OneThread(ContextDecorator):
    """The one-thread limit of :func:`one_blas_thread`, counted over its holders.

    Also a decorator: a function made of many small products holds the limit once.
    """

    # holders in this process, across threads: the first one in sets the limit, the last one
    # out restores the thread counts it found
    _lock = threading.Lock()
    _holders = 0
    _restore: ClassVar[list[tuple[Any, int]]] = []

    def __enter__(self) -> None:
        cls = type(self)
        with cls._lock:
            if cls._holders == 0:
                cls._restore = [(c, n) for c in _blas() if (n := c.get_num_threads()) != 1]
                for c, _ in cls._restore:
                    c.set_num_threads(1)
            cls._holders += 1

    def __exit__(self, *exc: object) -> None:
        cls = type(self)
        with cls._lock:
            cls._holders -= 1
            if cls._holders == 0:
                for c, n in cls._restore:
                    c.set_num_threads(n)


_ONE_THREAD = _OneThread()


def one_blas_thread() -> AbstractContextManager[Any]:
    """Hold every BLAS library of this process to one thread while inside (re-entrant).

    The limit of ``threadpoolctl.threadpool_limits(1, user_api="blas")``, but a holder inside
    another (a product inside a chunk of a batch, chunks on threads of one executor) only
    counts itself in: the limit is set and restored once, not per product (25 us each).
    OpenBLAS ignores a raise of its thread count from a thread other than the main one, so a
    limit last released on another thread stays (as threadpoolctl's does).
    """
    return _ONE_THREAD


def small_blas(entries: int) -> AbstractContextManager[Any]:
    """Hold BLAS to one thread for a product of `entries` entries, if at most :data:`SMALL`."""
    if entries > SMALL:
        return nullcontext()
    return one_blas_thread()
