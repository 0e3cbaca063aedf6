"""Run a case: pack it for the compiled integrator, integrate to the ground, stream to sinks.

``simulate(case, sinks)`` integrates in segments; after each segment it hands the new samples
(as named columns) to every sink, so an MCAP log or a live viewer fills while the run goes on.
Segments never change the integration: steps are not cut at segment ends (see
:func:`chuteviz.physics.dynamics.integrate`), so a run gives the same numbers with or without
sinks.
"""

from __future__ import annotations

import time
from typing import Any, Callable, Mapping, Protocol, Sequence

import numpy as np

from chuteviz import __version__
from chuteviz.case import Case, CaseError
from chuteviz.errors import AtmosphereRangeError, IntegrationError
from chuteviz.physics import dynamics as dyn
from chuteviz.physics import shedding
from chuteviz.physics.outputs import OUTPUT_NAMES
from chuteviz.simulation.packing import (
    TURBULENCE_PATH_FACTOR,
    PackedCase,
    atmosphere_for,
    drag_area_m2,
    gravity_for,
    pack,
)
from chuteviz.simulation.trajectory import OwnedColumns, SampleBlock, SolverStats, Trajectory

#: Initial output capacity [samples]; doubled when full (65536 = 55 min at 20 Hz).
_INITIAL_CAPACITY = 65536
_ALTITUDE = OUTPUT_NAMES.index("altitude_m")


class Sink(Protocol):
    """Receives a run while it is integrated."""

    def open(self, case: Case, info: Mapping[str, Any]) -> None: ...

    def write(self, block: SampleBlock) -> None: ...

    def close(self, trajectory: Trajectory | None, error: str | None) -> None: ...


_compiled = {"done": False, "seconds": 0.0}


def ensure_compiled() -> float:
    """Compile (or load from numba's cache) the integrator; return the seconds it took once."""
    if _compiled["done"]:
        return 0.0
    t0 = time.perf_counter()
    run = _Integration(pack(Case()), capacity=64)
    run.advance(0.05, output_dt_s=0.05)
    _compiled["done"] = True
    _compiled["seconds"] = time.perf_counter() - t0
    return _compiled["seconds"]


def _run_info(case: Case, packed: PackedCase) -> dict[str, Any]:
    s = case.solver
    r = case.resonance
    seeds = []
    if r.shedding_force_coefficient > 0 and r.shedding_direction == "rotating":
        seeds.append(f"resonance.seed={r.seed}")
    if case.wind.turbulence.enabled:
        seeds.append(f"wind.turbulence.seed={case.wind.turbulence.seed}")
    return {
        "chuteviz_version": __version__,
        "equations": case.equations,
        "random_seed": "; ".join(seeds),
        "atmosphere": packed.atmosphere_name,
        "aero": packed.aero_name,
        "solver": {"method": "Dormand-Prince 5(4)", "rtol": s.rtol, "atol": s.atol,
                   "max_step_s": s.max_step_s, "output_rate_hz": s.output_rate_hz,
                   "max_time_s": s.max_time_s},
    }


class _Integration:
    """The integrator's working state for one run: the state vector, the output array (one
    row per output column, grown by doubling) and the counters the kernel updates in place.
    Private to :func:`simulate`, which owns it for the length of one call."""

    def __init__(self, packed: PackedCase, capacity: int = _INITIAL_CAPACITY):
        self.packed = packed
        self.y = packed.initial_state()
        self.f0 = np.zeros(dyn.NY)
        self.gust_t0 = np.full(len(packed.gusts), np.nan)
        self.stats = np.zeros(len(dyn.STATS_NAMES), dtype=np.int64)
        self.diag = np.zeros(2)
        self.out = np.empty((dyn.NOUT, capacity))  # column-major: out[i] is one quantity
        self.n_out = 0
        self.t, self.k_out, self.fresh = 0.0, 0, True
        self.h = min(0.01, packed.case.solver.max_step_s)

    def advance(self, t_target: float, output_dt_s: float | None = None) -> tuple[int, int]:
        """Integrate by whole steps to ``t_target``: (new samples, kernel status)."""
        s, p = self.packed.case.solver, self.packed
        dt = 1.0 / s.output_rate_hz if output_dt_s is None else output_dt_s
        self.t, self.h, self.k_out, n, status = dyn.integrate(
            self.y, self.f0, self.fresh, self.t, self.h, t_target, self.k_out, dt, self.out,
            self.n_out, s.rtol, s.atol, s.max_step_s, p.params, p.atm, p.aero, p.wind,
            p.gusts, self.gust_t0, self.stats, self.diag)
        self.fresh = False
        return n, status

    def grow(self) -> None:
        grown = np.empty((dyn.NOUT, 2 * self.out.shape[1]))
        grown[:, :self.n_out] = self.out[:, :self.n_out]
        self.out = grown

    def block(self, start: int, stop: int) -> SampleBlock:
        view = self.out[:, start:stop]
        view.flags.writeable = False
        return SampleBlock(view)

    def trajectory(self, termination: str, solver: SolverStats | None,
                   info: Mapping[str, Any]) -> Trajectory:
        """The samples so far as a trajectory whose columns are read-only views of the
        output array: nothing is copied."""
        cols = {}
        for i, name in enumerate(OUTPUT_NAMES):
            v = self.out[i, :self.n_out]
            v.flags.writeable = False
            cols[name] = v
        case = self.packed.case
        return Trajectory(OwnedColumns(cols), case, case.equations, termination, solver, info)

    def solver_stats(self, wall_s: float, compile_s: float) -> SolverStats:
        s, st = self.packed.case.solver, self.stats
        return SolverStats(int(st[dyn.ST_STEPS]), int(st[dyn.ST_REJECTED]), int(st[dyn.ST_RHS]),
                           wall_s, compile_s, s.rtol, s.atol, s.max_step_s)


def _termination(run: _Integration, status: int) -> str | None:
    """'impact' or 'max_time' when the run has ended, None while it goes on (a full output
    array included); raises on a state outside the models or a failed step."""
    if status == dyn.S_IMPACT:
        return "impact"
    if status == dyn.S_SEGMENT_DONE:
        return "max_time" if run.t >= run.packed.case.solver.max_time_s else None
    if status == dyn.S_BUFFER_FULL:  # simulate() grows the output array and goes on
        return None
    if status == dyn.S_TURBULENCE:
        raise IntegrationError(
            f"at t = {run.t:.2f} s the canopy has flown {run.diag[1]:.6g} m through the air, "
            f"past the end of its turbulence field ({TURBULENCE_PATH_FACTOR:g} times the "
            "release altitude); the descent is held up far longer than a descent should be")
    if status in (dyn.S_ATMOSPHERE, dyn.S_WIND):
        where = (f"'{run.packed.atmosphere_name}' atmosphere" if status == dyn.S_ATMOSPHERE
                 else "wind profile")
        raise AtmosphereRangeError(
            f"at t = {run.t:.2f} s the trajectory reached altitude {run.diag[1]:.6g} m, "
            f"outside the {where}; nothing is extrapolated")
    what = ("the step size collapsed" if status == dyn.S_STEP_UNDERFLOW
            else "the state became non-finite")
    raise IntegrationError(
        f"at t = {run.t:.3f} s {what} (h = {run.h:.3g} s); the case is numerically "
        "ill-posed or the tolerances (solver.rtol/atol) are too tight")


def _available_memory_bytes() -> float | None:
    """MemAvailable from /proc/meminfo (Linux); None where it cannot be read."""
    try:
        with open("/proc/meminfo") as f:
            for line in f:
                if line.startswith("MemAvailable:"):
                    return float(line.split()[1]) * 1024.0
    except OSError:
        pass
    return None


def expected_descent_s(case: Case) -> float:
    """A quick estimate of the descent time [s]: the integral of dh / V over the release
    altitude, with V the steady-descent speed (seed IV.B eq. 1) at each height; at most
    ``solver.max_time_s``."""
    h = np.linspace(0.0, case.initial.altitude_m, 200)
    rho = atmosphere_for(case)(h + case.ground_elevation_m).density_kg_m3
    v = shedding.steady_descent_velocity(rho, case.system_mass_kg, drag_area_m2(case),
                                         gravity_for(case))
    return float(min(np.trapezoid(1.0 / v, h), case.solver.max_time_s))


def check_output_memory(case: Case, available_bytes: float | None = None) -> float:
    """Refuse, before integrating, a run whose output would not fit in memory: samples
    (output rate times the expected descent time) x columns x 8 bytes, doubled for the growth
    of the output buffer, against 80 % of the memory available. Returns the estimate
    [bytes]."""
    descent_s = expected_descent_s(case)
    need = 2.0 * descent_s * case.solver.output_rate_hz * len(OUTPUT_NAMES) * 8.0
    avail = _available_memory_bytes() if available_bytes is None else available_bytes
    if avail is not None and need > 0.8 * avail:
        raise CaseError("solver.output_rate_hz",
                        f"{case.solver.output_rate_hz:g} Hz over a descent of about "
                        f"{descent_s:.0f} s needs about {need / 2**30:.1f} GiB "
                        f"of output, more than the {avail / 2**30:.1f} GiB available; lower "
                        "the output rate (the integration does not depend on it)")
    return need


def simulate(case: Case, sinks: Sequence[Sink] = (), *,
             progress: Callable[[float, float], None] | None = None,
             segment_s: float | None = None) -> Trajectory:
    """Integrate a case from release to ground impact.

    Parameters
    ----------
    case : Case
        The system, environment, initial state and solver settings.
    sinks : sequence of Sink
        Receivers of the samples while the run is integrated (MCAP writer, live viewer).
    progress : callable, optional
        Called after each segment with ``(t_s, altitude_m)``.
    segment_s : float, optional
        Simulated time per segment handed to the sinks [s]; default 1 s with sinks, else the
        whole run. It does not change the result.

    Returns
    -------
    Trajectory
        ``termination`` is ``"impact"``, or ``"max_time"`` if ``solver.max_time_s`` came
        first.

    Raises
    ------
    CaseError, AtmosphereRangeError, IntegrationError
        Sinks are closed with the samples written so far before the error propagates.
    """
    packed = pack(case)
    check_output_memory(case)
    compile_s = ensure_compiled()
    s = case.solver
    seg = segment_s if segment_s is not None else (1.0 if sinks else s.max_time_s)
    info = _run_info(case, packed)
    for sink in sinks:
        sink.open(case, info)
    run = _Integration(packed)
    termination = None
    wall0 = time.perf_counter()
    try:
        while termination is None:
            n, status = run.advance(min(run.t + seg, s.max_time_s))
            if n:
                if sinks:
                    block = run.block(run.n_out, run.n_out + n)
                    for sink in sinks:
                        sink.write(block)
                run.n_out += n
                if progress is not None:
                    progress(float(run.out[0, run.n_out - 1]),
                             float(run.out[_ALTITUDE, run.n_out - 1]))
            termination = _termination(run, status)
            if status == dyn.S_BUFFER_FULL:
                run.grow()
    except BaseException as e:
        error = str(e) or type(e).__name__
        partial = run.trajectory("error", None, info) if run.n_out else None
        for sink in sinks:
            sink.close(partial, error)
        raise
    traj = run.trajectory(termination, run.solver_stats(time.perf_counter() - wall0,
                                                        compile_s), info)
    for sink in sinks:
        sink.close(traj, None)
    return traj
