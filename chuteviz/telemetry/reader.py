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


class McapError(ChutevizError):
    """The file is not a readable chuteviz MCAP log."""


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
    complete: bool = False
    problem: str = ""
    # decompressed message data of all chunks, one buffer, and its message table
    data: np.ndarray = field(default=None, repr=False)
    msg_channel: np.ndarray = field(default=None, repr=False)
    msg_time: np.ndarray = field(default=None, repr=False)
    msg_offset: np.ndarray = field(default=None, repr=False)
    msg_length: np.ndarray = field(default=None, repr=False)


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


def _decompress(kind: str, data: bytes, size: int) -> bytes:
    if kind == "":
        return data
    if kind == "zstd":
        import zstandard

        return zstandard.ZstdDecompressor().decompress(data, max_output_size=size)
    if kind == "lz4":
        import lz4.frame

        return lz4.frame.decompress(data)
    raise McapError(f"unsupported chunk compression '{kind}'")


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


# Record handlers of :func:`scan`: (buffer, body offset, body length, record offset, scan,
# message parts) -> None. Message parts collect (data, channel, log time, offset, length).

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
    data = bytes(buf[q + 8:q + 8 + clen])
    try:
        records = _decompress(kind, data, usize)
        ok = len(records) == usize and (crc == 0 or zlib.crc32(records) == crc)
    except McapError:
        raise
    except Exception:
        ok = False
    if not ok:
        out.bad_chunks += 1
        out.problem = f"a chunk at byte {at} is damaged (CRC or size mismatch)"
        return
    out.chunks += 1
    out.compression.add(kind or "none")
    rb = np.frombuffer(records, dtype=np.uint8)
    cap = len(records) // 31 + 1
    ch = np.empty(cap, np.int64)
    lt = np.empty(cap, np.uint64)
    off = np.empty(cap, np.int64)
    ln = np.empty(cap, np.int64)
    other = np.empty(cap, np.int64)
    nm, no, _ = _wire.scan_records(rb, 0, len(records), ch, lt, off, ln, other)
    for k in range(no):
        o = int(other[k])
        op2, _ = _u("<BQ", records, o)
        if op2 in (Opcode.SCHEMA, Opcode.CHANNEL):
            _schema_or_channel(memoryview(records), o + 9, op2, out)
    parts.append((rb, ch[:nm], lt[:nm], off[:nm], ln[:nm]))


def _on_message(buf, body, length, at, out, parts):
    """A message outside any chunk."""
    cid, _seq, lt_ = _u("<HIQ", buf, body)
    parts.append((np.frombuffer(buf.obj, dtype=np.uint8), np.array([cid]),
                  np.array([lt_], np.uint64), np.array([body + 22]), np.array([length - 22])))


def _on_metadata(buf, body, length, at, out, parts):
    name, q = _string(buf, body)
    meta, _ = _string_map(buf, q)
    out.metadata[name] = meta


def _on_attachment(buf, body, length, at, out, parts):
    name, q = _string(buf, body + 16)  # after log and create time
    _media, q = _string(buf, q)
    (dlen,) = _u("<Q", buf, q)
    out.attachments[name] = bytes(buf[q + 8:q + 8 + dlen])


_HANDLERS = {Opcode.HEADER: _on_header, Opcode.SCHEMA: _on_schema_or_channel,
             Opcode.CHANNEL: _on_schema_or_channel, Opcode.CHUNK: _on_chunk,
             Opcode.MESSAGE: _on_message, Opcode.METADATA: _on_metadata,
             Opcode.ATTACHMENT: _on_attachment}


def scan(path: str | Path) -> Scan:
    """Parse a file's records, tolerating truncation. Raises McapError if it is not MCAP."""
    p_ = Path(path)
    try:
        raw = p_.read_bytes()
    except OSError as e:
        raise McapError(f"{p_}: cannot read: {e.strerror}") from None
    buf = memoryview(raw)
    out = Scan(str(p_), len(raw))
    if len(raw) < 8 or raw[:8] != MAGIC:
        raise McapError(f"{p_}: not an MCAP file (it does not start with the MCAP magic bytes)")
    parts = []
    p = 8
    n = len(raw)
    while True:
        if p + 9 > n:
            out.problem = "the file ends before the footer"
            break
        op, length = _u("<BQ", buf, p)
        body = p + 9
        if body + length > n:
            out.problem = f"the last record (at byte {p}) is cut short"
            break
        if op == Opcode.FOOTER:
            out.complete = raw[body + length:body + length + 8] == MAGIC and not out.bad_chunks
            if not out.complete and not out.problem:
                out.problem = "the footer is not followed by the closing magic bytes"
            break
        handler = _HANDLERS.get(op)
        if handler is not None:
            handler(buf, body, length, p, out, parts)
        p = body + length
    return _with_messages(out, parts)


def _with_messages(out: Scan, parts: list) -> Scan:
    """The scan with every message part joined into one buffer and one message table."""
    bases = np.cumsum([0] + [len(part[0]) for part in parts])
    out.data = np.concatenate([part[0] for part in parts]) if parts else np.zeros(0, np.uint8)
    out.msg_channel = np.concatenate([part[1] for part in parts] or [np.zeros(0, np.int64)])
    out.msg_time = np.concatenate([part[2] for part in parts] or [np.zeros(0, np.uint64)])
    out.msg_offset = np.concatenate([part[3] + b for part, b in zip(parts, bases)]
                                    or [np.zeros(0, np.int64)])
    out.msg_length = np.concatenate([part[4] for part in parts] or [np.zeros(0, np.int64)])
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


# ------------------------------------------------------------------------------------------
# decoding
# ------------------------------------------------------------------------------------------

def _messages(scan_: Scan, cid: int):
    """Data buffer, offsets, lengths and log times of one channel's messages."""
    sel = scan_.msg_channel == cid
    return scan_.data, scan_.msg_offset[sel], scan_.msg_length[sel], scan_.msg_time[sel]


def _decode_custom(scan_: Scan, chan: _Chan) -> dict[str, np.ndarray]:
    fields = _check_schema(scan_, chan)
    names = list(fields)  # t_s, then the fields the file's schema version has
    numbers = np.array([fields[nm][0] for nm in names])
    number_to_slot = np.full(int(numbers.max()) + 1, -1, dtype=np.int64)
    number_to_slot[numbers] = np.arange(len(names))
    buf, offs, lens, _ = _messages(scan_, chan.id)
    out = np.zeros((len(names), len(offs)))
    bad = _wire.decode_doubles(buf, offs, lens, number_to_slot, out)
    if bad >= 0:
        raise McapError(f"{scan_.path}: message {bad} on {chan.topic} is not valid protobuf")
    decoded = dict(zip(names, out))
    for f in chm.channel(chan.topic).fields:  # fields an older schema version lacks
        if f.name not in decoded:
            decoded[f.name] = np.full(len(offs), chm.V1_ABSENT_FIELDS[f.name])
    return decoded


def _decode_tf(scan_: Scan, chan: _Chan) -> dict[str, np.ndarray]:
    schema = scan_.schemas.get(chan.schema_id)
    if schema is None or schema[0] != chm.TF_SCHEMA:
        raise McapError(f"{scan_.path}: {chan.topic} has schema "
                        f"'{schema[0] if schema else None}', expected '{chm.TF_SCHEMA}'")
    frames = [name for name, _ in chm.TF_FRAMES]
    names = np.zeros((len(frames), 16), np.uint8)
    lens_ = np.array([len(f) for f in frames], np.int64)
    for k, f in enumerate(frames):
        names[k, :len(f)] = np.frombuffer(f.encode(), np.uint8)
    buf, offs, lens, times = _messages(scan_, chan.id)
    out = np.full((7 * len(frames), len(offs)), np.nan)
    bad = _wire.decode_frame_transforms(buf, offs, lens, names, lens_, out)
    if bad >= 0:
        raise McapError(f"{scan_.path}: message {bad} on {chan.topic} is not valid protobuf")
    result = {"log_time_ns": times}
    for k, f in enumerate(frames):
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
    s = scan(path)
    topics: dict[str, dict[str, np.ndarray]] = {}
    known = {c.topic for c in chm.CHANNELS} | {chm.TF_TOPIC}
    for chan in s.channels.values():
        if chan.topic not in known:
            continue
        if chan.encoding != "protobuf":
            raise McapError(f"{s.path}: {chan.topic} is encoded as '{chan.encoding}', "
                            "not protobuf")
        topics[chan.topic] = (_decode_tf(s, chan) if chan.topic == chm.TF_TOPIC
                              else _decode_custom(s, chan))
    if not any(t in topics for t in (c.topic for c in chm.CHANNELS)):
        found = ", ".join(sorted(c.topic for c in s.channels.values())) or "none"
        raise McapError(f"{s.path}: no chuteviz telemetry in this file (topics: {found})")
    return Log(s, topics)


def _common_samples(log: Log) -> int:
    """Samples present on every channel (a truncated file ends on a chunk boundary, so
    all channels normally agree; a foreign file may not)."""
    n = [len(v["t_s"]) for k, v in log.topics.items() if k != chm.TF_TOPIC]
    if chm.TF_TOPIC in log.topics:
        n.append(len(log.topics[chm.TF_TOPIC]["log_time_ns"]))
    return min(n)


def read_mcap(path: str | Path) -> Trajectory:
    """Rebuild the :class:`~chuteviz.trajectory.Trajectory` a log was written from.

    A complete log gives back every column to within 1e-12 relative (degrees on the wire
    become radians again). A truncated one gives every complete chunk, with
    ``termination = "truncated"`` and ``metadata["mcap"]["complete"] = False``.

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
    n = _common_samples(log)
    cols: dict[str, np.ndarray] = {}
    first = log.topics[chm.CHANNELS[0].topic]
    cols["time_s"] = first["t_s"][:n].copy()
    for ch in chm.CHANNELS:
        data = log.topics[ch.topic]
        if not np.array_equal(data["t_s"][:n], cols["time_s"]):
            raise McapError(f"{s.path}: {ch.topic} is not sampled at the same times as "
                            f"{chm.CHANNELS[0].topic}")
        for f in ch.fields:
            if f.column not in cols:
                v = data[f.name][:n]
                cols[f.column] = v / f.scale if f.scale != 1.0 else v.copy()
    tf = log.topics[chm.TF_TOPIC]
    for frame, (ce, cn, cu) in chm.TF_FRAMES:
        for comp, col in (("x", ce), ("y", cn), ("z", cu)):
            if col not in cols:
                cols[col] = tf[f"{frame}.{comp}"][:n].copy()
    for comp, col in zip(("qx", "qy", "qz", "qw"), chm.TF_ROTATION):
        cols[col] = tf[f"canopy.{comp}"][:n].copy()
    from chuteviz.simulation.trajectory import COLUMNS
    ordered = OwnedColumns((c, cols[c]) for c in COLUMNS)

    meta = s.metadata
    case_toml = meta.get("case", {}).get("toml")
    if case_toml is None:
        raise McapError(f"{s.path}: no case metadata; not written by chuteviz")
    import tomllib

    try:
        case = case_from_dict(tomllib.loads(case_toml))
    except ChutevizError as e:
        raise McapError(f"{s.path}: the stored case does not load: {e}") from None
    run = meta.get("run", {})
    termination = run.get("termination", "") if s.complete else "truncated"
    solver = None
    if run.get("steps"):
        sv = meta.get("solver", {})
        solver = SolverStats(int(run["steps"]), int(run["rejected_steps"]),
                             int(run["rhs_evaluations"]), float(run["wall_time_s"]), 0.0,
                             float(sv.get("rtol", "nan")), float(sv.get("atol", "nan")),
                             float(sv.get("max_step_s", "nan")))
    info: dict[str, Any] = {
        "chuteviz_version": meta.get("chuteviz", {}).get("version", ""),
        "equations": meta.get("chuteviz", {}).get("equations", case.equations),
        "random_seed": meta.get("chuteviz", {}).get("random_seed", ""),
        "mcap": {"path": s.path, "complete": s.complete, "problem": s.problem,
                 "chunks": s.chunks, "damaged_chunks": s.bad_chunks},
    }
    return Trajectory(ordered, case, info["equations"], termination, solver, info)
