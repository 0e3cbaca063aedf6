"""The replay layout, embedded in every recording."""

from __future__ import annotations

from typing import Mapping, Sequence

import rerun.blueprint as rrb

from chuteviz.viewer.recording import ALTITUDE, TIME, TRAIL_ALT_M, TRAIL_S

#: (group, title) of every time-series view; units in the titles.
PLOTS = {
    "altitude": "Altitude [km]",
    "mach": "Mach [-]",
    "angles": "Pitch θ, yaw φ, total AoA α_tot [deg]",
    "rates": "Pitch rate Q, yaw rate P, RSS [deg/s]",
    "cg": "CG fraction L_c/L [-]",
    "mass": "Canopy apparent mass [kg]",
    "descent": "Descent rate [m/s]",
    "q": "Dynamic pressure [Pa]",
    "airspeed": "Airspeed [m/s]",
    "resonance": "Natural and shedding frequency f_n, f_PVS [Hz]",
    "margin": "Frequency margin (f_PVS - f_n)/f_n [%], ±20% band",
    "damping": "Linear-mode damping ratio ζ at the flight altitude (ζ = 0 marked; < 0 grows)",
}


def _history():
    """Everything up to the cursor, on both timelines (altitude decreases in time)."""
    return rrb.VisibleTimeRanges([
        rrb.VisibleTimeRange(TIME, start=rrb.TimeRangeBoundary.infinite(),
                             end=rrb.TimeRangeBoundary.cursor_relative()),
        rrb.VisibleTimeRange(ALTITUDE, start=rrb.TimeRangeBoundary.cursor_relative(),
                             end=rrb.TimeRangeBoundary.infinite()),
    ])


def _trail():
    """The last TRAIL_S seconds (or TRAIL_ALT_M metres of descent) before the cursor."""
    return rrb.VisibleTimeRanges([
        rrb.VisibleTimeRange(TIME, start=rrb.TimeRangeBoundary.cursor_relative(seconds=-TRAIL_S),
                             end=rrb.TimeRangeBoundary.cursor_relative()),
        rrb.VisibleTimeRange(ALTITUDE, start=rrb.TimeRangeBoundary.cursor_relative(),
                             end=rrb.TimeRangeBoundary.cursor_relative(seq=TRAIL_ALT_M)),
    ])


def blueprint(runs: Sequence[str], overlays: Mapping[str, Sequence[str]], vscale: float,
              limits: Mapping[str, tuple], system_extent_m: float,
              extra_plots: Sequence[str] = (),
              images: Sequence[tuple[str, str]] = (), images_title: str = "Resonance maps",
              damping: bool = False) -> rrb.Blueprint:
    """The chuteviz layout.

    Parameters
    ----------
    runs : run entity names (under /runs, /system, /world, /phase)
    overlays : reconstruction name -> plot groups it has
    vscale : the world view's vertical division factor
    limits : phase-plot ranges from :func:`recording.phase_limits`
    system_extent_m : system size for the 3D camera
    extra_plots : further plot groups with data (e.g. "airspeed" when a reconstruction has it)
    images : (entity path, title) of images (the resonance maps) for a second tab
    images_title : that tab's name
    damping : add the plot of the linear modes' damping ratios (``chuteviz stability``)
    """
    d = 1.6 * system_extent_m
    system = rrb.Spatial3DView(
        name="System, moving with the CG [m]", origin="/system",
        overrides={f"/system/{r}/trace": _trail() for r in runs},
        eye_controls=rrb.EyeControls3D(position=[-d, -0.8 * d, 0.45 * d],
                                       look_target=[0, 0, 0.3 * system_extent_m],
                                       eye_up=[0, 0, 1]))
    world = rrb.Spatial3DView(
        name=f"World: east, north [m]; up [m ÷ {vscale:g}]", origin="/world",
        overrides={f"/world/{r}/flown": _history() for r in runs})
    phase = []
    for plot, title in (("angles", "Pitch θ (up) vs yaw φ (right) [deg]"),
                        ("rates", "Pitch rate Q (up) vs yaw rate P (right) [deg/s]")):
        (x0, x1), (y0, y1) = limits[plot]
        mx, my = 0.16 * (x1 - x0), 0.16 * (y1 - y0)  # room for the tick labels and titles
        phase.append(rrb.Spatial2DView(
            name=title, origin=f"/phase/{plot}",
            visual_bounds=rrb.VisualBounds2D(x_range=[x0 - mx, x1 + mx],
                                             y_range=[y0 - my, y1 + my]),
            overrides={f"/phase/{plot}/{r}/trace": _history() for r in runs}))

    def plot(group, y_range=None):
        contents = [f"/runs/{r}/{group}/**" for r in runs]
        contents += [f"/overlays/{o}/{group}/**" for o, groups in overlays.items()
                     if group in groups]
        return rrb.TimeSeriesView(
            name=PLOTS[group], origin="/", contents=contents,
            plot_legend=rrb.PlotLegend(corner="RightTop", visible=True),
            axis_y=rrb.ScalarAxis(range=y_range) if y_range else None,
            # the whole run (on either timeline); linking the axes to the time panel would
            # replace this with the panel's window around the cursor
            axis_x=rrb.TimeAxis(view_range=rrb.TimeRange(
                start=rrb.TimeRangeBoundary.infinite(), end=rrb.TimeRangeBoundary.infinite())))

    series = rrb.Vertical(
        rrb.Horizontal(plot("altitude"), plot("mach")),
        plot("angles"),
        plot("rates"),
        rrb.Horizontal(plot("cg"), plot("mass")),
        rrb.Horizontal(plot("descent"), plot("q"), *[plot(g) for g in extra_plots]),
        rrb.Horizontal(plot("resonance"), plot("margin", y_range=(-100.0, 100.0))),
        *([plot("damping", y_range=(-1.05, 1.05))] if damping else []),
        row_shares=[2, 3, 3, 2, 2, 2] + ([2] if damping else []))
    left = rrb.Vertical(rrb.Horizontal(system, world, column_shares=[3, 2]),
                        rrb.Horizontal(*phase), row_shares=[3, 2])
    main = rrb.Horizontal(left, series, column_shares=[5, 4], name="Replay")
    if images:
        maps = rrb.Grid(*[rrb.Spatial2DView(name=title, origin=path) for path, title in images],
                        name=images_title)
        main = rrb.Tabs(main, maps)
    return rrb.Blueprint(
        main,
        rrb.TimePanel(timeline=TIME, state="collapsed"),
        rrb.SelectionPanel(state="collapsed"),
        rrb.BlueprintPanel(state="collapsed"),
        collapse_panels=False)
