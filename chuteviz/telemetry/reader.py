"""Read chuteviz MCAP logs, including ones cut short.

The file is parsed record by record. A record that runs past the end of the file, or a chunk
whose CRC does not match, marks the file as truncated; everything before it is returned.
Field numbers come from the schemas embedded in the file, matched by field name, so any
valid protobuf encoding of the chuteviz.v2 (or v1) messages reads back, not only chuteviz's own.
"""

from __future__ import annotations

import struct
import zlib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from mcap.opcode import Opcode

from chuteviz.case import case_from_dict
from chuteviz.errors import ChutevizError
from chuteviz.simulation.trajectory import OwnedColumns, SolverStats, Trajectory
from chuteviz.telemetry import _wire
from chuteviz.telemetry import channels as chm

MAGIC = b"\x89MCAP0\r\n"


def is_mcap_file(path: str | Path) -> bool:
    """Whether ``path`` is a file that starts with the MCAP magic bytes (whatever its name:
    ``chuteviz simulate -o`` writes a log under any name it is given)."""
    try:
        with open(path, "rb") as f:
            return f.read(len(MAGIC)) == MAGIC
    except OSError:
        return False


class McapError(ChutevizError):
    """The file is not a readable chuteviz MCAP log."""


class EmptyLogError(McapError):
    """The log holds no samples: it was cut short before its first chunk, or its run wrote
    none (:func:`_no_samples_error`)."""


@dataclass
class _Chan:
    id: int
    topic: str
    encoding: str
    schema_id: int
    metadata: dict


@dataclass
class Scan:
    """What a pass over the file found."""

    path: str
    size: int
    library: str = ""
    schemas: dict[int, tuple[str, str, bytes]] = field(default_factory=dict)
    channels: dict[int, _Chan] = field(default_factory=dict)
    metadata: dict[str, dict[str, str]] = field(default_factory=dict)
    attachments: dict[str, bytes] = field(default_factory=dict)
    chunks: int = 0
    bad_chunks: int = 0
    compression: set[str] = field(default_factory=set)
    ended: bool = False        # the footer and the closing magic bytes are there
    problems: list[str] = field(default_factory=list)
    damaged: bool = False      # a CRC, a record or a count does not match (not a clean cut)
    #: what a CRC-checked summary says the file holds: chunks, messages per channel id
    expected_chunks: int = -1
    expected_messages: dict[int, int] = field(default_factory=dict)
    data_crc_ok: bool | None = None   # None: the file carries no data-section CRC
    unknown_compression: set[str] = field(default_factory=set)
    data_crc_explained: bool = False
    # decompressed message data of all chunks, one buffer, and its message table
    data: np.ndarray = field(default=None, repr=False)
    msg_channel: np.ndarray = field(default=None, repr=False)
    msg_time: np.ndarray = field(default=None, repr=False)
    msg_offset: np.ndarray = field(default=None, repr=False)
    msg_length: np.ndarray = field(default=None, repr=False)
    #: the chuteviz channels, decoded chunk by chunk as the file was read (``read_log``'s
    #: pass, :class:`_Streamed`); None when the messages were gathered instead (above)
    topics: dict[str, dict[str, np.ndarray]] | None = field(default=None, repr=False)

    @property
    def complete(self) -> bool:
        """The file ended properly and nothing in it is damaged."""
        return self.ended and not self.damaged and not self.problems

    @property
    def problem(self) -> str:
        return "; ".join(self.problems)

    def report(self, text: str, damage: bool = True) -> None:
        if text not in self.problems:
            self.problems.append(text)
        self.damaged = self.damaged or damage


def _u(fmt, buf, p):
    return struct.unpack_from(fmt, buf, p)


def _string(buf, p):
    (n,) = _u("<I", buf, p)
    return bytes(buf[p + 4:p + 4 + n]).decode("utf-8", "replace"), p + 4 + n


def _string_map(buf, p):
    (n,) = _u("<I", buf, p)
    end = p + 4 + n
    p += 4
    out = {}
    while p < end:
        k, p = _string(buf, p)
        v, p = _string(buf, p)
        out[k] = v
    return out, end


_COMPRESSIONS = ("", "lz4", "zstd")


def _decompress(kind: str, data, size: int) -> bytes:
    if kind == "":
        return bytes(data)
    if kind == "zstd":
        import zstandard

        return zstandard.ZstdDecompressor().decompress(data, max_output_size=size)
    if kind == "lz4":
        import lz4.frame

        return lz4.frame.decompress(data)
    raise McapError(f"unsupported chunk compression {kind[:20]!r}")


def _schema_or_channel(buf, p, op, scan: Scan):
    if op == Opcode.SCHEMA:
        (sid,) = _u("<H", buf, p)
        name, q = _string(buf, p + 2)
        enc, q = _string(buf, q)
        (n,) = _u("<I", buf, q)
        scan.schemas.setdefault(sid, (name, enc, bytes(buf[q + 4:q + 4 + n])))
    elif op == Opcode.CHANNEL:
        cid, sid = _u("<HH", buf, p)
        topic, q = _string(buf, p + 4)
        enc, q = _string(buf, q)
        meta, _ = _string_map(buf, q)
        scan.channels.setdefault(cid, _Chan(cid, topic, enc, sid, meta))


class _Parts:
    """The messages a pass finds: every chunk's records copied, as each is decompressed,
    into one growing buffer with one message table, plus loose messages (outside any chunk)
    as (channel, log time, offset, length) in the file's own bytes.

    Gathering as it goes, rather than joining per-chunk parts at the end, spares a second
    copy of all the data and of the table (measured: ``read_mcap`` of pitch-10 at 20 Hz
    about 15 % faster; of its 1000 Hz log, 1.2 GB, 5.1 GB peak memory against 8.5 GB).
    ``read_log`` decodes chunk by chunk instead where it can (:class:`_Streamed`); this is
    the general path, and ``scan``'s (``chuteviz info``).
    """

    def __init__(self, nbytes: int = 0, nmessages: int = 0):
        self.data = np.empty(max(nbytes, 1 << 16), np.uint8)
        self.size = 0
        cap = max(nmessages, 1024)
        self.channel = np.empty(cap, np.int64)
        self.time = np.empty(cap, np.uint64)
        self.offset = np.empty(cap, np.int64)
        self.length = np.empty(cap, np.int64)
        self.count = 0
        self.other = np.empty(1024, np.int64)
        self.loose: list[tuple[int, int, int, int]] = []
        self.file: bytes = b""

    def add_loose(self, file: bytes, channel: int, log_time: int, offset: int,
                  length: int) -> None:
        """A message outside any chunk, at ``offset`` in ``file`` (the whole file)."""
        self.file = file
        self.loose.append((channel, log_time, offset, length))

    def _room(self, nbytes: int, nmessages: int) -> None:
        """Grow the buffers, where needed, to take ``nbytes`` more records and
        ``nmessages`` more messages (doubling, so growth costs amortised O(1) a byte)."""
        if self.size + nbytes > len(self.data):
            grown = np.empty(max(2 * len(self.data), self.size + nbytes), np.uint8)
            grown[:self.size] = self.data[:self.size]
            self.data = grown
        if self.count + nmessages > len(self.channel):
            cap = max(2 * len(self.channel), self.count + nmessages)
            for name in ("channel", "time", "offset", "length"):
                old = getattr(self, name)
                new = np.empty(cap, old.dtype)
                new[:self.count] = old[:self.count]
                setattr(self, name, new)
        if nmessages > len(self.other):
            self.other = np.empty(nmessages, np.int64)

    def add_chunk(self, records: bytes) -> list[int]:
        """Copy a chunk's records in and list its messages; returns the offsets, within
        ``records``, of its other records (schemas and channels)."""
        n = len(records)
        self._room(n, n // 31 + 1)
        base = self.size
        self.data[base:base + n] = np.frombuffer(records, np.uint8)
        nm, no, _ = _wire.scan_records(self.data, base, base + n, self.count, self.channel,
                                       self.time, self.offset, self.length, self.other)
        self.size += n
        self.count += nm
        return [int(o) - base for o in self.other[:no]] if no else []

    def joined(self) -> tuple[np.ndarray, ...]:
        """(data, channel, log time, offset, length): one buffer and its message table, in
        time order. Chunks that are out of order or overlap in time (MCAP allows both), and
        loose messages, are merged by a stable sort on log time (file order among equal
        times)."""
        n = self.count
        data = self.data[:self.size] if 4 * self.size >= 3 * len(self.data) \
            else self.data[:self.size].copy()
        table = [self.channel[:n], self.time[:n], self.offset[:n], self.length[:n]]
        if self.loose:  # another writer's messages outside chunks: the file's bytes follow
            loose = np.array(self.loose, dtype=np.uint64).T
            loose[2] += np.uint64(len(data))
            data = np.concatenate([data, np.frombuffer(self.file, np.uint8)])
            table = [np.concatenate([a, b.astype(a.dtype)]) for a, b in zip(table, loose)]
        t = table[1]
        if len(t) > 1 and np.any(t[1:] < t[:-1]):
            order = np.argsort(t, kind="stable")
            table = [a[order] for a in table]
        return (data, *table)


class _NotStreamable(Exception):
    """The file is not one :class:`_Streamed` decodes; the general path reads it."""


class _Streamed:
    """``read_log``'s pass over an indexed chuteviz log: each chunk's messages decoded into
    the channels' arrays as the chunk is decompressed (:func:`_wire.decode_chunk`), while it
    is in cache, instead of gathering every chunk's records and a message table first.

    It takes only what the general path would decode the same way: a summary that names
    every channel, known topics with their current schemas, one channel per topic. Anything
    else in the chunks (a schema or channel stored in one, a message out of time order, a
    malformed message) sets ``failed``, and :func:`scan` then reads the file again by the
    general path, which gives its usual result or error. Measured against gathering:
    pitch-10's 1000 Hz log (1.2 GB) reads in 6.2 s against 35 s, 2.46 GB peak resident
    against 4.04 GB; at 20 Hz 130-140 ms against 137-143 ms, 90 MB against 137 MB. The
    decoder itself allocates nothing (``_nrt=False``): with numba's reference counting it
    was about 15 % slower than the general path's decoders.
    """

    def __init__(self, out: Scan, summary: dict):
        known = {c.topic for c in chm.CHANNELS}
        chans = [c for c in out.channels.values() if c.topic in known]
        tf = [c for c in out.channels.values() if c.topic == chm.TF_TOPIC]
        topics = [c.topic for c in chans + tf]
        if (not chans or len(tf) > 1 or len(set(topics)) != len(topics)
                or summary["stats"] is None
                or any(c.encoding != "protobuf" for c in chans + tf)
                or any(out.schemas.get(c.schema_id, ("",) * 3)[1:] !=
                       ("protobuf", chm.custom_schema_bytes()) for c in chans)
                or any(out.schemas.get(c.schema_id, ("",))[0] != chm.TF_SCHEMA for c in tf)):
            raise _NotStreamable
        try:
            self.layout = _custom_layout(out, chans)
        except McapError:
            raise _NotStreamable from None
        self.chans, self.tf = chans, (tf[0] if tf else None)
        expected = summary["stats"][1]
        cap = max([expected.get(c.id, 0) for c in chans + tf] + [1])
        _, number_to_slot, row0, chan_index = self.layout
        self.out = np.zeros((int(row0[-1]), cap))
        self.frame_names, self.frame_lens = _frame_names()
        self.tf_out = np.full((7 * len(self.frame_lens), cap if tf else 0), np.nan)
        self.tf_time = np.empty(cap if tf else 0, np.uint64)
        self.count = np.zeros(len(chans) + 1, np.int64)
        self.id_count = np.zeros(max(out.channels) + 1, np.int64)
        self.last_time = np.zeros(1, np.uint64)
        self.args = (chan_index, number_to_slot, row0[:-1].astype(np.int64))
        self.tf_id = self.tf.id if tf else -1
        self.scratch = _wire.decode_scratch()
        self.failed = False

    def add_chunk(self, records: bytes) -> list[int]:
        """Decode a chunk's messages (the chunk itself was checked by the caller)."""
        if self.failed:
            return []
        buf = np.frombuffer(records, np.uint8)
        at = 0
        while True:
            status, at = _wire.decode_chunk(
                buf, at, *self.args, self.out, self.tf_id,
                self.frame_names, self.frame_lens, self.tf_out, self.tf_time, self.count,
                self.id_count, self.last_time, self.scratch)
            if status != _wire.CHUNK_FULL:
                break
            self._grow()
        self.failed = status != _wire.CHUNK_DONE
        return []

    def _grow(self) -> None:
        """Double the channels' arrays (a file holding more messages than its statistics
        count)."""
        cap = 2 * max(self.out.shape[1], 1)
        out = np.zeros((self.out.shape[0], cap))
        out[:, :self.out.shape[1]] = self.out
        tf_out = np.full((self.tf_out.shape[0], cap if self.tf else 0), np.nan)
        tf_out[:, :self.tf_out.shape[1]] = self.tf_out
        tf_time = np.empty(tf_out.shape[1], np.uint64)
        tf_time[:len(self.tf_time)] = self.tf_time
        self.out, self.tf_out, self.tf_time = out, tf_out, tf_time

    def count_of(self, cid: int) -> int:
        return int(self.id_count[cid]) if cid < len(self.id_count) else 0

    def topics(self) -> dict[str, dict[str, np.ndarray]]:
        """The decoded channels by topic and field (as :func:`_decode_custom` and
        :func:`_decode_tf` give them)."""
        topics = _custom_topics(self.chans, self.layout, self.out, self.count[:-1])
        if self.tf is not None:
            n = int(self.count[-1])
            topics[chm.TF_TOPIC] = _tf_topic(self.tf_time[:n], self.tf_out[:, :n])
        return topics


# Record handlers of :func:`scan`: (buffer, body offset, body length, record offset, scan,
# message parts) -> None. Message parts (_Parts) gather the chunks' records and messages.

def _on_header(buf, body, length, at, out, parts):
    _, q = _string(buf, body)
    out.library, _ = _string(buf, q)


def _on_schema_or_channel(buf, body, length, at, out, parts):
    _schema_or_channel(buf, body, buf[at], out)


def _on_chunk(buf, body, length, at, out, parts):
    """Decompress and check a chunk; index its messages, read its schemas and channels."""
    start, end, usize, crc = _u("<QQQI", buf, body)
    kind, q = _string(buf, body + 28)
    (clen,) = _u("<Q", buf, q)
    data = buf[q + 8:q + 8 + clen]  # a view: lz4 and zstd read it in place
    if kind not in _COMPRESSIONS:
        out.unknown_compression.add(kind[:20])
    try:
        records = _decompress(kind, data, usize)
        ok = len(records) == usize and (crc == 0 or zlib.crc32(records) == crc)
    except Exception:
        ok = False
    if not ok:
        out.bad_chunks += 1
        out.report(f"the chunk at byte {at} is damaged (CRC or size mismatch); its "
                   f"{(end - start) / 1e9:.2f} s of data are skipped" if end >= start else
                   f"the chunk at byte {at} is damaged (CRC or size mismatch) and skipped")
        return
    out.chunks += 1
    out.compression.add(kind or "none")
    for o in parts.add_chunk(records):
        op2, _ = _u("<BQ", records, o)
        if op2 in (Opcode.SCHEMA, Opcode.CHANNEL):
            _schema_or_channel(memoryview(records), o + 9, op2, out)


def _on_message(buf, body, length, at, out, parts):
    """A message outside any chunk (chuteviz itself never writes one: in its own logs such a
    record is damage)."""
    if out.library.startswith("chuteviz"):
        raise _Damaged("a message record outside any chunk, which chuteviz never writes")
    if length < 22:
        raise _Damaged("a message record shorter than its header")
    cid, _seq, lt_ = _u("<HIQ", buf, body)
    parts.add_loose(buf.obj, cid, lt_, body + 22, length - 22)


def _on_metadata(buf, body, length, at, out, parts):
    name, q = _string(buf, body)
    meta, _ = _string_map(buf, q)
    out.metadata[name] = meta


def _on_attachment(buf, body, length, at, out, parts):
    name, q = _string(buf, body + 16)  # after log and create time
    _media, q = _string(buf, q)
    (dlen,) = _u("<Q", buf, q)
    data = bytes(buf[q + 8:q + 8 + dlen])
    (crc,) = _u("<I", buf, q + 8 + dlen)
    if crc and zlib.crc32(buf[body:q + 8 + dlen]) != crc:
        out.report(f"the attachment '{name}' (at byte {at}) is damaged (CRC mismatch) and "
                   "ignored")
        return
    out.attachments[name] = data


_HANDLERS = {Opcode.HEADER: _on_header, Opcode.SCHEMA: _on_schema_or_channel,
             Opcode.CHANNEL: _on_schema_or_channel, Opcode.CHUNK: _on_chunk,
             Opcode.MESSAGE: _on_message, Opcode.METADATA: _on_metadata,
             Opcode.ATTACHMENT: _on_attachment}


#: Record types a chuteviz log holds in its data section; anything else there is damage.
_DATA_OPS = {Opcode.HEADER, Opcode.SCHEMA, Opcode.CHANNEL, Opcode.MESSAGE, Opcode.CHUNK,
             Opcode.MESSAGE_INDEX, Opcode.METADATA, Opcode.ATTACHMENT, Opcode.DATA_END,
             Opcode.FOOTER}
_FOOTER_SIZE = 1 + 8 + 20


class _Damaged(Exception):
    """A record that does not parse: the scan resynchronises past it."""


#: What parsing a damaged record can raise; each is reported as damage, never escapes.
_PARSE_ERRORS = (_Damaged, struct.error, ValueError, KeyError, IndexError, OverflowError,
                 UnicodeDecodeError, MemoryError)


def _footer(raw: bytes):
    """(footer offset, summary start, summary-offset start, summary CRC) from the end of the
    file, or None if the file does not end with a footer and the magic bytes."""
    n = len(raw)
    if n < 8 + _FOOTER_SIZE + 8 or raw[-8:] != MAGIC:
        return None
    at = n - 8 - _FOOTER_SIZE
    op, length, ss, sos, crc = struct.unpack_from("<BQQQI", raw, at)
    if op != Opcode.FOOTER or length != 20 or not 8 <= ss <= at or not ss <= sos <= at:
        return None
    return at, ss, sos, crc


def _summary(raw: bytes, foot, out: Scan) -> dict | None:
    """The summary section's chunk index and statistics, if its CRC matches (or it has none);
    None if it is absent or damaged."""
    at, ss, sos, crc = foot
    if crc and zlib.crc32(raw[at:at + 25], zlib.crc32(raw[ss:at])) != crc:
        out.report("the summary section is damaged (CRC mismatch); the data were read "
                   "without it")
        return None
    chunks, stats, meta, atts = [], None, [], []
    p = ss
    try:
        while p < sos:
            op, length = _u("<BQ", raw, p)
            body = p + 9
            if op in (Opcode.SCHEMA, Opcode.CHANNEL):
                # CRC-checked copies: they take precedence over the data section's
                _schema_or_channel(raw, body, op, out)
            elif op == Opcode.CHUNK_INDEX:
                start, end, offset, clen = _u("<QQQQ", raw, body)
                chunks.append((int(offset), int(clen), int(start), int(end)))
            elif op in (Opcode.METADATA_INDEX, Opcode.ATTACHMENT_INDEX):
                (offset,) = _u("<Q", raw, body)
                (meta if op == Opcode.METADATA_INDEX else atts).append(int(offset))
            elif op == Opcode.STATISTICS:
                (count, _ns, _nc, _na, _nm, nchunks, _t0, _t1, mlen) = _u("<QHIIIIQQI", raw, body)
                per = {}
                q = body + 46
                for _ in range(mlen // 10):
                    cid, k = _u("<HQ", raw, q)
                    per[cid] = k
                    q += 10
                stats = (int(nchunks), per)
            p = body + length
    except (struct.error, UnicodeDecodeError, ValueError):
        out.report("the summary section does not parse; the data were read without it")
        out.schemas.clear()
        out.channels.clear()
        return None
    return {"chunks": sorted(chunks), "stats": stats, "data_end": ss - 13,
            "metadata": sorted(meta), "attachments": sorted(atts)}


def _next_chunk(raw: bytes, after: int, limit: int, tried: set) -> int | None:
    """The offset of the next record after ``after`` that parses as a chunk whose CRC
    matches (the resynchronisation of a file whose summary cannot be used)."""
    q = after
    while True:
        q = raw.find(bytes([Opcode.CHUNK]), q + 1, limit)
        if q < 0:
            return None
        if q in tried or q + 9 + 40 > limit:
            continue
        length, start, end, usize, crc, klen = struct.unpack_from("<QQQQII", raw, q + 1)
        if klen > 8 or q + 9 + length > limit or start > end:
            continue
        (clen,) = struct.unpack_from("<Q", raw, q + 9 + 32 + klen)
        if 40 + klen + clen != length:
            continue
        kind = raw[q + 9 + 32:q + 9 + 32 + klen].decode("ascii", "replace")
        try:
            data = _decompress(kind, raw[q + 9 + 40 + klen:q + 9 + 40 + klen + clen], usize)
        except Exception:
            continue
        if len(data) == usize and zlib.crc32(data) == crc:
            return q


def _read_records(raw: bytes, buf, out: Scan, parts: _Parts, resync) -> int:
    """Walk the file record by record up to DataEnd or the footer; on a damaged record,
    report it and jump to ``resync(offset)``. Returns the DataEnd offset, or -1."""
    data_end = -1
    p, n = 8, len(raw)
    while p < n:
        if p + 9 > n:
            out.report("the file ends before the footer", damage=False)
            break
        op, length = _u("<BQ", buf, p)
        body = p + 9
        if body + length > n:
            out.report(f"the last record (at byte {p}) is cut short", damage=False)
            break
        try:
            if op not in _DATA_OPS:
                raise _Damaged(f"unknown record type 0x{op:02x}")
            if op == Opcode.FOOTER:
                out.ended = raw[body + length:body + length + 8] == MAGIC
                if not out.ended:
                    out.report("the footer is not followed by the closing magic bytes")
                break
            if op == Opcode.DATA_END:
                data_end = p
                break
            handler = _HANDLERS.get(op)
            if handler is not None:
                handler(buf, body, length, p, out, parts)
        except _PARSE_ERRORS as e:
            why = str(e) if isinstance(e, _Damaged) else "it does not parse"
            out.report(f"a damaged record at byte {p} ({why})")
            nxt = resync(p)
            if nxt is None:
                break
            p = nxt
            continue
        p = body + length
    if p >= n and data_end < 0:  # cut between two records: nothing says it but the end
        out.report(f"the file ends at byte {n}, between two records, without its summary "
                   "and footer", damage=False)
    return data_end


def _file_bytes(path: Path) -> bytes:
    """The whole file, or a one-line McapError saying why not."""
    if path.is_dir():
        raise McapError(f"{path} is a folder: give one of its .mcap logs (chuteviz view "
                        "replays a whole folder)")
    try:
        return path.read_bytes()
    except OSError as e:
        raise McapError(f"{path}: cannot read: {e.strerror}") from None


def scan(path: str | Path, *, decode: bool = False) -> Scan:
    """Parse a file's records, tolerating truncation and damage. Raises McapError if it is
    not MCAP.

    ``decode=True`` (``read_log``'s pass) decodes the chuteviz channels of an indexed log
    chunk by chunk into ``topics`` (:class:`_Streamed`) rather than gathering the messages;
    a file it does not take is read the general way, and ``topics`` is None.

    Every CRC the format has is checked: each chunk's, each attachment's, the data
    section's (DataEnd) and the summary's (Footer). With an intact summary, every record is
    read at the offset its indexes give, so a damaged record costs only itself; without one
    (a truncated file, a damaged summary), the records are walked in order, resuming after a
    damaged one at the next record that parses as a chunk with a matching CRC. The chunks
    found are cross-checked against the statistics (docs/telemetry.md).
    """
    p_ = Path(path)
    raw = _file_bytes(p_)
    buf = memoryview(raw)
    out = Scan(str(p_), len(raw))
    if len(raw) == 0:
        raise McapError(f"{p_}: the file is empty (0 bytes): the run was killed before it "
                        "wrote anything")
    if len(raw) < 8 or raw[:8] != MAGIC:
        if MAGIC.startswith(raw[:8]):
            raise McapError(f"{p_}: the file is cut short inside its first 8 bytes")
        raise McapError(f"{p_}: not an MCAP file (it does not start with the MCAP magic bytes)")
    foot = _footer(raw)
    summary = _summary(raw, foot, out) if foot else None
    if summary is not None and summary["chunks"]:
        parts = None
        if decode:
            try:
                parts = _Streamed(out, summary)
            except _NotStreamable:
                pass
        parts = parts or _Parts(*_sizes(raw, summary))
        data_end = _read_indexed(raw, buf, out, parts, summary)
        if getattr(parts, "failed", False):
            del raw, buf, parts
            return scan(path)  # something the chunk-by-chunk pass does not take
    else:   # truncated, a damaged summary, or an unchunked file from another writer
        parts = _Parts(2 * len(raw), len(raw) // 40)
        tried: set[int] = set()

        def resync(at: int) -> int | None:
            nxt = _next_chunk(raw, at, len(raw), tried)
            if nxt is not None:
                tried.add(nxt)
            return nxt

        data_end = _read_records(raw, buf, out, parts, resync)
    out.ended = out.ended or foot is not None
    if out.unknown_compression and not out.chunks:
        raise McapError(f"{p_}: unsupported chunk compression "
                        f"{', '.join(map(repr, sorted(out.unknown_compression)))}: this "
                        "chuteviz reads lz4, zstd and uncompressed chunks")
    _check_data_crc(raw, out, data_end)
    meta_case = out.metadata.get("case", {}).get("toml")
    copy = out.attachments.get("case.toml")
    if meta_case is not None and copy is not None and meta_case.encode() != copy:
        out.report("the case metadata differs from its CRC-checked copy (case.toml): the "
                   "metadata is damaged, and the copy is used")
    out = _with_messages(out, parts)
    for cid, k in out.expected_messages.items():
        got = parts.count_of(cid) if isinstance(parts, _Streamed) \
            else int(np.sum(out.msg_channel == cid))
        if got != k and cid in out.channels:
            out.report(f"{out.channels[cid].topic}: {got} of the {k} messages the statistics "
                       "count were read")
    return out


def _check_data_crc(raw: bytes, out: Scan, data_end: int) -> None:
    """The DataEnd record's CRC of every byte before it. It is what covers the records that
    carry no CRC of their own: header, schemas, channels, metadata, message indexes."""
    if data_end < 0 or data_end + 13 > len(raw):
        return
    (crc,) = struct.unpack_from("<I", raw, data_end + 9)
    if crc == 0:
        return  # not recorded (older chuteviz, other writers)
    out.data_crc_ok = zlib.crc32(memoryview(raw)[:data_end]) == crc  # no copy
    # a damaged chunk or attachment already found accounts for the mismatch (one fault);
    # otherwise it is in a record that has no CRC of its own, metadata included
    out.data_crc_explained = out.damaged
    if not out.data_crc_ok:
        out.report("the data section's CRC does not match: a record is damaged"
                   + ("" if out.damaged else " that has no CRC of its own (header, schema, "
                      "channel, metadata or message index)"))


def _sizes(raw: bytes, summary: dict) -> tuple[int, int]:
    """Room to reserve for an indexed file's messages: the bytes its chunk headers say
    they hold and the messages its statistics count, each capped by what the file's size
    makes plausible (a damaged size field must not reserve gigabytes; the buffers grow if
    the guess is short)."""
    usize = largest = 0
    for offset, *_ in summary["chunks"]:
        try:
            (size,) = _u("<Q", raw, offset + 9 + 16)
        except struct.error:
            continue
        usize += size
        largest = max(largest, size)
    stats = summary["stats"]
    count = sum(stats[1].values()) if stats is not None else 0
    cap = 16 * len(raw)
    # a chunk is listed into the table only where it has room for its most messages
    # possible (one per 31 bytes), so the last one needs that much beyond the count
    return min(usize, cap), min(count + largest // 31 + 1, cap // 31)


def _read_indexed(raw, buf, out: Scan, parts: _Parts, summary: dict) -> int:
    """Read a file whose summary is intact by its indexes: the header at byte 8, every
    chunk, metadata and attachment record at the offset the summary gives (schemas and
    channels came from the summary itself). A damaged record then costs only itself, and no
    record is ever parsed from a misaligned offset. Returns the DataEnd offset (or -1)."""
    jobs = ([(Opcode.HEADER, 8, None)] + [(Opcode.METADATA, o, None) for o in summary["metadata"]]
            + [(Opcode.ATTACHMENT, o, None) for o in summary["attachments"]]
            + [(Opcode.CHUNK, o, (clen, start, end))
               for o, clen, start, end in summary["chunks"]])
    for op, offset, chunk in jobs:
        try:
            found, length = _u("<BQ", raw, offset)
            if chunk is not None and chunk[0]:
                length = chunk[0] - 9      # the index's length, in case the record's is hit
            if offset + 9 + length > summary["data_end"]:
                raise _Damaged("its length runs past the data section")
            _HANDLERS[op](buf, offset + 9, length, offset, out, parts)
            if found != op:
                out.report(f"the record type byte at {offset} is damaged (0x{found:02x}); the "
                           "record was read as the summary's index says")
        except _PARSE_ERRORS as e:
            why = str(e) if isinstance(e, _Damaged) else "it does not parse"
            if chunk is not None:
                out.bad_chunks += 1
                out.report(f"the chunk at byte {offset} ({(chunk[2] - chunk[1]) / 1e9:.2f} s "
                           f"of data) could not be read ({why})")
            else:
                out.report(f"a damaged record at byte {offset} ({why})")
    stats = summary["stats"]
    if stats is not None:
        out.expected_chunks, out.expected_messages = stats
        if out.chunks + out.bad_chunks != stats[0]:
            out.report(f"the summary's statistics count {stats[0]} chunks and its index "
                       f"{out.chunks + out.bad_chunks}")
    data_end = summary["data_end"]
    if raw[data_end] != Opcode.DATA_END or _u("<Q", raw, data_end + 1)[0] != 4:
        out.report(f"the DataEnd record (at byte {data_end}) is damaged")
        return -1
    return data_end


def _with_messages(out: Scan, gathered) -> Scan:
    """The scan with every message in one buffer and one message table, in time order (or
    with the channels a :class:`_Streamed` pass decoded)."""
    if isinstance(gathered, _Streamed):
        out.topics = gathered.topics()
        return out
    (out.data, out.msg_channel, out.msg_time, out.msg_offset,
     out.msg_length) = gathered.joined()
    return out


# ------------------------------------------------------------------------------------------
# schemas
# ------------------------------------------------------------------------------------------

def _message_fields(schema: tuple[str, str, bytes], path: str) -> dict[str, tuple[int, int]]:
    """Field name -> (number, type) of the schema's message, from its FileDescriptorSet."""
    from google.protobuf import descriptor_pb2

    name, encoding, data = schema
    if encoding != "protobuf":
        raise McapError(f"{path}: schema '{name}' is encoded as '{encoding}', not protobuf")
    fds = descriptor_pb2.FileDescriptorSet()
    try:
        fds.ParseFromString(data)
    except Exception:
        raise McapError(f"{path}: schema '{name}' is not a valid protobuf "
                        "FileDescriptorSet") from None
    package, _, msg = name.rpartition(".")
    for fd in fds.file:
        if fd.package != package:
            continue
        for m in fd.message_type:
            if m.name == msg:
                return {f.name: (f.number, f.type) for f in m.field}
    raise McapError(f"{path}: schema '{name}' does not define message '{name}'")


def _check_schema(scan_: Scan, chan: _Chan) -> dict[str, tuple[int, int]]:
    expected = chm.channel(chan.topic)
    schema = scan_.schemas.get(chan.schema_id)
    if schema is None:
        raise McapError(f"{scan_.path}: channel {chan.topic} has no schema")
    package, _, message = schema[0].rpartition(".")
    if message != expected.message or package not in chm.READABLE_PACKAGES:
        if package.startswith("chuteviz.") and message == expected.message:
            raise McapError(f"{scan_.path}: {chan.topic} uses schema '{schema[0]}'; this chuteviz "
                            f"reads {' and '.join(chm.READABLE_PACKAGES)}; upgrade chuteviz to "
                            "read it")
        raise McapError(f"{scan_.path}: {chan.topic} has schema '{schema[0]}', expected "
                        f"'{expected.schema_name}'")
    wire = _message_fields(schema, scan_.path)
    if package == chm.PACKAGE:
        wire = _known_or_damaged(scan_, chan, schema, wire)
    double = 1  # FieldDescriptorProto.TYPE_DOUBLE
    fields = {}
    for name in ["t_s"] + [f.name for f in expected.fields]:
        if package == "chuteviz.v1" and name in chm.V1_ABSENT_FIELDS:
            continue
        on_wire = chm.wire_name(name, package)
        if on_wire not in wire or wire[on_wire][1] != double:
            raise McapError(f"{scan_.path}: schema '{schema[0]}' of {chan.topic} has no double "
                            f"field '{on_wire}'; the file does not follow {package}")
        fields[name] = wire[on_wire]
    return fields


def _known_or_damaged(scan_: Scan, chan: _Chan, schema, wire: dict) -> dict:
    """The embedded schema's fields, or chuteviz's own when a chuteviz-written (or
    CRC-failed) file embeds a schema that differs from the known one: that is damage, and
    decoding by a damaged schema would give wrong values. A foreign writer's own encoding of
    the same messages is decoded by its field names."""
    try:
        known = _message_fields((schema[0], "protobuf", chm.custom_schema_bytes()),
                                scan_.path)
    except McapError:
        return wire
    if wire == known:
        return wire
    if scan_.library.startswith("chuteviz") or scan_.data_crc_ok is False:
        names = sorted(repr(k) for k in set(known) ^ set(wire)
                       | {k for k in known if known.get(k) != wire.get(k)})
        scan_.report(f"the embedded schema of {chan.topic} differs from {chm.PACKAGE} "
                     f"(field {names[0][:40] if names else '?'}); it was decoded with the "
                     "known schema")
        return known
    return wire


# ------------------------------------------------------------------------------------------
# decoding
# ------------------------------------------------------------------------------------------

def _messages(scan_: Scan, cid: int):
    """Data buffer, offsets, lengths and log times of one channel's messages."""
    sel = scan_.msg_channel == cid
    return scan_.data, scan_.msg_offset[sel], scan_.msg_length[sel], scan_.msg_time[sel]


def _custom_layout(scan_: Scan, chans: list[_Chan]):
    """Where each channel's fields go in one decoding array: (field names per channel,
    field number -> slot per channel, first row per channel (and the total), channel id ->
    channel index). Raises McapError for a schema chuteviz does not read."""
    fields = [_check_schema(scan_, chan) for chan in chans]
    names = [list(f) for f in fields]  # t_s, then the fields the file's schema version has
    width = max(max(num for num, _ in f.values()) for f in fields) + 1
    number_to_slot = np.full((len(chans), width), -1, dtype=np.int64)
    row0 = np.cumsum([0] + [len(nm) for nm in names])
    for k, (f, nm) in enumerate(zip(fields, names)):
        number_to_slot[k, [f[n][0] for n in nm]] = np.arange(len(nm))
    chan_index = np.full(max(c.id for c in chans) + 1, -1, dtype=np.int64)
    chan_index[[c.id for c in chans]] = np.arange(len(chans))
    return names, number_to_slot, row0, chan_index


def _custom_topics(chans: list[_Chan], layout, out: np.ndarray, counts) -> dict:
    """Each channel's decoded fields (rows of ``out``, views), by topic and field name."""
    names, _, row0, _ = layout
    topics = {}
    for k, chan in enumerate(chans):
        decoded = dict(zip(names[k], out[row0[k]:row0[k + 1], :counts[k]]))
        for f in chm.channel(chan.topic).fields:  # fields an older schema version lacks
            if f.name not in decoded:
                decoded[f.name] = np.full(counts[k], chm.V1_ABSENT_FIELDS[f.name])
        topics[chan.topic] = decoded
    return topics


def _decode_custom(scan_: Scan, chans: list[_Chan]) -> dict[str, dict[str, np.ndarray]]:
    """Every chuteviz channel of ``chans``, decoded in one pass over the messages."""
    layout = _custom_layout(scan_, chans)
    _, number_to_slot, row0, chan_index = layout
    ids = scan_.msg_channel
    counts = [int(np.count_nonzero(ids == c.id)) for c in chans]
    out = np.zeros((int(row0[-1]), max(counts)))
    bad_k, bad = _wire.decode_channels(scan_.data, ids, scan_.msg_offset, scan_.msg_length,
                                       chan_index, number_to_slot, row0[:-1].astype(np.int64),
                                       out)
    if bad_k >= 0:
        raise McapError(f"{scan_.path}: message {bad} on {chans[bad_k].topic} is not valid "
                        "protobuf")
    return _custom_topics(chans, layout, out, counts)


def _decode_tf(scan_: Scan, chan: _Chan) -> dict[str, np.ndarray]:
    schema = scan_.schemas.get(chan.schema_id)
    if schema is None or schema[0] != chm.TF_SCHEMA:
        raise McapError(f"{scan_.path}: {chan.topic} has schema "
                        f"'{schema[0] if schema else None}', expected '{chm.TF_SCHEMA}'")
    names, lens_ = _frame_names()
    buf, offs, lens, times = _messages(scan_, chan.id)
    out = np.full((7 * len(names), len(offs)), np.nan)
    bad = _wire.decode_frame_transforms(buf, offs, lens, names, lens_, out,
                                        _wire.decode_scratch())
    if bad >= 0:
        raise McapError(f"{scan_.path}: message {bad} on {chan.topic} is not valid protobuf")
    return _tf_topic(times, out)


def _frame_names() -> tuple[np.ndarray, np.ndarray]:
    """/tf's child frame names as the decoders take them: (nframes, 16) bytes and lengths."""
    frames = [name for name, _ in chm.TF_FRAMES]
    names = np.zeros((len(frames), 16), np.uint8)
    for k, f in enumerate(frames):
        names[k, :len(f)] = np.frombuffer(f.encode(), np.uint8)
    return names, np.array([len(f) for f in frames], np.int64)


def _tf_topic(times: np.ndarray, out: np.ndarray) -> dict[str, np.ndarray]:
    """/tf's decoded frames (rows of ``out``, 7 per frame) by "frame.component"."""
    result = {"log_time_ns": times}
    for k, (f, _) in enumerate(chm.TF_FRAMES):
        for j, comp in enumerate(("x", "y", "z", "qx", "qy", "qz", "qw")):
            result[f"{f}.{comp}"] = out[7 * k + j]
    return result


@dataclass(frozen=True)
class Log:
    """A chuteviz log read back: channel data by topic and field, and what the file says."""

    scan: Scan
    topics: dict[str, dict[str, np.ndarray]]

    @property
    def complete(self) -> bool:
        return self.scan.complete

    @property
    def n_samples(self) -> int:
        return min((len(v["t_s"]) for k, v in self.topics.items() if k != chm.TF_TOPIC),
                   default=0)


def read_log(path: str | Path) -> Log:
    """Decode every chuteviz channel of a log (tolerating truncation)."""
    s = scan(path, decode=True)
    if s.topics is not None:
        return Log(s, s.topics)
    topics: dict[str, dict[str, np.ndarray]] = {}
    known = {c.topic for c in chm.CHANNELS} | {chm.TF_TOPIC}
    custom = []
    for chan in s.channels.values():
        if chan.topic not in known:
            continue
        if chan.encoding != "protobuf":
            raise McapError(f"{s.path}: {chan.topic} is encoded as '{chan.encoding}', "
                            "not protobuf")
        if chan.topic != chm.TF_TOPIC:
            custom.append(chan)
            continue
        try:
            topics[chan.topic] = _decode_tf(s, chan)
        except (struct.error, ValueError, IndexError, KeyError) as e:
            raise McapError(f"{s.path}: {chan.topic} does not decode ({e}); the file is "
                            "damaged") from None
    if custom:
        try:
            topics.update(_decode_custom(s, custom))
        except (struct.error, ValueError, IndexError, KeyError) as e:
            raise McapError(f"{s.path}: {', '.join(c.topic for c in custom)} do not decode "
                            f"({e}); the file is damaged") from None
    if not any(t in topics for t in (c.topic for c in chm.CHANNELS)):
        found = ", ".join(sorted(c.topic for c in s.channels.values())) or "none"
        if not s.ended and not s.channels:
            raise EmptyLogError(f"{s.path}: the file is cut short before its channels were "
                                f"written ({s.problem}): it holds no telemetry; the run was "
                                "stopped as it started")
        if found == chm.MODES.topic:
            raise McapError(f"{s.path}: holds the linear modes of 'chuteviz stability' "
                            f"({found}), not a run's telemetry; the stability.rrd beside it "
                            "replays them with the run (docs/stability.md)")
        raise McapError(f"{s.path}: no chuteviz telemetry in this file (topics: {found})")
    return Log(s, topics)


def _no_samples_error(s: Scan) -> EmptyLogError:
    """The error for a log whose channels hold no sample (a run stopped in its first
    segment, or one that failed before it): why, from the file."""
    run = s.metadata.get("run", {})
    reason = run.get("error") or run.get("termination") or "no reason recorded"
    why = (f"it is cut short before its first chunk ({s.problem})" if not s.ended else
           f"the run wrote none ({reason})")
    return EmptyLogError(f"{s.path}: the log holds no samples: {why}; 'chuteviz info' shows "
                         "what it does hold")


def common_samples(log: Log) -> int:
    """Samples present on every channel (a truncated file ends on a chunk boundary, so
    all channels normally agree; a foreign file may not). Raises :class:`EmptyLogError`
    (:func:`_no_samples_error`) if that is none."""
    n = [len(v["t_s"]) for k, v in log.topics.items() if k != chm.TF_TOPIC]
    if chm.TF_TOPIC in log.topics:
        n.append(len(log.topics[chm.TF_TOPIC]["log_time_ns"]))
    if min(n) == 0:
        raise _no_samples_error(log.scan)
    return min(n)


def damage_summary(traj: Trajectory) -> str:
    """One line on what is wrong with the log a trajectory was read from; "" if nothing is
    (or it was not read from a log)."""
    m = traj.metadata.get("mcap") if traj.metadata else None
    if not m or m.get("complete", True):
        return ""
    kind = "DAMAGED" if m.get("damaged") else "TRUNCATED"
    lost = f", about {m['samples_lost']} samples missing" if m.get("samples_lost") else ""
    problems = m.get("problems") or [m.get("problem", "")]
    more = f" (and {len(problems) - 1} more problems; chuteviz info lists them)" \
        if len(problems) > 1 else ""
    return f"{m['path']}: {kind}{lost}: {problems[0]}{more}"


def _stored_case(s: Scan):
    """The case the log was written from: the CRC-checked ``case.toml`` attachment when it
    is there (and the metadata copy checked against it), else the metadata, unless the data
    section's CRC says the metadata may be damaged."""
    import tomllib

    meta_toml = s.metadata.get("case", {}).get("toml")
    att = s.attachments.get("case.toml")
    text = att.decode("utf-8", "replace") if att is not None else meta_toml
    if text is None:
        raise McapError(f"{s.path}: no case metadata; not written by chuteviz, or damaged")
    if att is None and s.data_crc_ok is False and not s.data_crc_explained:
        raise McapError(f"{s.path}: the stored case cannot be trusted: the data section's CRC "
                        "fails and its CRC-checked copy (case.toml) is missing")
    try:
        return case_from_dict(tomllib.loads(text))
    except (ChutevizError, tomllib.TOMLDecodeError, ValueError) as e:
        raise McapError(f"{s.path}: the stored case does not load ({e}); the file is "
                        "damaged") from None


def _solver_stats(s: Scan) -> SolverStats | None:
    run, sv = s.metadata.get("run", {}), s.metadata.get("solver", {})
    if not run.get("steps"):
        return None
    try:
        return SolverStats(int(run["steps"]), int(run["rejected_steps"]),
                           int(run["rhs_evaluations"]), float(run["wall_time_s"]), 0.0,
                           float(sv.get("rtol", "nan")), float(sv.get("atol", "nan")),
                           float(sv.get("max_step_s", "nan")))
    except (KeyError, ValueError):
        s.report("the run metadata (solver statistics) is damaged; it is left out")
        return None


def _gaps(s: Scan, t: np.ndarray) -> int:
    """Samples missing inside the record (a skipped chunk leaves a gap in t_s): reported, and
    their number returned."""
    if len(t) < 3:
        return 0
    dt = np.diff(t)
    step = float(np.median(dt))
    if not step > 0:
        return 0
    holes = np.flatnonzero(dt > 1.5 * step)
    lost = int(np.sum(np.round(dt[holes] / step) - 1))
    for i in holes[:3]:
        s.report(f"t_s jumps by {dt[i]:.2f} s at t = {t[i]:.2f} s "
                 f"(about {int(round(dt[i] / step)) - 1} samples missing)")
    if len(holes) > 3:
        s.report(f"... and {len(holes) - 3} more gaps in t_s")
    return lost


def read_mcap(path: str | Path) -> Trajectory:
    """Rebuild the :class:`~chuteviz.trajectory.Trajectory` a log was written from.

    A complete log gives back every column to within 1e-12 relative (degrees on the wire
    become radians again). A truncated one gives every complete chunk, with
    ``termination = "truncated"`` and ``metadata["mcap"]["complete"] = False``. A damaged
    one gives every chunk whose CRC matches; ``metadata["mcap"]`` then says ``damaged``,
    lists the ``problems`` and counts the ``samples_lost`` (gaps in t_s). The case comes from
    the CRC-checked ``case.toml`` attachment.

    Raises
    ------
    McapError
        If the file is not MCAP, or not chuteviz.v1 telemetry.
    """
    log = read_log(path)
    s = log.scan
    missing = [c.topic for c in chm.CHANNELS if c.topic not in log.topics]
    if chm.TF_TOPIC not in log.topics:
        missing.append(chm.TF_TOPIC)
    if missing:
        raise McapError(f"{s.path}: cannot rebuild a trajectory without {', '.join(missing)}; "
                        "use 'chuteviz export' for the channels it has")
    n = common_samples(log)
    # the columns are rows of the decoder's arrays (contiguous views, not copies: at
    # 1000 Hz a copy of every column was a third of the read); they are handed over, as
    # nothing else keeps the log
    cols: dict[str, np.ndarray] = {}
    first = log.topics[chm.CHANNELS[0].topic]
    cols["time_s"] = first["t_s"][:n]
    for ch in chm.CHANNELS:
        data = log.topics[ch.topic]
        if not np.array_equal(data["t_s"][:n], cols["time_s"]):
            raise McapError(f"{s.path}: {ch.topic} is not sampled at the same times as "
                            f"{chm.CHANNELS[0].topic}")
        for f in ch.fields:
            if f.column not in cols:
                v = data[f.name][:n]
                cols[f.column] = np.divide(v, f.scale, out=v) if f.scale != 1.0 else v
    tf = log.topics[chm.TF_TOPIC]
    for frame, (ce, cn, cu) in chm.TF_FRAMES:
        for comp, col in (("x", ce), ("y", cn), ("z", cu)):
            if col not in cols:
                cols[col] = tf[f"{frame}.{comp}"][:n]
    for comp, col in zip(("qx", "qy", "qz", "qw"), chm.TF_ROTATION):
        cols[col] = tf[f"canopy.{comp}"][:n]
    from chuteviz.simulation.trajectory import COLUMNS
    ordered = OwnedColumns((c, cols[c]) for c in COLUMNS)

    meta = s.metadata
    case = _stored_case(s)
    run = meta.get("run", {})
    termination = run.get("termination", "") if s.ended and run else "truncated"
    solver = _solver_stats(s)
    lost = _gaps(s, cols["time_s"])
    info: dict[str, Any] = {
        "chuteviz_version": meta.get("chuteviz", {}).get("version", ""),
        "equations": meta.get("chuteviz", {}).get("equations", case.equations),
        "random_seed": meta.get("chuteviz", {}).get("random_seed", ""),
        "mcap": {"path": s.path, "complete": s.complete, "problem": s.problem,
                 "problems": list(s.problems), "damaged": s.damaged, "chunks": s.chunks,
                 "damaged_chunks": s.bad_chunks, "samples_lost": lost},
    }
    if info["equations"] not in ("consistent", "as-published"):
        info["equations"] = case.equations
    return Trajectory(ordered, case, info["equations"], termination, solver, info)
