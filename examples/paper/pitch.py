"""Seed Section III.A, Figs. 1-5: the pitching mode from 10 and 70 deg initial pitch offsets.

    python examples/paper/pitch.py -o out/paper-pitch
"""

from __future__ import annotations

import numpy as np
from _paper import COLOR, FORMS, LABEL, LIGHT, Row, at_altitude, fmt_km, pyplot, standalone

from chuteviz.simulation.packing import steady_descent_q_pa


def _seeds(study):
    return (1, 2) if study.quick else (1, 2, 3, 4)


def _first_above(traj, deg, below_m):
    h = traj.altitude_m
    hit = np.flatnonzero((h < below_m) & (np.degrees(traj.total_angle_of_attack_rad) >= deg))
    return float(h[hit[0]]) if hit.size else float("nan")


def run(study) -> list[Row]:
    plt = pyplot()
    p10 = {f: study.run("pitch-10", f) for f in FORMS}
    p70 = {f: study.run("pitch-70", f) for f in FORMS}
    met10 = {f: study.metrics(p10[f]) for f in FORMS}
    met70 = {f: study.metrics(p70[f]) for f in FORMS}
    rows = []

    # Fig. 1: Mach against altitude with q isobars
    fig, ax = plt.subplots(figsize=(5, 4), layout="constrained")
    for f in FORMS:
        t = p10[f]
        ax.plot(t.mach, t.altitude_m / 1e3, color=COLOR[f], label=LABEL[f], lw=1.2,
                ls="-" if f == "consistent" else "--")
    h = np.linspace(0, 80e3, 300)
    a = p10["consistent"]
    rho = at_altitude(a.altitude_m, a.density_kg_m3, h)
    c = at_altitude(a.altitude_m, a.speed_of_sound_m_s, h)
    for q_kpa in range(2, 13, 2):
        mach = np.sqrt(2 * q_kpa * 1e3 / rho) / c
        ax.plot(mach, h / 1e3, color="0.6", lw=0.7, ls=":")
        # labels on a diagonal, 2 kPa at 33 km down to 12 kPa at 8 km, so none overlap
        k = int(np.argmin(np.abs(h - (33e3 - 2.5e3 * (q_kpa - 2)))))
        ax.text(mach[k] + 0.05, h[k] / 1e3, f"{q_kpa} kPa", fontsize=7, color="0.4",
                ha="left", va="center", clip_on=True)
    ax.set(xlabel="Mach", ylabel="altitude [km]", xlim=(0, 3.0), ylim=(0, 80),
           title="Fig. 1: Mach vs altitude, q isobars 2:2:12 kPa")
    ax.legend(fontsize=7)
    img1 = study.save(fig, "fig01-mach-altitude.png")
    t = p10["consistent"]
    q_steady = steady_descent_q_pa(t.case)
    q_max = float(np.max(t.dynamic_pressure_pa))
    mass_6kpa = 6000.0 / q_steady * t.case.system_mass_kg
    mach_peak = float(t.mach[np.argmax(t.dynamic_pressure_pa)])
    pub = p10["as-published"]
    hi = t.altitude_m > 12e3   # above the printed form's divergence
    dmach = float(np.max(np.abs(at_altitude(pub.altitude_m, pub.mach, t.altitude_m[hi])
                                / t.mach[hi] - 1)))
    rows.append(Row(
        1, "\"the trajectory begins to converge to a single isobar (~6 kPa)\"",
        f"the same above 12 km (Mach within {100 * dmach:.2g} %), then the divergence; "
        f"steady-descent q = {q_steady:.0f} Pa",
        f"peak q {q_max:.0f} Pa at Mach {mach_peak:.2f}; converges to the steady-descent "
        f"q = {q_steady:.0f} Pa",
        "not reproduced",
        f"6 kPa can't be reached with the masses of Tables 1-2: weight over drag area gives "
        f"{q_steady:.0f} Pa; 6 kPa would need a {mass_6kpa / 1e3:.0f} t system",
        img1, {"q_steady_pa": q_steady, "q_max_pa": q_max, "mass_for_6kpa_kg": mass_6kpa}))

    # Fig. 2 and 3: pitch angle against altitude, and the low-altitude zoom
    fig, ax = plt.subplots(figsize=(6, 3.6), layout="constrained")
    for f in FORMS:
        t = p10[f]
        ax.plot(t.altitude_m / 1e3, np.degrees(t.pitch_rad), color=COLOR[f], lw=0.8,
                label=LABEL[f])
    ax.set(xlabel="altitude [km]", ylabel="pitch θ [deg]", xlim=(80, 0), ylim=(-12, 12),
           title="Fig. 2: pitch-10, pitch angle (undisturbed)")
    ax.legend(fontsize=7)
    img2 = study.save(fig, "fig02-pitch10.png")
    s = {f: met10[f]["settle_altitude_m"] for f in FORMS}
    rows.append(Row(
        2, "\"the system is dampening ... reaching stable flight around 45 km\"",
        f"rates under 0.1 deg/s from {fmt_km(s['as-published'])}",
        f"rates under 0.1 deg/s from {fmt_km(s['consistent'])}",
        "partly",
        f"damps as the seed says, {(s['consistent'] - 45e3) / 1e3:.0f} km higher; the seed "
        "gives no threshold (here 0.1 deg/s held for 60 s)",
        img2, {"settle_m": s}))

    turb = {f: [study.run("pitch-10", f, f"light{k}", **LIGHT, **{"wind.turbulence.seed": k})
                for k in _seeds(study)] for f in FORMS}
    tm = {f: [study.metrics(t) for t in turb[f]] for f in FORMS}
    fig, axs = plt.subplots(1, 2, figsize=(9, 3.6), layout="constrained", sharey=True)
    for ax, f in zip(axs, FORMS):
        ax.plot(p10[f].altitude_m / 1e3, np.degrees(p10[f].pitch_rad), color="k", lw=1.0,
                label="undisturbed")
        for k, t in zip(_seeds(study), turb[f]):
            ax.plot(t.altitude_m / 1e3, np.degrees(t.pitch_rad), color=COLOR[f], lw=0.6,
                    alpha=0.7, label="light turbulence" if k == 1 else None)
        cross = tm[f][0]["linear_crossing_m"]
        if np.isfinite(cross):
            ax.axvline(cross / 1e3, color="0.3", ls=":", lw=1, label="linear crossing")
        ax.set(xlabel="altitude [km]", xlim=(20, 0), ylim=(-45, 45), title=LABEL[f])
        ax.legend(fontsize=7)
    axs[0].set_ylabel("pitch θ [deg]")
    fig.suptitle("Fig. 3: pitch-10 below 20 km, undisturbed and in light turbulence")
    img3 = study.save(fig, "fig03-pitch10-low.png")
    on = np.array([x["onset_altitude_m"] for x in tm["as-published"]])
    cg = np.array([x["cg_fraction_at_onset"] for x in tm["as-published"]])
    old = _first_above(p10["as-published"], 1.0, met10["as-published"]["linear_crossing_m"])
    cons_tilt = [x["max_tilt_10_0km_deg"] for x in tm["consistent"]]
    rows.append(Row(
        3, "\"as the system reaches altitudes less than 8 km ... reducing its control "
           "authority\": unstable at low altitude",
        f"linear crossing {fmt_km(met10['as-published']['linear_crossing_m'])}. Undisturbed: "
        f"`{met10['as-published']['onset_status']}` (alpha_tot regrows from "
        f"{met10['as-published']['onset_floor_deg']:.0e} deg and passes 1 deg at "
        f"{fmt_km(old)}, an artifact). Light turbulence, {len(on)} seeds: onset "
        f"{np.median(on) / 1e3:.1f} km ({np.min(on) / 1e3:.1f}-{np.max(on) / 1e3:.1f}), "
        f"L_c/L {np.median(cg):.2f}; then it tumbles",
        f"stable at every altitude (no crossing); in light turbulence a bounded forced "
        f"response, max tilt {min(cons_tilt):.0f}-{max(cons_tilt):.0f} deg below 10 km, "
        f"no onset",
        "partly",
        f"the low-altitude instability exists only with the printed sign; in light turbulence "
        f"it starts {(np.median(on) - 8e3) / 1e3:.1f} km higher than the seed's 8 km",
        img3, {"onset_light_m": on.tolist(), "undisturbed_1deg_m": old}))

    # Fig. 4: apparent mass
    fig, ax = plt.subplots(figsize=(5, 3.6), layout="constrained")
    t = p10["consistent"]
    ax.semilogy(t.altitude_m / 1e3, t.apparent_mass_kg, color="k", label="m_app = π K ρ D0³")
    ax.axhline(t.case.system_mass_kg, color="0.5", ls="--", label="m_sys (payload + canopy)")
    ax.set(xlabel="altitude [km]", ylabel="apparent mass [kg]", xlim=(80, 0),
           title="Fig. 4: canopy apparent mass (both forms)")
    ax.legend(fontsize=7)
    img4 = study.save(fig, "fig04-apparent-mass.png")
    ma = {k: at_altitude(t.altitude_m, t.apparent_mass_kg, k * 1e3) for k in (40, 10, 0)}
    eq = float(np.interp(t.case.system_mass_kg, t.apparent_mass_kg, t.altitude_m))
    rows.append(Row(
        4, "\"Added mass increases sharply below 40 km\"",
        "the same (the apparent mass does not depend on the equation form)",
        f"{ma[40]:.0f} kg at 40 km, {ma[10]:.0f} kg at 10 km, {ma[0]:.0f} kg at the ground; "
        f"equals the system mass at {eq / 1e3:.1f} km",
        "reproduced", "the seed's formula m_app = π K_app ρ D0³ with Table 1's K_app = 0.035",
        img4, {"m_app_kg": ma, "m_app_equals_m_sys_m": eq}))

    # Fig. 5: 70 deg against 10 deg
    fig, ax = plt.subplots(figsize=(6, 3.6), layout="constrained")
    for f in FORMS:
        ax.plot(p70[f].altitude_m / 1e3, np.degrees(p70[f].pitch_rad), color=COLOR[f], lw=0.8,
                label=f"70 deg, {LABEL[f]}")
    ax.set(xlabel="altitude [km]", ylabel="pitch θ [deg]", xlim=(80, 0), ylim=(-75, 75),
           title="Fig. 5: pitch-70, pitch angle (undisturbed)")
    ax.legend(fontsize=7)
    img5 = study.save(fig, "fig05-pitch70.png")
    diff = {}
    for f in FORMS:
        a, b = p10[f], p70[f]
        sel = (a.altitude_m < 40e3) & (a.altitude_m > 12e3)
        th70 = at_altitude(b.altitude_m, b.pitch_rad, a.altitude_m[sel])
        diff[f] = float(np.degrees(np.max(np.abs(th70 - a.pitch_rad[sel]))))
    rows.append(Row(
        5, "\"Large initial disturbance ... similar behavior ... Again, damping at ~45 km\"; "
           "the two cases \"align within tenths of a degree\"",
        f"settles from {fmt_km(met70['as-published']['settle_altitude_m'])}; θ70 and θ10 "
        f"within {diff['as-published']:.2f} deg between 40 and 12 km",
        f"settles from {fmt_km(met70['consistent']['settle_altitude_m'])}; θ70 and θ10 "
        f"within {diff['consistent']:.2f} deg between 40 and 12 km",
        "reproduced", "the damped mid-altitude phase erases the initial condition, in both forms",
        img5, {"max_diff_deg": diff}))
    return rows


if __name__ == "__main__":
    standalone(run, __doc__)
