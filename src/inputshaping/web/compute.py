"""The designer's compute pool: worker processes with a memory and a CPU-time budget each.

A request's computation runs in a worker process, so the server's event loop stays free for the
page, the catalog and cheap designs; a computation is cancelled (its worker killed and replaced)
when the client goes away; and the budgets are enforced by the kernel, not estimated: a worker's
address space is capped (``RLIMIT_AS``: an allocation past :data:`MEMORY_BUDGET` is a
``MemoryError``) and so is its CPU time per job (``RLIMIT_CPU``: ``SIGXCPU`` after
:data:`CPU_BUDGET` seconds). A job still running :data:`WALL_BUDGET` seconds after it started
(a machine too busy to give it its CPU time) is killed as well. At most :data:`QUEUE` requests
wait for a worker; one more is told to come back later (:class:`BusyError`, HTTP 503 with
``Retry-After``).

Workers run at a lower priority (nice 10) than the server's event loop, so the page and cheap
designs come first on a machine whose cores they fill; and they hold BLAS to one thread
(threadpoolctl): the designs' linear algebra is small, and threads fanning out over the cores a
worker shares with the others only fight for them. Code that starts the server must guard its
entry point with ``if __name__ == "__main__":`` (the workers come from a fork server).
"""

from __future__ import annotations

import asyncio
import contextlib
import math
import multiprocessing
import os
import resource
import signal
import threading
import time
import traceback
from collections import deque
from collections.abc import Callable
from multiprocessing.connection import Connection
from typing import Any

# worker processes (each computes one request at a time)
WORKERS = 2
# requests waiting for a worker (each costs the server a few kB); one more is answered 503
QUEUE = 256
# memory one job may add to its worker's size at start (1 GiB)
MEMORY_BUDGET = 1 << 30
# CPU seconds one job may use
CPU_BUDGET = 20.0
# wall-clock seconds a job may run before its worker is killed (a machine too busy for it)
WALL_BUDGET = 60.0
# the longest a request waits for a worker before it is told to come back (503)
BUSY_WAIT = 30.0


class BusyError(Exception):
    """No worker is free and the queue is full (or stayed full); retry after ``retry_after`` s."""

    def __init__(self, retry_after: int) -> None:
        super().__init__(f"busy: retry after {retry_after} s")
        self.retry_after = retry_after


class OverBudgetError(Exception):
    """A job needed more memory or CPU time than its budget; ``message`` says which."""

    def __init__(self, message: str) -> None:
        super().__init__(message)
        self.message = message


class RefusedError(Exception):
    """A job refused its input: ``field`` and ``message`` as the job's error named them."""

    def __init__(self, field: str, message: str) -> None:
        super().__init__(f"{field}: {message}")
        self.field = field
        self.message = message


class _CpuExceeded(BaseException):
    """Raised by the SIGXCPU handler (a BaseException: no ``except Exception`` swallows it)."""


def _on_xcpu(*_: Any) -> None:
    raise _CpuExceeded


def _address_space() -> int:
    with open("/proc/self/statm") as f:
        return int(f.read().split()[0]) * resource.getpagesize()


def _cpu_used() -> float:
    r = resource.getrusage(resource.RUSAGE_SELF)
    return r.ru_utime + r.ru_stime


def _outcome(fn: Callable[..., Any], args: tuple[Any, ...]) -> tuple[Any, ...]:
    """Run one job; its result or its error as a picklable tuple."""
    from inputshaping import _validation as check
    from inputshaping.web.analysis import FieldError

    try:
        return ("ok", fn(*args))
    except _CpuExceeded:
        return ("budget", f"the request needs more than {CPU_BUDGET:g} s of computing")
    except MemoryError:
        return ("budget", f"the request needs more than {MEMORY_BUDGET >> 20} MiB of memory")
    except FieldError as exc:
        return ("field", exc.field, exc.message)
    except (check.ParameterError, check.DesignError) as exc:
        return ("field", "", str(exc))
    except Exception:
        return ("internal", traceback.format_exc())


def _worker(conn: Connection, memory: int, cpu: float) -> None:
    """A worker's loop: receive (fn, args), send the outcome, until None or the pipe closes."""
    from threadpoolctl import threadpool_limits

    threadpool_limits(1)
    os.nice(10)  # the event loop that serves the page and cheap designs comes first
    _, hard = resource.getrlimit(resource.RLIMIT_AS)
    cap = _address_space() + memory
    resource.setrlimit(resource.RLIMIT_AS, (cap if hard < 0 else min(cap, hard), hard))
    signal.signal(signal.SIGXCPU, _on_xcpu)
    _, cpu_hard = resource.getrlimit(resource.RLIMIT_CPU)
    while True:
        try:
            job = conn.recv()
        except EOFError:
            return
        if job is None:
            return
        limit = math.ceil(_cpu_used() + cpu)
        resource.setrlimit(resource.RLIMIT_CPU, (limit if cpu_hard < 0 else min(limit, cpu_hard),
                                                 cpu_hard))
        try:
            outcome = _outcome(*job)
        except _CpuExceeded:  # the signal landed between the job's end and here
            outcome = ("budget", f"the request needs more than {CPU_BUDGET:g} s of computing")
        finally:
            resource.setrlimit(resource.RLIMIT_CPU, (cpu_hard, cpu_hard))
        try:
            conn.send(outcome)
        except Exception:  # an unpicklable result is a bug of the job, not of the request
            conn.send(("internal", traceback.format_exc()))


class _Process:
    """One worker process and the parent's end of its pipe."""

    def __init__(self, context: Any, memory: int, cpu: float) -> None:
        self.conn, child = context.Pipe()
        self.process = context.Process(target=_worker, args=(child, memory, cpu), daemon=True)
        self.process.start()
        child.close()
        # held while a thread waits on the pipe: a cancelled request's wait goes on in its
        # thread, and closing the pipe under it would let it read the next pipe given that fd
        self._reading = threading.Lock()

    def kill(self) -> None:
        self.process.kill()
        self.process.join(5)
        with self._reading:  # the dead worker's end is closed: a waiting thread sees EOF
            self.conn.close()

    def wait(self, deadline: float) -> tuple[Any, ...]:
        """The job's outcome; ``("died", code)`` if the worker ended or ran past `deadline`."""
        with self._reading:
            try:
                if self.conn.poll(max(0.0, deadline - time.monotonic())):
                    return tuple(self.conn.recv())
            except (EOFError, OSError):
                pass
        return ("died", self.process.exitcode)


class Pool:
    """Worker processes behind a bounded queue; :meth:`run` computes one job in one of them.

    Parameters
    ----------
    workers : int, optional
        Worker processes, started on first use.
    queue : int, optional
        Requests that may wait for a worker; beyond, :meth:`run` raises :class:`BusyError`.
    memory, cpu, wall : float, optional
        A job's budgets: bytes of memory, CPU seconds, wall-clock seconds.
    """

    def __init__(self, workers: int = WORKERS, queue: int = QUEUE, *,
                 memory: int = MEMORY_BUDGET, cpu: float = CPU_BUDGET,
                 wall: float = WALL_BUDGET) -> None:
        self.workers, self.queue = workers, queue
        self.memory, self.cpu, self.wall = memory, cpu, wall
        self._lock = threading.Lock()
        self._idle: deque[_Process] = deque()
        self._waiters: deque[asyncio.Future[_Process]] = deque()
        self._started = 0
        self._mean = 1.0  # running mean of a job's seconds, for Retry-After
        self._context: Any = None

    def _new(self) -> _Process:
        if self._context is None:
            self._context = multiprocessing.get_context("forkserver")
            self._context.set_forkserver_preload(["inputshaping.web.app"])
        return _Process(self._context, self.memory, self.cpu)

    @property
    def idle(self) -> int:
        """Workers started and waiting for a job."""
        return len(self._idle)

    def retry_after(self) -> int:
        """Seconds until a place in the queue is likely to be free."""
        return max(1, math.ceil(self._mean * (len(self._waiters) + 1) / self.workers))

    async def _checkout(self) -> _Process:
        loop = asyncio.get_running_loop()
        with self._lock:
            if self._idle:
                return self._idle.popleft()
            start = self._started < self.workers
            if start:
                self._started += 1
            elif len(self._waiters) >= self.queue:
                raise BusyError(self.retry_after())
            else:
                waiter: asyncio.Future[_Process] = loop.create_future()
                self._waiters.append(waiter)
        if start:
            return await asyncio.to_thread(self._new)
        try:
            async with asyncio.timeout(BUSY_WAIT):
                return await waiter
        except BaseException as exc:
            with self._lock, contextlib.suppress(ValueError):
                self._waiters.remove(waiter)
            handed = waiter.done() and not waiter.cancelled()
            if isinstance(exc, TimeoutError):
                if handed:  # the worker came just as the wait ran out
                    return waiter.result()
                raise BusyError(self.retry_after()) from None
            if handed:
                self._checkin(waiter.result())
            raise

    def _hand(self, waiter: asyncio.Future[_Process], proc: _Process) -> None:
        if waiter.done():  # its request gave up meanwhile: the next one gets the worker
            self._checkin(proc)
        else:
            waiter.set_result(proc)

    def _checkin(self, proc: _Process) -> None:
        with self._lock:
            while self._waiters:
                waiter = self._waiters.popleft()
                if not waiter.done():
                    waiter.get_loop().call_soon_threadsafe(self._hand, waiter, proc)
                    return
            self._idle.append(proc)

    def _replace(self, proc: _Process) -> None:
        """Kill `proc` and put a fresh worker in its place (in a thread: it takes a moment)."""
        def renew() -> None:
            proc.kill()
            self._checkin(self._new())

        threading.Thread(target=renew, daemon=True).start()

    async def run(self, fn: Callable[..., Any], *args: Any) -> Any:
        """Compute ``fn(*args)`` in a worker; `fn` and `args` must pickle.

        Raises
        ------
        BusyError
            When the queue is full, no worker came free within :data:`BUSY_WAIT` s, or the
            worker it got had died (a fresh one takes its place).
        OverBudgetError
            When the job needed more memory or CPU time than its budget.
        RefusedError
            When the job refused its input (a FieldError, ParameterError or DesignError).
        RuntimeError
            For a bug in the job (the traceback is in the message, for the server's log).
        """
        proc = await self._checkout()
        began = time.monotonic()
        try:
            proc.conn.send((fn, args))
        except OSError:  # the worker died while idle (killed, or it never started): a new one
            self._replace(proc)
            raise BusyError(self.retry_after()) from None
        try:
            outcome = await asyncio.to_thread(proc.wait, began + self.wall)
        except BaseException:  # cancelled (the client went away): stop the computation
            self._replace(proc)
            raise
        if outcome[0] == "died":
            self._replace(proc)
            if outcome[1] is None:  # still running at the deadline
                raise BusyError(self.retry_after())
            raise OverBudgetError(f"the request needs more than {self.memory >> 20} MiB or "
                             f"{self.cpu:g} s of computing (worker ended, code {outcome[1]})")
        self._mean = 0.8 * self._mean + 0.2 * (time.monotonic() - began)
        if outcome[0] == "budget":  # a worker that hit a limit may be in a poor state
            self._replace(proc)
            raise OverBudgetError(outcome[1])
        self._checkin(proc)
        if outcome[0] == "field":
            raise RefusedError(outcome[1], outcome[2])
        if outcome[0] == "internal":
            raise RuntimeError(outcome[1])
        return outcome[1]

    def close(self) -> None:
        """Stop every idle worker (busy ones are stopped as their jobs end or at exit)."""
        with self._lock:
            idle, self._idle = list(self._idle), deque()
            self._started -= len(idle)
        for proc in idle:
            with contextlib.suppress(OSError):
                proc.conn.send(None)
            proc.process.join(5)
            if proc.process.is_alive():
                proc.kill()
