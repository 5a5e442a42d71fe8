"""SIGTERM ends a command the way Ctrl-C does.

By default SIGTERM kills a Python process on the spot: no ``finally`` and no ``__exit__`` runs,
so the children a run owns (the local cloud's moto server and Lambda workers, each a
subprocess) outlive it. Raising an exception instead unwinds the run, and every context
manager closes what it started. The study's pool workers install the same handler, and the
study stops them through it when it is interrupted (``stop_workers``).
"""

from __future__ import annotations

import signal
import threading
from collections.abc import Iterator
from concurrent.futures import ProcessPoolExecutor
from contextlib import contextmanager
from types import FrameType

TERMINATED_EXIT = 128 + signal.SIGTERM


class Terminated(KeyboardInterrupt):
    """SIGTERM received: unwinds like an interrupt (``except Exception`` does not catch it)."""


def _raise(signum: int, frame: FrameType | None) -> None:
    raise Terminated


def terminate_as_interrupt() -> None:
    """Install the handler (a ProcessPoolExecutor initializer; main thread only)."""
    signal.signal(signal.SIGTERM, _raise)


@contextmanager
def sigterm_interrupts() -> Iterator[None]:
    """The handler for the duration of a command, then the previous one (a command may run
    inside a test process); a no-op off the main thread, where Python allows no handler."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    old = signal.signal(signal.SIGTERM, _raise)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, old)


def stop_workers(pool: ProcessPoolExecutor, timeout_s: float = 30.0) -> None:
    """Cancel what has not started, ask each worker to unwind its run, then kill stragglers.

    Without this, leaving the pool's ``with`` block waits for every running run to finish.
    """
    # The executor has no public handle on its processes before Python 3.14's
    # terminate_workers(), which sends SIGTERM too; shutdown() drops the private one.
    procs = list((getattr(pool, "_processes", None) or {}).values())
    pool.shutdown(wait=False, cancel_futures=True)
    for p in procs:
        if p.is_alive():
            p.terminate()
    for p in procs:
        p.join(timeout_s)
        if p.is_alive():
            p.kill()
            p.join()
