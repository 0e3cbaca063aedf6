"""Analyses of a case or a trajectory, as computation only: run metrics, the Section IV
vortex-shedding resonance, and linear stability. Their outputs (tables, figures, reports,
recordings) are in :mod:`chuteviz.reports`."""
