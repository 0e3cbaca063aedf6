"""Benchmark: sweep throughput on 1 and 2 local workers and on Dask, and the 1000-case
Monte Carlo.

    python benchmarks/bench_sweep.py [--cases 200] [--no-dask] [--no-monte-carlo]

* Baseline, measured in the same run: the single-case time, ``simulate()`` of the full
  80 km pitch-10 descent in this process (the core benchmark's case; median of 5).
* A 200-case sweep of full 80 km descents (the first 200 draws of
  examples/sweeps/monte-carlo.toml: dispersed mass, canopy, release attitude and gust), run
  with 1 worker, then 2 local workers, then a 2-worker Dask LocalCluster. Each run starts from
  an empty folder and includes process start-up and the numba cache load in every worker.
  Reported: cases per second, parallel efficiency = rate(2) / (2 rate(1)) (target >= 80 %), and
  the per-case overhead = (wall x workers - sum of the cases' own times) / cases.
* The 1000-case Monte Carlo (examples/sweeps/monte-carlo.toml) as ``chuteviz sweep --workers 2``
  in a new process: end to end (start-up, results table, summary and figures included) and
  its case phase as the CLI reports it (issue 15's target: <= 8 s).
"""

from __future__ import annotations

import argparse
import json
import re
import statistics
import tempfile
import time
from pathlib import Path

import _numpy_env  # noqa: F401 - before numpy: it sets numpy's huge-page switch

from chuteviz.case import load_case
from chuteviz.simulation import simulate
from chuteviz.simulation.pool import available_cpus
from chuteviz.studies import load_sweep, run_sweep

REPO = Path(__file__).resolve().parents[1]
MC = REPO / "examples" / "sweeps" / "monte-carlo.toml"


def single_case_s(repeat: int = 5) -> float:
    case = load_case("pitch-10")
    simulate(case)  # compile or load the cache
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        simulate(case)
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def sweep_file(tmp: Path, n: int) -> Path:
    text = MC.read_text().replace("n = 1000", f"n = {n}")
    p = tmp / f"mc-{n}.toml"
    p.write_text(text)
    return p


def timed(spec, out: Path, **kw) -> tuple[float, float, int]:
    """(wall time of the run phase: pool start-up to last case, sum of per-case times, cases).
    Writing the table, summary and figures comes after and is timed separately."""
    res = run_sweep(spec, out, **kw)
    wall = res.wall_time_s
    rows = [json.loads(line) for line in (out / "cases.jsonl").read_text().splitlines()]
    return wall, sum(r["elapsed_s"] for r in rows), res.ran


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--cases", type=int, default=200)
    ap.add_argument("--no-dask", action="store_true")
    ap.add_argument("--no-monte-carlo", action="store_true")
    args = ap.parse_args()
    cores = available_cpus()
    print(f"CPU cores available: {cores}")
    one = single_case_s()
    print(f"baseline: single full descent (pitch-10, in-process) {one * 1e3:.1f} ms")
    with tempfile.TemporaryDirectory() as d:
        tmp = Path(d)
        spec = load_sweep(sweep_file(tmp, args.cases))
        results = {}
        for label, kw, workers in (("1 worker", {"workers": 1}, 1),
                                   ("2 workers", {"workers": 2}, 2)):
            wall, busy, n = timed(spec, tmp / label.replace(" ", "-"), **kw)
            results[label] = (wall, busy, n, workers)
        if not args.no_dask:
            from dask.distributed import LocalCluster

            with LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                              dashboard_address=None) as cluster:
                wall, busy, n = timed(spec, tmp / "dask", dask=cluster.scheduler_address)
            results["Dask LocalCluster, 2 workers"] = (wall, busy, n, 2)
        print(f"\n{args.cases}-case sweep of full 80 km descents (examples/sweeps/monte-carlo.toml"
              " dispersions)")
        print(f"{'':32s} {'wall [s]':>9s} {'cases/s':>8s} {'mean case [ms]':>15s} "
              f"{'overhead/case [ms]':>19s}")
        for label, (wall, busy, n, w) in results.items():
            over = (wall * w - busy) / n
            print(f"{label:32s} {wall:9.2f} {n / wall:8.1f} {busy / n * 1e3:15.1f} "
                  f"{over * 1e3:19.1f}")
        r1 = results["1 worker"][2] / results["1 worker"][0]
        r2 = results["2 workers"][2] / results["2 workers"][0]
        eff = r2 / (2 * r1)
        mean_case = results["1 worker"][1] / results["1 worker"][2]
        print(f"\nparallel efficiency on 2 workers: {eff:.0%} (target >= 80%)"
              + ("" if cores >= 2 else "  [only one core available: not meaningful]"))
        print(f"mean sweep case / single-case baseline: {mean_case / one:.2f} "
              "(the sweep's cases are dispersed gust cases, with metrics)")
        if "Dask LocalCluster, 2 workers" in results:
            wd = results["Dask LocalCluster, 2 workers"]
            print(f"Dask / local pool wall time: {wd[0] / results['2 workers'][0]:.2f}")
        ok = eff >= 0.8
        if not args.no_monte_carlo:
            import subprocess
            import sys

            t0 = time.perf_counter()
            out = subprocess.run([sys.executable, "-m", "chuteviz", "sweep", str(MC), "-o",
                                  str(tmp / "mc-1000"), "--workers", "2"], check=True,
                                 capture_output=True, text=True).stdout
            cli = time.perf_counter() - t0
            rows = [json.loads(line) for line in
                    (tmp / "mc-1000" / "cases.jsonl").read_text().splitlines()]
            failed = sum(r["status"] != "ok" for r in rows)
            found = re.search(r"run now in ([0-9.]+) s", out)  # the CLI's own case-phase time
            cases_wall = float(found.group(1)) if found else float("nan")
            print(f"\n1000-case Monte Carlo, chuteviz sweep --workers 2 (a new process): "
                  f"{cli:.1f} s end to end ({failed} failed), of which the cases "
                  f"{cases_wall:.1f} s (output.metrics_rate_hz = 5 Hz), the rest start-up, "
                  "results table, summary and figures")
            good = cases_wall <= 8.0
            ok &= good
            print(f"1000-case Monte Carlo cases <= 8 s (issue 15): {'PASS' if good else 'FAIL'}")
        print(f"2-worker efficiency target: {'PASS' if eff >= 0.8 else 'FAIL'}")
        raise SystemExit(0 if ok else 1)


if __name__ == "__main__":
    main()
