"""Drop-test reconstruction: the flown motion estimated from a test's sensor log
(docs/reconstruction.md).

* :func:`reconstruct`: alignment, an error-state Kalman filter driven by the IMU with GPS
  and barometer updates, and its Rauch-Tung-Striebel smoother; an :class:`Estimate`.
* :class:`Settings`: the sensor grade whose noise model it assumes, and the rest.
* :func:`detect`: release, line stretch and the opening load from the accelerometer.
* :func:`as_run`: the estimate as a run's columns, with the case's geometry (a
  ``chuteviz.v2`` log through :func:`chuteviz.telemetry.write_reconstruction_mcap`).

>>> from chuteviz import sensors, reconstruction
>>> log = sensors.read_sensor_log("flight.csv", "logger-map.toml")        # doctest: +SKIP
>>> est = reconstruction.reconstruct(log)                                  # doctest: +SKIP
>>> est["tilt_rad"], est["sigma_tilt_rad"]                                 # doctest: +SKIP
"""

from chuteviz.reconstruction.as_run import as_run, describe
from chuteviz.reconstruction.estimate import Estimate, Settings, pressure_altitude, reconstruct
from chuteviz.reconstruction.events import Events, detect

__all__ = ["Estimate", "Events", "Settings", "as_run", "describe", "detect",
           "pressure_altitude", "reconstruct"]
