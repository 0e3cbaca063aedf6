"""Seed Section III.B, Figs. 6-13: coning from combined 1 and 20 deg pitch and yaw offsets.

    python examples/paper/coning.py -o out/paper-coning

With the printed Q equation, pitch and yaw have different gravity stiffness, so a diagonal
(pitch + yaw) disturbance does not swing in one plane: the two planes oscillate at different
frequencies and the plane of motion precesses, which the seed reads as coning. The
axisymmetric (consistent) system swings in the plane it was displaced in, and damps. A cone
that physics does cause is the coning-trim15 preset: a canopy whose C_N crosses zero at 15 deg.
"""

from __future__ import annotations

import numpy as np
from _paper import (
    COLOR,
    FORMS,
    LABEL,
    Row,
    at_altitude,
    band,
    fmt_km,
    plot_tilt_trace,
    pyplot,
    standalone,
    tilt_deg,
)


def _rates(t, sel):
    return np.degrees(t.pitch_rate_rad_s[sel]), np.degrees(t.yaw_rate_rad_s[sel])


def _phase_figure(study, runs, top_m, bottom_m, title, name):
    plt = pyplot()
    fig, axs = plt.subplots(1, 2, figsize=(8, 3.8), layout="constrained")
    peaks = {}
    for ax, f in zip(axs, FORMS):
        t = runs[f]
        sel = band(t, top_m, bottom_m)
        q, p = _rates(t, sel)
        peaks[f] = float(np.max(np.hypot(q, p))) if sel.any() else float("nan")
        ax.plot(q, p, color=COLOR[f], lw=0.6)
        ax.set(xlabel="pitch rate Q [deg/s]", ylabel="yaw rate P [deg/s]", title=LABEL[f])
        ax.set_aspect("equal", adjustable="datalim")
        ax.ticklabel_format(style="sci", scilimits=(-3, 3))
    fig.suptitle(title)
    return study.save(fig, name), peaks


def _rss_figure(study, runs, title, name):
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(6, 3.6), layout="constrained")
    for f in FORMS:
        t = runs[f]
        ax.semilogy(t.altitude_m / 1e3, np.maximum(np.degrees(t.rss_rate_rad_s), 1e-60),
                    color=COLOR[f], lw=0.8, label=LABEL[f])
    ax.axhline(0.1, color="0.5", ls=":", lw=1, label="0.1 deg/s")
    ax.set(xlabel="altitude [km]", ylabel="RSS of P and Q [deg/s]", xlim=(80, 0),
           ylim=(1e-60, 1e2), title=title)
    ax.legend(fontsize=7)
    return study.save(fig, name)


def _index(study, runs):
    return {f: study.metrics(runs[f]) for f in FORMS}


def run(study) -> list[Row]:
    plt = pyplot()
    c1 = {f: study.run("coning-1", f) for f in FORMS}
    c20 = {f: study.run("coning-20", f) for f in FORMS}
    m1, m20 = _index(study, c1), _index(study, c20)
    rows = []

    img6 = _rss_figure(study, c1, "Fig. 6: coning-1, RSS rate (undisturbed)",
                       "fig06-coning1-rss.png")
    rows.append(Row(
        6, "\"Coupled pitch/yaw dynamics damp initially and begin an unorganized coning motion "
           "in low-altitude flight\"",
        f"damps (under 0.1 deg/s from {fmt_km(m1['as-published']['settle_altitude_m'])}) to "
        f"~1e-54 deg/s, then regrows below the {fmt_km(m1['as-published']['linear_crossing_m'])} "
        f"crossing and tumbles (onset `{m1['as-published']['onset_status']}`)",
        f"damps (from {fmt_km(m1['consistent']['settle_altitude_m'])}) and keeps damping to "
        f"the ground: no low-altitude motion at all",
        "partly", "the low-altitude motion needs the printed sign, and its altitude is set by "
                  "an undisturbed residual", img6))

    img7, pk7 = _phase_figure(study, c1, 80e3, 40e3, "Fig. 7: coning-1, P against Q, 80-40 km",
                              "fig07-coning1-phase-high.png")
    rows.append(Row(
        7, "\"Nearly planar motion in high altitude flight\"",
        f"coning index {m1['as-published']['coning_index_80_40km']:.2f} (0 planar, 1 circular)",
        f"coning index {m1['consistent']['coning_index_80_40km']:.2f}: one diagonal plane",
        "reproduced", "released in a diagonal plane, both forms swing in it while the "
                      "aerodynamic stiffness dominates", img7))

    img8, pk8 = _phase_figure(study, c1, 40e3, 10e3, "Fig. 8: coning-1, P against Q, 40-10 km",
                              "fig08-coning1-phase-mid.png")
    low8 = {f: float(np.degrees(c1[f].rss_rate_rad_s[band(c1[f], 12e3, 10e3)]).max())
            for f in FORMS}
    rows.append(Row(
        8, "\"Re-excited into a light coning motion as it descends deeper\"",
        f"the RSS rate decays from {pk8['as-published']:.0e} deg/s at 40 km to "
        f"{low8['as-published']:.0e} deg/s at 12-10 km",
        f"decays from {pk8['consistent']:.0e} deg/s at 40 km to {low8['consistent']:.0e} "
        "deg/s at 12-10 km",
        "not reproduced", "nothing re-excites an undisturbed system between 40 and 10 km in "
                          "either form: the equations hold no source for it",
        img8, {"peak_rss_deg_s": pk8}))

    fig, ax = plt.subplots(figsize=(5, 3.6), layout="constrained")
    for f in FORMS:
        ax.plot(c1[f].altitude_m / 1e3, c1[f].cg_fraction, color=COLOR[f], lw=1.5 if
                f == "consistent" else 0.8, ls="-" if f == "consistent" else "--",
                label=LABEL[f])
    ax.set(xlabel="altitude [km]", ylabel="L_c / L (CG to canopy CP, per trailing distance)",
           xlim=(80, 0), ylim=(0, 1), title="Fig. 9: CG distance from the canopy CP")
    ax.legend(fontsize=7)
    img9 = study.save(fig, "fig09-cg-fraction.png")
    t = c1["consistent"]
    cg = {k: at_altitude(t.altitude_m, t.cg_fraction, k * 1e3) for k in (40, 10, 0)}
    rows.append(Row(
        9, "\"CG distance from the canopy CP, normalized by the canopy trailing distance\": "
           "moves towards the canopy below 40 km",
        "the same curve (mass properties do not depend on the form)",
        f"L_c/L = {cg[40]:.2f} at 40 km, {cg[10]:.2f} at 10 km, {cg[0]:.2f} at the ground",
        "reproduced", "K_app apparent mass at the canopy, Tables 1-2 masses", img9,
        {"cg_fraction": cg}))

    img10, pk10 = _phase_figure(study, c1, 10e3, 0.0, "Fig. 10: coning-1, P against Q, 10-0 km",
                                "fig10-coning1-phase-low.png")
    rows.append(Row(
        10, "\"Final region of flight is very dynamic and shows evidence of coning\"",
        f"tumbling, peak RSS rate {pk10['as-published']:.0f} deg/s, coning index "
        f"{m1['as-published']['coning_index_10_0km']:.2f}",
        f"peak RSS rate {pk10['consistent']:.0e} deg/s: at rest",
        "partly", "violent low-altitude motion only with the printed sign, and it is a "
                  "divergence (tumble), not a cone", img10, {"peak_rss_deg_s": pk10}))

    img11 = _rss_figure(study, c20, "Fig. 11: coning-20, RSS rate (undisturbed)",
                        "fig11-coning20-rss.png")
    rows.append(Row(
        11, "\"Large, coupled initial disturbance results in similar coupling characteristics "
            "... but more significant\"",
        f"settles from {fmt_km(m20['as-published']['settle_altitude_m'])}, regrows below the "
        "crossing as coning-1",
        f"settles from {fmt_km(m20['consistent']['settle_altitude_m'])} and stays at rest",
        "partly", "as Fig. 6", img11))

    # the explanation: the same diagonal release, 5 deg in pitch and in yaw at 20 km at the
    # steady-descent speed, under both forms; and a cone that physics causes
    diag = {f: study.run("coning-20", f, "diagonal-20km", **{
        "initial.altitude_m": 20000.0, "initial.velocity_m_s": [0.0, 0.0, 24.0],
        "initial.pitch_deg": 5.0, "initial.yaw_deg": 5.0}) for f in FORMS}
    trim = study.run("coning-trim15", "consistent")

    fig, axs = plt.subplots(1, 3, figsize=(11, 3.9), layout="constrained")
    idx = {}
    for ax, f in zip(axs[:2], FORMS):
        sel = diag[f].time_s <= 200.0
        plot_tilt_trace(ax, diag[f], sel, COLOR[f], f"5+5 deg at 20 km, 200 s:\n{LABEL[f]}")
        idx[f] = study.metrics(diag[f])["coning_index_40_10km"]
    sel = band(trim, 10e3, 5e3)
    plot_tilt_trace(axs[2], trim, sel, "tab:green", "coning-trim15, 10-5 km:\na physical cone")
    fig.suptitle("Why the seed sees coning: with the printed sign pitch and yaw stiffness "
                 "differ, so a diagonal swing precesses")
    img_why = study.save(fig, "fig12-coning-explained.png")
    mt = study.metrics(trim)
    tilt_trim = tilt_deg(trim)[sel]
    rows.append(Row(
        12, "\"Definitive coning motion is initiated around 40 km altitude and becomes more "
            "organized within 10 km\"",
        f"coning-20 has no motion left at 40-10 km (~1e-50 deg/s). A fresh diagonal 5+5 deg "
        f"release at 20 km precesses into an ellipse: coning index {idx['as-published']:.2f}",
        f"the same release swings in its own plane and damps: coning index "
        f"{idx['consistent']:.2f}. coning-trim15 (C_N = 0 at 15 deg) cones at "
        f"{np.median(tilt_trim):.0f} deg tilt, index {mt['coning_index_10_0km']:.2f}",
        "not reproduced", "the seed's coning is the printed sign's unequal pitch and yaw "
                          "stiffness; an axisymmetric system needs a cause, such as a non-zero "
                          "trim angle, to cone", img_why,
        {"coning_index_diagonal": idx, "trim15_tilt_deg": float(np.median(tilt_trim))}))

    img13, pk13 = _phase_figure(study, c20, 20e3, 0.0,
                                "Fig. 13: coning-20, P against Q, final 20 km",
                                "fig13-coning20-phase-low.png")
    rows.append(Row(
        13, "\"The final 20 km of flight begins to converge into similar behavior shown from "
            "the small disturbance example\"",
        f"the same tumble as coning-1 (peak RSS {pk13['as-published']:.0f} deg/s)",
        f"at rest (peak RSS {pk13['consistent']:.0e} deg/s)",
        "partly", "the initial condition is washed out in both forms, as the seed says; what "
                  "follows is the printed sign's divergence", img13))
    return rows


if __name__ == "__main__":
    standalone(run, __doc__)
