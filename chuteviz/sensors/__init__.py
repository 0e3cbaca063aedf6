"""Drop-test sensors: what an IMU, a barometer and a GPS receiver on the payload log, read
from a test's files or synthesized on a simulated run (docs/reconstruction.md).

* :class:`SensorLog`: every instrument's samples at its own stamps, in SI.
* :func:`read_sensor_log`: a canonical sensor CSV, any logger's CSV through a mapping, a
  ROS 2 MCAP bag or a PX4 ULog.
* :func:`synthesize`: the log a simulated run's instruments would have written, with a
  sensor grade's seeded error model (:func:`load_grade`; ``mems``, ``tactical``).
* :func:`check`: gaps, dropouts and saturated readings, reported, never mended.

>>> from chuteviz import load_case, simulate, sensors
>>> traj = simulate(load_case("pitch-10").with_overrides({"output.rate_hz": 200}))  # doctest: +SKIP
>>> log = sensors.synthesize(traj, "mems")                                          # doctest: +SKIP
>>> sensors.write_csv(log, "pitch-10-sensors.csv")                                  # doctest: +SKIP
"""

from __future__ import annotations

from pathlib import Path

from chuteviz.errors import DataFileError
from chuteviz.sensors.canonical import read_csv, write_csv
from chuteviz.sensors.findings import Finding, check, nominal_period_s, saturated
from chuteviz.sensors.grades import PERFECT, Grade, load_grade
from chuteviz.sensors.log import COLUMNS, STREAMS, SensorLog
from chuteviz.sensors.mapping import load_mapping, read_mapped_csv
from chuteviz.sensors.synthesize import synthesize

#: Logger formats that carry their own names and units, by file suffix: the reader
#: (``path -> SensorLog``) and what it reads. A new format is one module and one line here.
FORMATS = {
    ".mcap": ("chuteviz.sensors.ros2", "ROS 2 MCAP (sensor_msgs Imu, NavSatFix, FluidPressure)"),
    ".ulg": ("chuteviz.sensors.ulog", "PX4 ULog (sensor_combined, GPS, vehicle_air_data)"),
}


def read_sensor_log(path: str | Path, mapping: str | Path | None = None) -> SensorLog:
    """A test's sensor log: a ROS 2 MCAP or PX4 ULog (:data:`FORMATS`, by suffix), the
    canonical CSV, or with ``mapping`` any logger's CSV.

    Raises
    ------
    DataFileError
        One line naming the file, the column (or the mapping's key) and the line.
    """
    fmt = FORMATS.get(Path(path).suffix.lower())
    if fmt is not None:
        if mapping:
            raise DataFileError(f"{path}: a {fmt[1].split(' (')[0]} carries its own names and "
                                "units; --mapping is for CSV logs")
        import importlib

        return importlib.import_module(fmt[0]).read(path)
    return read_mapped_csv(path, mapping) if mapping else read_csv(path)


__all__ = ["COLUMNS", "FORMATS", "PERFECT", "STREAMS", "Finding", "Grade", "SensorLog", "check",
           "load_grade", "load_mapping", "nominal_period_s", "read_csv", "read_mapped_csv",
           "read_sensor_log",
           "saturated", "synthesize", "write_csv"]
