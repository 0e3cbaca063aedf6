"""Benchmark: writing the full pitch-10 descent (all channels, 20 Hz) to MCAP.

    python benchmarks/bench_mcap.py

Four measurements in one run:

1. ``simulate`` alone (no sink), the baseline for "writing costs less than the simulation";
2. ``simulate`` streaming to chuteviz's MCAP writer. The writer times its own encoding and
   its compression plus I/O; the extra wall time over (1) is reported too;
3. the floor: LZ4 and the chunk CRC-32 alone, per 1 s chunk, on the exact records (2)
   writes. No writer that emits those records in LZ4-compressed, CRC-checked chunks can
   cost less, however it encodes them;
4. the straightforward way: one ``mcap_protobuf`` ``write_message`` per message, with
   protobuf objects filled field by field, zstd-compressed chunks (that writer's default).

Prints messages per second for (2) and (4) and their ratio (target >= 3x), the write time
as a fraction of the simulation's wall time (target < 1) and of the simulated time, and
the floor (3) as a fraction of the simulation and of the write time.
"""

from __future__ import annotations

import statistics
import tempfile
import time
import zlib
from pathlib import Path

import numpy as np

import chuteviz
from chuteviz import telemetry
from chuteviz.simulation.trajectory import COLUMNS
from chuteviz.telemetry import _wire
from chuteviz.telemetry import channels as chm
from chuteviz.telemetry.writer import _compressor, _Layout


def straightforward(traj, path: Path) -> tuple[float, int]:
    """One write_message per message, as the mcap_protobuf examples do."""
    from foxglove_schemas_protobuf.FrameTransforms_pb2 import FrameTransforms
    from google.protobuf import descriptor_pb2, descriptor_pool, message_factory
    from mcap_protobuf.writer import Writer

    fds = descriptor_pb2.FileDescriptorSet()
    fds.ParseFromString(chm.custom_schema_bytes())
    pool = descriptor_pool.DescriptorPool()
    for f in fds.file:
        pool.Add(f)
    classes = {c.topic: message_factory.GetMessageClass(pool.FindMessageTypeByName(c.schema_name))
               for c in chm.CHANNELS}
    cols = {c: np.asarray(traj[c]) for c in traj.names}
    n = len(traj)
    t0 = time.perf_counter()
    count = 0
    with open(path, "wb") as f:
        writer = Writer(f)
        for i in range(n):
            t = float(cols["time_s"][i])
            ns = int(round(t * 1e9))
            for c in chm.CHANNELS:
                msg = classes[c.topic](t_s=t)
                for fld in c.fields:
                    setattr(msg, fld.name, float(cols[fld.column][i]) * fld.scale)
                writer.write_message(c.topic, msg, log_time=ns, publish_time=ns)
                count += 1
            tf = FrameTransforms()
            for frame, (ce, cn, cu) in chm.TF_FRAMES:
                tr = tf.transforms.add()
                tr.timestamp.seconds, tr.timestamp.nanos = divmod(ns, 10**9)
                tr.parent_frame_id, tr.child_frame_id = chm.TF_PARENT, frame
                tr.translation.x, tr.translation.y, tr.translation.z = (
                    float(cols[ce][i]), float(cols[cn][i]), float(cols[cu][i]))
                (tr.rotation.x, tr.rotation.y, tr.rotation.z, tr.rotation.w) = (
                    float(cols[q][i]) for q in chm.TF_ROTATION)
            writer.write_message(chm.TF_TOPIC, tf, log_time=ns, publish_time=ns)
            count += 1
        writer.finish()
    return time.perf_counter() - t0, count


def floor(traj, compression: str) -> tuple[float, float, int]:
    """The compressor and the chunk CRC alone, on the exact records chuteviz writes.

    Encodes the run into the writer's 1 s chunks once (untimed), then times only
    ``compress(records)`` and ``zlib.crc32(records)`` per chunk: a lower bound on any
    writer that emits these records in compressed, CRC-checked chunks, whatever its
    encoder. Returns (compress seconds, crc seconds, uncompressed bytes)."""
    L = _Layout()
    data = np.vstack([np.asarray(traj[c]) for c in COLUMNS])
    t = data[0]
    edges = np.unique(np.concatenate([[0], np.searchsorted(t, np.arange(0.0, t[-1] + 1.0)),
                                      [len(t)]]))
    seq = np.zeros(L.n_custom + 1, dtype=np.int64)
    chunks = []
    for a, b in zip(edges[:-1], edges[1:]):
        out = np.empty((b - a) * L.per_sample, dtype=np.uint8)
        index = np.empty((L.n_custom + 1, b - a, 2), dtype=np.uint64)
        nb = _wire.encode_block(np.ascontiguousarray(data[:, a:b]), 0, seq, L.ch_ids, L.ch_nf,
                                L.f_rows, L.f_scale, L.tf_id, L.tf_rows, L.rot_rows, L.names,
                                L.name_lens, out, index)
        chunks.append(out[:nb].tobytes())
    compress = _compressor(compression)
    best_c = best_crc = float("inf")
    for _ in range(5):
        t0 = time.perf_counter()
        for c in chunks:
            compress(c)
        t1 = time.perf_counter()
        for c in chunks:
            zlib.crc32(c)
        t2 = time.perf_counter()
        best_c, best_crc = min(best_c, t1 - t0), min(best_crc, t2 - t1)
    return best_c, best_crc, sum(len(c) for c in chunks)


def main() -> None:
    case = chuteviz.load_case("pitch-10")
    chuteviz.simulate(case)  # compile / load caches
    tmp = Path(tempfile.mkdtemp())

    sims = []
    for _ in range(5):
        t0 = time.perf_counter()
        traj = chuteviz.simulate(case)
        sims.append(time.perf_counter() - t0)
    sim = statistics.median(sims)
    n_channels = len(chm.CHANNELS) + 1  # the chuteviz channels and /tf
    n_msgs = n_channels * len(traj)

    totals, writes = [], []
    for k in range(5):
        path = tmp / f"chuteviz-{k}.mcap"
        w = telemetry.McapWriter(path)
        t0 = time.perf_counter()
        chuteviz.simulate(case, sinks=[w])
        totals.append(time.perf_counter() - t0)
        writes.append(w.encode_seconds + w.write_seconds)
    total, write = statistics.median(totals), statistics.median(writes)
    size = path.stat().st_size

    lz4_s, crc_s, raw_bytes = floor(traj, "lz4")
    base_time, base_count = straightforward(traj, tmp / "straightforward.mcap")
    base_size = (tmp / "straightforward.mcap").stat().st_size
    assert base_count == n_msgs

    ours = n_msgs / write
    base = base_count / base_time
    print(f"pitch-10: {len(traj)} samples x {n_channels} channels = {n_msgs} messages, "
          f"{traj.time_s[-1]:.0f} s simulated")
    print(f"simulate, no sink (median of 5)        {sim * 1e3:8.1f} ms")
    print(f"simulate + chuteviz writer (median)    {total * 1e3:8.1f} ms   "
          f"({(total - sim) * 1e3:.1f} ms more than the simulation alone)")
    print(f"  of which writing (encode + compress + I/O) {write * 1e3:8.1f} ms   "
          f"{ours / 1e6:.2f} M msg/s   {size / 1e6:.1f} MB (lz4)")
    print(f"  floor: LZ4 alone {lz4_s * 1e3:.1f} ms + CRC-32 alone {crc_s * 1e3:.1f} ms on the "
          f"same {raw_bytes / 1e6:.1f} MB of records = {(lz4_s + crc_s) * 1e3:.1f} ms "
          f"({(lz4_s + crc_s) / sim:.2f}x the simulation; "
          f"LZ4 alone {lz4_s / sim:.2f}x); the writer is {write / (lz4_s + crc_s):.2f}x this floor")
    print(f"straightforward mcap_protobuf writer   {base_time * 1e3:8.1f} ms   "
          f"{base / 1e6:.3f} M msg/s   {base_size / 1e6:.1f} MB (zstd)")
    print(f"throughput: {ours / base:.1f}x the straightforward writer (target >= 3x)")
    print(f"write time / simulation wall time: {write / sim:.2f} (target < 1); "
          f"/ simulated time: {write / traj.time_s[-1]:.1e}")
    ok = ours / base >= 3.0 and write / sim < 1.0
    print(f"{'PASS' if ok else 'FAIL'} (targets: >= 3x the straightforward writer, "
          "write time < simulation wall time)")
    raise SystemExit(0 if ok else 1)


if __name__ == "__main__":
    main()
