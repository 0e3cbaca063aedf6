"""A sensor log: what the instruments of a test recorded, each sensor at its own stamps, in
the canonical units and columns (docs/reconstruction.md).

Streams and their columns (SI; angles of the GPS fix in degrees, as receivers give them):

* ``accel``: ``accel_x_m_s2``, ``accel_y_m_s2``, ``accel_z_m_s2`` (specific force, IMU axes);
* ``gyro``: ``gyro_x_rad_s``, ``gyro_y_rad_s``, ``gyro_z_rad_s`` (angular rate, IMU axes);
* ``baro``: ``pressure_pa`` (static pressure);
* ``gps``: ``gps_lat_deg``, ``gps_lon_deg``, ``gps_alt_m`` (WGS-84 height) and, where the
  receiver gives it, ``gps_vel_n_m_s``, ``gps_vel_e_m_s``, ``gps_vel_d_m_s``.

Each stream has its own ``time_s``. The log also says how the IMU is mounted (its axes and
position in the system's display frame), the GPS reference point, the sensors' ranges where
known, its name and its source.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Mapping

import numpy as np

#: Stream -> its columns, in the canonical CSV's order.
STREAMS: Mapping[str, tuple[str, ...]] = MappingProxyType({
    "accel": ("accel_x_m_s2", "accel_y_m_s2", "accel_z_m_s2"),
    "gyro": ("gyro_x_rad_s", "gyro_y_rad_s", "gyro_z_rad_s"),
    "baro": ("pressure_pa",),
    "gps": ("gps_lat_deg", "gps_lon_deg", "gps_alt_m", "gps_vel_n_m_s", "gps_vel_e_m_s",
            "gps_vel_d_m_s"),
})
#: The columns a stream must have all of in a row where it has any (GPS velocity is
#: optional: many receivers log position alone).
REQUIRED = MappingProxyType({"accel": STREAMS["accel"], "gyro": STREAMS["gyro"],
                             "baro": STREAMS["baro"], "gps": STREAMS["gps"][:3]})
#: Every column of the canonical CSV, in order.
COLUMNS = ("time_s", *(c for cols in STREAMS.values() for c in cols))


@dataclass(frozen=True, eq=False)
class SensorLog:
    """A test's sensor records (read-only arrays).

    ``streams[name]`` maps ``time_s`` and the stream's columns (:data:`STREAMS`) to arrays
    of one length per stream; a stream the log does not have is absent. ``ranges`` gives
    the full scale of ``accel`` [m/s²] and ``gyro`` [rad/s] where known (a reading at it is
    saturated).
    """

    streams: Mapping[str, Mapping[str, np.ndarray]] = field(repr=False)
    imu_mounting_euler_zyx_deg: tuple[float, float, float] = (0.0, 0.0, 0.0)
    imu_position_m: tuple[float, float, float] = (0.0, 0.0, 0.0)
    gps_reference_lat_lon_deg: tuple[float, float] | None = None
    ranges: Mapping[str, float] = field(default_factory=dict)
    name: str = ""
    source: str = ""

    def __post_init__(self):
        frozen = {}
        for stream, cols in self.streams.items():
            arrays = {}
            for k, v in cols.items():
                a = np.array(v, dtype=np.float64)
                a.setflags(write=False)
                arrays[k] = a
            frozen[stream] = MappingProxyType(arrays)
        object.__setattr__(self, "streams", MappingProxyType(frozen))
        object.__setattr__(self, "ranges", MappingProxyType(dict(self.ranges)))

    def count(self, stream: str) -> int:
        """Samples of a stream (0 if the log has none)."""
        s = self.streams.get(stream)
        return len(s["time_s"]) if s else 0

    def vector(self, stream: str) -> np.ndarray:
        """A stream's values as one (n, k) array, its columns in :data:`STREAMS` order (those
        it has)."""
        s = self.streams[stream]
        return np.column_stack([s[c] for c in STREAMS[stream] if c in s])

    def at(self, stream: str, time_s: np.ndarray) -> np.ndarray:
        """A stream's values at other stamps [s] (:func:`at`), as :meth:`vector`'s (n, k)
        array."""
        return at(self.vector(stream), self.streams[stream]["time_s"], time_s)


    def span_s(self) -> tuple[float, float]:
        """The first and last stamp of any stream."""
        times = [s["time_s"] for s in self.streams.values() if len(s["time_s"])]
        return float(min(t[0] for t in times)), float(max(t[-1] for t in times))


def at(values: np.ndarray, time_s: np.ndarray, when_s: np.ndarray) -> np.ndarray:
    """``values`` (n, ...) sampled at ``time_s``, linearly interpolated at ``when_s`` (the
    end values beyond them)."""
    v = np.asarray(values, dtype=float)
    flat = v.reshape(len(v), -1)
    out = np.column_stack([np.interp(when_s, time_s, flat[:, j]) for j in range(flat.shape[1])])
    return out.reshape((len(when_s),) + v.shape[1:])


def merge(logs, files=None) -> SensorLog:
    """One log of several files' streams (an IMU file, a GPS file, ...): each stream from the
    one file that has it; the mounting, position and reference of the first that gives them.
    ``files`` names them in an error (default: the logs' names).

    Raises
    ------
    DataFileError
        If two files have the same stream.
    """
    from chuteviz.errors import DataFileError

    logs = list(logs)
    if len(logs) == 1:
        return logs[0]
    files = [str(f) for f in files] if files is not None else [g.name for g in logs]
    streams, owner = {}, {}
    for log, file in zip(logs, files):
        for name, cols in log.streams.items():
            if name in streams:
                raise DataFileError(f"{file}: both it and {owner[name]} have {name} samples: "
                                    "give each sensor's samples in one file")
            streams[name], owner[name] = dict(cols), file
    first = next((g for g in logs if any(g.imu_position_m) or any(g.imu_mounting_euler_zyx_deg)),
                 logs[0])
    ref = next((g.gps_reference_lat_lon_deg for g in logs if g.gps_reference_lat_lon_deg), None)
    ranges = {}
    for g in logs:
        ranges.update(g.ranges)
    return SensorLog(streams, first.imu_mounting_euler_zyx_deg, first.imu_position_m, ref, ranges,
                     name=" + ".join(dict.fromkeys(g.name for g in logs)),
                     source="; ".join(dict.fromkeys(g.source for g in logs if g.source)))
