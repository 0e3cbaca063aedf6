"""Stream a run to an MCAP file while it is integrated.

:class:`McapWriter` is a simulation sink (see :func:`chuteviz.simulate`). Each block of new
samples (one segment, 1 s of simulated time by default) is encoded in one compiled pass
(:mod:`._wire`), compressed into one chunk and written with its message indexes, and the
file is flushed. Schemas, channels, the case and the solver settings are written first,
outside any chunk, so a file cut short at any point still says what it holds. On close the
run's outcome, the summary section and the footer follow.

Data at risk if the process is killed: only the segment being integrated (at most one chunk,
1 s of simulated time at the default segment length). Everything written before it survives,
because the operating system holds it even when the process dies. See docs/telemetry.md.
"""

from __future__ import annotations

import struct
import time
import zlib
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from chuteviz import __version__
from chuteviz.case import Case, epoch_ns
from chuteviz.errors import ChutevizError, OutputExistsError
from chuteviz.simulation.trajectory import COLUMNS, SampleBlock, Trajectory
from chuteviz.telemetry import _wire
from chuteviz.telemetry import channels as chm

MAGIC = b"\x89MCAP0\r\n"
COMPRESSIONS = ("lz4", "zstd")
_COLUMN_INDEX = {name: i for i, name in enumerate(COLUMNS)}


def _compressor(name: str):
    if name == "lz4":
        import lz4.frame

        return lambda data: lz4.frame.compress(data)
    if name == "zstd":
        import zstandard

        return zstandard.ZstdCompressor(level=1).compress
    raise ChutevizError(f"unknown compression '{name}'; use one of {', '.join(COMPRESSIONS)}")


class _Layout:
    """Arrays that tell the encoder which trajectory rows go into which fields."""

    def __init__(self):
        chans = chm.CHANNELS
        self.n_custom = len(chans)
        self.tf_id = self.n_custom + 1
        self.ch_ids = np.arange(1, self.n_custom + 1, dtype=np.int64)
        self.ch_nf = np.array([len(c.fields) for c in chans], dtype=np.int64)
        self.f_rows = np.array([_COLUMN_INDEX[f.column] for c in chans for f in c.fields],
                               dtype=np.int64)
        self.f_scale = np.array([f.scale for c in chans for f in c.fields], dtype=np.float64)
        self.tf_rows = np.array([[_COLUMN_INDEX[c] for c in cols] for _, cols in chm.TF_FRAMES],
                                dtype=np.int64)
        self.rot_rows = np.array([_COLUMN_INDEX[c] for c in chm.TF_ROTATION], dtype=np.int64)
        frames = [chm.TF_PARENT] + [name for name, _ in chm.TF_FRAMES]
        self.names = np.zeros((len(frames), 16), dtype=np.uint8)
        self.name_lens = np.zeros(len(frames), dtype=np.int64)
        for k, name in enumerate(frames):
            b = name.encode()
            self.names[k, :len(b)] = np.frombuffer(b, dtype=np.uint8)
            self.name_lens[k] = len(b)
        self.per_sample = _wire.bound(1, len(self.f_rows), self.n_custom, len(chm.TF_FRAMES))
        self.all_ids = np.append(self.ch_ids, self.tf_id).astype(np.int64)


def _record(opcode: int, body: bytes) -> bytes:
    return struct.pack("<BQ", opcode, len(body)) + body


def _string(s: str) -> bytes:
    b = s.encode()
    return struct.pack("<I", len(b)) + b


def _string_map(d: Mapping[str, str]) -> bytes:
    body = b"".join(_string(k) + _string(v) for k, v in d.items())
    return struct.pack("<I", len(body)) + body


class McapWriter:
    """A simulation sink that writes the chuteviz.v1 telemetry of a run to ``path``.

    Parameters
    ----------
    path : str or Path
        Output file. Its folder is created if needed.
    overwrite : bool
        Replace an existing file. Without it an existing file is an error and is left alone.
    compression : {"lz4", "zstd"}
        Chunk compression.
    attachments : mapping of str to bytes, optional
        Extra attachments (name -> content), e.g. the user's original case file.
    """

    def __init__(self, path: str | Path, *, overwrite: bool = False, compression: str = "lz4",
                 attachments: Mapping[str, bytes] | None = None):
        self.path = Path(path)
        self.overwrite = overwrite
        self.compression = compression
        self._compress = _compressor(compression)
        self._extra = dict(attachments or {})
        self._layout = _Layout()
        self._file = None
        self._pos = 0
        self._chunk_indexes: list[tuple] = []
        self._metadata_indexes: list[tuple[int, int, str]] = []
        self._attachment_indexes: list[tuple] = []
        self._seq = np.zeros(self._layout.n_custom + 1, dtype=np.int64)
        self._buf = np.empty(0, dtype=np.uint8)
        self._index = np.empty((self._layout.n_custom + 1, 0, 2), dtype=np.uint64)
        self._idx = np.empty(0, dtype=np.uint8)
        self._n_messages = 0
        self._t_first = None
        self._t_last = 0
        self.encode_seconds = 0.0
        self.write_seconds = 0.0

    # -- low-level output ----------------------------------------------------------------
    def _write(self, data: bytes) -> int:
        offset = self._pos
        self._file.write(data)
        self._pos += len(data)
        return offset

    def _metadata(self, name: str, values: Mapping[str, str]) -> None:
        rec = _record(0x0C, _string(name) + _string_map({k: str(v) for k, v in values.items()}))
        self._metadata_indexes.append((self._write(rec), len(rec), name))

    def _attachment(self, name: str, media_type: str, data: bytes, log_time: int) -> None:
        body = (struct.pack("<QQ", log_time, log_time) + _string(name) + _string(media_type)
                + struct.pack("<Q", len(data)) + data)
        crc = zlib.crc32(body)
        rec = _record(0x09, body + struct.pack("<I", crc))
        offset = self._write(rec)
        self._attachment_indexes.append((offset, len(rec), log_time, log_time, len(data), name,
                                         media_type))

    # -- sink protocol -------------------------------------------------------------------
    def open(self, case: Case, info: Mapping[str, Any]) -> None:
        if self.path.exists() and not self.overwrite:
            raise OutputExistsError(self.path)
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            self._file = open(self.path, "wb")
        except OSError as e:
            raise ChutevizError(f"cannot write {self.path}: {e.strerror}") from None
        self._epoch_ns = epoch_ns(case.epoch_utc)
        self._write(MAGIC)
        self._write(_record(0x01, _string("") + _string(f"chuteviz {__version__}")))
        # schemas and channels first, outside chunks: a truncated file still describes itself
        custom = chm.custom_schema_bytes()
        self._schemas = []
        self._channels = []
        for i, ch in enumerate(chm.CHANNELS, start=1):
            self._schemas.append(_record(0x03, struct.pack("<H", i) + _string(ch.schema_name)
                                         + _string("protobuf") + struct.pack("<I", len(custom))
                                         + custom))
            units = {f.name: f.unit for f in ch.fields}
            self._channels.append(_record(0x04, struct.pack("<HH", i, i) + _string(ch.topic)
                                          + _string("protobuf")
                                          + _string_map({"units": ",".join(
                                              f"{k}={v}" for k, v in units.items())})))
        tf = chm.tf_schema_bytes()
        tf_id = self._layout.tf_id
        self._schemas.append(_record(0x03, struct.pack("<H", tf_id) + _string(chm.TF_SCHEMA)
                                     + _string("protobuf") + struct.pack("<I", len(tf)) + tf))
        self._channels.append(_record(0x04, struct.pack("<HH", tf_id, tf_id)
                                      + _string(chm.TF_TOPIC) + _string("protobuf")
                                      + _string_map({})))
        for rec in self._schemas + self._channels:
            self._write(rec)
        self._metadata("chuteviz", {
            "schema": chm.PACKAGE, "version": __version__, "equations": case.equations,
            "case_name": case.name, "epoch_utc": case.epoch_utc,
            "random_seed": info.get("random_seed", ""),
            "atmosphere": info.get("atmosphere", ""), "aero": info.get("aero", ""),
            "compression": self.compression})
        self._metadata("case", {"toml": case.to_toml()})
        self._metadata("solver", {k: v for k, v in info.get("solver", {}).items()})
        self._attachment("case.toml", "application/toml", case.to_toml().encode(),
                         self._epoch_ns)
        for key, path in (("canopy.aero", case.canopy.aero), ("atmosphere", case.atmosphere),
                          ("wind.profile", case.wind.profile)):
            if path and Path(path).is_file():
                self._attachment(f"{key}/{Path(path).name}", "text/csv",
                                 Path(path).read_bytes(), self._epoch_ns)
        for name, data in self._extra.items():
            self._attachment(name, "application/octet-stream", data, self._epoch_ns)
        self._file.flush()

    def write(self, block: SampleBlock) -> None:
        t0 = time.perf_counter()
        arr = block.array
        n = arr.shape[1]
        L = self._layout
        if len(self._buf) < n * L.per_sample:
            self._buf = np.empty(2 * n * L.per_sample, dtype=np.uint8)
            self._index = np.empty((L.n_custom + 1, 2 * n, 2), dtype=np.uint64)
        nbytes = _wire.encode_block(arr, self._epoch_ns, self._seq, L.ch_ids, L.ch_nf, L.f_rows,
                                    L.f_scale, L.tf_id, L.tf_rows, L.rot_rows, L.names,
                                    L.name_lens, self._buf, self._index)
        start, end = int(self._index[0, 0, 0]), int(self._index[0, n - 1, 0])
        self._n_messages += n * (L.n_custom + 1)
        if self._t_first is None:
            self._t_first = start
        self._t_last = end
        t1 = time.perf_counter()
        self.encode_seconds += t1 - t0
        try:
            self._write_chunk(self._buf[:nbytes], self._index, n, start, end)
        except OSError as e:
            raise ChutevizError(f"writing {self.path} failed: {e.strerror}") from None
        self.write_seconds += time.perf_counter() - t1

    def _write_chunk(self, records: np.ndarray, index: np.ndarray, n: int, start: int,
                     end: int) -> None:
        compressed = self._compress(records)
        kind = self.compression.encode()
        head = struct.pack(f"<BQQQQII{len(kind)}sQ", 0x06, 40 + len(kind) + len(compressed),
                           start, end, len(records), zlib.crc32(records), len(kind), kind,
                           len(compressed))
        ids = self._layout.all_ids
        each = 15 + 16 * n
        if len(self._idx) < len(ids) * each:
            self._idx = np.empty(2 * len(ids) * each, dtype=np.uint8)
        nidx = _wire.message_indexes(index, n, ids, self._idx)
        offset = self._pos
        self._write(head + compressed + self._idx[:nidx].tobytes())
        self._file.flush()
        self._chunk_indexes.append((start, end, offset, len(head) + len(compressed), each, nidx,
                                    len(compressed), len(records)))

    def close(self, trajectory: Trajectory | None, error: str | None) -> None:
        if self._file is None:
            return
        run = {"termination": "error" if error else (trajectory.termination if trajectory else ""),
               "samples": str(len(trajectory)) if trajectory is not None else "0"}
        if error:
            run["error"] = error
        if trajectory is not None and trajectory.solver is not None:
            st = trajectory.solver
            run.update(steps=st.steps, rejected_steps=st.rejected_steps,
                       rhs_evaluations=st.rhs_evaluations, wall_time_s=f"{st.wall_time_s:.6f}")
        self._metadata("run", run)
        self._write(_record(0x0F, struct.pack("<I", 0)))  # DataEnd, no data-section CRC
        self._write_summary()
        self._file.close()
        self._file = None

    def _chunk_index_records(self) -> bytes:
        """All ChunkIndex records (opcode 0x08) at once: with a fixed channel set and
        compression they have one fixed layout, so they are one packed numpy array."""
        ids = self._layout.all_ids
        kind = self.compression.encode()
        fields = [("op", "u1"), ("len", "<u8"), ("start", "<u8"), ("end", "<u8"),
                  ("offset", "<u8"), ("length", "<u8"), ("map_len", "<u4")]
        for k in range(len(ids)):
            fields += [(f"id{k}", "<u2"), (f"index{k}", "<u8")]
        fields += [("index_len", "<u8"), ("kind_len", "<u4"), ("kind", f"S{len(kind)}"),
                   ("csize", "<u8"), ("usize", "<u8")]
        rec = np.zeros(len(self._chunk_indexes), dtype=np.dtype(fields))
        start, end, offset, length, each, nidx, csize, usize = (
            np.array(self._chunk_indexes, dtype=np.uint64).T)
        rec["op"], rec["len"] = 0x08, rec.dtype.itemsize - 9
        rec["start"], rec["end"], rec["offset"], rec["length"] = start, end, offset, length
        rec["map_len"] = 10 * len(ids)
        for k, cid in enumerate(ids):  # message index k follows the chunk, each bytes apart
            rec[f"id{k}"], rec[f"index{k}"] = cid, offset + length + k * each
        rec["index_len"], rec["kind_len"], rec["kind"] = nidx, len(kind), kind
        rec["csize"], rec["usize"] = csize, usize
        return rec.tobytes()

    def _write_summary(self) -> None:
        summary_start = self._pos
        groups: list[tuple[int, int, int]] = []

        def group(opcode, records):
            if records:
                start = self._pos
                self._write(b"".join(records))
                groups.append((opcode, start, self._pos - start))

        group(0x03, self._schemas)
        group(0x04, self._channels)
        L = self._layout
        counts = {int(cid): int(self._seq[k]) for k, cid in enumerate(L.all_ids)}
        stats = (struct.pack("<QHIIIIQQ", self._n_messages, len(self._schemas),
                             len(self._channels), len(self._attachment_indexes),
                             len(self._metadata_indexes), len(self._chunk_indexes),
                             self._t_first or 0, self._t_last)
                 + struct.pack("<I", 10 * len(counts))
                 + b"".join(struct.pack("<HQ", cid, n) for cid, n in counts.items()))
        group(0x0B, [_record(0x0B, stats)])
        if self._chunk_indexes:
            group(0x08, [self._chunk_index_records()])
        group(0x0A, [_record(0x0A, struct.pack("<QQQQQ", off, ln, lt, ct, size) + _string(name)
                             + _string(media))
                     for off, ln, lt, ct, size, name, media in self._attachment_indexes])
        group(0x0D, [_record(0x0D, struct.pack("<QQ", off, ln) + _string(name))
                     for off, ln, name in self._metadata_indexes])
        summary_offset_start = self._pos
        self._write(b"".join(_record(0x0E, struct.pack("<BQQ", op, start, length))
                             for op, start, length in groups))
        self._write(_record(0x02, struct.pack("<QQI", summary_start, summary_offset_start, 0)))
        self._write(MAGIC)


def write_mcap(trajectory: Trajectory, path: str | Path, *, overwrite: bool = False,
               compression: str = "lz4", segment_s: float = 1.0) -> Path:
    """Write an existing trajectory to MCAP, in chunks of ``segment_s`` simulated seconds."""
    writer = McapWriter(path, overwrite=overwrite, compression=compression)
    info = dict(trajectory.metadata)
    writer.open(trajectory.case, info)
    data = np.vstack([trajectory[c] for c in COLUMNS])
    t = trajectory["time_s"]
    edges = np.searchsorted(t, np.arange(t[0], t[-1] + segment_s, segment_s), side="left")
    edges = np.unique(np.concatenate([[0], edges, [len(t)]]))
    try:
        for a, b in zip(edges[:-1], edges[1:]):
            if b > a:
                writer.write(SampleBlock(data[:, a:b]))
    except BaseException as e:
        writer.close(trajectory, str(e))
        raise
    writer.close(trajectory, None)
    return writer.path
