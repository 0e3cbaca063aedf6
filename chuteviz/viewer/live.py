"""Stream a simulation to a Rerun viewer while it is integrated (``simulate --live``)."""

from __future__ import annotations

import time
import uuid
from typing import Any, Mapping

import numpy as np
import rerun as rr

from chuteviz.case import Case
from chuteviz.simulation.trajectory import SampleBlock, Trajectory
from chuteviz.viewer import framing, headless
from chuteviz.viewer.blueprint import blueprint
from chuteviz.viewer.recording import (
    RUN_COLORS,
    RunStyle,
    axis_tip_offset,
    log_legend,
    log_phase_grids,
    log_resonance_marks,
    log_run_samples,
    log_run_static,
    log_world_path,
    slug,
    vertical_scale,
)


class RerunLiveSink:
    """A simulation sink that sends each segment's samples to a viewer.

    Parameters
    ----------
    connect : str, optional
        URL of a running viewer; by default a native viewer is spawned.
    max_rate_hz : float
        Sends are batched to at most this many per wall-clock second.
    bind : str
        The address a spawned viewer listens on (loopback by default).
    """

    def __init__(self, connect: str | None = None, max_rate_hz: float = 20.0,
                 bind: str = headless.LOOPBACK):
        self.connect = connect
        self.bind = bind
        self.period = 1.0 / max_rate_hz
        self._pending: list[np.ndarray] = []
        self._last = 0.0

    def open(self, case: Case, info: Mapping[str, Any]) -> None:
        self.style = RunStyle(slug(case.name), RUN_COLORS[0], "", axis_tip_offset(case))
        ini = case.initial
        self.vscale = vertical_scale(ini.altitude_m, 0.0)
        a = max(abs(ini.pitch_deg), abs(ini.yaw_deg), 5.0) * 1.3
        r = max(abs(ini.pitch_rate_deg_s), abs(ini.yaw_rate_deg_s), 5.0) * 1.3
        limits = {"angles": ((-a, a), (-a, a)), "rates": ((-r, r), (-r, r))}
        extent = case.canopy.trailing_distance_m + 0.5 * case.canopy.diameter_m
        d = 1.7 * extent   # nothing flown yet: the default side-on camera, the first 5 minutes
        camera = framing.Camera((d, -0.3 * d, 0.55 * extent), (0.0, 0.0, 0.4 * extent),
                                (0.0, 0.0, 1.0), "side-on")
        bp = blueprint([self.style.name], {}, self.vscale, limits, camera,
                       (0.0, framing.WINDOW_MAX_S))
        self.rec = rr.RecordingStream("chuteviz", recording_id=str(uuid.uuid4()))
        if self.connect:
            self.rec.connect_grpc(self.connect, default_blueprint=bp)
        else:
            self.rec.connect_grpc(headless.spawn_viewer(self.bind), default_blueprint=bp)
        self.rec.send_recording_name(f"{case.name} (live)")
        log_run_static(self.rec, self.style, case)
        log_phase_grids(self.rec, limits)
        log_legend(self.rec)

    def write(self, block: SampleBlock) -> None:
        self._pending.append(np.array(block.array))
        now = time.perf_counter()
        if now - self._last >= self.period:
            self._send()
            self._last = now

    def _send(self) -> None:
        if not self._pending:
            return
        data = np.concatenate(self._pending, axis=1)
        self._pending = []
        log_run_samples(self.rec, self.style, SampleBlock(data), self.vscale)

    def close(self, trajectory: Trajectory | None, error: str | None) -> None:
        self._send()
        if trajectory is not None and len(trajectory) > 1:
            log_world_path(self.rec, self.style, trajectory, self.vscale)
            log_resonance_marks(self.rec, self.style, trajectory, self.vscale)
        self.rec.flush()
        self.rec.disconnect()
