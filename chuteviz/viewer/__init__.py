"""The Rerun replay viewer: canopy, payload and coning trace in 3D, beside time series and
phase plots. This package is the only part of chuteviz that imports ``rerun``.

The layout and entity paths are documented in docs/viewer.md.
"""

from chuteviz.viewer.app import ReplayResult, load_runs, replay, scene, write_rrd
from chuteviz.viewer.headless import has_display, render, vulkan_available
from chuteviz.viewer.live import RerunLiveSink
from chuteviz.viewer.overlay import Reconstruction, load_reconstruction

__all__ = ["Reconstruction", "ReplayResult", "RerunLiveSink", "has_display", "load_reconstruction",
           "load_runs", "render", "replay", "scene", "vulkan_available", "write_rrd"]
