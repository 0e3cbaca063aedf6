"""What the CLI prints: run summaries, and a long run's or a sweep's progress."""

from __future__ import annotations

import contextlib
import math
import sys
import threading
import time
from typing import TYPE_CHECKING

if TYPE_CHECKING:  # annotations only: importing them would load the kernel at start-up
    from chuteviz.simulation.trajectory import Trajectory
    from chuteviz.studies.run import SweepProgress


def format_summary(traj: Trajectory) -> str:
    """The run summary printed by ``chuteviz simulate``: ``str(traj.summary())``."""
    return str(traj.summary())


@contextlib.contextmanager
def notice_if_slow(message: str, after_s: float = 1.0):
    """Print ``message`` on stderr if the block is still running after ``after_s`` (the
    numba compilation of a first run: nothing to say when the cache is warm)."""
    done = threading.Event()

    def say():
        if not done.wait(after_s):
            sys.stderr.write(message + "\n")
            sys.stderr.flush()

    thread = threading.Thread(target=say, daemon=True)
    thread.start()
    try:
        yield
    finally:
        done.set()
        thread.join()   # no thread left behind (the worker pools fork only a single thread)


#: Set in the environment of a command restarted by :func:`build_on_first_run`, so that it
#: never restarts twice (were a module built but not loadable, it runs on the JIT instead).
_RESTARTED = "CHUTEVIZ_RESTARTED_AFTER_BUILD"


def build_on_first_run(linear_model: bool = False) -> None:
    """The first run of a ``chuteviz`` command that needs the kernels, for these sources (no
    compiled integrator yet, or with ``linear_model``, for ``stability`` and ``sweep``, no
    compiled linear model): build every missing ahead-of-time module in child processes, two
    at a time on two CPUs (``chuteviz._aot.build_in_children``), then run the same command
    line again in this process's place (``os.execve``), which loads them.

    Before, a first run compiled the integrator with numba's JIT, ran on it, and then built
    the modules one after another: the integrator's again (with pycc), the codec's and the
    linear model's, and the codec on the JIT too when it wrote a log. It is called before
    the command does anything, so the restarted command starts from the beginning with
    nothing done twice. Nothing happens where the modules cannot be built (no C compiler),
    with ``CHUTEVIZ_AOT=0``, or off POSIX: the command then runs on the JIT as before."""
    import os

    from chuteviz import _aot

    restarted = os.environ.pop(_RESTARTED, None)
    if restarted or not _aot.enabled() or os.name != "posix":
        return
    from chuteviz.physics import dynamics

    kernels = [dynamics]
    if linear_model:   # imported by these commands anyway
        from chuteviz.physics import linear

        kernels.append(linear)
    if all(k._COMPILED is not None or _aot.failure_marker(k.AOT).exists() for k in kernels):
        return
    with notice_if_slow("compiling chuteviz's kernels with numba (first run only, 2-3 "
                        "min; later runs load them) ..."):
        built = _aot.build_in_children()
    if not (built or any(_aot.module_path(k.AOT).is_file() for k in kernels
                         if k._COMPILED is None)):
        return  # not buildable here: the command runs on the JIT, as it always could
    sys.stdout.flush()
    sys.stderr.flush()
    os.execve(sys.executable, sys.orig_argv, {**os.environ, _RESTARTED: "1"})


def compile_kernels(linear_model: bool = False) -> None:
    """Compile (or load from numba's cache) the integrator, saying so when it is slow. On
    numba's JIT this also builds the ahead-of-time modules (chuteviz._aot): the
    integrator's; the MCAP codec's when the integrator's was missing (a first run) or when
    this command has loaded the codec on the JIT (it reads or writes a log); and the linear
    model's on a first run, when this command has loaded it on the JIT, or when it will use
    it (``linear_model``: stability analyses, sweeps' linear crossing)."""
    from chuteviz import _aot
    from chuteviz.physics import dynamics
    from chuteviz.simulation import ensure_compiled

    first = dynamics._COMPILED is None
    with notice_if_slow("compiling the integrator with numba (first run only, 1-2 min; "
                        "later runs load it from the cache) ..."):
        ensure_compiled()
        if _aot.enabled() and (first or "chuteviz.telemetry._wire" in sys.modules):
            from chuteviz.telemetry import _wire

            _aot.build_missing(_wire)
    if first or linear_model or "chuteviz.physics.linear" in sys.modules:
        compile_linear_model()


def compile_linear_model() -> None:
    """On numba's JIT, build the linear model's ahead-of-time module (chuteviz._aot) for
    later processes, saying so when it is slow; nothing when it is loaded already."""
    from chuteviz import _aot

    if not _aot.enabled():
        return
    with notice_if_slow("compiling the linear model with numba (first run only, 1-2 min; "
                        "later runs load it) ..."):
        from chuteviz.physics import linear

        _aot.build_missing(linear)


class RunProgress:
    """A long ``simulate``'s simulated time and altitude on stderr, on a terminal only: one
    line rewritten in place, first after ``after_s`` of wall time and then at most every
    0.5 s, cleared by :meth:`done`. Pass it as ``simulate(progress=...)``."""

    def __init__(self, name: str, stream=None, after_s: float = 2.0):
        self.name = name
        self.stream = sys.stderr if stream is None else stream
        self.tty = self.stream.isatty()
        self.start = time.perf_counter()
        self.next = self.start + after_s
        self.shown = False

    def __call__(self, t_s: float, altitude_m: float) -> None:
        now = time.perf_counter()
        if not self.tty or now < self.next:
            return
        self.next = now + 0.5
        self.shown = True
        self.stream.write(f"\r{self.name}: t = {t_s:.0f} s, altitude {altitude_m / 1e3:.2f} km"
                          f" ({now - self.start:.0f} s) ")
        self.stream.flush()

    def done(self) -> None:
        """Clear the progress line, if one was shown."""
        if self.shown:
            self.stream.write("\r\033[K")
            self.stream.flush()
            self.shown = False


class ProgressPrinter:
    """A sweep's cases done, failed and time remaining on stderr: a live bar on a terminal, a
    line every 10 % otherwise (logs, CI). Pass it as ``run_sweep(progress=...)``."""

    def __init__(self):
        self.tty = sys.stderr.isatty()
        self.last = 0.0
        self.last_decile = None
        self.printed = -1

    def __call__(self, p: SweepProgress) -> None:
        if p.total == 0:
            return
        if self.last_decile is None:
            self.last_decile = 10 * p.resumed // p.total
        now = time.perf_counter()
        decile = 10 * p.done // p.total
        if self.tty and now - self.last < 0.2 and not p.final:
            return
        if not self.tty and (decile == self.last_decile and not p.final
                             or p.final and self.printed == p.done):
            return
        self.last, self.last_decile, self.printed = now, decile, p.done
        ran = p.done - p.resumed
        rate = ran / p.elapsed_s if ran and p.elapsed_s > 0 else 0.0
        eta = (p.total - p.done) / rate if rate else float("nan")
        filled = int(30 * p.done / p.total)
        bar = "#" * filled + "." * (30 - filled)
        eta_s = f"{eta:5.0f} s" if math.isfinite(eta) else "    ? s"
        text = (f"{p.name} [{bar}] {p.done}/{p.total} done, {p.failed} failed, "
                f"{rate:5.1f} cases/s, {eta_s} left")
        sys.stderr.write(("\r" + text + ("\n" if p.final else "")) if self.tty else text + "\n")
        sys.stderr.flush()
