"""Trade studies, sensitivities and Monte Carlo sweeps (docs/sweeps.md)."""

from chuteviz.studies.case_metrics import METRICS, case_metrics
from chuteviz.studies.run import SweepResult, run_sweep
from chuteviz.studies.spec import SweepSpec, load_sweep

__all__ = ["METRICS", "SweepResult", "SweepSpec", "case_metrics", "load_sweep", "run_sweep"]
