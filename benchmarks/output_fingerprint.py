"""Record every output column of seven runs, or compare them with a recording: the check that
a speed-up left the numbers bit-identical.

    python benchmarks/output_fingerprint.py --save before.npz     # on the old code
    python benchmarks/output_fingerprint.py --compare before.npz  # on the new code

The runs: pitch-10, coning-trim15, gust-25-cross, gust-1-single, msl-mars, droptest-ringsail,
and pitch-10 through a wind profile with severe Dryden turbulence (both wind tables). For each
run, ``--compare`` prints "identical" or how many columns differ and the largest difference
relative to the column's largest magnitude; it exits 1 if any differs. Kernel changes in
issue 15 were checked this way (identical on all seven).
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

import chuteviz
from chuteviz.physics.outputs import OUTPUT_NAMES

RUNS = {
    "pitch-10": ("pitch-10", {}),
    "coning-trim15": ("coning-trim15", {}),
    "gust-25-cross": ("gust-25-cross", {}),
    "gust-1-single": ("gust-1-single", {}),
    "msl-mars": ("msl-mars", {}),
    "droptest": ("droptest-ringsail", {}),
    "wind-turbulence": ("pitch-10", {
        "wind.altitude_m": [0.0, 30000.0, 90000.0], "wind.east_m_s": [3.0, 40.0, 10.0],
        "wind.north_m_s": [0.0, -5.0, 2.0], "wind.turbulence.intensity": "severe",
        "wind.turbulence.seed": 3}),
}


def record() -> dict[str, np.ndarray]:
    out = {}
    for label, (preset, overrides) in RUNS.items():
        traj = chuteviz.simulate(chuteviz.load_case(preset, overrides))
        for name in OUTPUT_NAMES:
            out[f"{label}/{name}"] = np.asarray(traj[name])
    return out


def compare(ref: dict[str, np.ndarray], new: dict[str, np.ndarray]) -> bool:
    same = True
    for label in RUNS:
        diffs = []
        for name in OUTPUT_NAMES:
            a, b = ref.get(f"{label}/{name}"), new[f"{label}/{name}"]
            if a is None or a.shape != b.shape:
                diffs.append((np.inf, name))
            elif not np.array_equal(a, b, equal_nan=True):
                scale = np.nanmax(np.abs(a)) or 1.0
                diffs.append((float(np.nanmax(np.abs(a - b))) / scale, name))
        if diffs:
            same = False
            worst = max(diffs)
            print(f"{label:<16} {len(diffs)} columns differ; worst {worst[1]} "
                  f"(relative {worst[0]:.2g})")
        else:
            print(f"{label:<16} identical")
    return same


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    g = ap.add_mutually_exclusive_group(required=True)
    g.add_argument("--save", type=Path, metavar="FILE.npz")
    g.add_argument("--compare", type=Path, metavar="FILE.npz")
    args = ap.parse_args()
    if args.save and args.save.exists():  # both checked before the seven runs
        raise SystemExit(f"{args.save} exists; remove it or choose another name")
    if args.compare and not args.compare.is_file():
        raise SystemExit(f"{args.compare}: no such recording; make one with --save on the "
                         "code to compare against")
    new = record()
    if args.save:
        np.savez(args.save, **new)
        print(f"wrote {args.save} ({len(RUNS)} runs x {len(OUTPUT_NAMES)} columns)")
        return 0
    with np.load(args.compare) as f:
        ref = {k: f[k] for k in f.files}
    ok = compare(ref, new)
    print("PASS: bit-identical" if ok else "FAIL: outputs changed")
    return 0 if ok else 1


if __name__ == "__main__":
    raise SystemExit(main())
