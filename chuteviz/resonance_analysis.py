"""``chuteviz resonance``: the seed's Section IV analysis of a case or a log.

From a trajectory (simulated from a case, or read from an MCAP log) this computes

* the frequencies along the actual trajectory (``/chute/resonance``) and along the seed's
  idealised vertical steady descent, with both natural-frequency estimates;
* the resonance bands: altitude ranges where |margin| <= 20 % (IV.D) and 30 % (IV.E);
* the critical Strouhal map over altitude x velocity and the critical Reynolds map over
  altitude x Strouhal (IV.E), with the trajectory drawn on each;
* a verdict, and the outputs: report.md, CSV tables, PNG figures (matplotlib, the ``plots``
  extra) and a Rerun recording with the run, the frequency plots and the maps as images.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Sequence

import numpy as np

from . import mass, resonance
from .case import Case
from .errors import ChutevizError
from .trajectory import Trajectory


@dataclass(frozen=True)
class Inputs:
    """Everything the IV.B chain needs, from a case."""

    strouhal: float
    model: str
    projected_diameter_m: float
    nominal_diameter_m: float
    gravity_m_s2: float
    seed_args: tuple  # pendulum_ratio arguments after (rho, V): the seed's IV.B values
    five_dof_args: tuple  # the same with the 5-DOF model's mass properties
    canopy_drag_coefficient: float
    canopy_inertia_seed_kg_m2: float

    @property
    def args(self) -> tuple:
        """Arguments of the f_n the margin uses."""
        return self.five_dof_args if self.model == "5dof" else self.seed_args


def inputs(case: Case, strouhal: float | None = None) -> Inputs:
    """The IV.B parameters of a case (``strouhal`` overrides ``resonance.strouhal``)."""
    from .simulation import GRAVITY_M_S2, aero_for, apparent_mass_per_density

    c, p, r = case.canopy, case.payload, case.resonance
    st = r.strouhal if strouhal is None else strouhal
    if not st > 0:
        raise ChutevizError(f"--strouhal: must be > 0 (got {st:g})")
    ct0 = aero_for(case).c_t0
    cd = r.canopy_drag_coefficient or ct0
    dp = c.projected_diameter_ratio * c.diameter_m
    s0 = math.pi * c.diameter_m**2 / 4.0
    g = GRAVITY_M_S2[case.planet]
    i_seed = float(resonance.canopy_inertia_seed(c.mass_kg, cd, c.diameter_m))
    app_hs = float(mass.apparent_mass_half_sphere(1.0, c.half_sphere_coefficient, dp))
    seed = (p.mass_kg, p.inertia_kg_m2, p.drag_area_m2, c.mass_kg, i_seed, cd * s0, app_hs,
            c.trailing_distance_m, g)
    five = (p.mass_kg, p.inertia_kg_m2, p.drag_area_m2, c.mass_kg, c.inertia_kg_m2, ct0 * s0,
            apparent_mass_per_density(case), c.trailing_distance_m, g)
    return Inputs(st, r.natural_frequency, dp, c.diameter_m, g, seed, five, cd, i_seed)


@dataclass(frozen=True)
class Map:
    """A critical-value map on a grid, with the trajectory drawn on it."""

    name: str
    altitude_m: np.ndarray
    x: np.ndarray  # velocity [m/s] (Strouhal map) or Strouhal [-] (Reynolds map)
    values: np.ndarray  # (n_altitude, n_x)
    trajectory_x: np.ndarray
    trajectory_altitude_m: np.ndarray


@dataclass
class Report:
    case: Case
    inputs: Inputs
    thresholds_pct: tuple[float, ...]
    trajectory: dict[str, np.ndarray]
    steady: dict[str, np.ndarray]
    bands: dict[float, list[tuple[float, float]]]
    closest_margin_pct: float
    closest_altitude_m: float
    maps: list[Map] = field(default_factory=list)
    source: str = ""
    partial: str = ""  # why the trajectory stops short of the ground, if it does

    def verdict(self) -> list[str]:
        """One line per threshold: the altitude bands at risk, or 'no intersection'; first a
        warning if the trajectory does not reach the ground (a truncated log, say)."""
        lines = [f"PARTIAL: {self.partial}"] if self.partial else []
        for thr in self.thresholds_pct:
            b = self.bands[thr]
            if b:
                ranges = ", ".join(f"{top / 1e3:.1f}-{bot / 1e3:.1f} km" for top, bot in b)
                lines.append(f"|margin| <= {thr:g}%: AT RISK {ranges}")
            else:
                lines.append(f"|margin| <= {thr:g}%: no intersection")
        lines.append(f"closest approach: margin {self.closest_margin_pct:+.1f}% at "
                     f"{self.closest_altitude_m / 1e3:.2f} km")
        return lines


def _atmosphere_on(case: Case, altitude_m: np.ndarray, key: str):
    from .errors import AtmosphereRangeError
    from .simulation import atmosphere_for

    model = atmosphere_for(case)
    try:
        return model(np.asarray(altitude_m) + case.ground_elevation_m)
    except AtmosphereRangeError as e:
        raise ChutevizError(f"resonance.{key}: the map grid leaves the atmosphere: {e}") from None


def trajectory_table(traj: Trajectory, ins: Inputs) -> dict[str, np.ndarray]:
    """Frequencies along the trajectory, recomputed for ``ins`` (so a new St applies)."""
    v = traj.airspeed_m_s
    rho = traj.density_kg_m3
    fn_seed = resonance.natural_frequency(rho, v, *ins.seed_args)
    fn_5dof = resonance.natural_frequency(rho, v, *ins.five_dof_args)
    fn = fn_5dof if ins.model == "5dof" else fn_seed
    fpvs = resonance.pvs_frequency(v, ins.strouhal, ins.projected_diameter_m)
    with np.errstate(invalid="ignore", divide="ignore"):
        margin = resonance.frequency_margin_pct(fpvs, fn)
    return {"time_s": traj.time_s, "altitude_m": traj.altitude_m, "airspeed_m_s": v,
            "density_kg_m3": rho, "natural_frequency_seed_hz": fn_seed,
            "natural_frequency_5dof_hz": fn_5dof, "natural_frequency_hz": fn,
            "pvs_frequency_hz": fpvs, "frequency_margin_pct": margin}


def steady_table(case: Case, ins: Inputs, altitude_m: np.ndarray) -> dict[str, np.ndarray]:
    """The seed's idealisation: vertical steady descent at each altitude (IV.B eq. 1)."""
    atm = _atmosphere_on(case, altitude_m, "map_altitude_m")
    rho = atm.density_kg_m3
    p = ins.seed_args
    v = resonance.steady_descent_velocity(rho, p[0] + p[3], p[2] + p[5], ins.gravity_m_s2)
    fn_seed = resonance.natural_frequency(rho, v, *ins.seed_args)
    fn_5dof = resonance.natural_frequency(rho, v, *ins.five_dof_args)
    fn = fn_5dof if ins.model == "5dof" else fn_seed
    fpvs = resonance.pvs_frequency(v, ins.strouhal, ins.projected_diameter_m)
    with np.errstate(invalid="ignore", divide="ignore"):
        margin = resonance.frequency_margin_pct(fpvs, fn)
    return {"altitude_m": np.asarray(altitude_m, float), "steady_velocity_m_s": v,
            "density_kg_m3": rho, "natural_frequency_seed_hz": fn_seed,
            "natural_frequency_5dof_hz": fn_5dof, "natural_frequency_hz": fn,
            "pvs_frequency_hz": fpvs, "frequency_margin_pct": margin}


def maps(case: Case, ins: Inputs, traj: Trajectory | None, n: int = 200) -> list[Map]:
    """The critical Strouhal and Reynolds maps on n x n grids (vectorised over the grid)."""
    r = case.resonance
    h = np.linspace(*r.map_altitude_m, n)
    atm = _atmosphere_on(case, h, "map_altitude_m")
    v = np.linspace(*r.map_velocity_m_s, n)
    st = np.linspace(*r.map_strouhal, n)
    st_map = resonance.strouhal_map(atm.density_kg_m3, v, ins.args, ins.projected_diameter_m)
    re_map, _ = resonance.reynolds_map(atm.density_kg_m3, atm.viscosity_pa_s, st, ins.args,
                                       ins.projected_diameter_m, ins.nominal_diameter_m)
    if traj is not None:
        th, tv = traj.altitude_m, traj.airspeed_m_s
        fn = resonance.natural_frequency(traj.density_kg_m3, tv, *ins.args)
        t_st = fn * ins.projected_diameter_m / tv  # the trajectory's own critical St
    else:
        th = tv = t_st = np.zeros(0)
    return [Map("critical_strouhal", h, v, st_map, tv, th),
            Map("critical_reynolds", h, st, re_map, t_st, th)]


def analyse(traj: Trajectory, *, strouhal: float | None = None,
            thresholds_pct: Sequence[float] | None = None, grid: int = 200,
            source: str = "") -> Report:
    """The whole Section IV analysis of a trajectory and its case."""
    case = traj.case
    ins = inputs(case, strouhal)
    thr = tuple(thresholds_pct) if thresholds_pct else case.resonance.bands_pct
    if any(not t > 0 for t in thr):
        raise ChutevizError(f"--band: thresholds must be > 0 % (got {', '.join(map(str, thr))})")
    tt = trajectory_table(traj, ins)
    hs = np.linspace(max(0.0, case.resonance.map_altitude_m[0]),
                     min(float(np.max(traj.altitude_m)), case.resonance.map_altitude_m[1]), 400)
    st_tab = steady_table(case, ins, hs)
    m = tt["frequency_margin_pct"]
    finite = np.isfinite(m)
    i = int(np.nanargmin(np.abs(np.where(finite, m, np.inf)))) if np.any(finite) else 0
    return Report(case, ins, thr, tt, st_tab,
                  {t: resonance.bands(tt["altitude_m"], m, t) for t in thr},
                  float(m[i]) if np.any(finite) else float("nan"), float(tt["altitude_m"][i]),
                  maps(case, ins, traj, grid), source, _partial(traj))


_ENDINGS = {"truncated": "the log is truncated (the run did not finish writing)",
            "max_time": "the run reached solver.max_time_s",
            "error": "the run stopped with an error"}


def _partial(traj: Trajectory) -> str:
    """'' for a run that reached the ground, else what the analysis covers and why."""
    if traj.termination == "impact":
        return ""
    why = _ENDINGS.get(traj.termination, f"the run ended with '{traj.termination}'")
    return (f"only {traj.altitude_m[0] / 1e3:.2f}-{traj.altitude_m[-1] / 1e3:.2f} km "
            f"(t = {traj.time_s[0]:.1f}-{traj.time_s[-1]:.1f} s) analysed: {why}")


# ------------------------------------------------------------------------------------------
# outputs
# ------------------------------------------------------------------------------------------

def _write_csv(path: Path, cols: dict[str, np.ndarray]) -> Path:
    data = np.column_stack([np.asarray(v, dtype=float) for v in cols.values()])
    np.savetxt(path, data, delimiter=",", fmt="%.10g", header=",".join(cols), comments="")
    return path


def _long(m: Map, xname: str, vname: str) -> dict[str, np.ndarray]:
    hh, xx = np.meshgrid(m.altitude_m, m.x, indexing="ij")
    return {"altitude_m": hh.ravel(), xname: xx.ravel(), vname: m.values.ravel()}


def figures(report: Report, out: Path) -> list[Path]:
    """PNG figures of the frequencies, the margin and the two maps (needs matplotlib)."""
    from ._plots import pyplot

    plt = pyplot()
    if plt is None:
        return []
    ins, tt, st = report.inputs, report.trajectory, report.steady
    name = report.case.name
    paths = []
    band = max(report.thresholds_pct)
    other = "5dof" if ins.model == "seed-iv" else "seed"

    def shade(ax, thr=min(report.thresholds_pct)):
        for top, bot in report.bands[thr]:
            ax.axhspan(bot / 1e3, top / 1e3, color="magenta", alpha=0.15,
                       label=f"|margin| <= {thr:g}%")

    fig, ax = plt.subplots(figsize=(7, 6))
    h = tt["altitude_m"] / 1e3
    ax.plot(tt["natural_frequency_hz"], h, "C0", label=f"f_n ({ins.model}), trajectory")
    ax.plot(tt[f"natural_frequency_{other}_hz"], h, "C0--", lw=0.8,
            label=f"f_n ({other}), trajectory")
    ax.plot(tt["pvs_frequency_hz"], h, "C3", label=f"f_PVS (St = {ins.strouhal:g}), trajectory")
    ax.plot(st["natural_frequency_hz"], st["altitude_m"] / 1e3, "C0:", label="f_n, steady descent")
    ax.plot(st["pvs_frequency_hz"], st["altitude_m"] / 1e3, "C3:", label="f_PVS, steady descent")
    shade(ax)
    ax.set_xscale("log")
    ax.set_xlabel("frequency [Hz]")
    ax.set_ylabel("altitude [km]")
    ax.set_title(f"{name}: shedding vs natural frequency (seed IV.B)")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    paths.append(out / "frequencies.png")
    fig.savefig(paths[-1], dpi=120, bbox_inches="tight")
    plt.close(fig)

    fig, ax = plt.subplots(figsize=(7, 6))
    ax.plot(tt["frequency_margin_pct"], h, "C3", label="trajectory")
    ax.plot(st["frequency_margin_pct"], st["altitude_m"] / 1e3, "k:", label="steady descent")
    for thr, alpha in zip(sorted(report.thresholds_pct), (0.25, 0.12, 0.08)):
        ax.axvspan(-thr, thr, color="magenta", alpha=alpha, label=f"±{thr:g}%")
    ax.axvline(0, color="k", lw=0.5)
    ax.set_xlim(-100, 300)
    ax.set_xlabel("frequency margin 100 (f_PVS - f_n) / f_n [%]")
    ax.set_ylabel("altitude [km]")
    ax.set_title(f"{name}: frequency margin (seed IV.D)")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    paths.append(out / "margin.png")
    fig.savefig(paths[-1], dpi=120, bbox_inches="tight")
    plt.close(fig)

    lo, hi = ins.strouhal * (1 - band / 100), ins.strouhal * (1 + band / 100)
    for m in report.maps:
        fig, ax = plt.subplots(figsize=(7, 6))
        hk = m.altitude_m / 1e3
        if m.name == "critical_strouhal":
            pc = ax.pcolormesh(m.x, hk, m.values, shading="auto", cmap="viridis")
            fig.colorbar(pc, ax=ax, label="critical Strouhal number St_crit [-]")
            cs = ax.contour(m.x, hk, m.values, levels=sorted({lo, ins.strouhal, hi}),
                            colors=["w", "r", "w"], linewidths=[1, 2, 1])
            ax.clabel(cs, fmt="%.3f", fontsize=8)
            ax.plot(m.trajectory_x, m.trajectory_altitude_m / 1e3, "c", lw=2,
                    label="trajectory (airspeed)")
            ax.set_xlabel("velocity [m/s]")
            ax.set_title(f"{name}: critical Strouhal, St {lo:.3f}-{hi:.3f} in white (±{band:g}%)")
        else:
            with np.errstate(divide="ignore", invalid="ignore"):
                lv = np.log10(m.values)
            pc = ax.pcolormesh(m.x, hk, lv, shading="auto", cmap="magma")
            fig.colorbar(pc, ax=ax, label="log10 critical Reynolds number on D0 [-]")
            ax.axvspan(lo, hi, color="w", alpha=0.15, label=f"St {lo:.3f}-{hi:.3f}")
            ax.axvline(ins.strouhal, color="r", lw=1.5, label=f"St = {ins.strouhal:g}")
            ax.plot(m.trajectory_x, m.trajectory_altitude_m / 1e3, "c", lw=2,
                    label="trajectory's critical St")
            ax.set_xlim(m.x[0], m.x[-1])
            ax.set_xlabel("Strouhal number [-]")
            ax.set_title(f"{name}: critical Reynolds number (white: NaN = never resonant)")
        ax.set_ylim(hk[0], hk[-1])
        ax.set_ylabel("altitude [km]")
        ax.legend(fontsize=8, loc="upper right")
        paths.append(out / f"{m.name}.png")
        fig.savefig(paths[-1], dpi=120, bbox_inches="tight")
        plt.close(fig)
    return paths


def write_outputs(report: Report, traj: Trajectory, out_dir: str | Path, *,
                  overwrite: bool = False) -> dict[str, Path]:
    """report.md, CSV tables, PNG figures and resonance.rrd in ``out_dir``."""
    out = Path(out_dir)
    if (out / "report.md").exists() and not overwrite:
        raise ChutevizError(f"{out} already holds a report; pass --force to overwrite it")
    out.mkdir(parents=True, exist_ok=True)
    files = {
        "trajectory": _write_csv(out / "trajectory.csv", report.trajectory),
        "steady": _write_csv(out / "steady_descent.csv", report.steady),
    }
    rows = [(t, top, bot) for t in report.thresholds_pct for top, bot in report.bands[t]]
    (out / "bands.csv").write_text("threshold_pct,top_m,bottom_m\n"
                                   + "".join(f"{t:g},{a:.1f},{b:.1f}\n" for t, a, b in rows))
    files["bands"] = out / "bands.csv"
    sm, rm = report.maps
    files["critical_strouhal"] = _write_csv(out / "critical_strouhal.csv",
                                            _long(sm, "velocity_m_s", "critical_strouhal"))
    files["critical_reynolds"] = _write_csv(out / "critical_reynolds.csv",
                                            _long(rm, "strouhal", "critical_reynolds"))
    pngs = figures(report, out)
    for p in pngs:
        files[p.stem + "_png"] = p
    from .viewer import app

    files["recording"] = app.write_rrd(app.scene([traj]), out / "resonance.rrd",
                                       images={p.stem: p for p in pngs})
    (out / "report.md").write_text(_markdown(report, files, bool(pngs)))
    files["report"] = out / "report.md"
    return files


def _markdown(report: Report, files: dict[str, Path], have_png: bool) -> str:
    ins, c = report.inputs, report.case
    p = ins.seed_args
    lines = [f"# PVS resonance: {c.name}", "", c.description, "",
             f"Source: {report.source or 'simulation'}; equations: {c.equations}; "
             f"planet: {c.planet}.", "", "## Verdict", ""]
    lines += [f"- {v}" for v in report.verdict()]
    lines += ["", f"The margin uses f_n = `{ins.model}` (`resonance.natural_frequency`). Both "
              "estimates are in trajectory.csv.", "", "## Inputs (seed IV.B)", "",
              "| quantity | value |", "|---|---|",
              f"| Strouhal number St | {ins.strouhal:g} |",
              f"| projected diameter d_p | {ins.projected_diameter_m:.2f} m |",
              f"| nominal diameter d_0 | {ins.nominal_diameter_m:.2f} m |",
              f"| chute C_d (eqs. 3, 5) | {ins.canopy_drag_coefficient:.3f} |",
              f"| chute inertia, eq. 3 | {ins.canopy_inertia_seed_kg_m2:.0f} kg m² |",
              f"| half-sphere m_A / rho | {p[6]:.0f} m³ |",
              f"| DTV mass, inertia, C_D A | {p[0]:g} kg, {p[1]:g} kg m², {p[2]:g} m² |",
              f"| chute mass, trailing distance | {p[3]:g} kg, {p[7]:g} m |",
              f"| gravity | {ins.gravity_m_s2:g} m/s² |", "", "## Bands", "",
              "| threshold | top | bottom |", "|---|---|---|"]
    for t in report.thresholds_pct:
        for top, bot in report.bands[t] or [(float("nan"), float("nan"))]:
            lines.append(f"| {t:g}% | {top / 1e3:.2f} km | {bot / 1e3:.2f} km |"
                         if np.isfinite(top) else f"| {t:g}% | none | |")
    lines += ["", "## Files", ""] + [f"- `{f.name}`" for f in files.values()]
    if not have_png:
        lines.append("- (no PNG figures: pip install 'chuteviz[plots]' for matplotlib)")
    return "\n".join(lines) + "\n"
