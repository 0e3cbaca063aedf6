"""Command-line interface: parse, call the library, print.

Every user error (a :class:`~chuteviz.errors.ChutevizError`) is printed as one line on
stderr with exit code 2; nothing here decides physics or formats files.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from typing import Sequence

from chuteviz import __version__
from chuteviz._aot.build import ANALYSIS, RUN
from chuteviz.case import EQUATION_FORMS, STROUHAL_MAX, load_case, preset_names
from chuteviz.cli.format import (
    ProgressPrinter,
    RunProgress,
    building_notice,
    compile_kernels,
    format_summary,
)
from chuteviz.errors import ChutevizError, OutputExistsError

#: ``chuteviz info`` exit codes for a log it could read but that is not whole (2 is an error).
EXIT_TRUNCATED = 3
EXIT_DAMAGED = 4
NO_FIGURES = "  no figures: matplotlib is not installed (pip install -e '.[plots]')"


def _count(n: int, noun: str) -> str:
    """``n`` and ``noun``, plural unless n is 1."""
    return f"{n} {noun}{'' if n == 1 else 's'}"


def _set_keys(args) -> set[str]:
    """The case keys the command's ``--set KEY=VALUE`` options name."""
    from chuteviz.case import parse_assignment

    return {parse_assignment(a)[0] for a in args.set or ()}


def _warn_name(flag: str, path: str, suffix: str, what: str, readers: str) -> None:
    """Warn of an output whose name other tools will not recognise: it is ``what``
    whatever its name, and ``readers`` open such files by ``suffix``."""
    from pathlib import Path

    if Path(path).suffix.lower() != suffix and not Path(path).is_dir():  # a folder is refused
        print(f"warning: {flag} {path}: the {what} whatever its name; {readers} by the "
              f"{suffix} extension", file=sys.stderr)


def cmd_cases(args) -> int:
    names = preset_names()
    width = max(len(n) for n in names)
    for name in names:
        case = load_case(name)
        print(f"{name:<{width}}  {case.description}")
    return 0


#: The rate of the samples ``simulate -o`` keeps in memory for its summary [Hz]; the log
#: gets every sample at the case's output rate.
SUMMARY_RATE_HZ = 20.0


def cmd_simulate(args) -> int:
    from pathlib import Path

    from chuteviz.cli import args as cli_args
    from chuteviz.simulation import simulate

    case = load_case(args.case, overrides=args.set, equations=args.equations)
    case, grade = _sensors_for(case, args)
    if args.compression is not None and not args.output:
        raise ChutevizError("--compression applies to a log (-o FILE.mcap)")
    if args.chunk_s is not None and not (args.output or args.live or args.connect):
        raise ChutevizError("--chunk-s applies to a log (-o FILE.mcap) or a live viewer "
                            "(--live, --connect)")
    chunk_s = 1.0 if args.chunk_s is None else args.chunk_s
    cli_args.finite(str(chunk_s), "--chunk-s", low=1e-3)
    sinks = []
    if args.connect:
        cli_args.viewer_url(args.connect)
    if args.live or args.connect:
        from chuteviz.viewer import RerunLiveSink, has_display

        if args.live and not args.connect and not has_display():
            raise ChutevizError("--live needs a display to open the viewer; use --connect URL "
                                "to send to a running viewer, or -o FILE.mcap and view it later")
        _warn_bind(args.bind)
        sinks.append(RerunLiveSink(connect=args.connect, bind=args.bind))
    if args.output:
        from chuteviz.telemetry import McapWriter

        extra = {}
        if Path(args.case).is_file():
            extra[f"source/{Path(args.case).name}"] = Path(args.case).read_bytes()
        sinks.append(McapWriter(args.output, overwrite=args.force,
                                compression=args.compression or "lz4", attachments=extra))
    if args.output:
        _warn_name("-o", args.output, ".mcap", "log is MCAP", "Foxglove and Rerun open logs")
    if grade is not None:   # claimed before the run: a refusal costs no integration
        from chuteviz.overwrite import claim

        claim([f for f in (args.sensors_csv, args.sensors_mcap) if f], overwrite=args.force)
        if args.sensors_csv:
            _warn_name("--sensors-csv", args.sensors_csv, ".csv", "sensor log is CSV",
                       "spreadsheets open tables")
        if args.sensors_mcap:
            _warn_name("--sensors-mcap", args.sensors_mcap, ".mcap", "sensor log is a ROS 2 "
                       "MCAP bag", "Foxglove and 'chuteviz sensors' read bags")
    _warn_step_count(case)
    compile_kernels(args.kernels)
    # on a terminal, a run that takes more than 2 s shows its progress; segments of 10 s
    # when nothing else asks for segments (they do not change the steps or the numbers)
    progress = RunProgress(case.name) if sys.stderr.isatty() else None
    segment_s = chunk_s if sinks else (10.0 if progress else None)
    # a log holds every sample; memory holds 20 Hz of them, for the summary (docs/telemetry.md)
    try:
        traj = simulate(case, sinks=sinks,
                        retain_hz=SUMMARY_RATE_HZ if args.output and grade is None else None,
                        segment_s=segment_s, progress=progress)
    finally:
        if progress is not None:
            progress.done()
    print(format_summary(traj))
    if args.output:
        n = traj.metadata.get("samples_streamed", len(traj))
        print(f"  telemetry               {args.output} ({n} samples per channel)")
    if grade is not None:
        _write_sensor_logs(traj, grade, case, args)
    return 0


def _write_sensor_logs(traj, grade, case, args) -> None:
    """What the run's instruments would have logged, to --sensors-csv and --sensors-mcap."""
    from chuteviz import sensors

    log = sensors.synthesize(traj, grade)
    counts = ", ".join(f"{s} {log.count(s)}" for s in log.streams)
    label = f"sensors ({grade.name})"
    if args.sensors_csv:
        sensors.write_csv(log, args.sensors_csv, overwrite=args.force)
        print(f"  {label:<24}{args.sensors_csv} ({counts} samples)")
    if args.sensors_mcap:
        from chuteviz.epoch import epoch_ns
        from chuteviz.sensors import ros2

        ros2.write(log, args.sensors_mcap, epoch_ns=epoch_ns(case.epoch_utc),
                   overwrite=args.force)
        print(f"  {label:<24}{args.sensors_mcap} (ROS 2 bag: /imu, /fix, /pressure)")


def _sensors_for(case, args):
    """The case to run and the sensor grade when ``simulate`` writes a sensor log
    (``--sensors-csv``): the grade is ``--sensors`` or the case's ``sensors.grade``, and the
    run's output rate is raised to the fastest instrument's, so that the truth the sensors
    sample is the run's own samples (docs/reconstruction.md)."""
    if args.sensors and not (args.sensors_csv or args.sensors_mcap):
        raise ChutevizError("--sensors needs --sensors-csv FILE.csv or --sensors-mcap "
                            "FILE.mcap: the file the sensor log is written to")
    if not (args.sensors_csv or args.sensors_mcap):
        return case, None
    from chuteviz.sensors import load_grade

    spec = args.sensors or case.sensors.grade
    if not spec:
        raise ChutevizError(f"--sensors-{'csv' if args.sensors_csv else 'mcap'}: case "
                            f"'{case.name}' has no sensors.grade; give "
                            "--sensors mems (or tactical, or a grade TOML file)")
    grade = load_grade(spec)
    if args.sensors_mcap and (any(case.sensors.imu_mounting_euler_zyx_deg)
                              or any(case.sensors.imu_position_m)):
        raise ChutevizError(f"--sensors-mcap {args.sensors_mcap}: a ROS 2 bag does not carry "
                            "the IMU's mounting and position (case sensors.imu_*); write the "
                            "sensor log with --sensors-csv, whose header does")
    fastest = max(grade.gyro.rate_hz, grade.accel.rate_hz, grade.baro.rate_hz,
                  grade.gps.rate_hz)
    over = {"sensors.grade": spec}
    if case.solver.output_rate_hz < fastest:
        over["solver.output_rate_hz"] = fastest
    return case.with_overrides(over), grade


#: ``simulate`` warns when ``solver.max_step_s`` forces at least this many steps (the
#: presets take about 3,000; 10 million take tens of seconds here).
MANY_STEPS = 1e7


def _warn_step_count(case) -> None:
    """Warn before a run whose ``solver.max_step_s`` alone makes the integration long: the
    steps are at least the descent time over the largest step (here its estimate)."""
    from chuteviz.simulation.run import expected_descent_s

    s = case.solver
    steps = expected_descent_s(case) / s.max_step_s
    if steps > MANY_STEPS:
        print(f"warning: solver.max_step_s = {s.max_step_s:g} s means about {steps:.1e} "
              "steps or more over the expected descent (the presets take about 3,000); the "
              "step adapts to the dynamics within solver.rtol and atol, so a largest step of "
              "0.01-1 s is usual. Ctrl-C stops the run", file=sys.stderr, flush=True)


def _warn_bind(bind: str) -> None:
    from chuteviz.viewer.headless import is_loopback

    if not is_loopback(bind):
        print(f"warning: --bind {bind}: the viewer will accept connections from other "
              "machines, with no authentication; anyone who reaches it can read and send "
              "recordings", file=sys.stderr)


def _bind_option(p: argparse.ArgumentParser) -> None:
    p.add_argument("--bind", default="127.0.0.1", metavar="ADDRESS",
                   help="address a viewer started here listens on (default 127.0.0.1: this "
                        "machine only; 0.0.0.0 exposes it to the network)")


def _check_view_names(output: str | None, screenshot: str | None) -> None:
    """Refuse a name that promises the other file (a picture from -o, anything but a PNG
    from --screenshot); warn of a recording Rerun will not recognise by its name."""
    from pathlib import Path

    if screenshot is not None and Path(screenshot).suffix.lower() != ".png":
        raise ChutevizError(f"--screenshot {screenshot}: the screenshot is a PNG; name it "
                            f"{Path(screenshot).with_suffix('.png')}")
    if output is None:
        return
    suffix = Path(output).suffix.lower()
    if suffix in (".png", ".jpg", ".jpeg"):
        raise ChutevizError(f"-o {output}: -o writes the Rerun recording (.rrd); for a "
                            f"picture, use --screenshot {Path(output).with_suffix('.png')}")
    _warn_name("-o", output, ".rrd", "recording is .rrd",
               "the Rerun viewer opens recordings")


def cmd_view(args) -> int:
    from chuteviz.cli import args as cli_args
    from chuteviz.viewer import replay

    _warn_bind(args.bind)
    _check_view_names(args.output, args.screenshot)
    if args.at is not None:
        cli_args.finite(str(args.at), "--at", low=0.0)
        if args.screenshot is None:
            raise ChutevizError("--at applies to --screenshot (the time the picture shows); "
                                "a recording or viewer opens with the whole run, and its "
                                "time panel moves the cursor")
    if args.connect:
        cli_args.viewer_url(args.connect)
    result = replay(args.files, args.overlay, output=args.output, screenshot=args.screenshot,
                    connect=args.connect, serve_web=args.serve_web, overwrite=args.force,
                    at_time_s=args.at, bind=args.bind)
    for w in result.warnings:
        print(f"warning: {w}", file=sys.stderr)
    if result.message:
        print(result.message + ("; press Ctrl-C to stop" if args.serve_web else ""), flush=True)
    if args.serve_web:
        try:
            while True:
                time.sleep(3600)
        except KeyboardInterrupt:
            pass
        finally:
            result.close()
    return 0


def cmd_demo(args) -> int:
    from chuteviz.cli.demo import run_demo

    run_demo(args.recordings, viewer=not args.no_viewer, overwrite=args.force)
    return 0


def cmd_resonance(args) -> int:
    from pathlib import Path

    from chuteviz.analysis import resonance as ra
    from chuteviz.reports.resonance import write_outputs
    from chuteviz.simulation import simulate

    if args.strouhal is not None:
        from chuteviz.cli import args as cli_args

        if cli_args.finite(str(args.strouhal), "--strouhal", positive=True) > STROUHAL_MAX:
            raise ChutevizError(f"--strouhal: must be in (0, {STROUHAL_MAX:g}] (got "
                                f"{args.strouhal:g}); parachute wakes shed at St of about "
                                "0.1-0.3 (seed IV.B)")
    if args.band and any(not b > 0 for b in args.band):
        raise ChutevizError(f"--band: thresholds must be > 0 % (got "
                            f"{', '.join(f'{b:g}' for b in args.band)})")
    fixed = _set_keys(args)
    for flag, key, given in (("--strouhal", "resonance.strouhal", args.strouhal),
                             ("--band", "resonance.bands_pct", args.band)):
        if given and key in fixed:
            raise ChutevizError(f"{flag} and --set {key} set the same thing; give one of them")
    if args.output:   # refuse an existing output before the work, not after it
        from chuteviz.overwrite import claim_folder
        from chuteviz.reports.resonance import OUTPUT_FILES

        claim_folder(args.output, OUTPUT_FILES, overwrite=args.force)
    from chuteviz.telemetry import is_mcap_file

    if Path(args.source).suffix.lower() == ".mcap" or is_mcap_file(args.source):
        from chuteviz.telemetry import damage_summary, read_mcap

        traj = read_mcap(args.source)
        if damage_summary(traj):
            print(f"warning: {damage_summary(traj)}", file=sys.stderr)
        if args.set or args.equations:
            raise ChutevizError("--set and --equations apply to cases, not to a recorded log")
    else:
        case = load_case(args.source, overrides=args.set, equations=args.equations)
        compile_kernels(args.kernels)
        traj = simulate(case)
    report = ra.resonance_report(traj, strouhal=args.strouhal,
                        thresholds_pct=args.band or None, source=args.source)
    print(f"{traj.case.name}: vortex-shedding resonance, St = {report.inputs.strouhal:g}, "
          f"f_n by {report.inputs.model}")
    for line in report.verdict():
        print(f"  {line}")
    if args.output:
        files = write_outputs(report, traj, args.output, overwrite=args.force)
        pngs = [k for k in files if k.endswith("_png")]
        print(f"  wrote {len(files)} files to {args.output} (report.md, CSV tables, "
              + (f"{len(pngs)} figures, " if pngs else "") + "resonance.rrd)")
        if not pngs:
            print(NO_FIGURES)
    return 0


def _warn_dask(address: str) -> None:
    """Dask's protocol is pickle: whoever can reach a plain tcp:// scheduler can run code on
    it and on this machine. tls:// with a Dask security configuration is the safe way."""
    from urllib.parse import urlsplit

    from chuteviz.viewer.headless import is_loopback

    parts = urlsplit(address if "://" in address else f"tcp://{address}")
    try:
        port = parts.port
    except ValueError:
        port = None
    if parts.scheme not in ("tcp", "tls", "inproc", "ucx", "ws", "wss") or not parts.hostname \
            or (port is None and parts.scheme in ("tcp", "tls")):
        raise ChutevizError(f"--dask {address}: not a Dask address; give e.g. "
                            "tcp://127.0.0.1:8786 or tls://scheduler:8786")
    if parts.scheme == "tcp" and not is_loopback(parts.hostname or ""):
        print(f"warning: --dask {address}: plain tcp:// is unauthenticated pickle; anyone who "
              "reaches the scheduler can run code on it and here. Use tls:// with a Dask "
              "security configuration (docs/sweeps.md)", file=sys.stderr)


def cmd_sweep(args) -> int:
    from chuteviz.simulation.pool import available_cpus
    from chuteviz.studies import load_sweep, run_sweep

    spec = load_sweep(args.file, args.set)
    if args.workers is not None and args.workers < 1:
        raise ChutevizError(f"--workers: must be at least 1 (got {args.workers})")
    if args.workers is not None and args.dask:
        raise ChutevizError("--workers applies to the local pool; a Dask scheduler runs the "
                            "cases on its own workers (size the cluster instead)")
    workers = args.workers or available_cpus()
    if args.dask:
        _warn_dask(args.dask)
    workers = min(workers, max(spec.n_cases, 1))   # no idle worker started
    where = f"Dask scheduler {args.dask}" if args.dask else _count(workers, "local worker")
    print(f"{spec.name}: {_count(spec.n_cases, 'case')} on {where} -> {args.output}",
          flush=True)
    compile_kernels(args.kernels)   # the runs, their logs and the cases' linear crossing
    try:
        res = run_sweep(spec, args.output, workers=workers, dask=args.dask,
                        save_mcap=True if args.save_mcap else None, force=args.force,
                        progress=ProgressPrinter())
    except KeyboardInterrupt:
        print(f"chuteviz: interrupted; finished cases are kept in {args.output}; run the same "
              "command again to resume", file=sys.stderr)
        return 130
    for w in res.warnings[:5]:
        print(f"warning: {w}", file=sys.stderr)
    if len(res.warnings) > 5:
        print(f"warning: ... {len(res.warnings) - 5} more journal lines skipped", file=sys.stderr)
    earlier = len(res.rows) - res.ran
    print(f"  {_count(len(res.rows), 'case')} ({res.ran} run now in {res.wall_time_s:.1f} s"
          + (f", {earlier} from an earlier run" if earlier else "") + f"), "
          f"{len(res.failed)} failed")
    for r in res.failed[:5]:
        print(f"  case {r['case']} failed: {r['error']}")
    if len(res.failed) > 5:
        print(f"  ... {len(res.failed) - 5} more failures in results.csv")
    names = ", ".join(p.name for p in res.files.values())
    print(f"  wrote {names}")
    if res.rows and len(res.failed) == len(res.rows):
        raise ChutevizError(f"every case failed (the first: {res.failed[0]['error']}); the "
                            f"journal and results.csv in {args.output} list them all")
    return 0


def cmd_stability(args) -> int:
    import numpy as np

    from chuteviz.analysis import stability as st
    from chuteviz.cli.args import km_band, km_grid, map_axis
    from chuteviz.reports import stability as sa

    case = load_case(args.case, overrides=args.set, equations=args.equations)
    altitudes = km_grid(args.altitudes_km, "--altitudes-km") if args.altitudes_km else None
    if args.output:   # refuse an existing output before the work, not after it
        from chuteviz.overwrite import claim_folder

        claim_folder(args.output, sa.MAP_FILES if args.map else sa.PROFILE_FILES,
                     overwrite=args.force)
    compile_kernels(("linear",))
    if args.map:
        x, y = (map_axis(a) for a in args.map)
        fixed = _set_keys(args)
        for key in (x.key, y.key):
            if key in fixed:
                raise ChutevizError(f"--set {key} and --map {key}: the map's values would "
                                    "replace the set one; drop one of them")
        band = km_band(args.band_km, "--band-km") if args.band_km else None
        t0 = time.perf_counter()
        if args.workers is not None and args.workers < 1:
            raise ChutevizError(f"--workers: must be at least 1 (got {args.workers})")
        from chuteviz.simulation.pool import available_cpus
        from chuteviz.studies.run import SweepProgress

        workers = args.workers or available_cpus()
        show = ProgressPrinter()
        smap = st.stability_map(case, x, y, altitudes, band, workers=workers,
                                progress=lambda done, total: show(SweepProgress(
                                    f"{case.name} map", total, done, 0, 0,
                                    time.perf_counter() - t0, final=done == total)))
        wall = time.perf_counter() - t0
        cross = smap.crossing_altitude_m
        print(f"{case.name}: stability map {x.key} x {y.key}, {cross.size} cells x "
              f"{len(smap.altitude_m)} altitudes in {wall:.1f} s ({case.equations} equations)")
        print(f"  least damping ratio in the band: {np.nanmin(smap.min_damping_ratio):.3f} to "
              f"{np.nanmax(smap.min_damping_ratio):.3f}; unstable cells: "
              f"{int(np.isfinite(cross).sum())} of {cross.size}")
        if args.output:
            files = sa.write_map_outputs(smap, args.output, overwrite=args.force, elapsed_s=wall)
            print(f"  wrote {', '.join(p.name for p in files.values())} to {args.output}")
            if "figure" not in files:
                print(NO_FIGURES)
        return 0
    for given, flag, why in ((args.band_km, "--band-km", "the profile reports every band"),
                             (args.workers, "--workers", "the profile runs in one process")):
        if given is not None:
            raise ChutevizError(f"{flag} applies to --map ({why})")
    profile = st.stability_modes(case, altitudes)
    print(f"{case.name}: linear modes about steady descent ({case.equations} equations)")
    for line in sa.verdict(profile):
        print(f"  {line}")
    if args.output:
        from chuteviz.simulation import simulate

        compile_kernels(("dynamics",))
        traj = simulate(case)
        files = sa.write_profile_outputs(profile, traj, args.output, overwrite=args.force)
        print(f"  wrote {', '.join(p.name for p in files.values())} to {args.output}")
        if "figure" not in files:
            print(NO_FIGURES)
    return 0


def cmd_info(args) -> int:
    from chuteviz.telemetry import info

    log = info(args.file)
    print(log.format())
    return 0 if log.complete else EXIT_DAMAGED if log.damaged else EXIT_TRUNCATED


def cmd_sensors(args) -> int:
    from chuteviz import sensors

    log = _sensor_logs(args)
    t0, t1 = log.span_s()
    print(f"{' + '.join(map(str, args.files))}: {log.name}")
    if log.source:
        print(f"  source                  {log.source}")
    print(f"  span                    {t0:.3f} to {t1:.3f} s ({t1 - t0:.1f} s)")
    for stream, cols in log.streams.items():
        period = sensors.nominal_period_s(cols["time_s"])
        rate = f"{1 / period:.4g} Hz" if period == period else "one sample"
        extra = " (with velocity)" if stream == "gps" and "gps_vel_n_m_s" in cols else ""
        print(f"  {stream:<24}{log.count(stream)} samples, {rate}{extra}")
    print("  imu mounting            " + ", ".join(f"{v:g}" for v in
                                                   log.imu_mounting_euler_zyx_deg)
          + " deg (z-y-x); position " + ", ".join(f"{v:g}" for v in log.imu_position_m)
          + " m")
    for f in sensors.check(log):
        print(f"warning: {f.message}", file=sys.stderr)
    return 0


def _sensor_logs(args):
    """The command's sensor files, read (through ``--mapping``) and merged into one log."""
    from chuteviz import sensors
    from chuteviz.sensors.log import merge

    return merge((sensors.read_sensor_log(f, args.mapping) for f in args.files), args.files)


def cmd_reconstruct(args) -> int:
    import numpy as np

    from chuteviz import reconstruction as rc
    from chuteviz import sensors
    from chuteviz.reports.reconstruction import write_overlay_csv

    settings = {}
    if args.case:
        from chuteviz.simulation.packing import atmosphere_for, gravity_for

        case = load_case(args.case)
        settings.update(gravity_m_s2=gravity_for(case), ground_height_m=case.ground_elevation_m,
                        atmosphere=atmosphere_for(case))
        if case.sensors.grade and not args.sensors:
            settings["grade"] = case.sensors.grade
    if args.sensors:
        settings["grade"] = args.sensors
    from pathlib import Path

    from chuteviz.overwrite import claim

    as_log = Path(args.output).suffix.lower() == ".mcap"
    if as_log and not args.case:
        raise ChutevizError(f"-o {args.output}: a reconstruction log needs --case CASE, the "
                            "tested system (its geometry places the canopy and the CG, and "
                            "its atmosphere gives the air data); without one, write the "
                            "angles as an overlay CSV (-o recon.csv)")
    claim([args.output], overwrite=args.force)
    log = _sensor_logs(args)
    for f in sensors.check(log):
        print(f"warning: {f.message}", file=sys.stderr)
    est = rc.reconstruct(log, rc.Settings(**settings))
    ev = est.events
    name = log.name + ", reconstructed"
    if as_log:
        from chuteviz.telemetry import write_reconstruction_mcap

        traj, extra = rc.as_run(est, case)
        write_reconstruction_mcap(traj, extra, rc.describe(est, args.files, args.case),
                                  args.output, overwrite=args.force)
    else:
        _warn_name("-o", args.output, ".csv", "reconstruction is an overlay CSV unless it "
                   "ends in .mcap", "'chuteviz view --overlay' reads it")
        write_overlay_csv(est, args.output, name=name, overwrite=args.force)
    t = est["time_s"]
    tilt = np.degrees(est["tilt_rad"])
    print(f"{name}: {t[0]:.2f} to {t[-1]:.2f} s at {1.0 / (t[1] - t[0]):.0f} Hz")
    print(f"  release                 t = {ev.release_s:.3f} s"
          + (f" (after a still period from {ev.still_start_s:.2f} s)"
             if ev.still_end_s == ev.still_end_s else " (the log's start)"))
    if ev.line_stretch_s == ev.line_stretch_s:
        sat = " (accelerometer saturated: at least)" if ev.opening_load_saturated else ""
        print(f"  line stretch            t = {ev.line_stretch_s:.3f} s, opening load "
              f"{ev.opening_load_m_s2 / 9.80665:.1f} g{sat}")
    print(f"  alignment               {est.alignment.how}")
    print("  scalar updates          " + ", ".join(
        f"{k.replace('_', ' ')} {v}" + (f" ({est.rejected[k]} rejected)" if est.rejected[k]
                                        else "")
        for k, v in est.used.items() if v or est.rejected[k]))
    print(f"  tilt                    max {tilt.max():.2f} deg, median 1-sigma "
          f"{np.degrees(np.median(est['sigma_tilt_rad'])):.2f} deg")
    for u in est.unobserved:
        print(f"  not observed            {u}")
    for n in est.notes:
        print(f"  note                    {n}")
    if as_log:
        print(f"  descent                 {traj.termination}, {traj['time_s'][-1]:.1f} s "
              f"from release; wind from the drag lag (docs/reconstruction.md)")
    print(f"  wrote                   {args.output}")
    return 0


def cmd_compare(args) -> int:
    from pathlib import Path

    from chuteviz.analysis.comparison import QUANTITIES, compare
    from chuteviz.overwrite import claim_folder
    from chuteviz.reports import comparison as report
    from chuteviz.telemetry import read_mcap, read_reconstruction

    claim_folder(args.output, report.OUTPUT_FILES, overwrite=args.force)
    bands = None
    if args.bands:
        try:
            bands = [float(v) for v in args.bands.split(",")]
        except ValueError:
            raise ChutevizError(f"--bands {args.bands}: give altitudes in metres separated by "
                                "commas, e.g. 3000,2000,1000,0") from None
        if len(set(bands)) < 2:
            raise ChutevizError(f"--bands {args.bands}: give at least two altitudes")
    logs = [read_mcap(f) for f in args.files]
    sigmas = [read_reconstruction(f) for f in args.files]
    names = [Path(f).stem + (" (test)" if s is not None else "")
             for f, s in zip(args.files, sigmas)]
    comp = compare(logs, names, sigmas, bands)
    files = report.write_outputs(comp, logs, sigmas, args.output, sources=args.files,
                                 overwrite=args.force)
    width = max(len(n) for n in names)
    for b, (top, bottom) in enumerate(comp.bands):
        print(f"{top / 1e3:.2f}-{bottom / 1e3:.2f} km (swing fitted to "
              f"{comp.motions[0][b].axis})")
        for k, name in enumerate(names):
            vals = comp.motions[k][b].values
            cells = [report.value_text(vals[q], *report.SHOWN[q][2:]) for q in QUANTITIES]
            print(f"  {name:<{width}}  tilt RMS {cells[0]} deg, max {cells[1]} deg; "
                  f"f {cells[2]} Hz, zeta {cells[3]}; coning {cells[4]}")
    print(f"wrote {len(files)} files to {args.output} (report.md, bands.csv"
          + (", 2 figures)" if "tilt" in files else "; no figures without matplotlib)"))
    return 0


def cmd_export(args) -> int:
    from chuteviz.telemetry import export, info

    out = export(args.file, args.output, overwrite=args.force)
    log = info(args.file)
    note = ("" if log.complete else
            f"  (the log is {'damaged' if log.damaged else 'truncated'}: every intact chunk "
            f"exported; {log.problem})")
    print(f"wrote {out}{note}")
    return 0


def _case_options(p: argparse.ArgumentParser) -> None:
    """--set and --equations, for the subcommands that run one case."""
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="override any case key, e.g. --set payload.mass_kg=800 (repeatable)")
    p.add_argument("--equations", choices=EQUATION_FORMS, default=None,
                   help="gravity-moment form: consistent (default) or as-published (the "
                        "seed's printed Q equation)")


def _add_cases(sub) -> None:
    p = sub.add_parser("cases", help="list the preset cases, one line each")
    p.set_defaults(func=cmd_cases)


def _add_simulate(sub) -> None:
    p = sub.add_parser("simulate", help="simulate a case from release to ground impact")
    p.add_argument("case", help="a preset name (see 'chuteviz cases') or a case TOML file")
    _case_options(p)
    p.add_argument("-o", "--output", metavar="FILE.mcap",
                   help="stream the run's telemetry to this MCAP file while integrating")
    p.add_argument("--force", action="store_true", help="overwrite an existing output file")
    p.add_argument("--compression", choices=("lz4", "zstd"), default=None,
                   help="MCAP chunk compression (default lz4)")
    p.add_argument("--chunk-s", type=float, default=None, metavar="SECONDS",
                   help="simulated seconds per MCAP chunk (default 1): what a killed run "
                        "can lose at most, besides the segment being integrated; longer "
                        "chunks write a little faster (docs/telemetry.md)")
    p.add_argument("--live", action="store_true",
                   help="stream to a Rerun viewer (spawned) while integrating")
    p.add_argument("--connect", metavar="URL",
                   help="stream to a running viewer, e.g. rerun+http://127.0.0.1:9876/proxy")
    p.add_argument("--sensors", metavar="GRADE",
                   help="instruments on the payload: mems, tactical or a grade TOML file "
                        "(default: the case's sensors.grade); needs --sensors-csv or "
                        "--sensors-mcap")
    p.add_argument("--sensors-csv", metavar="FILE.csv",
                   help="write what the payload's IMU, barometer and GPS would have logged, "
                        "as a canonical sensor CSV (docs/reconstruction.md); raises the "
                        "run's output rate to the fastest sensor's")
    p.add_argument("--sensors-mcap", metavar="FILE.mcap",
                   help="the same sensors as a ROS 2 bag in MCAP (sensor_msgs Imu, "
                        "NavSatFix, FluidPressure), which Foxglove and 'chuteviz sensors' "
                        "read")
    _bind_option(p)
    p.set_defaults(func=cmd_simulate, kernels=RUN)


def _add_view(sub) -> None:
    p = sub.add_parser("view", help="replay MCAP logs in the Rerun viewer (3D system, world "
                                    "path, time series, phase plots)")
    p.add_argument("files", nargs="+", help=".mcap logs, or folders of them (a sweep's output)")
    p.add_argument("--overlay", action="append", default=[], metavar="CSV",
                   help="drop-test reconstruction to plot beside the runs (docs/overlays.md)")
    p.add_argument("-o", "--output", metavar="FILE.rrd",
                   help="write the recording, with its layout, instead of opening a viewer")
    p.add_argument("--screenshot", metavar="FILE.png",
                   help="render the whole layout headlessly to a PNG (needs a Vulkan driver)")
    p.add_argument("--at", type=float, metavar="SECONDS",
                   help="simulation time to show in the screenshot (default: the largest "
                        "tilt after the first minute)")
    p.add_argument("--serve-web", action="store_true",
                   help="serve the web viewer (on --bind, 127.0.0.1 by default)")
    p.add_argument("--connect", metavar="URL", help="send to a running viewer at this URL")
    p.add_argument("--force", action="store_true", help="overwrite existing output files")
    _bind_option(p)
    p.set_defaults(func=cmd_view)


def _add_demo(sub) -> None:
    p = sub.add_parser("demo", help="the main job: simulate pitch-10, coning-20 and "
                                    "coning-trim15, log them, and replay them")
    p.add_argument("--recordings", default="recordings", metavar="DIR",
                   help="where the logs, recordings and screenshots go (default recordings/)")
    p.add_argument("--no-viewer", action="store_true",
                   help="write .rrd files and PNGs even if a display is available")
    p.add_argument("--force", action="store_true",
                   help="replace the recordings of an earlier demo")
    p.set_defaults(func=cmd_demo, kernels=RUN)


def _add_resonance(sub) -> None:
    p = sub.add_parser("resonance", help="vortex-shedding resonance: frequencies, margin, "
                                         "bands and critical Strouhal/Reynolds maps")
    p.add_argument("source", help="a preset, a case TOML file, or a recorded .mcap log")
    p.add_argument("-o", "--output", metavar="DIR", help="write report.md, CSVs, figures and "
                                                         "resonance.rrd here")
    p.add_argument("--strouhal", type=float, help="Strouhal number (default: the case's)")
    p.add_argument("--band", type=float, action="append", metavar="PCT",
                   help="|margin| threshold in percent (repeatable; default 20 and 30)")
    _case_options(p)
    p.add_argument("--force", action="store_true", help="overwrite an existing report")
    p.set_defaults(func=cmd_resonance, kernels=ANALYSIS)


def _add_sweep(sub) -> None:
    p = sub.add_parser("sweep", help="run a trade study or Monte Carlo set from a sweep TOML "
                       "(docs/sweeps.md); resumes an interrupted sweep")
    p.add_argument("file", help="a sweep TOML file, e.g. examples/sweeps/payload-mass.toml")
    p.add_argument("-o", "--output", required=True, metavar="DIR",
                   help="folder for results.csv/.parquet, summary.md, figures and the journal")
    p.add_argument("--workers", type=int, metavar="N",
                   help="local worker processes (default: one per CPU core)")
    p.add_argument("--dask", metavar="ADDRESS",
                   help="run on a Dask distributed scheduler, e.g. tcp://127.0.0.1:8786")
    p.add_argument("--save-mcap", action="store_true",
                   help="keep each case's MCAP log, decimated (view them: chuteviz view DIR)")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="override a case key on every case, e.g. --set equations=as-published")
    p.add_argument("--force", action="store_true",
                   help="start afresh if DIR holds the results of a different sweep file")
    p.set_defaults(func=cmd_sweep, kernels=ANALYSIS)


def _add_stability(sub) -> None:
    p = sub.add_parser("stability", help="linear stability about steady descent: modes, "
                       "frequencies and damping against altitude, or a stability map")
    p.add_argument("case", help="a preset name or a case TOML file")
    p.add_argument("-o", "--output", metavar="DIR",
                   help="write modes.csv, modes.png, report.md, stability.rrd and modes.mcap "
                        "(or map.csv, map.png, report.md with --map)")
    p.add_argument("--map", nargs=2, metavar="KEY=START:STOP:N",
                   help="a stability map over two numeric case keys, e.g. "
                        "canopy.trailing_distance_m=20:120:41 payload.mass_kg=400:3000:41")
    p.add_argument("--band-km", metavar="TOP:BOTTOM",
                   help="altitude band of the map's least damping ratio (default: all)")
    p.add_argument("--altitudes-km", metavar="START:STOP:N",
                   help="altitude grid (default 0:80:161)")
    p.add_argument("--workers", type=int, metavar="N",
                   help="processes for --map (default: every CPU this process may use)")
    _case_options(p)
    p.add_argument("--force", action="store_true", help="overwrite existing outputs")
    p.set_defaults(func=cmd_stability, kernels=ANALYSIS)


def _add_info(sub) -> None:
    p = sub.add_parser("info", help="what an MCAP log holds: channels, counts, duration, case, "
                                    "complete or truncated")
    p.add_argument("file", help="a chuteviz .mcap log")
    p.epilog = (f"exit status: 0 complete, {EXIT_TRUNCATED} truncated (every whole chunk is "
                f"readable), {EXIT_DAMAGED} damaged (corrupt records skipped), 2 not readable")
    p.set_defaults(func=cmd_info)


def _add_export(sub) -> None:
    p = sub.add_parser("export", help="an MCAP log as one table (CSV or Parquet), one row per "
                                      "sample, every channel")
    p.add_argument("file", help="a chuteviz .mcap log")
    p.add_argument("-o", "--output", required=True, metavar="FILE.csv|FILE.parquet",
                   help="the table to write; its extension picks the format (Parquet needs "
                        "pyarrow); missing folders are made")
    p.add_argument("--force", action="store_true", help="overwrite an existing output file")
    p.set_defaults(func=cmd_export)


def _add_compare(sub) -> None:
    p = sub.add_parser("compare", help="a test against the model: the motion of each log per "
                                       "altitude band, with its uncertainty")
    p.add_argument("files", nargs="+", metavar="LOG.mcap",
                   help="chuteviz logs, the test's reconstruction first (chuteviz "
                        "reconstruct -o recon.mcap), then runs")
    p.add_argument("-o", "--output", required=True, metavar="DIR",
                   help="folder for report.md, bands.csv and the figures")
    p.add_argument("--bands", metavar="ALTITUDES",
                   help="band edges, CG altitude in metres, e.g. 3000,2000,1000,0 (default: "
                        "4 equal bands over the altitudes every log covers)")
    p.add_argument("--force", action="store_true", help="overwrite existing output files")
    p.set_defaults(func=cmd_compare)


def _add_sensors(sub) -> None:
    p = sub.add_parser("sensors", help="read a drop test's sensor log (IMU, barometer, GPS) "
                                       "and report its streams, rates, gaps and saturation")
    p.add_argument("files", nargs="+", metavar="SENSORS",
                   help="sensor logs: canonical CSVs, any CSVs with --mapping, ROS 2 .mcap "
                        "bags or PX4 .ulg logs; several files are one test (say an IMU file "
                        "and a barometer file)")
    p.add_argument("--mapping", metavar="MAP.toml",
                   help="which of the CSVs' columns are which sensor's, in which units "
                        "(docs/reconstruction.md)")
    p.set_defaults(func=cmd_sensors)


def _add_reconstruct(sub) -> None:
    p = sub.add_parser("reconstruct", help="estimate the flown motion of a drop test from its "
                                           "sensor logs (IMU, barometer, GPS)")
    p.add_argument("files", nargs="+", metavar="SENSORS",
                   help="sensor logs: canonical CSVs, any CSVs with --mapping, ROS 2 .mcap "
                        "bags or PX4 .ulg logs; several files are one test (say an IMU file "
                        "and a GPS file)")
    p.add_argument("--mapping", metavar="MAP.toml",
                   help="which of the CSVs' columns are which sensor's (docs/reconstruction.md)")
    p.add_argument("--sensors", metavar="GRADE",
                   help="the sensors' error model the estimator assumes: mems (default), "
                        "tactical or a grade TOML file")
    p.add_argument("--case", metavar="CASE",
                   help="the tested system's case: its planet's gravity, atmosphere, ground "
                        "elevation and sensor grade, and the geometry a .mcap log needs")
    p.add_argument("-o", "--output", required=True, metavar="FILE.mcap|FILE.csv",
                   help="the reconstruction: a chuteviz log (.mcap, with --case) that info, "
                        "view, export and resonance read like a run, or an overlay CSV for "
                        "'chuteviz view --overlay'; each with its 1-sigma")
    p.add_argument("--force", action="store_true", help="overwrite an existing output file")
    p.set_defaults(func=cmd_reconstruct)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="chuteviz",
        description="Parachute system stability analysis: 5-DOF descent simulation, "
                    "instability modes, vortex-shedding resonance, MCAP telemetry, Rerun replay.")
    parser.add_argument("--version", action="version", version=f"chuteviz {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    _add_cases(sub)
    _add_simulate(sub)
    _add_view(sub)
    _add_demo(sub)
    _add_resonance(sub)
    _add_sweep(sub)
    _add_stability(sub)
    _add_info(sub)
    _add_export(sub)
    _add_sensors(sub)
    _add_reconstruct(sub)
    _add_compare(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return 2
    try:
        if argv is None and getattr(args, "kernels", ()):  # the command line itself
            from chuteviz._aot import build

            build.build_then_restart(args.kernels, building_notice("chuteviz's kernels"))
        return args.func(args)
    except OutputExistsError as e:
        print(f"chuteviz: error: {e}; pass --force to {e.force_action}", file=sys.stderr)
        return 2
    except ChutevizError as e:
        print(f"chuteviz: error: {e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("chuteviz: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # output piped into e.g. head, which has exited
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 141
    except OSError as e:   # a read-only folder, a full disk, -o FILE/x: the system's words
        import errno

        where = f" {e.filename}" if e.filename else ""
        hint = "; free some space or write elsewhere" if e.errno == errno.ENOSPC else ""
        print(f"chuteviz: error: cannot write{where}: {e.strerror or e}{hint}", file=sys.stderr)
        return 2


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
