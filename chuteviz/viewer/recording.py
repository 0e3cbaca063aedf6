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
``altitude_m`` (a sequence of whole metres), so a user can scrub by altitude as the seed's
figures read.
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
from chuteviz.viewer import geometry
from chuteviz.viewer.overlay import Reconstruction

TIME = "sim_time"
ALTITUDE = "altitude_m"
DEG = 180.0 / np.pi
BAND_COLORS = ((80, 150, 255), (255, 175, 40), (235, 60, 60))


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
RUN_COLORS = ((235, 130, 40), (60, 150, 235), (80, 190, 90), (205, 80, 190), (170, 170, 170),
              (240, 220, 60))
TRAIL_S = 60.0  # [s] coning-trace window on the time timeline
TRAIL_ALT_M = 1000  # [m] the same on the altitude timeline

#: (group, quantity, column, scale, label) of every plotted series.
SERIES = (
    ("altitude", "altitude_km", "altitude_m", 1e-3, "altitude"),
    ("mach", "mach", "mach", 1.0, "Mach"),
    ("angles", "pitch_deg", "pitch_rad", DEG, "pitch θ"),
    ("angles", "yaw_deg", "yaw_rad", DEG, "yaw φ"),
    ("angles", "alpha_deg", "total_angle_of_attack_rad", DEG, "α_tot"),
    ("rates", "pitch_rate_deg_s", "pitch_rate_rad_s", DEG, "pitch rate Q"),
    ("rates", "yaw_rate_deg_s", "yaw_rate_rad_s", DEG, "yaw rate P"),
    ("rates", "rss_rate_deg_s", "rss_rate_rad_s", DEG, "RSS"),
    ("cg", "cg_fraction", "cg_fraction", 1.0, "L_c/L"),
    ("mass", "apparent_mass_kg", "apparent_mass_kg", 1.0, "m_app"),
    ("descent", "descent_rate_m_s", "descent_rate_m_s", 1.0, "descent rate"),
    ("q", "dynamic_pressure_pa", "dynamic_pressure_pa", 1.0, "q"),
    ("resonance", "natural_frequency_hz", "natural_frequency_hz", 1.0, "f_n"),
    ("resonance", "pvs_frequency_hz", "pvs_frequency_hz", 1.0, "f_PVS"),
    ("margin", "frequency_margin_pct", "frequency_margin_pct", 1.0, "margin"),
)
MARGIN_BAND_PCT = MARGIN_BANDS_PCT[0]  # the band marked on the margin plot (seed IV.D)
#: Reconstruction columns and the plot group and quantity they join.
OVERLAY_SERIES = (
    ("altitude", "altitude_km", "altitude_m", 1e-3, "altitude"),
    ("angles", "alpha_deg", "total_angle_of_attack_deg", 1.0, "α_tot"),
    ("angles", "pitch_deg", "pitch_deg", 1.0, "pitch θ"),
    ("angles", "yaw_deg", "yaw_deg", 1.0, "yaw φ"),
    ("rates", "pitch_rate_deg_s", "pitch_rate_deg_s", 1.0, "pitch rate Q"),
    ("rates", "yaw_rate_deg_s", "yaw_rate_deg_s", 1.0, "yaw rate P"),
    ("airspeed", "airspeed_m_s", "airspeed_m_s", 1.0, "airspeed"),
)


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
    name: str
    color: tuple[int, int, int]
    label_suffix: str  # "" for a single run, " · <name>" when several are compared
    tip_beyond_cp_m: float = 20.0  # the traced axis tip: this far beyond the canopy CP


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
    shades = (1.0, 0.65, 1.35)
    k_in_group: dict[str, int] = {}
    for group, qty, _, _, label in SERIES:
        k = k_in_group.get(group, 0)
        k_in_group[group] = k + 1
        rec.log(f"/runs/{style.name}/{group}/{qty}",
                rr.SeriesLines(colors=[_shade(style.color, shades[k % 3])], widths=[1.5],
                               names=[label + style.label_suffix]), static=True)
    c = case.canopy
    dp = c.projected_diameter_ratio * c.diameter_m
    strips, skirt = geometry.rigging(c.trailing_distance_m, dp)
    dome = geometry.canopy_dome(dp, skirt)
    base = f"/system/{style.name}"
    rec.log(f"{base}/payload/canopy", rr.Mesh3D(
        vertex_positions=dome.vertices, triangle_indices=dome.triangles,
        vertex_normals=dome.normals, albedo_factor=style.color + (255,)), static=True)
    rec.log(f"{base}/payload/rigging", rr.LineStrips3D(
        strips, colors=[(210, 210, 210)], radii=[0.06]), static=True)
    rec.log(f"{base}/payload/body", rr.Boxes3D(
        half_sizes=[[2.0, 2.0, 1.4]], centers=[[0.0, 0.0, -1.4]], colors=[(120, 170, 220)],
        fill_mode="solid"), static=True)
    rec.log(f"{base}/cg", rr.Points3D([[0.0, 0.0, 0.0]], radii=[0.7], colors=[(255, 255, 255)],
                                      labels=["CG"]), static=True)
    # sizes and fixed colours of the per-sample points, once (negative radii: UI points)
    light = _shade(style.color, 1.5)
    rec.log(f"{base}/trace", rr.Points3D.from_fields(radii=[-2.5], colors=[light]), static=True)
    rec.log(f"{base}/wind", rr.Arrows3D.from_fields(radii=[0.25], colors=[(120, 220, 255)]),
            static=True)
    rec.log(f"/world/{style.name}/now", rr.Points3D.from_fields(radii=[-6.0], colors=[style.color]),
            static=True)
    rec.log(f"/world/{style.name}/flown", rr.Points3D.from_fields(radii=[-1.5]), static=True)
    for plot in ("angles", "rates"):
        rec.log(f"/phase/{plot}/{style.name}/trace", rr.Points2D.from_fields(radii=[-1.2]),
                static=True)
        rec.log(f"/phase/{plot}/{style.name}/now",
                rr.Points2D.from_fields(radii=[-5.0], colors=[style.color]), static=True)


#: History trails (the axis-tip trace, the path flown, the phase traces) are drawn from the
#: samples at about this rate [Hz]; the time series and current-state markers use every sample.
TRAIL_RATE_HZ = 5.0


def log_run_samples(rec: rr.RecordingStream, style: RunStyle, cols: Mapping[str, np.ndarray],
                    vscale: float) -> None:
    """Every time-varying entity of a run for a block of samples (whole columns at once)."""
    idx = indexes(cols)
    t = np.asarray(cols["time_s"])
    n = len(t)
    # the samples drawn in trails: every k-th on the output grid (k from the grid spacing)
    dt = float(np.median(np.diff(t))) if n > 2 else 1.0
    k = max(1, int(round(1.0 / (TRAIL_RATE_HZ * dt)))) if dt > 0 else 1
    grid = np.rint(t / dt).astype(np.int64) if dt > 0 else np.arange(n)
    keep = np.flatnonzero(grid % k == 0)
    trail_idx = indexes({"time_s": t[keep], "altitude_m": np.asarray(cols["altitude_m"])[keep]})
    for group, qty, column, scale, _ in SERIES:
        v = np.asarray(cols[column])
        rec.send_columns(f"/runs/{style.name}/{group}/{qty}", indexes=idx,
                         columns=rr.Scalars.columns(scalars=v * scale if scale != 1.0 else v))
    cg = np.column_stack([cols["cg_east_m"], cols["cg_north_m"], cols["altitude_m"]])
    payload = np.column_stack([cols["payload_east_m"], cols["payload_north_m"],
                               cols["payload_altitude_m"]]) - cg
    canopy = np.column_stack([cols["canopy_east_m"], cols["canopy_north_m"],
                              cols["canopy_altitude_m"]]) - cg
    quat = np.column_stack([cols["quat_x"], cols["quat_y"], cols["quat_z"], cols["quat_w"]])
    base = f"/system/{style.name}"
    rec.send_columns(f"{base}/payload", indexes=idx,
                     columns=rr.Transform3D.columns(translation=payload, quaternion=quat))
    axis = canopy - payload
    axis /= np.linalg.norm(axis, axis=1)[:, None]
    _points(rec, f"{base}/trace", trail_idx, (canopy + style.tip_beyond_cp_m * axis)[keep])
    wind = np.column_stack([cols["wind_east_m_s"], cols["wind_north_m_s"], cols["wind_up_m_s"]])
    if np.any(wind):
        rec.send_columns(f"{base}/wind", indexes=idx, columns=rr.Arrows3D.columns(
            origins=canopy + np.array([0.0, 0.0, 12.0]), vectors=wind).partition([1] * n))
    world = cg / np.array([1.0, 1.0, vscale])
    wbase = f"/world/{style.name}"
    bands = band_colors(np.asarray(cols["altitude_m"]))
    _points(rec, f"{wbase}/now", idx, world)
    _points(rec, f"{wbase}/flown", trail_idx, world[keep], bands[keep])
    for plot, (xc, yc) in (("angles", ("yaw_rad", "pitch_rad")),
                           ("rates", ("yaw_rate_rad_s", "pitch_rate_rad_s"))):
        xy = np.column_stack([np.asarray(cols[xc]) * DEG, -np.asarray(cols[yc]) * DEG])
        pbase = f"/phase/{plot}/{style.name}"
        _points(rec, f"{pbase}/trace", trail_idx, xy[keep], bands[keep])
        _points(rec, f"{pbase}/now", idx, xy)


def _points(rec, path, idx, positions, colors=None):
    """One point per sample; per-sample colours only when given (sizes and fixed colours are
    static components, see :func:`log_run_static`), which keeps the columns small."""
    n = len(positions)
    kind = rr.Points3D if positions.shape[1] == 3 else rr.Points2D
    kw = {"positions": positions} if colors is None else {"positions": positions, "colors": colors}
    rec.send_columns(path, indexes=idx, columns=kind.columns(**kw).partition(np.ones(n, np.int32)))


def log_world_path(rec: rr.RecordingStream, style: RunStyle, traj: Trajectory,
                   vscale: float, max_points: int = 4000) -> None:
    """The whole descent path, once, as three strips coloured by altitude band, with the
    release and landing points labelled."""
    step = max(1, len(traj) // max_points)
    h = traj.altitude_m
    pts = np.column_stack([traj.cg_east_m, traj.cg_north_m, h / vscale])
    strips, colors = [], []
    for lo, hi, _, color in BANDS:
        sel = np.flatnonzero((h >= lo) & (h < hi))
        if len(sel) > 1:
            strips.append(pts[sel[::step].tolist() + [sel[-1]]])
            colors.append(color)
    wbase = f"/world/{style.name}"
    rec.log(f"{wbase}/path", rr.LineStrips3D(strips, colors=colors, radii=[-1.0]), static=True)
    rec.log(f"{wbase}/ends", rr.Points3D(
        [pts[0], pts[-1]], radii=[-4.0], colors=[style.color, style.color],
        labels=[f"release {h[0] / 1e3:.0f} km", f"{traj.termination} {traj.time_s[-1]:.0f} s"]),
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
        rec.log(path, rr.SeriesLines(colors=[(200, 80, 200)], widths=[1.0],
                                     names=[f"±{MARGIN_BAND_PCT:g}%{style.label_suffix}"]),
                static=True)
        rec.send_columns(path, indexes=ends,
                         columns=rr.Scalars.columns(scalars=[sign * MARGIN_BAND_PCT] * 2))
    inside = np.abs(m) <= MARGIN_BAND_PCT
    rec.log(f"{base}/in_band", rr.SeriesPoints(colors=[(255, 60, 255)], markers=["circle"],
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
    if strips:
        rec.log(f"/world/{style.name}/resonance_band", rr.LineStrips3D(
            strips, colors=[(255, 60, 255)], radii=[-3.0], labels=["PVS resonance band"]),
            static=True)
    text = [f"### {style.name}: vortex-shedding resonance (St = {traj.strouhal[0]:g})", ""]
    for thr, bs in found.items():
        ranges = ", ".join(f"{a / 1e3:.1f}-{b / 1e3:.1f} km" for a, b in bs) or "none"
        text.append(f"* |margin| <= {thr:g}%: {ranges}")
    rec.log(f"/resonance/{style.name}", rr.TextDocument("\n".join(text),
                                                         media_type=rr.MediaType.MARKDOWN),
            static=True)
    return found[MARGIN_BAND_PCT]


#: (quantity, column of stability.modes_along, colour, label) on the damping plot.
DAMPING_SERIES = (
    ("pitch_pendulum_zeta", "pitch_pendulum_damping_ratio", (235, 130, 40), "ζ pitch pendulum"),
    ("yaw_pendulum_zeta", "yaw_pendulum_damping_ratio", (60, 150, 235), "ζ yaw pendulum"),
)


def log_modes(rec: rr.RecordingStream, style: RunStyle, traj: Trajectory,
              cols: Mapping[str, np.ndarray]) -> None:
    """The linear modes' damping ratios at the run's altitude (``/runs/<run>/damping``) on
    both timelines, so the plot reads against altitude on ``altitude_m``, with ζ = 0 marked."""
    idx = indexes(traj.columns)
    base = f"/runs/{style.name}/damping"
    for qty, column, color, label in DAMPING_SERIES:
        rec.log(f"{base}/{qty}", rr.SeriesLines(colors=[color], widths=[1.5],
                                                names=[label + style.label_suffix]), static=True)
        rec.send_columns(f"{base}/{qty}", indexes=idx,
                         columns=rr.Scalars.columns(scalars=np.asarray(cols[column])))
    t, h = traj.time_s, traj.altitude_m
    rec.log(f"{base}/zero", rr.SeriesLines(colors=[(220, 40, 40)], widths=[1.0],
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
        f"* Phase traces are coloured by altitude band: blue {BANDS[0][2]}, orange {BANDS[1][2]}, "
        f"red {BANDS[2][2]} ({bands}); the big dot is the current state.\n"
        "* The system view moves with the CG (axes east, north, up). The canopy trail covers "
        f"the last {TRAIL_S:.0f} s (or {TRAIL_ALT_M} m on the altitude timeline): a line for "
        "planar pitching, a circle or ellipse for coning.\n"
        "* Two timelines: `sim_time`, and `altitude_m` to scrub by altitude.\n",
        media_type=rr.MediaType.MARKDOWN), static=True)


def log_overlay(rec: rr.RecordingStream, name: str, recon: Reconstruction,
                color=(255, 255, 255)) -> list[str]:
    """A reconstruction's channels as point series on both timelines. Returns the groups."""
    cols = recon.columns
    groups = []
    for group, qty, column, scale, label in OVERLAY_SERIES:
        if column not in cols:
            continue
        v = np.asarray(cols[column], dtype=float) * scale
        ok = np.isfinite(v)
        path = f"/overlays/{name}/{group}/{qty}"
        rec.log(path, rr.SeriesPoints(colors=[color], names=[f"{label} · {recon.name}"],
                                      markers=["circle"], marker_sizes=[2.5]), static=True)
        sel_idx = [rr.TimeColumn(TIME, duration=cols["time_s"][ok]),
                   rr.TimeColumn(ALTITUDE,
                                 sequence=np.rint(cols["altitude_m"][ok]).astype(np.int64))]
        rec.send_columns(path, indexes=sel_idx, columns=rr.Scalars.columns(scalars=v[ok]))
        groups.append(group)
    return groups


def phase_limits(trajs: Sequence[Trajectory], recons: Sequence[Reconstruction] = ()) -> dict:
    """Ranges of the two phase plots [deg, deg/s]: symmetric, rounded out to the grid step."""
    out = {}
    for plot, (xc, yc), (xo, yo) in (("angles", ("yaw_rad", "pitch_rad"), ("yaw_deg", "pitch_deg")),
                                     ("rates", ("yaw_rate_rad_s", "pitch_rate_rad_s"),
                                      ("yaw_rate_deg_s", "pitch_rate_deg_s"))):
        xs = [np.asarray(t[xc]) * DEG for t in trajs] + [r.columns[xo] for r in recons
                                                        if xo in r.columns]
        ys = [np.asarray(t[yc]) * DEG for t in trajs] + [r.columns[yo] for r in recons
                                                        if yo in r.columns]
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
