"""Benchmark: a 41 x 41 linear stability map over a 0-80 km grid of 161 altitudes.

    python benchmarks/bench_stability.py [--n 41]

Baseline, measured in the same run: one mode profile (one case, 161 altitudes: trim, Jacobian
and eigenvalues at each) with ``stability.modes``. Then the map over
canopy.trailing_distance_m = 20..120 m x payload.mass_kg = 400..3000 kg with 1 and 2
workers. Reported: wall times, cells per second, the map's time over (cells x the per-cell
core time), and the target (41 x 41 in at most 1 s on 2 workers; issue 15).
"""

from __future__ import annotations

import argparse
import statistics
import time

import _numpy_env  # noqa: F401 - before numpy: it sets numpy's huge-page switch
import numpy as np

from chuteviz.analysis import stability as st
from chuteviz.case import load_case
from chuteviz.simulation.pool import available_cpus


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--n", type=int, default=41)
    args = ap.parse_args()
    case = load_case("baseline")
    h = st.DEFAULT_ALTITUDES_M
    st.modes(case, h)  # compile or load the cache
    times = []
    for _ in range(5):
        t0 = time.perf_counter()
        st.modes(case, h)
        times.append(time.perf_counter() - t0)
    profile = statistics.median(times)
    tol = st._neutral_tol(case)
    cell_times = []
    for m in (800.0, 1300.0, 2000.0):
        t0 = time.perf_counter()
        st._map_cell((case, {"payload.mass_kg": m}, h, tol))
        cell_times.append(time.perf_counter() - t0)
    cell = statistics.median(cell_times)
    print(f"CPU cores available: {available_cpus()}")
    print(f"baseline: one mode profile (161 altitudes, with mode naming) {profile * 1e3:.1f} ms; "
          f"one map cell (damping only) {cell * 1e3:.2f} ms")
    x = st.MapAxis("canopy.trailing_distance_m", np.linspace(20.0, 120.0, args.n))
    y = st.MapAxis("payload.mass_kg", np.linspace(400.0, 3000.0, args.n))
    cells = args.n * args.n
    walls = {}
    for workers in (1, 2):
        t0 = time.perf_counter()
        smap = st.stability_map(case, x, y, h, workers=workers)
        walls[workers] = time.perf_counter() - t0
        print(f"{args.n}x{args.n} map, {workers} worker(s): {walls[workers]:.1f} s, "
              f"{cells / walls[workers]:.0f} cells/s, {walls[workers] / (cells * cell):.2f} x "
              f"(cells x one cell)")
    assert np.isfinite(smap.min_damping_ratio).all()
    ok = walls[2] <= 1.0
    print(f"2-worker speed-up {walls[1] / walls[2]:.2f}; 41 x 41 on 2 workers "
          f"{walls[2]:.2f} s, target <= 1 s (issue 15; was < 60 s): {'PASS' if ok else 'FAIL'}")
    raise SystemExit(0 if ok else 1)

if __name__ == "__main__":
    main()
