"""Winds: an altitude profile of horizontal components plus discrete gusts.

The wind is the horizontal velocity of the air [m/s] in the local east/north frame (the
direction the air moves toward). It is the sum of

* a profile, linear in altitude between its points: from a CSV (columns ``altitude_m``,
  ``east_m_s``, ``north_m_s``) or inline in the case. It must cover every altitude the
  system visits; there is no extrapolation.
* discrete gusts, each switched on when the CG first descends through its onset altitude and
  then a function of the time tau since onset, applied uniformly along the system (the gust is
  a change of the surrounding air, not a travelling front):

  - ``step``: magnitude for 0 <= tau < duration (``inf`` = persists),
  - ``1-cosine``: magnitude (1 - cos(2 pi tau / duration)) / 2 for 0 <= tau <= duration.

The seed's gusts (Section III.C) are 1 and 25 m/s at 20 km, along one axis or across two.
It gives no shape or duration; the presets use a 10 s 1-cosine, which is an assumption.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from chuteviz.csvtable import read_numeric_csv


@dataclass(frozen=True)
class WindProfile:
    """Horizontal wind against altitude (arrays of equal length, altitude increasing)."""

    altitude_m: np.ndarray
    east_m_s: np.ndarray
    north_m_s: np.ndarray
    source: str = ""

    @classmethod
    def from_csv(cls, path) -> "WindProfile":
        tab = read_numeric_csv(path, required=("altitude_m", "east_m_s", "north_m_s"),
                               increasing="altitude_m")
        c = tab.columns
        return cls(c["altitude_m"], c["east_m_s"], c["north_m_s"],
                   tab.metadata.get("source", ""))

    def __call__(self, altitude_m):
        """East and north components at the given altitudes [m/s]."""
        h = np.asarray(altitude_m, dtype=float)
        return (np.interp(h, self.altitude_m, self.east_m_s),
                np.interp(h, self.altitude_m, self.north_m_s))

