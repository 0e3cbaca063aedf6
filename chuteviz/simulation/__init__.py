"""The run: a case packed for the compiled kernel, integrated to the ground, streamed to
sinks, and returned as one immutable :class:`Trajectory`.

``packing`` turns a case into the kernel's inputs, ``run`` integrates it, ``trajectory`` is
the result type and ``pool`` starts worker processes. The names below are imported on first
use, so reading a trajectory or a log does not load the compiled kernel.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from chuteviz._lazy import lazy_attributes

_P, _R, _T = "chuteviz.simulation.packing", "chuteviz.simulation.run", \
    "chuteviz.simulation.trajectory"
_API = {
    "GRAVITY_M_S2": ("chuteviz.physics.planets", "GRAVITY_M_S2"),
    **{n: (_P, n) for n in ("PackedCase", "ResonanceInputs", "aero_for",
                            "apparent_mass_per_density", "atmosphere_for", "drag_area_m2",
                            "gravity_for", "pack", "resonance_inputs", "shedding_direction",
                            "steady_descent_q_pa")},
    **{n: (_R, n) for n in ("Sink", "ensure_compiled", "simulate")},
    **{n: (_T, n) for n in ("COLUMNS", "RunSummary", "SampleBlock", "SolverStats",
                            "Trajectory")},
}

__all__ = ["COLUMNS", "GRAVITY_M_S2", "PackedCase", "ResonanceInputs", "RunSummary",
           "SampleBlock", "Sink", "SolverStats", "Trajectory", "aero_for",
           "apparent_mass_per_density", "atmosphere_for", "drag_area_m2", "ensure_compiled",
           "gravity_for", "pack", "resonance_inputs", "shedding_direction", "simulate",
           "steady_descent_q_pa"]

__getattr__, __dir__ = lazy_attributes(__name__, _API, globals())

if TYPE_CHECKING:  # pragma: no cover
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
    from chuteviz.simulation.trajectory import (
        COLUMNS,
        RunSummary,
        SampleBlock,
        SolverStats,
        Trajectory,
    )
