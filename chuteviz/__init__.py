"""chuteviz: parachute system stability analysis.

A 5-DOF parachute-payload descent simulator (the White & Wolf equations as used by the
Georgia Tech "A Method to Characterize Parachute System Instability Modes" study), with
instability-mode studies, vortex-shedding resonance analysis, MCAP telemetry and a Rerun
replay viewer.

>>> import chuteviz
>>> traj = chuteviz.simulate(chuteviz.load_case("pitch-10"))    # doctest: +SKIP
>>> traj.summary().descent_time_s                                # doctest: +SKIP
"""

__version__ = "0.1.0"

from chuteviz.case import Case, load_case, preset_names  # noqa: E402
from chuteviz.errors import ChutevizError  # noqa: E402
from chuteviz.simulation import simulate  # noqa: E402
from chuteviz.simulation.trajectory import Trajectory  # noqa: E402

__all__ = ["Case", "ChutevizError", "Trajectory", "load_case", "preset_names", "simulate",
           "__version__"]
