"""``modes.mcap``: the ``/chute/modes`` channel of ``chuteviz stability`` (docs/telemetry.md).

The linear modes come from the linearisation, after the run is integrated, so they go in a
log of their own. It has the same time base as the run (``t_s``, log time = the case epoch +
t_s), so Foxglove and Rerun can show both logs side by side.
"""

from __future__ import annotations

from pathlib import Path
from typing import Mapping

import numpy as np

from chuteviz import __version__
from chuteviz.case import Case
from chuteviz.epoch import epoch_ns
from chuteviz.telemetry import channels as chm
from chuteviz.telemetry.writer import McapWriter, _Layout


def write_modes_mcap(path: str | Path, time_s: np.ndarray, columns: Mapping[str, np.ndarray],
                     case: Case, *, termination: str = "", overwrite: bool = False) -> Path:
    """Write ``/chute/modes`` messages, one per sample of ``time_s``, in one chunk.

    ``columns`` holds every field of :data:`chuteviz.telemetry.channels.MODES` by column name
    (``chuteviz.analysis.stability.modes_along`` plus ``altitude_m``); ``termination`` is how
    the run they follow ended.
    """
    ch = chm.MODES
    missing = [f.column for f in ch.fields if f.column not in columns]
    if missing:
        raise ValueError(f"modes columns missing: {missing}")
    block = np.vstack([np.asarray(time_s, dtype=float)]
                      + [np.asarray(columns[f.column], dtype=float) for f in ch.fields])
    w = McapWriter(path, overwrite=overwrite, _layout=_Layout.modes())
    w.start(epoch_ns(case.epoch_utc))
    w.add_metadata("chuteviz", {"schema": chm.PACKAGE, "version": __version__,
                                "case_name": case.name, "equations": case.equations,
                                "epoch_utc": case.epoch_utc})
    w.add_metadata("case", {"toml": case.to_toml()})
    w.write_block(np.ascontiguousarray(block))
    w.finish({"termination": termination, "samples": str(block.shape[1]),
              "content": "linear modes at the run's altitude"})
    return w.path


def read_modes_mcap(path: str | Path) -> dict[str, np.ndarray]:
    """The ``/chute/modes`` fields of a ``modes.mcap`` as arrays (``t_s`` and the fields),
    read and checked like a run log (:mod:`chuteviz.telemetry.reader`)."""
    from chuteviz.telemetry.container import McapError
    from chuteviz.telemetry.reader import decode_topics

    topics = decode_topics(path, (chm.MODES,))
    if chm.MODES.topic not in topics:
        raise McapError(f"{path}: no {chm.MODES.topic} channel in this file")
    return topics[chm.MODES.topic]
