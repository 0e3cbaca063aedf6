"""The bad-input table of docs/reliability.md: every kind of bad input the fault campaign of
issue 13 found, run through the CLI as a user would, counted by category.

    python benchmarks/bad_inputs.py            # prints the table and PASS or FAIL

Each input must give exit code 2, one line on stderr naming the problem, and no traceback.
(The MCAP bit flips have their own script, benchmarks/fuzz_mcap.py.)
``tests/test_bad_inputs.py`` runs the same list.
"""

from __future__ import annotations

import subprocess
import sys
import tempfile
from pathlib import Path

import _bench_env  # noqa: F401 - before numpy: the environment its processes run in

REPO = Path(__file__).resolve().parents[1]


def _files(d: Path) -> dict[str, Path]:
    """The bad files the inputs below refer to, written into ``d``."""
    f = {}

    def put(name: str, data: bytes) -> None:
        f[name] = d / name
        f[name].write_bytes(data)

    sweep = b'base = "baseline"\n'
    mc = b'[monte_carlo]\nn = 10\n[monte_carlo.dispersions]\n'
    put("latin1.toml", 'base = "baseline"\nname = "caf\u00e9"\n'.encode("latin-1"))
    put("utf16.toml", 'base = "baseline"\n'.encode("utf-16"))
    put("set5.toml", sweep + b"set = 5\n")
    put("metrics-str.toml", sweep + b'metrics = "x"\n')
    put("high-inf.toml", sweep + mc + b'"payload.mass_kg" = { distribution = "uniform", '
                                       b'low = 1.0, high = inf }\n')
    put("mean-nan.toml", sweep + mc + b'"payload.mass_kg" = { distribution = "normal", '
                                       b'mean = nan, std = 1.0 }\n')
    put("n-huge.toml", sweep + b"[monte_carlo]\nn = 1000000000000\n[monte_carlo.dispersions]"
                               b'\n"payload.mass_kg" = { distribution = "normal", mean = 1000.0,'
                               b" std = 1.0 }\n")
    put("metric-negative.toml", sweep + b'[grid]\n"payload.mass_kg" = [1000.0]\n[metrics]\n'
                                        b"settle_threshold_deg_s = -1.0\n")
    put("empty.mcap", b"")
    put("ok.toml", sweep + b'[grid]\n"payload.mass_kg" = [1000.0]\n')
    put("mc-copies.toml", sweep + b"[monte_carlo]\nn = 10\n")
    put("mc-negative.toml", sweep + mc + b'"payload.mass_kg" = { distribution = "normal", '
                                         b"mean = 300.0, std = 200.0 }\n")
    put("thrust.csv", b"# source: test\nalpha_deg,c_t,c_n\n0,-0.6,0\n180,0.6,0\n")
    (d / "folder.csv").mkdir()
    put("binary.toml", bytes(range(256)))
    head = b"time_s,gyro_x_rad_s,gyro_y_rad_s,gyro_z_rad_s,pressure_pa\n"
    put("sensors-nan.csv", head + b"0,0.1,0.2,0.3,101000\n0.005,nan,0.2,0.3,\n")
    put("sensors-back.csv", head + b"0,0.1,0.2,0.3,101000\n-0.005,0.1,0.2,0.3,\n")
    put("sensors-psi.csv", head.replace(b"pressure_pa", b"pressure_psi") + b"0,0.1,0.2,0.3,14.7\n")
    put("logger.csv", b"t_ms,gx,gy,gz\n0,1,2,3\n5,1,2,3\n")
    put("dps.toml", b'[time]\ncolumn = "t_ms"\nunit = "ms"\n[gyro]\ncolumns = ["gx", "gy", '
                    b'"gz"]\nunit = "dps"\n')
    put("gyro-x.toml", b'[time]\ncolumn = "t_ms"\nunit = "ms"\n[gyro]\ncolumns = ["gyro_x", '
                       b'"gy", "gz"]\nunit = "deg/s"\n')
    put("grade-negative.toml", b'base = "mems"\n[gyro]\nbias = -1.0\n')
    put("semicolons.csv", b"time_s;altitude_m\n0;1000\n1;990\n")
    return f


def inputs(d: Path) -> list[tuple[str, list[str], str]]:
    """(category, argv, words the one line must contain)."""
    f = _files(d)
    log = d / "ok.mcap"
    return [
        ("case and sweep files", ["sweep", f["latin1.toml"], "-o", d / "o1"], "UTF-8"),
        ("case and sweep files", ["sweep", f["utf16.toml"], "-o", d / "o2"], "UTF-8"),
        ("case and sweep files", ["simulate", f["binary.toml"]], "UTF-8"),
        ("case and sweep files", ["stability", log], "MCAP log"),
        ("case and sweep files", ["sweep", f["set5.toml"], "-o", d / "o3"], "must be a table"),
        ("case and sweep files", ["sweep", f["metrics-str.toml"], "-o", d / "o4"],
         "must be a table"),
        ("case and sweep files", ["sweep", f["high-inf.toml"], "-o", d / "o5"], "finite"),
        ("case and sweep files", ["sweep", f["mean-nan.toml"], "-o", d / "o6"], "finite"),
        ("case and sweep files", ["sweep", f["n-huge.toml"], "-o", d / "o7"], "more than"),
        ("case and sweep files", ["sweep", f["metric-negative.toml"], "-o", d / "o8"], "> 0"),
        ("case and sweep files", ["sweep", f["mc-copies.toml"], "-o", d / "o10"],
         "identical runs"),
        ("case and sweep files", ["sweep", f["mc-negative.toml"], "-o", d / "o11"],
         "use a truncated-normal"),
        ("case values", ["simulate", "baseline", "--set", f"canopy.aero={f['thrust.csv']}"],
         "must be > 0"),
        ("case values", ["simulate", "baseline", "--set", "canopy.diameter_m=1e300"],
         "beyond any physical"),
        ("case values", ["simulate", "baseline", "--set", "solver.output_rate_hz=1e14"],
         "output_rate_hz"),
        ("case values", ["simulate", "baseline", "--set", "solver.max_step_s=1e9"],
         "must be at most 60 s"),
        ("case values", ["simulate", "baseline", "--set", "canopy.aero=/etc/passwd"],
         "not a row of column names"),
        ("case values", ["simulate", "baseline", "--set", "wind.altitude_m=[0, 90000]",
                         "--set", "wind.east_m_s=[0, 1500]", "--set", "wind.north_m_s=[0, 0]"],
         "no measured wind is faster"),
        ("CLI arguments", ["stability", "baseline", "--altitudes-km", "0:80:1e12"],
         "more than"),
        ("CLI arguments", ["view", log, "--at", "nan", "--screenshot", d / "x.png"], "finite"),
        ("CLI arguments", ["view", log, "--at", "1e9", "--screenshot", d / "y.png"],
         "after the end of every run"),
        ("CLI arguments", ["resonance", "pitch-10", "--strouhal", "inf"], "finite"),
        ("CLI arguments", ["stability", "baseline", "--map", "payload.mass_kg=1000:1600:3",
                           "canopy.trailing_distance_m=40:80:3", "--workers", "0"],
         "at least 1"),
        ("CLI arguments", ["sweep", f["ok.toml"], "-o", d / "o9", "--dask", "not-an-address"],
         "not a Dask address"),
        ("CLI arguments", ["view", log, "--connect", "not a url"], "expected rerun+http"),
        ("CLI arguments", ["view", log, "-o", d / "picture.png"], "use --screenshot"),
        ("CLI arguments", ["stability", "baseline", "--map", "payload.mass_kg=1000:1600:3",
                           "initial.pitch_deg=0:20:3"], "do not depend on it"),
        ("hangs", ["simulate", "baseline", "--connect", "rerun+http://127.0.0.1:1/proxy"],
         "no viewer answers"),
        ("hangs", ["view", log, "--connect", "rerun+http://127.0.0.1:1/proxy"],
         "no viewer answers"),
        ("hangs", ["simulate", "baseline", "--set", "initial.altitude_m=1500", "--live",
                   "--display-for-test", ":99"], "could not start"),
        ("output targets", ["export", log, "-o", log / "x.csv"], "is a file, not a folder"),
        ("output targets", ["export", log, "-o", "/proc/chuteviz-read-only/x.csv"],
         "cannot write"),
        ("output targets", ["export", log, "-o", d / "folder.csv", "--force"],
         "is a folder, not a file"),
        ("logs", ["view", log, "--overlay", f["semicolons.csv"], "-o", d / "s.rrd"],
         "separated by semicolons"),
        ("logs", ["info", f["empty.mcap"]], "empty"),
        ("sensor logs", ["sensors", f["sensors-nan.csv"]], "gyro_x_rad_s', line 3"),
        ("sensor logs", ["sensors", f["sensors-back.csv"]], "never decrease"),
        ("sensor logs", ["sensors", f["sensors-psi.csv"]], "unknown column 'pressure_psi'"),
        ("sensor logs", ["sensors", f["logger.csv"], "--mapping", f["dps.toml"]],
         "gyro.unit: unknown unit 'dps'"),
        ("sensor logs", ["sensors", f["logger.csv"], "--mapping", f["gyro-x.toml"]],
         "no column 'gyro_x'"),
        ("sensor logs", ["simulate", "baseline", "--sensors", f["grade-negative.toml"],
                         "--sensors-csv", d / "s.csv"], "gyro.bias"),
        ("sensor logs", ["reconstruct", f["sensors-back.csv"], "-o", d / "r.mcap"],
         "needs --case CASE"),
        ("sensor logs", ["compare", log, log, "-o", d / "cmp", "--bands", "3000"],
         "--bands 3000: give at least two altitudes"),
        ("logs", ["export", f["empty.mcap"], "-o", d / "e.csv"], "empty"),
        ("logs", ["resonance", d / "first-second.mcap"], "holds no samples"),
        ("logs", ["view", d / "first-second.mcap", "-o", d / "f.rrd"], "holds no samples"),
    ]


def run_one(argv, timeout_s: float = 120.0) -> tuple[int, str]:
    """Run ``chuteviz argv``. ``--display-for-test X`` (not a chuteviz flag) runs it with
    DISPLAY=X: a display the viewer cannot open."""
    import os

    argv = [str(a) for a in argv]
    env = dict(os.environ)
    if "--display-for-test" in argv:
        i = argv.index("--display-for-test")
        env["DISPLAY"] = argv[i + 1]
        env.pop("WAYLAND_DISPLAY", None)
        argv = argv[:i] + argv[i + 2:]
    r = subprocess.run([sys.executable, "-m", "chuteviz", *argv], cwd=REPO, env=env,
                       capture_output=True, text=True, timeout=timeout_s)
    return r.returncode, r.stderr


def prepare(d: Path) -> None:
    """The one good log some inputs point at, and the start of it a run killed within its
    first simulated second leaves: up to its first chunk."""
    from mcap.reader import make_reader

    run_one(["simulate", "baseline", "--set", "initial.altitude_m=1500", "--set",
             "initial.velocity_m_s=[0,0,7]", "-o", d / "ok.mcap"])
    with open(d / "ok.mcap", "rb") as f:
        first = make_reader(f).get_summary().chunk_indexes[0].chunk_start_offset
    (d / "first-second.mcap").write_bytes((d / "ok.mcap").read_bytes()[:first])


def judge(code: int, err: str, words: str) -> str:
    lines = [ln for ln in err.strip().splitlines() if not ln.startswith("warning:")]
    if "Traceback" in err:
        return "traceback"
    if code == 2 and len(lines) == 1 and words.lower() in lines[0].lower():
        return "one-line"
    return "other"


def main() -> int:
    _bench_env.announce("bad_inputs", "15 s")
    import argparse

    argparse.ArgumentParser(description=__doc__.splitlines()[0]).parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        d = Path(tmp)
        prepare(d)
        table: dict[str, dict[str, int]] = {}
        bad = []
        for cat, argv, words in inputs(d):
            code, err = run_one(argv)
            kind = judge(code, err, words)
            row = table.setdefault(cat, {"tried": 0, "one-line": 0, "traceback": 0, "other": 0})
            row["tried"] += 1
            row[kind] += 1
            if kind != "one-line":
                bad.append((cat, " ".join(map(str, argv)), err.strip()[-300:]))
    print("| category | tried | one-line errors | tracebacks | other |")
    print("|---|---|---|---|---|")
    for cat, r in table.items():
        print(f"| {cat} | {r['tried']} | {r['one-line']} | {r['traceback']} | {r['other']} |")
    for cat, argv, err in bad:
        print(f"  {cat}: chuteviz {argv}\n    {err}")
    ok = not bad
    print("PASS" if ok else "FAIL", "(target: every input a one-line error, exit 2)")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
