"""Any logger's CSV, read through a mapping file: which of its columns are which sensor's,
in which units (docs/reconstruction.md, "Mapped CSV").

A mapping is a TOML file::

    name = "flight 12"               # optional, as are source and every table but [time]
    source = "our logger, SD card"
    [time]
    column = "timestamp_seconds"
    unit = "s"                       # s, ms, us or ns
    [accel]
    columns = ["ax_g", "ay_g", "az_g"]
    unit = "g"                       # m/s2 or g (standard gravity, 9.80665 m/s2)
    range = 16.0                     # optional full scale, in the unit above
    [gyro]
    columns = ["gx_dps", "gy_dps", "gz_dps"]
    unit = "deg/s"                   # rad/s or deg/s
    range = 2000.0
    [pressure]
    column = "pressure_pascals"
    unit = "Pa"                      # Pa, hPa, mbar or kPa
    [gps]
    lat = "lat"                      # degrees
    lon = "lon"
    alt = "alt_m"                    # metres (WGS-84 height)
    vel_n = "vn"                     # optional, m/s, with vel_e and vel_d
    vel_e = "ve"
    vel_d = "vd"
    reference_lat_lon_deg = [34.5, -117.0]
    [imu]
    mounting_euler_zyx_deg = [0.0, 0.0, 0.0]
    position_m = [0.0, 0.0, 0.0]

A column of a sensor counts as sampled in a row where it has a value; rows of interleaved
loggers (one sensor per row, the others empty) are read as they are. Columns the mapping
does not name are ignored. A mapped column that is not in the file, an unknown unit or key,
time going backwards, or a cell that is not a finite number is one line naming the file, the
column (or the mapping's key) and the line.
"""

from __future__ import annotations

import dataclasses
import math
import tomllib
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from chuteviz.csvtable import read_header, read_numeric_csv
from chuteviz.errors import DataFileError
from chuteviz.sensors.canonical import from_table
from chuteviz.sensors.log import STREAMS, SensorLog

STANDARD_GRAVITY_M_S2 = 9.80665   # CGPM 1901, the g of accelerometer data sheets
#: unit -> factor to SI, per table
UNITS = {
    "time": {"s": 1.0, "ms": 1e-3, "us": 1e-6, "ns": 1e-9},
    "accel": {"m/s2": 1.0, "g": STANDARD_GRAVITY_M_S2},
    "gyro": {"rad/s": 1.0, "deg/s": math.pi / 180.0},
    "pressure": {"Pa": 1.0, "hPa": 100.0, "mbar": 100.0, "kPa": 1000.0},
}
#: [gps] keys -> canonical columns
GPS_KEYS = {"lat": "gps_lat_deg", "lon": "gps_lon_deg", "alt": "gps_alt_m",
            "vel_n": "gps_vel_n_m_s", "vel_e": "gps_vel_e_m_s", "vel_d": "gps_vel_d_m_s"}
#: table -> the keys it may have
KEYS = {
    "time": ("column", "unit"),
    "accel": ("columns", "unit", "range"),
    "gyro": ("columns", "unit", "range"),
    "pressure": ("column", "unit"),
    "gps": (*GPS_KEYS, "reference_lat_lon_deg"),
    "imu": ("mounting_euler_zyx_deg", "position_m"),
}
_CANONICAL = {"accel": ("accel_x_m_s2", "accel_y_m_s2", "accel_z_m_s2"),
              "gyro": ("gyro_x_rad_s", "gyro_y_rad_s", "gyro_z_rad_s"),
              "pressure": ("pressure_pa",)}


@dataclass(frozen=True)
class Mapping:
    """A parsed mapping: canonical column -> (the file's column, factor to SI), plus the
    mounting, ranges (SI) and labels."""

    path: str
    columns: dict
    ranges: dict
    meta: dict


def _fail(path: str, key: str, problem: str):
    raise DataFileError(f"{path}: {key}: {problem}")


def _numbers(path, key, value, n):
    if (not isinstance(value, list) or len(value) != n
            or not all(isinstance(v, (int, float)) and not isinstance(v, bool)
                       and math.isfinite(v) for v in value)):
        _fail(path, key, f"must be a list of {n} numbers (got {value!r})")
    return tuple(float(v) for v in value)


def _name(path, key, value):
    if not isinstance(value, str) or not value.strip():
        _fail(path, key, f"must be a column name of the CSV (got {value!r})")
    return value.strip()


def _units_table(p, table, value, columns, ranges):
    """[time], [accel], [gyro] or [pressure]: its columns and unit, and a range."""
    unit = value.get("unit")
    if unit not in UNITS[table]:
        _fail(p, f"{table}.unit", f"unknown unit {unit!r}; use one of {', '.join(UNITS[table])}")
    factor = UNITS[table][unit]
    if table in ("time", "pressure"):
        canon = "time_s" if table == "time" else "pressure_pa"
        columns[canon] = (_name(p, f"{table}.column", value.get("column")), factor)
        return
    names = value.get("columns")
    if not isinstance(names, list) or len(names) != 3:
        _fail(p, f"{table}.columns", f"must be 3 column names, x y z (got {names!r})")
    for canon, name in zip(_CANONICAL[table], names):
        columns[canon] = (_name(p, f"{table}.columns", name), factor)
    if "range" in value:
        r = _numbers(p, f"{table}.range", [value["range"]], 1)[0]
        if r <= 0:
            _fail(p, f"{table}.range", f"must be positive (got {r:g})")
        ranges[table] = r * factor


def _gps_table(p, value, columns, meta):
    for key, canon in GPS_KEYS.items():
        if key in value:
            columns[canon] = (_name(p, f"gps.{key}", value[key]), 1.0)
    missing = [k for k in ("lat", "lon", "alt") if k not in value]
    if missing:
        _fail(p, f"gps.{missing[0]}", "missing: a GPS needs lat, lon and alt columns")
    vel = [k for k in ("vel_n", "vel_e", "vel_d") if k in value]
    if vel and len(vel) != 3:
        _fail(p, "gps", "give all of vel_n, vel_e and vel_d, or none")
    if "reference_lat_lon_deg" in value:
        meta["gps_reference_lat_lon_deg"] = _numbers(
            p, "gps.reference_lat_lon_deg", value["reference_lat_lon_deg"], 2)


def _toml(p: str) -> dict:
    try:
        return tomllib.loads(Path(p).read_text(encoding="utf-8"))
    except OSError as e:
        raise DataFileError(f"{p}: cannot read the mapping: {e.strerror}") from None
    except (UnicodeDecodeError, tomllib.TOMLDecodeError) as e:
        raise DataFileError(f"{p}: not a valid TOML mapping: {e}") from None


def load_mapping(path: str | Path) -> Mapping:
    """Read and check a mapping file.

    Raises
    ------
    DataFileError
        One line naming the mapping file and the key.
    """
    p = str(path)
    data = _toml(p)
    for key in data:
        if key not in KEYS and key not in ("name", "source"):
            _fail(p, key, f"unknown table or key; a mapping has {', '.join(KEYS)}, name and "
                  "source (docs/reconstruction.md)")
    if "time" not in data:
        _fail(p, "[time]", "missing: say which column is the time stamp and its unit")
    columns, ranges = {}, {}
    meta = {k: str(data[k]) for k in ("name", "source") if k in data}
    for table, value in data.items():
        if table not in KEYS:
            continue
        if not isinstance(value, dict):
            _fail(p, table, f"must be a table ([{table}])")
        for key in value:
            if key not in KEYS[table]:
                _fail(p, f"{table}.{key}", f"unknown key; [{table}] has "
                      f"{', '.join(KEYS[table])}")
        if table in UNITS:
            _units_table(p, table, value, columns, ranges)
        elif table == "gps":
            _gps_table(p, value, columns, meta)
        else:   # [imu]
            for key in ("mounting_euler_zyx_deg", "position_m"):
                if key in value:
                    meta[f"imu_{key}"] = _numbers(p, f"imu.{key}", value[key], 3)
    if len(columns) == 1:
        _fail(p, "(tables)", "maps no sensor: give [accel], [gyro], [pressure] or [gps]")
    return Mapping(p, columns, ranges, meta)


def read_mapped_csv(path: str | Path, mapping: str | Path | Mapping) -> SensorLog:
    """Read a logger's CSV through a mapping (see the module docstring).

    Raises
    ------
    DataFileError
        One line naming the file (the CSV or the mapping), the column or key and the line.
    """
    m = mapping if isinstance(mapping, Mapping) else load_mapping(mapping)
    name = str(path)
    header = {h.lower() for h in read_header(path)}
    time_col = m.columns["time_s"][0]
    if time_col.lower() not in header:
        raise DataFileError(f"{name}: no column '{time_col}' (the mapping {m.path} names it "
                            "for time_s); check the mapping against the CSV's header")
    # a logger that writes one file per sensor: a sensor none of whose columns is in this
    # file is another file's; one with some of them missing is a mistake
    columns = {"time_s": m.columns["time_s"]}
    for names in STREAMS.values():
        mine = {c: m.columns[c] for c in names if c in m.columns}
        here = [c for c, (col, _) in mine.items() if col.lower() in header]
        if mine and here and len(here) < len(mine):
            canon, (col, _) = next((c, v) for c, v in mine.items() if c not in here)
            raise DataFileError(f"{name}: no column '{col}' (the mapping {m.path} names it "
                                f"for {canon}); check the mapping against the CSV's header")
        if here:
            columns.update(mine)
    if len(columns) == 1:
        first = next(iter(v for k, v in m.columns.items() if k != "time_s"))[0]
        raise DataFileError(f"{name}: none of the sensor columns the mapping {m.path} names "
                            f"is in this file (no column '{first}'); check the mapping "
                            "against the CSV's header")
    m = dataclasses.replace(m, columns=columns)
    file_cols = [col for col, _ in m.columns.values()]
    tab = read_numeric_csv(path, required=tuple(dict.fromkeys(file_cols)),
                           allow_nan=tuple(c for c in file_cols if c != time_col),
                           increasing=time_col, allow_reversed=False, strictly=False,
                           min_rows=1)
    lower = {k.lower(): v for k, v in tab.columns.items()}
    columns = {canon: np.asarray(lower[col.lower()]) * factor
               for canon, (col, factor) in m.columns.items()}
    meta = dict(m.meta)
    meta.setdefault("name", Path(path).stem)
    meta.setdefault("source", f"{Path(path).name} through the mapping {Path(m.path).name}")
    log = from_table(name, columns, tab.lines, {},
                     {canon: col for canon, (col, _) in m.columns.items()})
    return SensorLog(log.streams, ranges=m.ranges, **meta)
