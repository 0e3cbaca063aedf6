"""What the CLI prints: run summaries and a sweep's progress."""

from __future__ import annotations

import math
import sys
import time
from typing import TYPE_CHECKING

if TYPE_CHECKING:  # annotations only: importing them would load the kernel at start-up
    from chuteviz.simulation.trajectory import Trajectory
    from chuteviz.studies.run import SweepProgress


def _fmt_angle(v: float) -> str:
    if math.isnan(v):
        return "n/a (no samples)"
    if abs(v) < 1e-3:
        return "< 0.001 deg"
    return f"{v:.3g} deg"


def _fmt_duration(seconds: float) -> str:
    m, s = divmod(seconds, 60.0)
    return f"{seconds:.1f} s ({int(m)} min {s:04.1f} s)"


def format_summary(traj: Trajectory) -> str:
    """The run summary printed by ``chuteviz simulate``."""
    s = traj.summary()
    case = traj.case
    lines = [f"{case.name} ({traj.equations} equations, {case.planet}, "
             f"{len(traj)} samples at {case.solver.output_rate_hz:g} Hz)"]
    if s.termination == "impact":
        lines.append(f"  descent time            {_fmt_duration(s.descent_time_s)}")
        lines.append(f"  impact speed            {s.impact_speed_m_s:.2f} m/s "
                     f"(descent rate {s.impact_descent_rate_m_s:.2f} m/s)")
    else:
        lines.append(f"  DID NOT LAND within solver.max_time_s = {case.solver.max_time_s:g} s; "
                     f"last altitude {traj.altitude_m[-1]:.0f} m")
    for i, (top, bot, v) in enumerate(s.max_alpha_by_band_deg):
        label = "  max total AoA" if i == 0 else "               "
        lines.append(f"{label} {top / 1e3:2.0f}-{bot / 1e3:<2.0f} km  {_fmt_angle(v)}")
    if math.isnan(s.settle_altitude_m):
        settle = "never for 60 s"
    else:
        settle = f"from {s.settle_altitude_m / 1e3:.2f} km (for 60 s or more)"
    lines.append(f"  rates < {s.settle_threshold_deg_s:g} deg/s      {settle}")
    import numpy as np

    fn = traj.natural_frequency_hz
    undefined = float(np.mean(~np.isfinite(fn))) if len(fn) else 0.0
    if undefined > 0:
        lines.append(f"  resonance channel       f_n undefined at {100 * undefined:.0f} % of the "
                     "samples (the IV.B restoring moment is negative; chuteviz resonance "
                     "explains)")
    st = traj.solver
    if st is not None:
        lines.append(f"  solver                  {st.steps} steps ({st.rejected_steps} rejected), "
                     f"{st.rhs_evaluations} RHS evaluations, {st.wall_time_s:.2f} s")
    return "\n".join(lines)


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
