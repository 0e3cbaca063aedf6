"""Benchmark: the pitch-10 descent against the compiled speed limit (issue 15's baseline).

    python benchmarks/bench_climit.py [--repeat N] [--c-source PATH]

The limit is ``../shared/reference/climit/descent.c`` (next to the repository): a plain C
Dormand-Prince 5(4) of the consistent pitch-10 descent (USSA-76, drag-aligned DGB, K_app
apparent mass) at rtol = atol = 1e-6, maximum step 0.5 s, no output. It is compiled here with
``gcc -O2`` and prints its best wall time of 5 runs, its steps and its RHS calls. In the same
process chuteviz runs, median of ``--repeat`` runs each:

* integration only: the same tolerances and maximum step, output at 0.01 Hz (matched to C's
  none); target <= 1.3x the C time;
* the full run: the default case (20 Hz, every output column); target <= 2x the C time.

Times are whole ``chuteviz.simulate`` calls (packing the case, integrating, building the
result); the solver loop's own time (``traj.solver.wall_time_s``) is printed beside them.

chuteviz's case is its own pitch-10 (tabulated DGB coefficients, its apparent-mass model), so
the step and RHS counts are printed beside the times: the ratio of times per RHS call is the
fair one when the counts differ. Prints PASS or FAIL for each target.
"""

from __future__ import annotations

import argparse
import shutil
import statistics
import subprocess
import tempfile
import time
from pathlib import Path

import chuteviz
from chuteviz import simulation

REPO = Path(__file__).resolve().parents[1]
C_SOURCE = REPO.parent / "shared" / "reference" / "climit" / "descent.c"
TARGET_INTEGRATION = 1.3
TARGET_FULL = 2.0


def c_limit(source: Path) -> dict:
    """Compile and run the C reference; its printed figures."""
    if not source.is_file():
        raise SystemExit(f"no C reference at {source}; give --c-source PATH")
    if not shutil.which("gcc"):
        raise SystemExit("gcc is needed to build the C reference")
    with tempfile.TemporaryDirectory() as d:
        exe = Path(d) / "descent"
        subprocess.run(["gcc", "-O2", str(source), "-lm", "-o", str(exe)], check=True)
        out = subprocess.run([str(exe)], capture_output=True, text=True, check=True).stdout
    words = out.split()
    return {k: float(v) for k, v in zip(words[::2], words[1::2])}


def timed(case, repeat: int):
    """(median wall time [s], the last trajectory) of ``repeat`` simulations."""
    times, traj = [], None
    for _ in range(repeat):
        t0 = time.perf_counter()
        traj = chuteviz.simulate(case)
        times.append(time.perf_counter() - t0)
    return statistics.median(times), traj


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=9)
    ap.add_argument("--c-source", type=Path, default=C_SOURCE)
    args = ap.parse_args()
    c = c_limit(args.c_source)
    simulation.ensure_compiled()
    matched = chuteviz.load_case("pitch-10", {"solver.rtol": 1e-6, "solver.atol": 1e-6,
                                              "solver.max_step_s": 0.5,
                                              "solver.output_rate_hz": 0.01})
    integ, ti = timed(matched, args.repeat)
    full, tf = timed(chuteviz.load_case("pitch-10"), args.repeat)
    c_ns = 1e9 * c["best_wall_s"] / c["rhs_calls"]
    print(f"C limit (gcc -O2, best of 5)      {c['best_wall_s'] * 1e3:8.2f} ms  "
          f"{c['steps']:.0f} steps, {c['rhs_calls']:.0f} RHS, {c_ns:.0f} ns/RHS, "
          f"impact {c['impact_t_s']:.1f} s")
    rows = []
    for label, t, traj, target in (("integration only (matched)", integ, ti, TARGET_INTEGRATION),
                                   ("full run, 20 Hz, all columns", full, tf, TARGET_FULL)):
        st = traj.solver
        ratio = t / c["best_wall_s"]
        per_rhs = 1e9 * t / st.rhs_evaluations / c_ns
        ok = ratio <= target
        rows.append(ok)
        print(f"{label:<33} {t * 1e3:8.2f} ms  (solver loop {st.wall_time_s * 1e3:.2f} ms) "
              f"{st.steps} steps, {st.rhs_evaluations} RHS, impact {traj.time_s[-1]:.1f} s: "
              f"{ratio:.2f}x the C time ({per_rhs:.2f}x per RHS call); target <= {target:g}x: "
              f"{'PASS' if ok else 'FAIL'}")
    return 0 if all(rows) else 1


if __name__ == "__main__":
    raise SystemExit(main())
