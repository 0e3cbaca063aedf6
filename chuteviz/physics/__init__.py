"""The physical models: planets, atmospheres, canopy aerodynamics, mass properties, winds,
the seed's Section IV.B shedding formulas, and the compiled equations of motion.

Each module is pure functions of arrays (or, in :mod:`~chuteviz.physics.dynamics`, of the
packed parameter vector) and knows nothing of cases, files or runs.
"""
