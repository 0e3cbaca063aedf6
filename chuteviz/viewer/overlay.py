"""Drop-test reconstruction data to overlay on simulated runs (docs/overlays.md)."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Mapping

import numpy as np

from chuteviz.csvtable import read_numeric_csv

REQUIRED = ("time_s", "altitude_m")
OPTIONAL = ("airspeed_m_s", "total_angle_of_attack_deg", "pitch_deg", "yaw_deg",
            "pitch_rate_deg_s", "yaw_rate_deg_s")
#: ``chuteviz export`` names its time column ``t_s`` (the channels' field): an exported run
#: overlays as it is.
ALIASES = {"t_s": "time_s"}


@dataclass(frozen=True)
class Reconstruction:
    """A reconstructed flight: time [s], altitude [m] and any of the optional channels.
    Empty cells in optional columns are gaps (NaN)."""

    name: str
    source: str
    columns: Mapping[str, np.ndarray] = field(repr=False)

    @property
    def time_s(self) -> np.ndarray:
        return self.columns["time_s"]

    @property
    def altitude_m(self) -> np.ndarray:
        return self.columns["altitude_m"]


def load_reconstruction(path: str | Path) -> Reconstruction:
    """Read a reconstruction CSV.

    Raises
    ------
    DataFileError
        One line naming the column and row: a missing required column, a non-numeric value,
        or time that does not strictly increase.
    """
    tab = read_numeric_csv(path, required=REQUIRED, optional=OPTIONAL, increasing="time_s",
                           allow_reversed=False, allow_nan=OPTIONAL, aliases=ALIASES)
    name = tab.metadata.get("name") or Path(path).stem
    return Reconstruction(name, tab.metadata.get("source", ""), dict(tab.columns))


def overlap_warnings(recon: Reconstruction, runs) -> list[str]:
    """A line for each timeline on which ``recon`` meets none of ``runs`` (trajectories):
    its time span after or before every run's (its time counts from another origin), or its
    altitudes outside every run's. Either way its points are drawn where no run is."""
    out = []
    for what, unit in (("time_s", "s"), ("altitude_m", "m")):  # the same names in both
        lo, hi = float(np.min(recon.columns[what])), float(np.max(recon.columns[what]))
        spans = [(float(np.min(t[what])), float(np.max(t[what]))) for t in runs]
        if spans and not any(lo <= b and a <= hi for a, b in spans):
            r_lo, r_hi = min(a for a, _ in spans), max(b for _, b in spans)
            out.append(f"overlay '{recon.name}': its {what} spans {lo:g}-{hi:g} {unit}, the "
                       f"runs' {r_lo:g}-{r_hi:g} {unit}: on that timeline it meets no run"
                       + (" (time_s counts from release; the system_altitude_m timeline "
                          "aligns by altitude)" if what == "time_s" else ""))
    return out
