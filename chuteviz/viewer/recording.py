"""Log runs and reconstructions into a Rerun recording, whole columns at a time.

Entity layout (docs/viewer.md):

* ``/runs/<run>/<group>/<quantity>``: time series (Scalars), one plot per group;
* ``/system/<run>/...``: the 3D system in a frame that moves with the CG (ENU axes, origin
  at the system CG). ``payload`` carries the attitude and position of the payload; the
  body, rigging and canopy mesh hang off it. ``cg`` is the CG marker, ``trace`` the path of
  the symmetry-axis tip just above the canopy (shown over a trailing window), and ``wind``
  the wind arrow;
* ``/world/<run>/...``: the descent path (vertical axis divided by a stated factor), the
  current position and the path flown so far;
* ``/phase/angles/<run>/...`` and ``/phase/rates/<run>/...``: pitch against yaw, and pitch
  rate against yaw rate, with traces coloured by altitude band and a marker at the current
  state;
* ``/overlays/<name>/...``: reconstruction data, on the same plots.

Every time-varying entity is indexed on two timelines: ``sim_time`` (a duration) and
``system_altitude_m`` (the CG altitude, a sequence of whole metres), so a user can scrub by
altitude as the seed's figures read.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from typing import Mapping, Sequence

import numpy as np
import rerun as rr

from chuteviz.analysis import metrics
from chuteviz.case import MARGIN_BANDS_PCT
from chuteviz.simulation.trajectory import Trajectory
from chuteviz.viewer import framing, geometry
from chuteviz.viewer.overlay import Reconstruction
from chuteviz.viewer.panels import PANEL, PANELS, QUANTITY_COLORS

TIME = "sim_time"
#: Its name must sort after TIME's: Rerun orders a chunk's rows by its alphabetically first
#: timeline, and on a descending altitude timeline it reversed and split every column
#: (the replay build was 2.5x slower, its send_columns 12x; benchmarks/bench_viewer.py).
ALTITUDE = "system_altitude_m"
DEG = 180.0 / np.pi
#: Altitude-band colours of the phase traces and the world path: light grey-blue, teal and
#: magenta-pink, none of them a quantity colour, and no red (red is nothing in particular).
BAND_COLORS = ((150, 170, 255), (60, 200, 170), (240, 110, 200))


def _open_bands():
    """(low, high, label, colour) of the seed's altitude bands (analysis.metrics.BANDS),
    open-ended at the top and the bottom so that every sample gets a colour."""
    out, last = [], len(metrics.BANDS) - 1
    for i, (band, color) in enumerate(zip(metrics.BANDS, BAND_COLORS)):
        lo = -np.inf if i == last else band.bottom_m
        hi = np.inf if i == 0 else band.top_m
        label = (f">{band.bottom_m / 1e3:.0f} km" if i == 0 else
                 f"<{band.top_m / 1e3:.0f} km" if i == last else band.label)
        out.append((lo, hi, label, color))
    return tuple(out)


#: Altitude bands of the seed's discussion (Section III): above 40 km, 40-10 km, below 10 km.
BANDS = _open_bands()
#: The runs' own colours in the 3D and phase views when several are compared (the canopy,
#: its trail, the markers); the time series keep one colour per quantity.
RUN_COLORS = ((235, 130, 40), (60, 150, 235), (80, 190, 90), (205, 80, 190), (170, 170, 170),
              (240, 220, 60))
TRAIL_S = framing.TRAIL_S  # [s] coning-trace window on the time timeline
TRAIL_ALT_M = 1000  # [m] the same on the altitude timeline

#: (group, quantity, column, scale, label, colour) of every series a run plots, from
#: :data:`chuteviz.viewer.panels.PANELS`. The first series of a group is its primary one: a
#: sweep view (many runs) plots only that, one line per run.
SERIES = tuple((p.group, s.quantity, s.column, s.scale, s.label, s.color)
               for p in PANELS for s in p.series)
PRIMARY = {p.group: p.series[0].quantity for p in PANELS if p.series}
MARGIN_BAND_COLOR = (220, 90, 220)
MARGIN_BAND_PCT = MARGIN_BANDS_PCT[0]  # the band marked on the margin plot (seed IV.D)
#: Reconstruction columns and the plot group and quantity they join.
OVERLAY_SERIES = tuple((p.group, s.quantity, s.column, s.scale, s.label)
                       for p in PANELS for s in p.overlays)
#: (quantity, column of stability.modes_along, colour, label) on the damping plot.
DAMPING_SERIES = tuple((s.quantity, s.column, s.color, s.label) for s in PANEL["damping"].modes)


def slug(text: str) -> str:
    """An entity-path-safe name."""
    s = re.sub(r"[^A-Za-z0-9_.-]+", "_", text).strip("_")
    return s or "run"


def unique_names(names: Sequence[str]) -> list[str]:
    out, seen = [], {}
    for n in map(slug, names):
        k = seen.get(n, 0)
        seen[n] = k + 1
        out.append(n if k == 0 else f"{n}-{k + 1}")
    return out


def _shade(color, factor):
    return tuple(int(min(255, max(0, c * factor))) for c in color)


def band_colors(altitude_m: np.ndarray) -> np.ndarray:
    """RGB per sample by the seed's altitude bands."""
    out = np.empty((len(altitude_m), 3), dtype=np.uint8)
    for lo, hi, _, color in BANDS:
        out[(altitude_m >= lo) & (altitude_m < hi)] = color
    return out


def vertical_scale(altitude_span_m: float, horizontal_span_m: float) -> float:
    """Factor the world view divides altitude by, so an 80 km tall path that drifts a few
    kilometres stays readable: a round number near H / (2 max(W, 500 m)), at least 1."""
    raw = altitude_span_m / (2.0 * max(horizontal_span_m, 500.0))
    if raw <= 1.0:
        return 1.0
    p = 10.0 ** np.floor(np.log10(raw))
    for m in (1.0, 2.0, 5.0, 10.0):
        if m * p >= raw:
            return float(m * p)
    return float(10 * p)


@dataclass(frozen=True)
class RunStyle:
    """How one run is drawn.

    One run, or a few compared: the series take their quantity's colour, at ``shade``
    brightness (the first run brightest). A sweep (``sweep``): each run has its own colour
    ``color`` everywhere and the plots show only each group's primary quantity.
    """

    name: str                      # entity name under /runs, /system, /world, /phase
    color: tuple[int, int, int]    # the run's colour (canopy, trails, markers)
    label_suffix: str  # "" for a single run, " · <label>" when several are compared
    tip_beyond_cp_m: float = 20.0  # the traced axis tip: this far beyond the canopy CP
    shade: float = 1.0             # brightness of the quantity colours for this run
    width: float = 2.0             # series line width [UI points]
    sweep: bool = False
    offset_m: tuple[float, float, float] = (0.0, 0.0, 0.0)  # where it stands in the System view
    label: str = ""                # display name (what differs from the other runs)
    band_colored: bool = True      # phase traces and path flown coloured by altitude band
    name_3d: str = ""              # the name above its canopy in the System view
    text_labels: bool = True       # the CG and world-path labels (off for a sweep)
    in_3d: bool = True             # drawn in the System view (a sweep: one run per value)

    def series_color(self, quantity: str) -> tuple[int, int, int]:
        return self.color if self.sweep else _shade(QUANTITY_COLORS[quantity], self.shade)

    def plots(self, group: str, quantity: str) -> bool:
        """Whether this run draws ``quantity`` (a sweep draws only the primary ones)."""
        return not self.sweep or PRIMARY.get(group) == quantity


def axis_tip_offset(case) -> float:
    """Distance from the canopy CP to the traced symmetry-axis tip, 8 m above the apex of the
    dome drawn by :func:`geometry.canopy_dome` (the CP sits inside the dome)."""
    c = case.canopy
    dp = c.projected_diameter_ratio * c.diameter_m
    _, skirt = geometry.rigging(c.trailing_distance_m, dp)
    return (skirt + 0.42 * dp) - c.trailing_distance_m + 8.0


def indexes(cols: Mapping[str, np.ndarray]):
    """The two timelines of a block of samples."""
    return [rr.TimeColumn(TIME, duration=np.asarray(cols["time_s"])),
            rr.TimeColumn(ALTITUDE, sequence=np.rint(cols["altitude_m"]).astype(np.int64))]


# ------------------------------------------------------------------------------------------
# per-run content
# ------------------------------------------------------------------------------------------

def log_run_static(rec: rr.RecordingStream, style: RunStyle, case) -> None:
    """Series styles and the rigid geometry of the system (payload frame)."""
    for group, qty, _, _, label, _ in SERIES:
        if style.plots(group, qty):
            rec.log(f"/runs/{style.name}/{group}/{qty}",
                    rr.SeriesLines(colors=[style.series_color(qty)], widths=[style.width],
                                   names=[label + style.label_suffix]), static=True)
    if style.in_3d:
        _log_system_static(rec, style, case)
    rec.log(f"/world/{style.name}/now", rr.Points3D.from_fields(radii=[-6.0], colors=[style.color]),
            static=True)
    rec.log(f"/world/{style.name}/flown", rr.LineStrips3D.from_fields(
        radii=[-2.0], **({} if style.band_colored else {"colors": [_shade(style.color, 1.4)]})),
        static=True)
    for plot in ("angles", "rates"):
        rec.log(f"/phase/{plot}/{style.name}/trace", rr.LineStrips2D.from_fields(
            radii=[-1.0], **({} if style.band_colored else {"colors": [style.color]})),
            static=True)
        rec.log(f"/phase/{plot}/{style.name}/now",
                rr.Points2D.from_fields(radii=[-5.0], colors=[style.color]), static=True)


def _log_system_static(rec: rr.RecordingStream, style: RunStyle, case) -> None:
    """The rigid geometry of the system in the System view (payload frame)."""
    c = case.canopy
    dp = c.projected_diameter_ratio * c.diameter_m
    strips, skirt = geometry.rigging(c.trailing_distance_m, dp)
    dome = geometry.canopy_dome(dp, skirt)
    base = f"/system/{style.name}"
    rec.log(base, rr.Transform3D(translation=style.offset_m), static=True)
    if style.name_3d:   # several runs: name each system (a sweep: by the value it differs in)
        rec.log(f"{base}/name", rr.Points3D([[0.0, 0.0, skirt + 0.42 * dp + 6.0]],
                                            radii=[-0.1], colors=[style.color],
                                            labels=[style.name_3d]), static=True)
    rec.log(f"{base}/payload/canopy", rr.Mesh3D(
        vertex_positions=dome.vertices, triangle_indices=dome.triangles,
        vertex_normals=dome.normals, albedo_factor=style.color + (255,)), static=True)
    rec.log(f"{base}/payload/rigging", rr.LineStrips3D(
        strips, colors=[(210, 210, 210)], radii=[0.06]), static=True)
    rec.log(f"{base}/payload/body", rr.Boxes3D(
        half_sizes=[[2.0, 2.0, 1.4]], centers=[[0.0, 0.0, -1.4]], colors=[(120, 170, 220)],
        fill_mode="solid"), static=True)
    rec.log(f"{base}/cg", rr.Points3D([[0.0, 0.0, 0.0]], radii=[0.7], colors=[(255, 255, 255)],
                                      labels=["CG"] if style.text_labels else None),
            static=True)
    # sizes and fixed colours of the per-sample entities, once (negative radii: UI points)
    light = _shade(style.color, 1.4)
    rec.log(f"{base}/trace", rr.LineStrips3D.from_fields(radii=[-1.5], colors=[light]),
            static=True)
    rec.log(f"{base}/wind", rr.Arrows3D.from_fields(radii=[0.25], colors=[(120, 220, 255)]),
            static=True)


#: History trails (the axis-tip trace, the path flown, the phase traces) are line strips of
#: this many seconds of samples each, logged at the time of their last sample, so a view
#: with a time window draws the lines of that window; the markers use every sample.
SEGMENT_S = 0.5


def segments(time_s: np.ndarray) -> np.ndarray:
    """Sample indices of consecutive SEGMENT_S pieces of a run, (pieces, k): each piece one
    sample longer than its span so that the pieces join into one line, and padded to a common
    length k by repeating its last sample (a regular array converts ~6x faster than a list of
    strips)."""
    t = np.asarray(time_s, dtype=float)
    if len(t) < 2:
        return np.zeros((0, 2), dtype=np.int64)
    piece = np.floor((t - t[0]) / SEGMENT_S).astype(np.int64)
    starts = np.flatnonzero(np.r_[True, piece[1:] != piece[:-1]])
    stops = np.minimum(np.r_[starts[1:] + 1, len(t)], len(t))
    keep = stops - starts > 1
    starts, stops = starts[keep], stops[keep]
    if not len(starts):
        return np.zeros((0, 2), dtype=np.int64)
    k = int(np.max(stops - starts))
    return np.minimum(starts[:, None] + np.arange(k)[None, :], (stops - 1)[:, None])


def _strips(rec, path, idx_of, pieces, points, colors=None):
    """One line strip per piece, at its last sample's time."""
    kind = rr.LineStrips3D if points.shape[1] == 3 else rr.LineStrips2D
    kw = {"strips": points[pieces]}
    if colors is not None:
        kw["colors"] = colors[pieces[:, -1]]
    rec.send_columns(path, indexes=idx_of, columns=kind.columns(**kw).partition(
        np.ones(len(pieces), np.int32)))


def log_run_samples(rec: rr.RecordingStream, style: RunStyle, cols: Mapping[str, np.ndarray],
                    vscale: float) -> None:
    """Every time-varying entity of a run for a block of samples (whole columns at once)."""
    idx = indexes(cols)
    t = np.asarray(cols["time_s"])
    h = np.asarray(cols["altitude_m"])
    pieces = segments(t)
    last = pieces[:, -1]
    piece_idx = indexes({"time_s": t[last], "altitude_m": h[last]})
    for group, qty, column, scale, _, _ in SERIES:
        if not style.plots(group, qty):
            continue
        v = np.asarray(cols[column])
        rec.send_columns(f"/runs/{style.name}/{group}/{qty}", indexes=idx,
                         columns=rr.Scalars.columns(scalars=v * scale if scale != 1.0 else v))
    cg, payload, canopy = framing.positions(cols)
    quat = np.column_stack([cols["quat_x"], cols["quat_y"], cols["quat_z"], cols["quat_w"]])
    base = f"/system/{style.name}"
    if style.in_3d:
        rec.send_columns(f"{base}/payload", indexes=idx,
                         columns=rr.Transform3D.columns(translation=payload, quaternion=quat))
        if len(pieces):
            _strips(rec, f"{base}/trace", piece_idx, pieces,
                    framing.axis_tip(payload, canopy, style.tip_beyond_cp_m))
        wind = np.column_stack([cols["wind_east_m_s"], cols["wind_north_m_s"],
                                cols["wind_up_m_s"]])
        if np.any(wind):
            rec.send_columns(f"{base}/wind", indexes=idx, columns=rr.Arrows3D.columns(
                origins=canopy + np.array([0.0, 0.0, 12.0]), vectors=wind).partition(
                    [1] * len(t)))
    world = cg / np.array([1.0, 1.0, vscale])
    wbase = f"/world/{style.name}"
    bands = band_colors(h) if style.band_colored else None
    _points(rec, f"{wbase}/now", idx, world)
    if len(pieces):
        _strips(rec, f"{wbase}/flown", piece_idx, pieces, world, bands)
    for plot, (xc, yc) in (("angles", ("yaw_rad", "pitch_rad")),
                           ("rates", ("yaw_rate_rad_s", "pitch_rate_rad_s"))):
        xy = np.column_stack([np.asarray(cols[xc]) * DEG, -np.asarray(cols[yc]) * DEG])
        pbase = f"/phase/{plot}/{style.name}"
        if len(pieces):
            _strips(rec, f"{pbase}/trace", piece_idx, pieces, xy, bands)
        _points(rec, f"{pbase}/now", idx, xy)


#: a test's band: these columns of ``/chute/reconstruction`` about the plotted angles
UNCERTAINTY = (("pitch_deg", "pitch_rad", "sigma_pitch_rad", "pitch θ"),
               ("yaw_deg", "yaw_rad", "sigma_yaw_rad", "yaw φ"))


def log_uncertainty(rec: rr.RecordingStream, style: RunStyle, cols: Mapping[str, np.ndarray],
                    sigma: Mapping[str, np.ndarray]) -> None:
    """A test's ±2σ band about its pitch and yaw (the smoother's 1-sigma): two thin lines
    each, in the quantity's colour, dimmed, under ``/runs/<test>/angles``."""
    idx = indexes(cols)
    for qty, column, sig, label in UNCERTAINTY:
        if not style.plots("angles", qty) or sig not in sigma:
            continue
        v, s2 = np.asarray(cols[column]) * DEG, 2.0 * np.asarray(sigma[sig]) * DEG
        color = _shade(style.series_color(qty), 0.55)
        for side, sign in (("hi", 1.0), ("lo", -1.0)):
            path = f"/runs/{style.name}/angles/{qty}_2sigma_{side}"
            rec.log(path, rr.SeriesLines(colors=[color], widths=[1.0],
                                         names=[f"{label} {'+' if sign > 0 else '−'}2σ"
                                                + style.label_suffix]), static=True)
            rec.send_columns(path, indexes=idx,
                             columns=rr.Scalars.columns(scalars=v + sign * s2))


def _points(rec, path, idx, positions, colors=None):
    """One point per sample; per-sample colours only when given (sizes and fixed colours are
    static components, see :func:`log_run_static`), which keeps the columns small."""
    n = len(positions)
    kind = rr.Points3D if positions.shape[1] == 3 else rr.Points2D
    kw = {"positions": positions} if colors is None else {"positions": positions, "colors": colors}
    rec.send_columns(path, indexes=idx, columns=kind.columns(**kw).partition(np.ones(n, np.int32)))


def log_world_path(rec: rr.RecordingStream, style: RunStyle, traj: Trajectory,
                   vscale: float, max_points: int = 4000) -> None:
    """The whole descent path, once, as three strips coloured by altitude band (or, when
    several runs are compared, one strip in the run's colour, as their phase traces are),
    with the release and landing points labelled."""
    step = max(1, len(traj) // max_points)
    h = traj.altitude_m
    pts = np.column_stack([traj.cg_east_m, traj.cg_north_m, h / vscale])
    strips, colors = [], []
    for lo, hi, _, color in (BANDS if style.band_colored else
                             ((-np.inf, np.inf, "", style.color),)):
        sel = np.flatnonzero((h >= lo) & (h < hi))
        if len(sel) > 1:
            strips.append(pts[sel[::step].tolist() + [sel[-1]]])
            colors.append(color)
    wbase = f"/world/{style.name}"
    rec.log(f"{wbase}/path", rr.LineStrips3D(strips, colors=colors, radii=[-1.0]), static=True)
    rec.log(f"{wbase}/ends", rr.Points3D(
        [pts[0], pts[-1]], radii=[-4.0], colors=[style.color, style.color],
        labels=[f"release {h[0] / 1e3:.0f} km", f"{traj.termination} {traj.time_s[-1]:.0f} s"]
        if style.text_labels else None),
        static=True)


def log_resonance_marks(rec: rr.RecordingStream, style: RunStyle, traj: Trajectory,
                        vscale: float) -> list[tuple[float, float]]:
    """The ±20 % band on the margin plot, the samples inside it, the band's segment of the
    world path, and a text summary of the bands (MARGIN_BANDS_PCT: 20 % and 30 %). Returns
    the 20 % bands."""
    t, h, m = traj.time_s, traj.altitude_m, traj.frequency_margin_pct
    ends = [rr.TimeColumn(TIME, duration=[t[0], t[-1]]),
            rr.TimeColumn(ALTITUDE, sequence=[int(round(h[0])), int(round(h[-1]))])]
    base = f"/runs/{style.name}/margin"
    for sign in (1, -1):
        path = f"{base}/band_{'plus' if sign > 0 else 'minus'}_{MARGIN_BAND_PCT:g}"
        rec.log(path, rr.SeriesLines(colors=[MARGIN_BAND_COLOR], widths=[1.0],
                                     names=[f"±{MARGIN_BAND_PCT:g}%{style.label_suffix}"]),
                static=True)
        rec.send_columns(path, indexes=ends,
                         columns=rr.Scalars.columns(scalars=[sign * MARGIN_BAND_PCT] * 2))
    inside = np.abs(m) <= MARGIN_BAND_PCT
    rec.log(f"{base}/in_band", rr.SeriesPoints(colors=[MARGIN_BAND_COLOR], markers=["circle"],
                                               marker_sizes=[2.0],
                                               names=[f"in band{style.label_suffix}"]),
            static=True)
    if np.any(inside):
        sel = np.flatnonzero(inside)
        rec.send_columns(f"{base}/in_band", indexes=[
            rr.TimeColumn(TIME, duration=t[sel]),
            rr.TimeColumn(ALTITUDE, sequence=np.rint(h[sel]).astype(np.int64))],
            columns=rr.Scalars.columns(scalars=m[sel]))
    found = {thr: metrics.resonance_bands(h, m, thr) for thr in MARGIN_BANDS_PCT}
    strips = []
    pts = np.column_stack([traj.cg_east_m, traj.cg_north_m, h / vscale])
    for top, bot in found[MARGIN_BAND_PCT]:
        seg = np.flatnonzero((h <= top) & (h >= bot))
        if len(seg) > 1:
            strips.append(pts[seg[:: max(1, len(seg) // 500)]])
    if strips and style.in_3d:
        rec.log(f"/world/{style.name}/resonance_band", rr.LineStrips3D(
            strips, colors=[MARGIN_BAND_COLOR], radii=[-1.5 if style.sweep else -3.0],
            labels=["PVS resonance band"] if style.text_labels else None),
            static=True)
    text = [f"### {style.name}: vortex-shedding resonance (St = {traj.strouhal[0]:g})", ""]
    for thr, bs in found.items():
        ranges = ", ".join(f"{a / 1e3:.1f}-{b / 1e3:.1f} km" for a, b in bs) or "none"
        text.append(f"* |margin| <= {thr:g}%: {ranges}")
    rec.log(f"/resonance/{style.name}", rr.TextDocument("\n".join(text),
                                                         media_type=rr.MediaType.MARKDOWN),
            static=True)
    return found[MARGIN_BAND_PCT]




def log_modes(rec: rr.RecordingStream, style: RunStyle, traj: Trajectory,
              cols: Mapping[str, np.ndarray]) -> None:
    """The linear modes' damping ratios at the run's altitude (``/runs/<run>/damping``) on
    both timelines, so the plot reads against altitude on ``system_altitude_m``, with ζ = 0
    marked."""
    idx = indexes(traj.columns)
    base = f"/runs/{style.name}/damping"
    for qty, column, color, label in DAMPING_SERIES:
        rec.log(f"{base}/{qty}", rr.SeriesLines(colors=[_shade(color, style.shade)],
                                                widths=[style.width],
                                                names=[label + style.label_suffix]), static=True)
        rec.send_columns(f"{base}/{qty}", indexes=idx,
                         columns=rr.Scalars.columns(scalars=np.asarray(cols[column])))
    t, h = traj.time_s, traj.altitude_m
    rec.log(f"{base}/zero", rr.SeriesLines(colors=[(150, 150, 150)], widths=[1.0],
                                           names=["ζ = 0"]), static=True)
    rec.send_columns(f"{base}/zero", indexes=[
        rr.TimeColumn(TIME, duration=[t[0], t[-1]]),
        rr.TimeColumn(ALTITUDE, sequence=[int(round(h[0])), int(round(h[-1]))])],
        columns=rr.Scalars.columns(scalars=[0.0, 0.0]))


def log_phase_grids(rec: rr.RecordingStream, limits: Mapping[str, tuple]) -> None:
    """Grid lines, tick labels and axis titles for the two phase plots."""
    titles = {"angles": ("yaw φ [deg] →", "↑ pitch θ [deg]"),
              "rates": ("yaw rate P [deg/s] →", "↑ pitch rate Q [deg/s]")}
    for plot, (xlim, ylim) in limits.items():
        strips, pos, labels = geometry.grid_2d(xlim, ylim)
        rec.log(f"/phase/{plot}/grid", rr.LineStrips2D(strips, colors=[(90, 90, 90)],
                                                       radii=[-0.5], draw_order=-10.0), static=True)
        rec.log(f"/phase/{plot}/ticks", rr.Points2D(pos, radii=[-0.1], labels=labels,
                                                    colors=[(150, 150, 150)]), static=True)
        xt, yt = titles[plot]
        x0, x1 = float(np.min(pos[:, 0])), float(np.max(pos[:, 0]))
        y0, y1 = float(np.min(pos[:, 1])), float(np.max(pos[:, 1]))
        gap = 0.09 * (x1 - x0)
        # x title below the axis, centred; y title above the top of the axis (2D y points down)
        rec.log(f"/phase/{plot}/axes", rr.Points2D(
            [[0.5 * (x0 + x1), y1 + gap], [x0, y0 - gap]], radii=[-0.1], labels=[xt, yt],
            colors=[(220, 220, 220)]), static=True)


def log_legend(rec: rr.RecordingStream) -> None:
    """A text panel explaining colours and frames."""
    bands = ", ".join(f"{label}" for _, _, label, _ in BANDS)
    rec.log("/about", rr.TextDocument(
        "## chuteviz replay\n\n"
        "* One colour per quantity: pitch orange, yaw blue, their total (α_tot, RSS) white. "
        "Compared runs are told apart by brightness (the first brightest); a sweep gives each "
        "run its own colour and plots α_tot, RSS and f_n only.\n"
        f"* Phase traces of one run are coloured by altitude band: lavender {BANDS[0][2]}, "
        f"teal {BANDS[1][2]}, pink {BANDS[2][2]} ({bands}); the big dot is the current state.\n"
        "* The system view moves with the CG (axes east, north, up). The canopy trail covers "
        f"the last {TRAIL_S:.0f} s (or {TRAIL_ALT_M} m on the altitude timeline): a line for "
        "planar pitching, a circle or ellipse for coning.\n"
        "* Two timelines: `sim_time`, and `system_altitude_m` to scrub by altitude.\n",
        media_type=rr.MediaType.MARKDOWN), static=True)


def log_overlay(rec: rr.RecordingStream, name: str, recon: Reconstruction,
                marker: str = "circle") -> list[str]:
    """A reconstruction's channels as point series (markers, in the quantity's colour, so a
    measured α_tot sits on the simulated α_tot lines) on both timelines. Returns the groups."""
    cols = recon.columns
    groups = []
    for group, qty, column, scale, label in OVERLAY_SERIES:
        color = _shade(QUANTITY_COLORS[qty], 1.15)
        if column not in cols:
            continue
        v = np.asarray(cols[column], dtype=float) * scale
        ok = np.isfinite(v)
        path = f"/overlays/{name}/{group}/{qty}"
        rec.log(path, rr.SeriesPoints(colors=[color], names=[f"{label} · {recon.name}"],
                                      markers=[marker], marker_sizes=[2.5]), static=True)
        sel_idx = [rr.TimeColumn(TIME, duration=cols["time_s"][ok]),
                   rr.TimeColumn(ALTITUDE,
                                 sequence=np.rint(cols["altitude_m"][ok]).astype(np.int64))]
        rec.send_columns(path, indexes=sel_idx, columns=rr.Scalars.columns(scalars=v[ok]))
        groups.append(group)
    return groups


def plot_ranges(styles_trajs, recons: Sequence[Reconstruction] = (),
                window_s: tuple[float, float] | None = None) -> dict[str, tuple[float, float]]:
    """y range of each plot group over what it draws (every run's series, the overlays),
    over the whole descent or, with ``window_s``, that time window; see
    :func:`geometry.decade_range`."""
    spans: dict[str, list[float]] = {}

    def add(group, t, v):
        v = np.asarray(v, dtype=float)
        if window_s is not None:
            v = v[(t >= window_s[0]) & (t <= window_s[1])]
        v = v[np.isfinite(v)]
        if v.size:
            lo, hi = spans.get(group, (np.inf, -np.inf))
            spans[group] = (min(lo, float(v.min())), max(hi, float(v.max())))

    for style, traj in styles_trajs:
        for group, qty, column, scale, _, _ in SERIES:
            if style.plots(group, qty):
                add(group, traj.time_s, np.asarray(traj[column]) * scale)
    for recon in recons:
        for group, _, column, scale, _ in OVERLAY_SERIES:
            if column in recon.columns:
                add(group, recon.time_s, np.asarray(recon.columns[column]) * scale)
    return {g: geometry.decade_range(lo, hi) for g, (lo, hi) in spans.items()}


def phase_limits(trajs: Sequence[Trajectory], recons: Sequence[Reconstruction] = (),
                 window_s: tuple[float, float] | None = None) -> dict:
    """Ranges of the two phase plots [deg, deg/s]: symmetric, rounded out to the grid step,
    over the whole runs or, with ``window_s``, over that time window (a later tumble then
    leaves the plot rather than shrinking the transient to a dot)."""
    def within(t, v):
        v = np.asarray(v, dtype=float)
        return v if window_s is None else v[(t >= window_s[0]) & (t <= window_s[1])]

    out = {}
    for plot, (xc, yc), (xo, yo) in (("angles", ("yaw_rad", "pitch_rad"), ("yaw_deg", "pitch_deg")),
                                     ("rates", ("yaw_rate_rad_s", "pitch_rate_rad_s"),
                                      ("yaw_rate_deg_s", "pitch_rate_deg_s"))):
        xs = [within(t.time_s, t[xc]) * DEG for t in trajs] + [
            within(r.time_s, r.columns[xo]) for r in recons if xo in r.columns]
        ys = [within(t.time_s, t[yc]) * DEG for t in trajs] + [
            within(r.time_s, r.columns[yo]) for r in recons if yo in r.columns]
        v = np.abs(np.concatenate(xs + ys)) if xs or ys else np.zeros(1)
        v = v[np.isfinite(v)]
        half = max(float(np.max(v)) if v.size else 0.0, 1e-3)
        step = geometry.nice_step(2 * half)
        half = np.ceil(half / step) * step
        out[plot] = ((-half, half), (-half, half))
    return out


__all__ = ["ALTITUDE", "BANDS", "SERIES", "TIME", "RunStyle", "axis_tip_offset", "band_colors",
           "log_legend", "log_modes", "log_overlay", "log_phase_grids", "log_resonance_marks",
           "log_run_samples", "log_run_static", "log_world_path", "phase_limits",
           "unique_names", "vertical_scale"]
