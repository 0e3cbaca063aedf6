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

Chunks are made on the caller's thread. Handing them to a second thread (three ways) and
making each in one compiled call were tried on the 2-core test machine and were slower or no
faster: the encoder and the integrator are both bound by memory traffic, and a hand-off costs
more than compressing a chunk (docs/performance.md, Telemetry, has the figures). Batches of
chunks would overlap, but they would widen the crash window to a batch.
"""

from __future__ import annotations

import struct
import time
import zlib
from pathlib import Path
from typing import Any, Mapping

import numpy as np
from mcap.opcode import Opcode

from chuteviz import __version__
from chuteviz.case import Case
from chuteviz.epoch import epoch_ns
from chuteviz.errors import ChutevizError
from chuteviz.overwrite import claim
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
    """Which channels a log has, and the arrays that tell the encoder which rows of a block
    go into which fields. The default is a run log: every channel of ``chm.CHANNELS`` from
    trajectory columns, plus ``/tf``."""

    def __init__(self, channels=chm.CHANNELS, schema: bytes | None = None,
                 columns=COLUMNS, tf: bool = True, schemas: tuple[bytes, ...] | None = None):
        index = {name: i for i, name in enumerate(columns)}
        self.channels = tuple(channels)
        one = chm.custom_schema_bytes() if schema is None else schema
        self.schemas = tuple(schemas) if schemas is not None else (one,) * len(self.channels)
        self.n_custom = len(self.channels)
        self.tf_id = self.n_custom + 1 if tf else -1
        self.ch_ids = np.arange(1, self.n_custom + 1, dtype=np.int64)
        self.ch_nf = np.array([len(c.fields) for c in self.channels], dtype=np.int64)
        self.f_rows = np.array([index[f.column] for c in self.channels for f in c.fields],
                               dtype=np.int64)
        self.f_scale = np.array([f.scale for c in self.channels for f in c.fields],
                                dtype=np.float64)
        frames = chm.TF_FRAMES if tf else ()
        self.tf_rows = np.array([[index[c] for c in cols] for _, cols in frames],
                                dtype=np.int64).reshape(len(frames), 3)
        self.rot_rows = np.array([index[c] for c in chm.TF_ROTATION] if tf else [0, 0, 0, 0],
                                 dtype=np.int64)
        names = [chm.TF_PARENT] + [name for name, _ in frames]
        self.names = np.zeros((len(names), 16), dtype=np.uint8)
        self.name_lens = np.zeros(len(names), dtype=np.int64)
        for k, name in enumerate(names):
            b = name.encode()
            self.names[k, :len(b)] = np.frombuffer(b, dtype=np.uint8)
            self.name_lens[k] = len(b)
        self.per_sample = _wire.bound(1, len(self.f_rows), self.n_custom,
                                      len(frames) if tf else None)
        self.all_ids = (np.append(self.ch_ids, self.tf_id) if tf else self.ch_ids).astype(np.int64)

    @classmethod
    def modes(cls) -> "_Layout":
        """``/chute/modes`` alone, from blocks whose rows are ``t_s`` then the fields."""
        return cls((chm.MODES,), chm.modes_schema_bytes(),
                   ["time_s"] + [f.column for f in chm.MODES.fields], tf=False)

    @classmethod
    def reconstruction(cls) -> "_Layout":
        """A run log plus ``/chute/reconstruction`` and ``/chute/biases``, from blocks whose
        rows are the trajectory columns then those channels' fields."""
        extra = chm.RECONSTRUCTION_CHANNELS
        return cls(chm.CHANNELS + extra,
                   columns=COLUMNS + tuple(f.column for c in extra for f in c.fields),
                   schemas=(chm.custom_schema_bytes(),) * len(chm.CHANNELS)
                   + (chm.reconstruction_schema_bytes(),) * len(extra))


def _record(opcode: int, body: bytes) -> bytes:
    return struct.pack("<BQ", opcode, len(body)) + body


def _string(s: str) -> bytes:
    b = s.encode()
    return struct.pack("<I", len(b)) + b


def _string_map(d: Mapping[str, str]) -> bytes:
    body = b"".join(_string(k) + _string(v) for k, v in d.items())
    return struct.pack("<I", len(body)) + body


class McapWriter:
    """A simulation sink that writes the chuteviz.v2 telemetry of a run to ``path``.

    As a sink it is ``open`` (the run's case and metadata), ``write`` per block, ``close``.
    Underneath, any log (``modes.mcap`` too) is ``start``, ``add_metadata``, ``write_block``
    and ``finish``: the one MCAP writer of chuteviz.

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
                 attachments: Mapping[str, bytes] | None = None, _layout: _Layout | None = None):
        self.path = Path(path)
        self.overwrite = overwrite
        self.compression = compression
        self._compress = _compressor(compression)
        self._extra = dict(attachments or {})
        self._layout = _layout or _Layout()
        self._file = None
        self._pos = 0
        self._chunk_indexes: list[tuple] = []
        self._metadata_indexes: list[tuple[int, int, str]] = []
        self._attachment_indexes: list[tuple] = []
        self._seq = np.zeros(len(self._layout.all_ids), dtype=np.int64)
        self._buf = np.empty(0, dtype=np.uint8)
        self._index = np.empty((len(self._layout.all_ids), 0, 2), dtype=np.uint64)
        self._idx = np.empty(0, dtype=np.uint8)
        self._n_messages = 0
        # running CRC-32s (MCAP spec): of every byte before the DataEnd record, then of the
        # summary section and the footer's fields before its own CRC
        self._crc = 0
        self._t_first = None
        self._t_last = 0
        self.encode_seconds = 0.0
        self.write_seconds = 0.0

    # -- low-level output ----------------------------------------------------------------
    def _write(self, data: bytes) -> int:
        offset = self._pos
        self._crc = zlib.crc32(data, self._crc)
        self._file.write(data)
        self._pos += len(data)
        return offset

    def _metadata(self, name: str, values: Mapping[str, str]) -> None:
        rec = _record(Opcode.METADATA,
                      _string(name) + _string_map({k: str(v) for k, v in values.items()}))
        self._metadata_indexes.append((self._write(rec), len(rec), name))

    def _attachment(self, name: str, media_type: str, data: bytes, log_time: int) -> None:
        body = (struct.pack("<QQ", log_time, log_time) + _string(name) + _string(media_type)
                + struct.pack("<Q", len(data)) + data)
        crc = zlib.crc32(body)
        rec = _record(Opcode.ATTACHMENT, body + struct.pack("<I", crc))
        offset = self._write(rec)
        self._attachment_indexes.append((offset, len(rec), log_time, log_time, len(data), name,
                                         media_type))

    # -- a log's life: start, add_metadata, write_block, finish ------------------------
    def start(self, epoch_ns: int) -> None:
        """Create the file and write the header, the schemas and the channels (outside any
        chunk, so that a truncated file still describes itself)."""
        claim([self.path], overwrite=self.overwrite)
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            self._file = open(self.path, "wb")
        except OSError as e:
            raise ChutevizError(f"cannot write {self.path}: {e.strerror}") from None
        self._epoch_ns = epoch_ns
        self._write(MAGIC)
        self._write(_record(Opcode.HEADER, _string("") + _string(f"chuteviz {__version__}")))
        L = self._layout
        self._schemas = []
        self._channels = []
        for i, ch, schema in zip(L.ch_ids.tolist(), L.channels, L.schemas):
            self._schemas.append(_record(Opcode.SCHEMA, struct.pack("<H", i)
                                         + _string(ch.schema_name) + _string("protobuf")
                                         + struct.pack("<I", len(schema)) + schema))
            units = ",".join(f"{f.name}={f.unit}" for f in ch.fields)
            self._channels.append(_record(Opcode.CHANNEL, struct.pack("<HH", i, i)
                                          + _string(ch.topic) + _string("protobuf")
                                          + _string_map({"units": units})))
        if L.tf_id >= 0:
            tf = chm.tf_schema_bytes()
            self._schemas.append(_record(Opcode.SCHEMA, struct.pack("<H", L.tf_id)
                                         + _string(chm.TF_SCHEMA) + _string("protobuf")
                                         + struct.pack("<I", len(tf)) + tf))
            self._channels.append(_record(Opcode.CHANNEL, struct.pack("<HH", L.tf_id, L.tf_id)
                                          + _string(chm.TF_TOPIC) + _string("protobuf")
                                          + _string_map({})))
        for rec in self._schemas + self._channels:
            self._write(rec)

    def add_metadata(self, name: str, values: Mapping[str, Any]) -> None:
        """A metadata record (values as strings)."""
        self._metadata(name, values)

    # -- sink protocol -------------------------------------------------------------------
    def open(self, case: Case, info: Mapping[str, Any]) -> None:
        self.start(epoch_ns(case.epoch_utc))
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
        self.write_block(block.array)

    def write_block(self, arr: np.ndarray) -> None:
        """One chunk of messages from a (rows, n) float64 block in the layout's row order
        (row 0 the time [s])."""
        t0 = time.perf_counter()
        n = arr.shape[1]
        L = self._layout
        if len(self._buf) < n * L.per_sample:
            self._buf = np.empty(2 * n * L.per_sample, dtype=np.uint8)
            self._index = np.empty((len(L.all_ids), 2 * n, 2), dtype=np.uint64)
        nbytes = _wire.encode_block(arr, self._epoch_ns, self._seq, L.ch_ids, L.ch_nf, L.f_rows,
                                    L.f_scale, L.tf_id, L.tf_rows, L.rot_rows, L.names,
                                    L.name_lens, self._buf, self._index)
        start, end = int(self._index[0, 0, 0]), int(self._index[0, n - 1, 0])
        self._n_messages += n * len(L.all_ids)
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
        head = struct.pack(f"<BQQQQII{len(kind)}sQ", Opcode.CHUNK, 40 + len(kind) + len(compressed),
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
        self.finish(run)

    def finish(self, run: Mapping[str, Any]) -> None:
        """The ``run`` metadata (how it ended), the summary section and the footer. If they
        cannot be written (a full disk), the file is left as a truncated log, readable up to
        its last complete chunk, and one error says so; it is raised once, not again on the
        way out."""
        try:
            self._metadata("run", run)
            data_crc = self._crc
            self._write(_record(Opcode.DATA_END, struct.pack("<I", data_crc)))
            self._write_summary()
            self._file.close()
        except OSError as e:
            try:
                self._file.close()
            except OSError:
                pass
            raise ChutevizError(f"writing {self.path} failed: {e.strerror or e}; it is left "
                                "as a truncated log (readable up to its last complete "
                                "chunk)") from None
        finally:
            self._file = None

    def _chunk_index_records(self) -> bytes:
        """All ChunkIndex records at once: with a fixed channel set and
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
        rec["op"], rec["len"] = Opcode.CHUNK_INDEX, rec.dtype.itemsize - 9
        rec["start"], rec["end"], rec["offset"], rec["length"] = start, end, offset, length
        rec["map_len"] = 10 * len(ids)
        for k, cid in enumerate(ids):  # message index k follows the chunk, each bytes apart
            rec[f"id{k}"], rec[f"index{k}"] = cid, offset + length + k * each
        rec["index_len"], rec["kind_len"], rec["kind"] = nidx, len(kind), kind
        rec["csize"], rec["usize"] = csize, usize
        return rec.tobytes()

    def _write_summary(self) -> None:
        summary_start = self._pos
        self._crc = 0
        groups: list[tuple[int, int, int]] = []

        def group(opcode, records):
            if records:
                start = self._pos
                self._write(b"".join(records))
                groups.append((opcode, start, self._pos - start))

        group(Opcode.SCHEMA, self._schemas)
        group(Opcode.CHANNEL, self._channels)
        L = self._layout
        counts = {int(cid): int(self._seq[k]) for k, cid in enumerate(L.all_ids)}
        stats = (struct.pack("<QHIIIIQQ", self._n_messages, len(self._schemas),
                             len(self._channels), len(self._attachment_indexes),
                             len(self._metadata_indexes), len(self._chunk_indexes),
                             self._t_first or 0, self._t_last)
                 + struct.pack("<I", 10 * len(counts))
                 + b"".join(struct.pack("<HQ", cid, n) for cid, n in counts.items()))
        group(Opcode.STATISTICS, [_record(Opcode.STATISTICS, stats)])
        if self._chunk_indexes:
            group(Opcode.CHUNK_INDEX, [self._chunk_index_records()])
        group(Opcode.ATTACHMENT_INDEX, [_record(Opcode.ATTACHMENT_INDEX,
                                                struct.pack("<QQQQQ", off, ln, lt, ct, size)
                                                + _string(name) + _string(media))
                     for off, ln, lt, ct, size, name, media in self._attachment_indexes])
        group(Opcode.METADATA_INDEX, [_record(Opcode.METADATA_INDEX, struct.pack("<QQ", off, ln)
                                              + _string(name))
                     for off, ln, name in self._metadata_indexes])
        summary_offset_start = self._pos
        self._write(b"".join(_record(Opcode.SUMMARY_OFFSET, struct.pack("<BQQ", op, start, length))
                             for op, start, length in groups))
        head = struct.pack("<BQQQ", Opcode.FOOTER, 20, summary_start, summary_offset_start)
        self._write(head + struct.pack("<I", zlib.crc32(head, self._crc)))
        self._write(MAGIC)


def _segments(t: np.ndarray, segment_s: float):
    """(first, end) sample index pairs of consecutive ``segment_s`` spans of ``t``."""
    edges = np.searchsorted(t, np.arange(t[0], t[-1] + segment_s, segment_s), side="left")
    edges = np.unique(np.concatenate([[0], edges, [len(t)]]))
    return [(a, b) for a, b in zip(edges[:-1], edges[1:]) if b > a]


def write_mcap(trajectory: Trajectory, path: str | Path, *, overwrite: bool = False,
               compression: str = "lz4", segment_s: float = 1.0) -> Path:
    """Write an existing trajectory to MCAP, in chunks of ``segment_s`` simulated seconds."""
    writer = McapWriter(path, overwrite=overwrite, compression=compression)
    info = dict(trajectory.metadata)
    writer.open(trajectory.case, info)
    return _write_segments(writer, trajectory, np.vstack([trajectory[c] for c in COLUMNS]),
                           segment_s)


def _write_segments(writer: McapWriter, trajectory: Trajectory, data: np.ndarray,
                    segment_s: float) -> Path:
    """Write an opened log's rows ``data`` (the layout's row order) in chunks of
    ``segment_s`` seconds, and close it with how the trajectory ended (or the error)."""
    try:
        for a, b in _segments(trajectory["time_s"], segment_s):
            writer.write_block(np.ascontiguousarray(data[:, a:b]))
    except BaseException as e:
        writer.close(trajectory, str(e))
        raise
    writer.close(trajectory, None)
    return writer.path


def write_reconstruction_mcap(trajectory: Trajectory, extra: Mapping[str, np.ndarray],
                              about: Mapping[str, Any], path: str | Path, *,
                              overwrite: bool = False, segment_s: float = 1.0) -> Path:
    """Write a test's reconstruction as a chuteviz.v2 log: every run channel from the
    trajectory's columns, ``/chute/reconstruction`` and ``/chute/biases`` from ``extra``
    (by their fields' column names), and ``about`` as the ``reconstruction`` metadata
    record (docs/telemetry.md)."""
    fields = [f for c in chm.RECONSTRUCTION_CHANNELS for f in c.fields]
    missing = [f.column for f in fields if f.column not in extra]
    if missing:
        raise ValueError(f"reconstruction columns missing: {missing}")
    writer = McapWriter(path, overwrite=overwrite, _layout=_Layout.reconstruction())
    writer.open(trajectory.case, dict(trajectory.metadata))
    writer.add_metadata("reconstruction", about)
    data = np.vstack([trajectory[c] for c in COLUMNS]
                     + [np.asarray(extra[f.column], dtype=float) for f in fields])
    return _write_segments(writer, trajectory, data, segment_s)
