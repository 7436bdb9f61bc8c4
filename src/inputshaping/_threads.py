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
from contextlib import AbstractContextManager, nullcontext
from typing import Any

# products of up to this many matrix entries run on one BLAS thread
SMALL = 1 << 20


@functools.cache
def _controller() -> Any:
    from threadpoolctl import ThreadpoolController

    return ThreadpoolController()


def small_blas(entries: int) -> AbstractContextManager[Any]:
    """Hold BLAS to one thread for a product of `entries` entries, if at most :data:`SMALL`."""
    if entries > SMALL:
        return nullcontext()
    return _controller().limit(limits=1, user_api="blas")
