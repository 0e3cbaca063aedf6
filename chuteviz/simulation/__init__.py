"""The run: a case packed for the compiled kernel, integrated to the ground, streamed to
sinks, and returned as one immutable :class:`Trajectory`."""

from chuteviz.physics.planets import GRAVITY_M_S2
from chuteviz.simulation.packing import (
                                         PackedCase,
                                         ResonanceInputs,
                                         aero_for,
                                         apparent_mass_per_density,
                                         atmosphere_for,
                                         drag_area_m2,
                                         gravity_for,
                                         pack,
                                         resonance_inputs,
                                         shedding_direction,
                                         steady_descent_q_pa,
)
from chuteviz.simulation.run import Sink, ensure_compiled, simulate
from chuteviz.simulation.trajectory import COLUMNS, RunSummary, SampleBlock, SolverStats, Trajectory

__all__ = ["COLUMNS", "GRAVITY_M_S2", "PackedCase", "ResonanceInputs", "RunSummary",
           "SampleBlock", "Sink", "SolverStats", "Trajectory", "aero_for",
           "apparent_mass_per_density", "atmosphere_for", "drag_area_m2", "ensure_compiled",
           "gravity_for", "pack", "resonance_inputs", "shedding_direction", "simulate",
           "steady_descent_q_pa"]
