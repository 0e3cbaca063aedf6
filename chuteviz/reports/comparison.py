"""``chuteviz compare``'s folder: report.md, bands.csv and two figures (docs/reconstruction.md,
"Test against model")."""

from __future__ import annotations

from pathlib import Path
from typing import Mapping, Sequence

import numpy as np

from chuteviz.analysis.comparison import QUANTITIES, Comparison, Value
from chuteviz.overwrite import claim_folder
from chuteviz.reports.figures import pyplot
from chuteviz.reports.tables import write_rows
from chuteviz.simulation.trajectory import Trajectory

OUTPUT_FILES = ("report.md", "bands.csv", "tilt.png", "swing.png")
DEG = 180.0 / np.pi
#: quantity -> (label, unit shown, scale from SI, format)
SHOWN = {
    "tilt_rms_rad": ("tilt RMS", "deg", DEG, ".2f"),
    "tilt_max_rad": ("tilt max", "deg", DEG, ".2f"),
    "frequency_hz": ("swing frequency", "Hz", 1.0, ".4f"),
    "damping_ratio": ("damping ratio", "-", 1.0, ".3f"),
    "coning_index": ("coning index", "-", 1.0, ".2f"),
}


def value_text(v: Value, scale: float, fmt: str) -> str:
    """A value and its 1-sigma as text: "n/a" (not known), "4.90" (exact), "4.90 ± 0.26"."""
    if not np.isfinite(v.value):
        return "n/a"
    if v.sigma == 0:
        return f"{v.value * scale:{fmt}}"
    if not np.isfinite(v.sigma):
        return f"{v.value * scale:{fmt}} ± ?"
    return f"{v.value * scale:{fmt}} ± {v.sigma * scale:{fmt}}"


def _verdict(d: Value) -> str:
    """Whether a difference is within twice its combined 1-sigma."""
    if not (np.isfinite(d.value) and np.isfinite(d.sigma)) or d.sigma == 0:
        return ""
    return "within 2σ" if abs(d.value) <= 2 * d.sigma else f"{abs(d.value) / d.sigma:.1f}σ"


def write_outputs(comp: Comparison, logs: Sequence[Trajectory],
                  sigmas: Sequence[Mapping[str, np.ndarray] | None], out_dir: str | Path, *,
                  sources: Sequence[str], overwrite: bool = False) -> dict[str, Path]:
    """report.md, bands.csv and the figures (when matplotlib is there) in ``out_dir``."""
    out = claim_folder(out_dir, OUTPUT_FILES, overwrite=overwrite)
    out.mkdir(parents=True, exist_ok=True)
    rows = []
    for k, name in enumerate(comp.names):
        for b, (top, bottom) in enumerate(comp.bands):
            m = comp.motions[k][b]
            for q in QUANTITIES:
                v = m.values[q]
                d = comp.difference(k, b, q) if k else Value(0.0, 0.0)
                rows.append((name, top, bottom, m.duration_s, m.axis, q, v.value, v.sigma,
                             d.value if k else "", d.sigma if k else ""))
    files = {"bands": write_rows(out / "bands.csv",
                                 ("log", "top_m", "bottom_m", "duration_s", "fitted_axis",
                                  "quantity", "value", "sigma", "minus_first", "sigma_of_it"),
                                 rows)}
    plt = pyplot()
    if plt is not None:
        with plt.style():
            files["tilt"] = _tilt_figure(plt, comp, logs, sigmas, out / "tilt.png")
            files["swing"] = _swing_figure(plt, comp, out / "swing.png")
    (out / "report.md").write_text(_markdown(comp, sources, files, plt is not None))
    files["report"] = out / "report.md"
    return files


def _markdown(comp: Comparison, sources: Sequence[str], files, have_png: bool) -> str:
    lines = ["# Test against model", ""]
    lines += [f"- **{n}**: `{s}`" for n, s in zip(comp.names, sources)]
    lines += ["", "Each value ± its 1-sigma: a reconstruction's from its smoother (the tilt) "
              "or from the fit (frequency, damping, coning index); a run's tilt is exact. "
              "Differences are against the first log, with the two 1-sigma combined "
              "(docs/reconstruction.md, \"Test against model\").", ""]
    for b, (top, bottom) in enumerate(comp.bands):
        m0 = comp.motions[0][b]
        lines += [f"## {top / 1e3:.2f}-{bottom / 1e3:.2f} km", "",
                  f"Swing fitted to {m0.axis}; the first log spends {m0.duration_s:.0f} s "
                  "here.", "",
                  "| quantity | " + " | ".join(comp.names)
                  + "".join(f" | {n} − {comp.names[0]}" for n in comp.names[1:]) + " |",
                  "|---" * (2 * len(comp.names)) + "|"]
        for q in QUANTITIES:
            label, unit, scale, fmt = SHOWN[q]
            cells = [value_text(comp.motions[k][b].values[q], scale, fmt)
                     for k in range(len(comp.names))]
            for k in range(1, len(comp.names)):
                d = comp.difference(k, b, q)
                cells.append(f"{value_text(d, scale, fmt)} {_verdict(d)}".strip())
            lines.append(f"| {label} [{unit}] | " + " | ".join(cells) + " |")
        lines.append("")
    lines += ["## Files", ""] + [f"- `{Path(f).name}`" for f in files.values()]
    if not have_png:
        lines.append("- (no PNG figures: pip install 'chuteviz[plots]' for matplotlib)")
    return "\n".join(lines) + "\n"


#: one colour per log, the same in both figures
COLOURS = ("#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#8c564b")


def _tilt_figure(plt, comp, logs, sigmas, path):
    fig, ax = plt.subplots(figsize=(7.5, 6.0), layout="constrained")
    for k, (traj, sig, name) in enumerate(zip(logs, sigmas, comp.names)):
        c = COLOURS[k % len(COLOURS)]
        h = traj["altitude_m"] / 1e3
        tilt = traj["tilt_rad"] * DEG
        if sig is not None:
            s = 2.0 * sig["sigma_tilt_rad"] * DEG
            ax.fill_betweenx(h, np.maximum(tilt - s, 0.0), tilt + s, color=c, alpha=0.25,
                             linewidth=0, label=f"{name}: ±2σ")
        ax.plot(tilt, h, color=c, linewidth=0.8, label=name)
    for _, bottom in comp.bands:
        ax.axhline(bottom / 1e3, color="0.5", linewidth=0.6, linestyle=":")
    top = comp.bands[0][0] / 1e3
    ax.set_ylim(comp.bands[-1][1] / 1e3, top + 0.02 * top)
    ax.set_xlabel("tilt of the symmetry axis [deg]")
    ax.set_ylabel("CG altitude [km]")
    ax.set_title("Tilt against altitude (dotted: the bands)")
    ax.legend(loc="upper right")
    return plt.save(fig, path)


def _swing_figure(plt, comp, path):
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(9.0, 4.8), layout="constrained")
    mids = np.array([(t + b) / 2e3 for t, b in comp.bands])
    width = np.array([(t - b) / 1e3 for t, b in comp.bands])
    n = len(comp.names)
    for k, name in enumerate(comp.names):
        off = (k - (n - 1) / 2) * 0.12 * width
        for ax, q in ((a1, "frequency_hz"), (a2, "damping_ratio")):
            v = np.array([comp.motions[k][b].values[q].value for b in range(len(mids))])
            s = np.array([comp.motions[k][b].values[q].sigma for b in range(len(mids))])
            ax.errorbar(v, mids + off, xerr=2 * np.nan_to_num(s), fmt="o", capsize=3,
                        color=COLOURS[k % len(COLOURS)], label=name)
    a1.set_xlabel("swing frequency [Hz] (±2σ)")
    a2.set_xlabel("damping ratio [-] (±2σ)")
    for ax in (a1, a2):
        ax.set_ylabel("altitude band (CG)")
        ax.set_yticks(mids, [f"{t / 1e3:.2f}-{b / 1e3:.2f} km" for t, b in comp.bands])
        ax.set_ylim(comp.bands[-1][1] / 1e3, comp.bands[0][0] / 1e3)
    a1.legend(loc="best")
    fig.suptitle("The swing per altitude band, fitted to the motion (none where it does not "
                 "swing)")
    return plt.save(fig, path)
