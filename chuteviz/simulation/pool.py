"""One way to start worker processes, shared by sweeps and stability maps."""

from __future__ import annotations

import multiprocessing
import os
import sys
import threading
from concurrent.futures import ProcessPoolExecutor
from typing import Callable


def die_with_parent() -> None:
    """Linux: ask the kernel to send this worker SIGTERM when its parent dies, so that
    killing only the parent (kill -9) does not leave the pool running for minutes."""
    if sys.platform != "linux":
        return
    try:
        import ctypes
        import signal

        ctypes.CDLL("libc.so.6", use_errno=True).prctl(1, signal.SIGTERM)  # PR_SET_PDEATHSIG
    except (OSError, AttributeError):
        pass


def _worker_start(warm_up: Callable[[], object] | None) -> None:
    die_with_parent()
    if warm_up is not None:
        warm_up()


def process_pool(workers: int, warm_up: Callable[[], object]) -> ProcessPoolExecutor:
    """A pool of ``workers`` processes that start with the compiled kernels loaded, and exit
    when this process dies.

    On Linux, with no other threads running, the workers are forked after ``warm_up`` has run
    in this process (compiling or loading the numba cache), so they start in milliseconds.
    Elsewhere they are spawned and each runs ``warm_up`` itself.
    """
    fork = sys.platform == "linux" and threading.active_count() == 1
    if fork:
        warm_up()
    ctx = multiprocessing.get_context("fork" if fork else "spawn")
    return ProcessPoolExecutor(max_workers=workers, mp_context=ctx, initializer=_worker_start,
                               initargs=(None if fork else warm_up,))


def available_cpus() -> int:
    """CPUs this process may run on: its affinity where the OS has one (Linux), else the
    machine's count (macOS and Windows have no ``os.sched_getaffinity``)."""
    if hasattr(os, "sched_getaffinity"):
        return len(os.sched_getaffinity(0))
    return os.cpu_count() or 1
