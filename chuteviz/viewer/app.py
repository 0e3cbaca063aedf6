"""Replay MCAP logs (and reconstructions) in Rerun: viewer, .rrd file, web viewer, PNG."""

from __future__ import annotations

import dataclasses
import shutil
import uuid
from dataclasses import dataclass
from pathlib import Path
from typing import Sequence

import numpy as np
import rerun as rr

from chuteviz.errors import ChutevizError, OutputExistsError
from chuteviz.overwrite import atomic, claim
from chuteviz.simulation.trajectory import Trajectory
from chuteviz.viewer import framing, headless, naming
from chuteviz.viewer.blueprint import blueprint
from chuteviz.viewer.geometry import decade_range
from chuteviz.viewer.overlay import Reconstruction, load_reconstruction, overlap_warnings
from chuteviz.viewer.panels import PANELS, WHEN_PRESENT
from chuteviz.viewer.recording import (
    MARGIN_BAND_PCT,
    RUN_COLORS,
    RunStyle,
    axis_tip_offset,
    log_legend,
    log_modes,
    log_overlay,
    log_phase_grids,
    log_resonance_marks,
    log_run_samples,
    log_run_static,
    log_uncertainty,
    log_world_path,
    phase_limits,
    plot_ranges,
    slug,
    unique_names,
    vertical_scale,
)

APPLICATION_ID = "chuteviz"
OVERLAY_MARKERS = ("circle", "diamond", "square", "cross")
#: More runs than this are a sweep: one colour per run, primary quantities only.
COMPARE_MAX_RUNS = 4
#: Brightness of the quantity colours of compared runs (the first brightest) and line widths.
COMPARE_SHADES = (1.0, 0.6, 0.38, 0.8)
COMPARE_WIDTHS = (2.0, 1.6, 1.3, 1.8)
SWEEP_LEGEND_MAX_RUNS = 12
SWEEP_3D_MAX = 8   # systems a sweep's System view shows side by side
#: Anchors of the sweep colour scale (matplotlib's viridis at 0, 1/4, ..., 1, lightened for a
#: dark background): the first run purple, the last yellow.
SWEEP_SCALE = ((110, 60, 150), (70, 110, 180), (40, 160, 160), (110, 200, 100), (250, 230, 60))


def load_runs(paths: Sequence[str | Path], *,
              skipped: list[str] | None = None) -> list[Trajectory]:
    """Trajectories from MCAP logs, or from every ``*.mcap`` in a folder (a sweep's output).

    A log that holds no samples (a run stopped in its first simulated second) is left out
    when another log has some, and its one-line reason appended to ``skipped``; with no
    samples in any log, the first one's error is raised."""
    from chuteviz.telemetry import read_mcap
    from chuteviz.telemetry.container import EmptyLogError

    files = []
    for p in map(Path, paths):
        if p.is_dir():
            logs = sorted(p.rglob("*.mcap"))
            if not logs:
                sweep = (p / "sweep.toml").is_file() and (p / "cases.jsonl").is_file()
                raise ChutevizError(f"{p}: no .mcap logs in this folder" + (
                    "; it is a sweep's results: run the sweep with --save-mcap to keep each "
                    "case's log in runs/" if sweep else ""))
            files += logs
        elif p.suffix.lower() == ".mcap" or p.is_file():
            files.append(p)
        else:
            raise ChutevizError(f"{p}: no such file")
    from chuteviz.telemetry import read_reconstruction

    trajs, empty = [], []
    for f in files:
        try:
            traj = read_mcap(f)
        except EmptyLogError as e:
            empty.append(e)
            continue
        if is_test(traj):        # its smoother 1-sigma, for the band drawn about it
            sigma = read_reconstruction(f)
            if sigma is not None:
                traj = dataclasses.replace(traj, metadata={**traj.metadata, "sigma": sigma})
        trajs.append(traj)
    if empty and not trajs:
        raise empty[0]
    if skipped is not None:
        skipped += [f"{e} (left out)" for e in empty]
    return aligned_by_altitude(trajs)


def is_test(traj: Trajectory) -> bool:
    """Whether a trajectory is a test's reconstruction (``chuteviz reconstruct``)."""
    return "reconstruction" in traj.metadata


def aligned_by_altitude(trajs: Sequence[Trajectory]) -> list[Trajectory]:
    """Tests shown beside simulated runs start at the time at which the first run's CG
    passes the test's release altitude, so that the two are compared at the same altitude
    (a test released below the run's release altitude, as most are). A test released
    above it, or with no run to follow, keeps its own time from release."""
    runs = [t for t in trajs if not is_test(t)]
    if not runs:
        return list(trajs)
    h, t_run = runs[0]["altitude_m"], runs[0]["time_s"]
    out = []
    for t in trajs:
        if is_test(t) and len(h) and h[-1] <= t["altitude_m"][0] < h[0]:
            offset = float(t_run[int(np.argmax(h <= t["altitude_m"][0]))])
            cols = dict(t.columns)
            cols["time_s"] = cols["time_s"] + offset
            t = dataclasses.replace(t, columns=cols,
                                    metadata={**t.metadata, "time_offset_s": offset})
        out.append(t)
    return out


@dataclass(frozen=True)
class Scene:
    """What a recording will hold, decided before anything is logged."""

    runs: list[tuple[RunStyle, Trajectory]]
    overlays: list[tuple[str, Reconstruction]]
    vscale: float
    limits: dict

    camera: framing.Camera
    window_s: tuple[float, float]
    moment_s: float      # what a still shows (framing.interesting_time of the first run)
    y_ranges: dict       # plot group -> y range, whole descent (recording.plot_ranges)
    window_ranges: dict  # the same over the transient window
    sweep: bool = False
    margin_clipped: float = 0.0   # the margin plot's top [%] when the data exceeds it
    colour_key: str = ""   # a sweep's colour scale in words

    images: tuple = ()  # (entity path, title, png path) of images to show in a further tab
    images_title: str = "Resonance maps"
    modes: tuple = ()  # (run name, columns from stability.modes_along) for the damping plot

    def blueprint(self):
        overlay_groups = {name: _overlay_groups(r) for name, r in self.overlays}
        # the plots only a reconstruction's channel brings (airspeed)
        extra = [p.group for p in PANELS if p.tab == WHEN_PRESENT and p.overlays
                 and any(p.group in groups for groups in overlay_groups.values())]
        return blueprint([s.name for s, _ in self.runs], overlay_groups, self.vscale,
                         self.limits, self.camera, self.window_s, extra_plots=extra,
                         images=[(path, title) for path, title, _ in self.images],
                         images_title=self.images_title, damping=bool(self.modes),
                         y_ranges=self.y_ranges, window_ranges=self.window_ranges,
                         sweep=self.sweep, margin_clipped=self.margin_clipped,
                         colour_key=self.colour_key,
                         legend=not self.sweep or len(self.runs) <= SWEEP_LEGEND_MAX_RUNS)


def _overlay_groups(recon: Reconstruction) -> list[str]:
    """The plot groups a reconstruction has a column for (viewer.panels), in their order."""
    return [p.group for p in PANELS if any(s.column in recon.columns for s in p.overlays)]


def sweep_color(k: int, n: int) -> tuple[int, int, int]:
    """Colour of run ``k`` of ``n`` on the sweep scale (first purple, last yellow)."""
    x = k / max(n - 1, 1) * (len(SWEEP_SCALE) - 1)
    i = min(int(x), len(SWEEP_SCALE) - 2)
    f = x - i
    return tuple(int(round((1 - f) * a + f * b))
                 for a, b in zip(SWEEP_SCALE[i], SWEEP_SCALE[i + 1]))


MARGIN_AXIS_MAX_PCT = 500.0


def _margin_range(trajs: Sequence[Trajectory]) -> tuple[float, float, bool]:
    """The margin plot's y range [%]: the data rounded out to 50 %, at least twice the band,
    at most -100 to MARGIN_AXIS_MAX_PCT (a margin beyond +500 % is far from resonance); and
    whether the data goes above that top."""
    m = np.concatenate([t.frequency_margin_pct for t in trajs])
    m = m[np.isfinite(m)]
    band = 2.0 * MARGIN_BAND_PCT
    lo = min(-band, 50.0 * np.floor(m.min() / 50.0)) if m.size else -band
    hi = max(band, 50.0 * np.ceil(m.max() / 50.0)) if m.size else band
    clipped = bool(m.size) and float(m.max()) > MARGIN_AXIS_MAX_PCT
    return float(max(lo, -100.0)), float(min(hi, MARGIN_AXIS_MAX_PCT)), clipped


def _sweep_systems(trajs: Sequence[Trajectory], keys: Sequence[str]):
    """Which runs of a sweep the System view shows: the first run of each value of the first
    key that differs (at most SWEEP_3D_MAX values, evenly picked, the last always), each named
    by that value. Returns (3D names, shown, the values in order)."""
    firsts = [naming.first_value(t.case, keys) for t in trajs]
    values = list(dict.fromkeys(firsts))
    step = -(-len(values) // SWEEP_3D_MAX)
    picked = set(values[::step]) | {values[-1]}
    shown, seen = [], set()
    for v in firsts:
        shown.append(v in picked and v not in seen)
        seen.add(v)
    names = [v if show else "" for v, show in zip(firsts, shown)]
    return names, shown, values


def scene(trajs: Sequence[Trajectory], recons: Sequence[Reconstruction] = ()) -> Scene:
    """What a recording of these runs (and reconstructions) holds: run names by what differs,
    styles (compare or sweep), the transient window and the camera."""
    if not trajs:
        raise ChutevizError("nothing to view: give at least one .mcap log")
    cases = [t.case for t in trajs]
    labels = [f"{label} (test)" if is_test(t) else label
              for label, t in zip(naming.run_labels(cases), trajs)]
    sweep = len(trajs) > COMPARE_MAX_RUNS
    if sweep:   # in the order of what differs, so the colour scale reads as the sweep
        keys = naming.differing_keys(cases)
        order = sorted(range(len(trajs)), key=lambda i: naming.sort_key(cases[i], keys))
        trajs, labels = [trajs[i] for i in order], [labels[i] for i in order]
    several = len(trajs) > 1
    # several runs: numbered entity names, so that legends (sorted by entity) keep run order
    names = unique_names([f"{i + 1:02d}-{label}" if several else label
                          for i, label in enumerate(labels)])
    extent = max(t.case.canopy.trailing_distance_m + 0.5 * t.case.canopy.diameter_m
                 for t in trajs)
    spacing = 1.9 * max(t.case.canopy.diameter_m * t.case.canopy.projected_diameter_ratio
                        for t in trajs) + 8.0   # room for the names between the canopies
    # side by side, not stacked: every compared run; a sweep's runs one per swept value
    names_3d = [label if several else "" for label in labels]
    in_3d = [True] * len(trajs)
    row_names: list[str] = []
    if sweep:
        names_3d, in_3d, row_names = _sweep_systems(trajs, keys)
    slots = np.cumsum(in_3d) - 1
    offsets = framing.row_offsets([int(s) for s in slots], spacing)
    key = (f"purple → yellow: {naming.span(row_names[0], row_names[-1])}"
           if sweep and len(row_names) > 1 else "")
    runs = []
    for i, (n, label, t) in enumerate(zip(names, labels, trajs)):
        k = i % len(COMPARE_SHADES)
        color = sweep_color(i, len(trajs)) if sweep else RUN_COLORS[i % len(RUN_COLORS)]
        runs.append((RunStyle(n, color, f" · {label}" if several else "", axis_tip_offset(t.case),
                              shade=1.0 if sweep else COMPARE_SHADES[k],
                              width=1.5 if sweep else COMPARE_WIDTHS[k], sweep=sweep,
                              offset_m=offsets[i], label=label if several else "",
                              band_colored=not several, name_3d=names_3d[i],
                              text_labels=not sweep or i == 0, in_3d=in_3d[i]), t))
    onames = unique_names([f"recon-{slug(r.name)}" for r in recons])
    height = max(float(np.max(t.altitude_m) - np.min(t.altitude_m)) for t in trajs)
    width = max(float(max(np.ptp(t.cg_east_m), np.ptp(t.cg_north_m))) for t in trajs)
    window = framing.common_window(trajs)
    first_style, first = runs[0]
    moment = framing.interesting_time(first, window)
    camera = (framing.row_camera([o for o, show in zip(offsets, in_3d) if show], extent)
              if several else
              framing.system_camera(first, first_style.tip_beyond_cp_m, extent, moment))
    y_ranges = plot_ranges(runs, recons)
    lo, hi, clipped = _margin_range(trajs)
    y_ranges["margin"] = decade_range(lo, hi)
    y_ranges["damping"] = (-1.05, 1.05)
    return Scene(runs, list(zip(onames, recons)), vertical_scale(height, width),
                 phase_limits(trajs, recons, window), camera, window, moment, y_ranges,
                 plot_ranges(runs, recons, window), sweep,
                 MARGIN_AXIS_MAX_PCT if clipped else 0.0, key)


def log_scene(rec: rr.RecordingStream, sc: Scene) -> None:
    """Log everything of a scene into ``rec`` (its sink must already be set)."""
    for style, traj in sc.runs:
        log_run_static(rec, style, traj.case)
        log_run_samples(rec, style, traj.columns, sc.vscale)
        if "sigma" in traj.metadata:
            log_uncertainty(rec, style, traj.columns, traj.metadata["sigma"])
        log_world_path(rec, style, traj, sc.vscale)
        log_resonance_marks(rec, style, traj, sc.vscale)
    trajs = {style.name: (style, traj) for style, traj in sc.runs}
    for name, cols in sc.modes:
        log_modes(rec, *trajs[name], cols)
    for path, _, png in sc.images:
        rec.log(path, rr.EncodedImage(path=str(png)), static=True)
    for i, (name, recon) in enumerate(sc.overlays):
        log_overlay(rec, name, recon, OVERLAY_MARKERS[i % len(OVERLAY_MARKERS)])
    log_phase_grids(rec, sc.limits)
    log_legend(rec)


#: Free space below which an .rrd is not started: rerun's file writer cannot report a full
#: disk to the caller, so it is checked first (a recording of one run is a few MiB).
MIN_FREE_BYTES = 64 * 2**20


def write_rrd(sc: Scene, path: str | Path, *, overwrite: bool = True,
              images: dict[str, Path] | None = None, images_title: str | None = None,
              modes: dict | None = None) -> Path:
    """Write a scene to an .rrd file with its layout embedded; ``images`` (name -> PNG) go in
    a second tab; ``modes`` (run name -> columns of ``stability.modes_along``) add the
    damping-ratio plot."""
    if images:
        sc = dataclasses.replace(sc, images=tuple(
            (f"/maps/{name}", name.replace("_", " "), png) for name, png in images.items()))
    if images_title:
        sc = dataclasses.replace(sc, images_title=images_title)
    if modes:
        names = {t.case.name: s.name for s, t in sc.runs}
        sc = dataclasses.replace(sc, modes=tuple((names.get(k, k), v) for k, v in modes.items()))
    path = Path(path)
    if path.exists() and not overwrite:
        raise OutputExistsError(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    if shutil.disk_usage(path.parent).free < MIN_FREE_BYTES:
        raise ChutevizError(f"cannot write {path}: less than {MIN_FREE_BYTES // 2**20} MiB free "
                            "on its disk")
    with atomic(path) as tmp:   # a partial .rrd never sits under the final name
        rec = rr.RecordingStream(APPLICATION_ID, recording_id=str(uuid.uuid4()))
        rec.save(str(tmp), default_blueprint=sc.blueprint())
        rec.send_recording_name(" vs ".join(s.name for s, _ in sc.runs))
        log_scene(rec, sc)
        try:
            rec.flush(timeout_sec=600.0)
        except RuntimeError as e:   # rerun's file writer stopped (a full disk, say)
            raise ChutevizError(f"writing {path} failed ({e}); is its disk full?") from None
        finally:
            rec.disconnect()
        if not tmp.exists() or tmp.stat().st_size == 0:
            raise ChutevizError(f"writing {path} failed: nothing was written; is its disk full?")
    return path


def interesting_time(sc: Scene) -> float:
    """The time a still of the scene shows: the first run's moment in the common transient
    window (:func:`framing.interesting_time`: the completed cone, or the largest swing)."""
    return sc.moment_s


@dataclass
class ReplayResult:
    """Where a replay went. ``stream`` is the open recording of a web viewer that is still
    serving (``serve_web``): the caller keeps it alive as long as it likes, then ``close()``."""

    rrd: Path | None = None
    png: Path | None = None
    url: str | None = None
    message: str = ""
    stream: rr.RecordingStream | None = None
    warnings: tuple[str, ...] = ()   # a line per damaged, truncated or left-out log
    process: object = None           # the web viewer's process (serve_web)

    def close(self) -> None:
        """Stop serving (a no-op for the other kinds of replay)."""
        if self.stream is not None:
            self.stream.disconnect()
            self.stream = None
        if self.process is not None:
            self.process.terminate()
            self.process.wait(timeout=10)
            self.process = None


def replay(inputs: Sequence[str | Path | Trajectory], overlays: Sequence[str | Path] = (), *,
           output: str | Path | None = None, screenshot: str | Path | None = None,
           connect: str | None = None, serve_web: bool = False, spawn: bool | None = None,
           overwrite: bool = False, at_time_s: float | None = None,
           bind: str = headless.LOOPBACK) -> ReplayResult:
    """Replay logs in Rerun.

    Where it goes:

    * ``connect``: to a running viewer at that URL (``rerun+http://host:port/proxy``);
    * ``serve_web``: a web viewer listening on ``bind`` (127.0.0.1 by default: this machine
      only), serving until ``result.close()``;
    * ``output``: an .rrd file with the layout embedded;
    * ``screenshot``: a PNG of the whole layout, rendered headlessly (also writes the .rrd);
    * otherwise a native viewer is spawned if there is a display, else the .rrd is written
      next to the first input and the command that opens it is returned in ``message``.
    """
    trajs = [x if isinstance(x, Trajectory) else None for x in inputs]
    paths = [x for x in inputs if not isinstance(x, Trajectory)]
    left_out: list[str] = []
    trajs = [t for t in trajs if t is not None] + (load_runs(paths, skipped=left_out)
                                                   if paths else [])
    recons = [load_reconstruction(p) for p in overlays]
    if at_time_s is not None and trajs:
        end = max(float(t.time_s[-1]) for t in trajs)
        if at_time_s > end:   # before anything is written
            raise ChutevizError(f"the time asked for ({at_time_s:g} s) is after the end of "
                                f"every run (the longest ends at {end:.1f} s); give a time "
                                "within it")
    sc = scene(trajs, recons)
    from chuteviz.telemetry import damage_summary

    result = ReplayResult(warnings=tuple(left_out) + tuple(w for w in map(damage_summary, trajs)
                                                           if w)
                          + tuple(w for r in recons for w in overlap_warnings(r, trajs)))
    if output is not None or screenshot is not None:
        claim([p for p in (output, screenshot) if p is not None], overwrite=overwrite)

    if connect or serve_web:
        rec = rr.RecordingStream(APPLICATION_ID, recording_id=str(uuid.uuid4()))
        if connect:
            rec.connect_grpc(connect, default_blueprint=sc.blueprint())
            result.url = connect
        else:
            proc, url, page = headless.serve_web(bind)
            rec.connect_grpc(url, default_blueprint=sc.blueprint())
            result.url, result.process = url, proc
        log_scene(rec, sc)
        rec.flush()
        if serve_web:
            result.message = (f"serving the web viewer on {page}/?url={url} (listening on "
                              f"{bind} only)" if headless.is_loopback(bind) else
                              f"serving the web viewer on {page}/?url={url}, listening on "
                              f"{bind}")
            result.stream = rec
        else:
            rec.disconnect()
        return result

    first_input = Path(paths[0]) if paths else Path("recordings") / f"{sc.runs[0][0].name}.mcap"
    want_viewer = spawn if spawn is not None else (output is None and screenshot is None
                                                   and headless.has_display())
    if want_viewer:
        rec = rr.RecordingStream(APPLICATION_ID, recording_id=str(uuid.uuid4()))
        rec.connect_grpc(headless.spawn_viewer(bind), default_blueprint=sc.blueprint())
        log_scene(rec, sc)
        rec.flush()
        rec.disconnect()
        result.message = "opened in the Rerun viewer"
        return result

    # the recording goes to -o; with only a screenshot, next to it; else next to the log
    rrd = (Path(output) if output is not None else
           Path(screenshot).with_suffix(".rrd") if screenshot is not None else
           first_input.with_suffix(".rrd") if first_input.suffix else first_input / "runs.rrd")
    if output is None:   # an implicit output: claimed like any other
        claim([rrd], overwrite=overwrite)
    result.rrd = write_rrd(sc, rrd, overwrite=True)
    if screenshot is not None:
        when = at_time_s if at_time_s is not None else interesting_time(sc)
        result.png = headless.render(result.rrd, screenshot, at_time_s=when).png
        result.message = f"wrote {result.rrd} and {result.png}"
    elif output is None:
        result.message = (f"no display: wrote {result.rrd}; open it with: rerun {result.rrd}")
    else:
        result.message = f"wrote {result.rrd}"
    return result
