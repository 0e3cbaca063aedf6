"""A chuteviz log read back: its channels (:func:`read_log`) and the trajectory it was written
from (:func:`read_mcap`), with what the file says of how it ended and of any damage.
"""

from __future__ import annotations

import struct
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from chuteviz.case import case_from_dict
from chuteviz.errors import ChutevizError
from chuteviz.simulation.trajectory import OwnedColumns, SolverStats, Trajectory
from chuteviz.telemetry import channels as chm
from chuteviz.telemetry.container import EmptyLogError, McapError, Scan, scan
from chuteviz.telemetry.decoding import _decode_custom, _decode_tf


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
    if "reconstruction" in meta:
        info["reconstruction"] = dict(meta["reconstruction"])
    if info["equations"] not in ("consistent", "as-published"):
        info["equations"] = case.equations
    return Trajectory(ordered, case, info["equations"], termination, solver, info)


def decode_topics(path: str | Path, channels) -> dict[str, dict[str, np.ndarray]]:
    """The fields of those of ``channels`` (chuteviz :class:`Channel` s) that a log has, by
    topic, each with its ``t_s``; read and checked like a run log. {} if it has none."""
    from chuteviz.telemetry.decoding import _decode_custom

    s = scan(path)
    wanted = {c.topic for c in channels}
    found = [c for c in s.channels.values() if c.topic in wanted]
    return _decode_custom(s, found) if found else {}


def read_reconstruction(path: str | Path) -> dict[str, np.ndarray] | None:
    """The ``/chute/reconstruction`` and ``/chute/biases`` fields of a reconstruction log as
    columns (``time_s`` and the fields' column names, SI: radians again), or None for a run
    log."""
    topics = decode_topics(path, chm.RECONSTRUCTION_CHANNELS)
    if not topics:
        return None
    out = {}
    for ch in chm.RECONSTRUCTION_CHANNELS:
        data = topics.get(ch.topic)
        if data is None:
            continue
        out.setdefault("time_s", data["t_s"])
        for f in ch.fields:
            out[f.column] = data[f.name] / f.scale
    return out
