"""Seed Section III.C, Figs. 14-16: 1 and 25 m/s gusts at 20 km, along one axis or across two;
and the measured effect of the modelling choices the seed leaves open.

    python examples/paper/gusts.py -o out/paper-gusts
"""

from __future__ import annotations

import numpy as np
from _paper import (
    COLOR,
    FORMS,
    LABEL,
    LIGHT,
    Row,
    fmt_km,
    plot_tilt_trace,
    pyplot,
    standalone,
    tilt_deg,
)

#: What the gust presets assume (the seed gives no shape or duration): a 10 s 1-cosine.
SHAPES = {
    "1-cosine 10 s (presets)": {},
    "1-cosine 3 s": {"wind.gusts[0].duration_s": 3.0},
    "1-cosine 30 s": {"wind.gusts[0].duration_s": 30.0},
    "1-cosine 1000 m of air": {"wind.gusts[0].length_m": 1000.0},
    "step 10 s": {"wind.gusts[0].shape": "step"},
    "ramp over 10 s, held": {"wind.gusts[0].shape": "ramp"},
    "1-cosine 10 s + fluid acceleration": {"wind.gust_fluid_acceleration": True},
}


def _after_gust(traj):
    """Samples from the gust's onset (20 km) to 10 km."""
    h = traj.altitude_m
    return (h <= 20000.0) & (h >= 10000.0)


def _tilt_figure(study, runs, title, name):
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(6, 3.6), layout="constrained")
    for (label, f), t in runs.items():
        ax.semilogy(t.altitude_m / 1e3, np.maximum(tilt_deg(t), 1e-12), color=COLOR[f],
                    lw=0.8 if "25" in label else 0.5, ls="-" if "25" in label else "--",
                    label=f"{label}, {LABEL[f]}")
    ax.set(xlabel="altitude [km]", ylabel="axis tilt from vertical [deg]", xlim=(21, 0),
           ylim=(1e-12, 200), title=title)
    ax.legend(fontsize=6)
    return study.save(fig, name)


def _trace_figure(study, runs, title, name):
    plt = pyplot()
    fig, axs = plt.subplots(1, 2, figsize=(8, 3.9), layout="constrained")
    for ax, f in zip(axs, FORMS):
        t = runs[f]
        sel = (t.altitude_m <= 20000.0) & (t.altitude_m >= 15000.0)
        plot_tilt_trace(ax, t, sel, COLOR[f], LABEL[f])
    fig.suptitle(title)
    return study.save(fig, name)


def run(study) -> list[Row]:
    g = {(size, f): study.run(f"gust-{size}-single", f) for size in (1, 25) for f in FORMS}
    x = {(size, f): study.run(f"gust-{size}-cross", f) for size in (1, 25) for f in FORMS}
    mg = {k: study.metrics(t) for k, t in g.items()}
    mx = {k: study.metrics(t) for k, t in x.items()}
    rows = []
    img14 = _tilt_figure(study, {(f"{s} m/s", f): g[s, f] for s in (1, 25) for f in FORMS},
                         "Fig. 14: single-axis gusts at 20 km", "fig14-gust-single.png")
    peak = {k: float(tilt_deg(t)[_after_gust(t)].max()) for k, t in g.items()}
    rows.append(Row(
        14, "\"the system aerodynamics provide enough control to initially damp the system "
            "quickly; however ... becomes unstable below 10 km\"; \"nearly identical for both "
            "large and small gusts\"",
        f"peak tilt {peak[1, 'as-published']:.2f} / {peak[25, 'as-published']:.1f} deg "
        f"(1 / 25 m/s), damped to {mg[1, 'as-published']['onset_floor_deg']:.0e} / "
        f"{mg[25, 'as-published']['onset_floor_deg']:.0e} deg by the "
        f"{fmt_km(mg[1, 'as-published']['linear_crossing_m'])} crossing, then diverges: onset "
        f"`{mg[1, 'as-published']['onset_status']}`",
        f"peak tilt {peak[1, 'consistent']:.2f} / {peak[25, 'consistent']:.1f} deg, damped, "
        f"stable to the ground (`{mg[1, 'consistent']['onset_status']}`)",
        "partly", "quick damping in both forms; the instability below 10 km needs the printed "
                  "sign, and grows from a residual the gust left ~1e-8 deg deep, so its "
                  "altitude is not a property of the gust", img14,
        {"peak_tilt_deg": {f"{k[0]} {k[1]}": v for k, v in peak.items()}}))

    img15 = _tilt_figure(study, {(f"{s} m/s", f): x[s, f] for s in (1, 25) for f in FORMS},
                         "Fig. 15: cross-axis (north-east) gusts at 20 km",
                         "fig15-gust-cross.png")
    ci = {k: study.metrics(t)["coning_index_40_10km"] for k, t in x.items()}
    rows.append(Row(
        15, "\"a gust coupled across planes immediately perturbs the system into a significant "
            "coning instability mode\"",
        f"coning index 40-10 km {ci[1, 'as-published']:.2f} / {ci[25, 'as-published']:.2f} "
        f"(1 / 25 m/s): the swing precesses; then the same divergence as Fig. 14 "
        f"(`{mx[25, 'as-published']['onset_status']}`)",
        f"coning index {ci[1, 'consistent']:.0e} / {ci[25, 'consistent']:.0e}: a planar "
        "swing in the gust's plane, damped",
        "partly", "the coupling across planes is the printed sign's unequal stiffness; "
                  "an axisymmetric system answers a diagonal gust in its plane", img15,
        {"coning_index_40_10km": {f"{k[0]} {k[1]}": v for k, v in ci.items()}}))

    xp = x[25, "as-published"]
    peak_x = float(tilt_deg(xp)[_after_gust(xp)].max())
    img16 = _trace_figure(study, {f: x[25, f] for f in FORMS},
                          "Fig. 16: 25 m/s cross gust, axis tilt trace, 20-15 km",
                          "fig16-gust-cross-trace.png")
    rows.append(Row(
        16, "\"Coning motion becomes evident soon after the coupled wind gust at 20 km\"",
        f"a precessing ellipse right after the gust (index {ci[25, 'as-published']:.2f}), "
        f"peak tilt {peak_x:.0f} deg",
        "a straight line through the vertical: no coning",
        "partly", "as Fig. 15", img16))
    return rows


def choices(study) -> list[dict]:
    """The open modelling choices (issue 12, part 3), each with its measured effect."""
    out = []
    for name, over in SHAPES.items():
        cells = {}
        for f in FORMS:
            t = study.run("gust-25-cross", f, "shape-" + "".join(c for c in name if c.isalnum()),
                          **over)
            cells[f] = (float(tilt_deg(t)[_after_gust(t)].max()),
                        study.metrics(t)["coning_index_40_10km"])
        out.append({"choice": f"gust shape: {name}", "figures": "14-16 (gust-25-cross)",
                    "as-published": f"peak tilt {cells['as-published'][0]:.1f} deg, coning "
                                    f"index {cells['as-published'][1]:.2f}",
                    "consistent": f"peak tilt {cells['consistent'][0]:.1f} deg, coning index "
                                  f"{cells['consistent'][1]:.0e}"})
    for name, over in (("aoa_reference = canopy (default)", {}),
                       ("aoa_reference = cg", {"canopy.aoa_reference": "cg"}),
                       ("velocity_frame = body (default)", {}),
                       ("velocity_frame = ned (Table 2 as vertical)",
                        {"initial.velocity_frame": "ned"})):
        cells = {}
        for f in FORMS:
            tag = "choice-" + "".join(c for c in name.split("(")[0] if c.isalnum())
            t = study.run("pitch-10", f, tag, **LIGHT, **{"wind.turbulence.seed": 1}, **over)
            mt = study.metrics(t)
            cells[f] = (f"settles from {fmt_km(mt['settle_altitude_m'])}, max alpha_tot "
                        f"80-40 km {mt['max_alpha_80_40km_deg']:.1f} deg, onset "
                        f"{fmt_km(mt['onset_altitude_m'])} ({mt['onset_status']})")
        out.append({"choice": name, "figures": "2-3 (pitch-10, light turbulence seed 1)",
                    "as-published": cells["as-published"], "consistent": cells["consistent"]})
    return out


if __name__ == "__main__":
    standalone(run, __doc__)
