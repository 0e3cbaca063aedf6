"""``chuteviz resonance``: the seed's Section IV analysis of a case or a log.

From a trajectory (simulated from a case, or read from an MCAP log) this computes

* the frequencies along the actual trajectory (``/chute/resonance``) and along the seed's
  idealised vertical steady descent, with both natural-frequency estimates;
* the resonance bands: altitude ranges where |margin| <= 20 % (IV.D) and 30 % (IV.E);
* the critical Strouhal map over altitude x velocity and the critical Reynolds map over
  altitude x Strouhal (IV.E), with the trajectory drawn on each;
* a verdict.

Its outputs (report.md, CSV tables, figures, a recording) are made by
:mod:`chuteviz.reports.resonance`.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Mapping, Sequence

import numpy as np

from chuteviz.analysis.metrics import resonance_bands
from chuteviz.case import Case
from chuteviz.errors import AtmosphereRangeError, ChutevizError
from chuteviz.physics import linear, shedding
from chuteviz.simulation.packing import (
    ResonanceInputs,
    atmosphere_for,
    pack,
    resonance_inputs,
    trim_candidates,
)
from chuteviz.simulation.trajectory import Trajectory, require_trajectory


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
    inputs: ResonanceInputs
    thresholds_pct: tuple[float, ...]
    trajectory: dict[str, np.ndarray]
    steady: dict[str, np.ndarray]
    bands: dict[float, list[tuple[float, float]]]
    closest_margin_pct: float
    closest_altitude_m: float
    maps: list[Map] = field(default_factory=list)
    source: str = ""
    partial: str = ""  # why the trajectory stops short of the ground, if it does
    models: dict = field(default_factory=dict)  # model_comparison: all three f_n choices

    def verdict(self) -> list[str]:
        """One line per threshold: the altitude bands at risk, or 'no intersection'; first a
        warning if the trajectory does not reach the ground (a truncated log, say)."""
        lines = [f"PARTIAL: {self.partial}"] if self.partial else []
        fn = np.asarray(self.trajectory["natural_frequency_hz"], dtype=float)
        bad = float(np.mean(~np.isfinite(fn))) if fn.size else 0.0
        if bad > 0 and self.inputs.model == "linear":
            lines.append(f"UNDEFINED: the linearised pitch pendulum does not swing at "
                         f"{100 * bad:.0f} % of the samples (overdamped or statically "
                         "unstable there); the margin covers only the rest")
        elif bad > 0:
            lines.append(f"UNDEFINED: f_n (IV.B eq. 6) is not real at {100 * bad:.0f} % of the "
                         "samples: its restoring moment d_dtv2cg (m_dtv g - D_dtv) + "
                         "d_chute2cg (D_chute - m_chute g) is negative there (e.g. a payload "
                         "lighter than its own drag); the margin covers only the rest")
        for thr in self.thresholds_pct:
            b = self.bands[thr]
            if b:
                ranges = ", ".join(
                    f"{top / 1e3:.1f}-{bot / 1e3:.1f} km" + (
                        f" (entered {n} times; gaps under {VERDICT_GAP_M / 1e3:g} km joined)"
                        if n > 1 else "")
                    for top, bot, n in joined_bands(b, VERDICT_GAP_M))
                lines.append(f"|margin| <= {thr:g}%: AT RISK {ranges}")
            else:
                lines.append(f"|margin| <= {thr:g}%: no intersection")
        if np.isfinite(self.closest_margin_pct):
            lines.append(f"closest approach: margin {self.closest_margin_pct:+.1f}% at "
                         f"{self.closest_altitude_m / 1e3:.2f} km")
        else:
            lines.append("closest approach: none (f_n is undefined everywhere)")
        return lines


#: Gaps shorter than this [m] of altitude between one threshold's bands are joined in the
#: verdict's text: in turbulence the margin flickers across a threshold, and one range read
#: as "entered 14 times" says more than fourteen 100 m pieces. A display choice; the bands
#: themselves (``Report.bands``, bands.csv) keep every piece.
VERDICT_GAP_M = 200.0


def joined_bands(bands, gap_m: float) -> list[tuple[float, float, int]]:
    """Bands [(top, bottom), ...] in flight order with the gaps shorter than ``gap_m`` [m]
    closed: [(top, bottom, pieces joined), ...]."""
    out: list[tuple[float, float, int]] = []
    for top, bottom in bands:
        if out and out[-1][1] - top < gap_m:
            first, last, n = out[-1]
            out[-1] = (max(first, top), min(last, bottom), n + 1)
        else:
            out.append((top, bottom, 1))
    return out


def _atmosphere_on(case: Case, altitude_m: np.ndarray, key: str):
    model = atmosphere_for(case)
    try:
        return model(np.asarray(altitude_m) + case.ground_elevation_m)
    except AtmosphereRangeError as e:
        raise ChutevizError(f"resonance.{key}: the map grid leaves the atmosphere: {e}") from None


def linear_frequency(case: Case, altitude_m, speed_m_s) -> np.ndarray:
    """The linearised pitch pendulum's natural frequency [Hz] at each (CG altitude [m],
    airspeed [m/s]) pair (:func:`chuteviz.physics.linear.pendulum_frequencies`, about the
    case's first statically stable trim, frozen density); NaN where it does not swing."""
    h = np.ascontiguousarray(np.asarray(altitude_m, dtype=float).ravel())
    v = np.ascontiguousarray(np.broadcast_to(np.asarray(speed_m_s, dtype=float),
                                             np.shape(altitude_m)).ravel())
    packed = pack(case)
    fn = linear.pendulum_frequencies(h, v, trim_candidates(case)[0][0], packed.params,
                                     packed.atm, packed.aero)
    return fn.reshape(np.shape(altitude_m))


def _frequencies(density_kg_m3, speed_m_s, ins: ResonanceInputs,
                 fn_linear) -> dict[str, np.ndarray]:
    """The three f_n estimates, the one the margin uses, f_PVS and the margin, at (rho, V)
    (the linear one computed by the caller, which knows the altitudes)."""
    fn_ivb = shedding.natural_frequency(density_kg_m3, speed_m_s, *ins.ivb)
    fn_5dof = shedding.natural_frequency(density_kg_m3, speed_m_s, *ins.five_dof)
    fn = {"5dof": fn_5dof, "linear": fn_linear}.get(ins.model, fn_ivb)
    fpvs = shedding.pvs_frequency(speed_m_s, ins.strouhal, ins.projected_diameter_m)
    with np.errstate(invalid="ignore", divide="ignore"):
        margin = shedding.frequency_margin_pct(fpvs, fn)
    return {"natural_frequency_ivb_hz": fn_ivb, "natural_frequency_5dof_hz": fn_5dof,
            "natural_frequency_linear_hz": fn_linear,
            "natural_frequency_hz": fn, "pvs_frequency_hz": fpvs,
            "frequency_margin_pct": margin}


#: The ``_frequencies`` column of each resonance.natural_frequency choice.
MODEL_COLUMNS = {"seed-iv": "natural_frequency_ivb_hz", "5dof": "natural_frequency_5dof_hz",
                 "linear": "natural_frequency_linear_hz"}


def frequencies_along(case: Case, ins: ResonanceInputs, altitude_m, density_kg_m3,
                      speed_m_s) -> dict[str, np.ndarray]:
    """Every f_n estimate, the one the margin uses, f_PVS and the margin at each (CG
    altitude [m], density [kg/m^3], airspeed [m/s]) sample (seed IV.B eqs. 1-6)."""
    fn_lin = linear_frequency(case, altitude_m, speed_m_s)
    return _frequencies(density_kg_m3, speed_m_s, ins, fn_lin)


def trajectory_table(traj: Trajectory, ins: ResonanceInputs) -> dict[str, np.ndarray]:
    """Frequencies along the trajectory, recomputed for ``ins`` (so a new St applies)."""
    v = traj.airspeed_m_s
    rho = traj.density_kg_m3
    return {"time_s": traj.time_s, "altitude_m": traj.altitude_m, "airspeed_m_s": v,
            "density_kg_m3": rho,
            **frequencies_along(traj.case, ins, traj.altitude_m, rho, v)}


def steady_table(case: Case, ins: ResonanceInputs,
                 altitude_m: np.ndarray) -> dict[str, np.ndarray]:
    """The seed's idealisation: vertical steady descent at each altitude (IV.B eq. 1)."""
    rho = _atmosphere_on(case, altitude_m, "map_altitude_m").density_kg_m3
    p = ins.ivb
    v = shedding.steady_descent_velocity(rho, p.system_mass_kg, p.drag_area_m2, p.gravity_m_s2)
    fn_lin = linear_frequency(case, altitude_m, v)
    return {"altitude_m": np.asarray(altitude_m, float), "steady_velocity_m_s": v,
            "density_kg_m3": rho, **_frequencies(rho, v, ins, fn_lin)}


def _crossing_speed(st_map: np.ndarray, v: np.ndarray, st: np.ndarray) -> np.ndarray:
    """For each map altitude (row) and Strouhal number, the lowest grid speed at which the
    row's St_crit(V) passes through St, interpolated linearly in log V between grid points
    [m/s]; NaN where it does not within the grid."""
    d = st_map[:, None, :] - st[None, :, None]            # (nh, ns, nv)
    with np.errstate(invalid="ignore"):
        cross = (d[..., :-1] * d[..., 1:] <= 0) & np.isfinite(d[..., :-1] * d[..., 1:])
    any_ = cross.any(axis=2)
    k = np.argmax(cross, axis=2)
    d0 = np.take_along_axis(d, k[..., None], axis=2)[..., 0]
    d1 = np.take_along_axis(d, k[..., None] + 1, axis=2)[..., 0]
    with np.errstate(invalid="ignore", divide="ignore"):
        f = np.where(d0 == d1, 0.0, d0 / (d0 - d1))
    lv = np.log(v)
    out = np.exp(lv[k] + f * (lv[np.minimum(k + 1, len(v) - 1)] - lv[k]))
    return np.where(any_, out, np.nan)


def maps(case: Case, ins: ResonanceInputs, traj: Trajectory | None, n: int = 200,
         model: str | None = None) -> list[Map]:
    """The critical Strouhal and Reynolds maps on n x n grids (vectorised over the grid), for
    the f_n of ``model`` (default: the case's ``resonance.natural_frequency``).

    The IV.B formulas give the Reynolds map's critical speed in closed form. The linear f_n
    has none: there the critical speed is where St_crit(h, V) crosses St along a log-spaced
    velocity grid of 2n points from a tenth of ``resonance.map_velocity_m_s``'s lowest to
    three times its highest (3 % apart at n = 200; linear in log V between), NaN outside it.
    """
    r = case.resonance
    model = ins.model if model is None else model
    h = np.linspace(*r.map_altitude_m, n)
    atm = _atmosphere_on(case, h, "map_altitude_m")
    v = np.geomspace(*r.map_velocity_m_s, n)   # log-spaced: the figure has a log axis
    st = np.linspace(*r.map_strouhal, n)
    dp = ins.projected_diameter_m
    pend = ins.five_dof if model == "5dof" else ins.ivb  # the formula's (unused by linear)
    if model == "linear":
        hh, vv = np.meshgrid(h, v, indexing="ij")
        st_map = linear_frequency(case, hh, vv) * dp / vv
        # the critical speeds on a wider grid than the map's own (a resonance below its
        # lowest speed is still one): a tenth of its lowest to three times its highest
        vw = np.geomspace(0.1 * v[0], 3.0 * v[-1], 2 * n)
        hw, vvw = np.meshgrid(h, vw, indexing="ij")
        v_crit = _crossing_speed(linear_frequency(case, hw, vvw) * dp / vvw, vw, st)
        re_map = atm.density_kg_m3[:, None] * v_crit * ins.nominal_diameter_m \
            / atm.viscosity_pa_s[:, None]
    else:
        st_map = shedding.strouhal_map(atm.density_kg_m3, v, pend, dp)
        re_map, _ = shedding.reynolds_map(atm.density_kg_m3, atm.viscosity_pa_s, st, pend, dp,
                                           ins.nominal_diameter_m)
    if traj is not None:
        th, tv = traj.altitude_m, traj.airspeed_m_s
        if model == "linear":
            fn = linear_frequency(case, th, tv)
        else:
            fn = shedding.natural_frequency(traj.density_kg_m3, tv, *pend)
        t_st = fn * dp / tv  # the trajectory's own critical St
    else:
        th = tv = t_st = np.zeros(0)
    return [Map("critical_strouhal", h, v, st_map, tv, th),
            Map("critical_reynolds", h, st, re_map, t_st, th)]


def model_comparison(tt: Mapping[str, np.ndarray], thresholds_pct: Sequence[float]
                     ) -> dict[str, dict]:
    """For each f_n choice (``MODEL_COLUMNS``), the margin's bands at each threshold and its
    closest approach (margin [%], altitude [m]) along the trajectory table ``tt``."""
    out = {}
    h, fpvs = tt["altitude_m"], tt["pvs_frequency_hz"]
    for model, col in MODEL_COLUMNS.items():
        with np.errstate(invalid="ignore", divide="ignore"):
            m = shedding.frequency_margin_pct(fpvs, tt[col])
        finite = np.isfinite(m)
        i = int(np.argmin(np.abs(np.where(finite, m, np.inf)))) if finite.any() else 0
        out[model] = {"bands": {t: resonance_bands(h, m, t) for t in thresholds_pct},
                      "closest_margin_pct": float(m[i]) if finite.any() else float("nan"),
                      "closest_altitude_m": float(h[i]) if finite.any() else float("nan")}
    return out


def resonance_report(traj: Trajectory, *, strouhal: float | None = None,
            thresholds_pct: Sequence[float] | None = None, grid: int = 200,
            source: str = "") -> Report:
    """The whole Section IV analysis of a trajectory and its case.

    References
    ----------
    .. [1] Georgia Institute of Technology, AE8900, "A Method to Characterize Parachute
       System Instability Modes" (the seed), Section IV.B-E and Figs. 24-31: the IV.B
       frequencies, the 20 % band of IV.D and the critical maps and 30 % margin of IV.E.
    """
    case = require_trajectory(traj, "resonance").case
    ins = resonance_inputs(case, strouhal)
    # each threshold once, smallest first, whatever order (or repeats) they came in
    thr = tuple(sorted(set(thresholds_pct or case.resonance.bands_pct)))
    if any(not t > 0 for t in thr):
        raise ChutevizError(f"resonance bands: thresholds must be > 0 % (got "
                            f"{', '.join(map(str, thr))})")
    tt = trajectory_table(traj, ins)
    hs = np.linspace(max(0.0, case.resonance.map_altitude_m[0]),
                     min(float(np.max(traj.altitude_m)), case.resonance.map_altitude_m[1]), 400)
    st_tab = steady_table(case, ins, hs)
    models = model_comparison(tt, thr)
    chosen = models[ins.model]  # the margin's own f_n: tt["frequency_margin_pct"]
    closest_m = chosen["closest_margin_pct"]
    return Report(case, ins, thr, tt, st_tab, chosen["bands"], closest_m,
                  chosen["closest_altitude_m"] if np.isfinite(closest_m)
                  else float(tt["altitude_m"][0]),
                  maps(case, ins, traj, grid), source, _partial(traj), models)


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


