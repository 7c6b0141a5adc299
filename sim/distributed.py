"""Work spread over worker processes: local ones (a pool whose workers leave Ctrl-C to their
parent) or the tasks of a Ray cluster.

``ray`` is an optional extra (``pip install 'wiregrasp[ray]'``).  Every machine of the cluster
needs wiregrasp installed (its Python packages and ``assets/``); each Ray worker process makes
its own renderer on its first task and keeps it, as a local worker process does.  Results come
back in task order, so a run on Ray gives the same files as a local run.

Ctrl-C in a terminal interrupts every process of the command, its workers too.  A worker that
took it would print its own traceback before the parent could say what happened, so the local
workers ignore it from the moment they start (:func:`process_pool`): the parent alone is
interrupted, terminates its pool and reports, in one line.
"""

from __future__ import annotations

import multiprocessing as mp
import signal
import threading
from collections.abc import Callable, Iterable, Iterator
from contextlib import contextmanager
from multiprocessing import resource_tracker
from multiprocessing.pool import Pool

__all__ = ["DistributedError", "ray_map", "ray_available", "ray_connect", "ignore_interrupts",
           "interrupts_held", "process_pool"]

RAY_MISSING = ("--ray needs Ray, which is not installed in this environment: install the 'ray' "
               "extra (pip install 'wiregrasp[ray]', or pip install -e '.[ray]' in a checkout), "
               "here and on every machine of the cluster, or leave out --ray")


class DistributedError(ValueError):
    """Ray is missing, or its cluster cannot be reached; the message says what to do."""


def ray_available() -> bool:
    try:
        import ray  # noqa: F401
    except ImportError:
        return False
    return True


def ignore_interrupts() -> None:
    """This process ignores SIGINT (Ctrl-C) from now on: what a worker process does, leaving
    the interruption to its parent."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)


@contextmanager
def interrupts_held() -> Iterator[None]:
    """Start worker processes in this block: they begin life with Ctrl-C held back (SIGINT
    blocked: a new process inherits the signal mask, not a handler) from their first
    instruction on, until their initializer ignores it (:func:`process_pool`'s workers do; the
    initializer runs only after the worker's imports, which take a second or more).  This
    process holds a Ctrl-C back too while the block runs (one taken half-way through starting
    a worker would leave that worker to die on a truncated start-up message, with a traceback)
    and raises it, as KeyboardInterrupt, when the block ends: none is lost.  Where signals
    cannot be set (outside the main thread, or without signal masks), or where this process
    ignores Ctrl-C (a command started in the background by a shell without job control: its
    workers inherit that and ignore it too), it does nothing."""
    if threading.current_thread() is not threading.main_thread() or \
            not hasattr(signal, "pthread_sigmask") or \
            signal.getsignal(signal.SIGINT) is signal.SIG_IGN:
        yield
        return
    # multiprocessing starts its resource tracker with SIGINT blocked and unblocks it after:
    # started inside the block, it would end the block early.
    resource_tracker.ensure_running()
    held: list[int] = []
    previous = signal.signal(signal.SIGINT, lambda signum, _frame: held.append(signum))
    mask = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, mask)
        signal.signal(signal.SIGINT, signal.SIG_DFL if previous is None else previous)
    if held:
        raise KeyboardInterrupt


def _quiet_worker(initializer: Callable | None, initargs: tuple) -> None:
    # Ignored first (a Ctrl-C held back since the worker started is dropped), then unblocked.
    ignore_interrupts()
    if hasattr(signal, "pthread_sigmask"):
        signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT})
    if initializer is not None:
        initializer(*initargs)


def process_pool(workers: int, initializer: Callable | None = None,
                 initargs: Iterable = ()) -> Pool:
    """A pool of ``workers`` "spawn" processes (never a fork of a process that may hold a GL
    context) that ignore Ctrl-C, each running ``initializer(*initargs)`` first.  On
    KeyboardInterrupt the caller terminates it (``with process_pool(...) as pool:`` does) and
    reports; a Ctrl-C while the workers start is taken when they have (the pool is then
    terminated here)."""
    pool = None
    try:
        with interrupts_held():
            pool = mp.get_context("spawn").Pool(workers, initializer=_quiet_worker,
                                                initargs=(initializer, tuple(initargs)))
        return pool
    except BaseException:
        if pool is not None:
            pool.terminate()
        raise


def _probe(address: str, timeout_s: float = 3.0) -> None:
    """Fail fast on a HOST:PORT nothing listens at (ray.init would wait for minutes)."""
    import socket

    text = address.removeprefix("ray://")
    host, sep, port = text.rpartition(":")
    if not sep or not port.isdigit():
        return  # 'auto', 'local' or another form Ray resolves itself
    try:
        socket.create_connection((host or "127.0.0.1", int(port)), timeout=timeout_s).close()
    except OSError as exc:
        why = exc.strerror or str(exc)
        raise DistributedError(f"cannot reach the Ray cluster at {address!r} ({why}); start "
                               "one with 'ray start --head' or check the address") from None


def ray_connect(address: str):
    """The ``ray`` module, connected to the cluster at ``address``; :class:`DistributedError`
    when Ray is not installed or the cluster cannot be reached.  Call it before writing
    anything, so that a run that cannot start leaves nothing behind."""
    try:
        import ray
    except ImportError:
        raise DistributedError(RAY_MISSING) from None
    if not ray.is_initialized():
        _probe(address)
        try:
            ray.init(address=address, ignore_reinit_error=True, log_to_driver=False,
                     logging_level="ERROR", include_dashboard=False)
        except (ConnectionError, RuntimeError, ValueError) as exc:
            first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
            raise DistributedError(f"cannot reach the Ray cluster at {address!r} ({first}); "
                                   "start one with 'ray start --head' or check the address"
                                   ) from None
    return ray


def ray_map(fn: Callable, items: Iterable, address: str, *,
            num_cpus: float = 1.0) -> Iterator:
    """``fn(item)`` for every item as a Ray task on the cluster at ``address``; results in
    item order.  ``fn`` must be a module-level function (Ray ships it by reference)."""
    ray = ray_connect(address)
    remote = ray.remote(num_cpus=num_cpus, max_retries=1)(fn)
    refs = [remote.remote(x) for x in items]
    try:
        for ref in refs:
            yield ray.get(ref)
    except BaseException:
        for ref in refs:
            ray.cancel(ref, force=True)
        raise
