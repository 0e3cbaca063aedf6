"""``modes.mcap``: the ``/chute/modes`` channel of ``chuteviz stability`` (docs/telemetry.md).

The linear modes come from the linearisation, after the run is integrated, so they go in a
log of their own. It has the same time base as the run (``t_s``, log time = the case epoch +
t_s), so Foxglove and Rerun can show both logs side by side.
"""

from __future__ import annotations

import struct
from pathlib import Path
from typing import Mapping

import numpy as np

from chuteviz import __version__
from chuteviz.case import Case, epoch_ns
from chuteviz.errors import OutputExistsError
from chuteviz.telemetry import channels as chm


def _encode(values: np.ndarray, numbers: list[int]) -> bytes:
    """One protobuf message of ``double`` fields (wire type 1), fields in number order."""
    out = bytearray()
    for n, v in zip(numbers, values):
        out += bytes([(n << 3) | 1]) + struct.pack("<d", v)
    return bytes(out)


def write_modes_mcap(path: str | Path, time_s: np.ndarray, columns: Mapping[str, np.ndarray],
                     case: Case, *, termination: str = "", overwrite: bool = False) -> Path:
    """Write ``/chute/modes`` messages, one per sample of ``time_s``.

    ``columns`` holds every field of :data:`chuteviz.telemetry.channels.MODES` by column name
    (``chuteviz.stability.modes_along`` plus ``altitude_m``); ``termination`` is how the run
    they follow ended.
    """
    from mcap.writer import CompressionType, Writer

    path = Path(path)
    if path.exists() and not overwrite:
        raise OutputExistsError(path)
    ch = chm.MODES
    missing = [f.column for f in ch.fields if f.column not in columns]
    if missing:
        raise ValueError(f"modes columns missing: {missing}")
    t = np.asarray(time_s, dtype=float)
    rows = np.column_stack([t] + [np.asarray(columns[f.column], dtype=float) * f.scale
                                  for f in ch.fields])
    numbers = list(ch.field_numbers.values())
    t0 = epoch_ns(case.epoch_utc)
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "wb") as f:
        w = Writer(f, compression=CompressionType.LZ4)
        w.start(profile="", library=f"chuteviz {__version__}")
        sid = w.register_schema(ch.schema_name, "protobuf", chm.modes_schema_bytes())
        cid = w.register_channel(ch.topic, "protobuf", sid, metadata={
            "units": ",".join(f"{x.name}={x.unit}" for x in ch.fields)})
        w.add_metadata("chuteviz", {"schema": chm.PACKAGE, "version": __version__,
                                    "case_name": case.name, "equations": case.equations,
                                    "epoch_utc": case.epoch_utc})
        w.add_metadata("case", {"toml": case.to_toml()})
        w.add_metadata("run", {"termination": termination, "samples": str(len(rows)),
                               "content": "linear modes at the run's altitude"})
        for k, row in enumerate(rows):
            stamp = t0 + int(round(row[0] * 1e9))
            w.add_message(cid, stamp, _encode(row, numbers), stamp, k)
        w.finish()
    return path


def read_modes_mcap(path: str | Path) -> dict[str, np.ndarray]:
    """The ``/chute/modes`` fields of a ``modes.mcap`` as arrays (``t_s`` and the fields),
    read and checked like a run log (:mod:`chuteviz.telemetry.reader`)."""
    from chuteviz.telemetry.reader import McapError, _decode_custom, scan

    s = scan(path)
    for chan in s.channels.values():
        if chan.topic == chm.MODES.topic:
            return _decode_custom(s, chan)
    raise McapError(f"{s.path}: no {chm.MODES.topic} channel in this file")
