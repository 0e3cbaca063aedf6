"""What a log holds, without decoding its messages: ``chuteviz info``."""

from __future__ import annotations

import tomllib
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from chuteviz.telemetry.container import scan


@dataclass(frozen=True)
class ChannelInfo:
    topic: str
    schema: str
    encoding: str
    messages: int


@dataclass(frozen=True)
class LogInfo:
    """Summary of a chuteviz MCAP log."""

    path: str
    size_bytes: int
    complete: bool
    damaged: bool
    problem: str
    library: str
    schema_package: str
    chuteviz_version: str
    case_name: str
    case_description: str
    equations: str
    epoch_utc: str
    termination: str
    duration_s: float
    chunks: int
    damaged_chunks: int
    compression: tuple[str, ...]
    channels: tuple[ChannelInfo, ...]
    metadata: tuple[str, ...]
    attachments: tuple[str, ...]
    reconstruction: str = ""  # the sources a reconstruction was made from; "" for a run

    def format(self) -> str:
        status = ("complete" if self.complete else
                  f"DAMAGED: {self.problem}" if self.damaged else f"TRUNCATED: {self.problem}")
        lines = [
            f"{self.path}  ({self.size_bytes / 1e6:.2f} MB, {status})",
            f"  written by   {self.library or 'unknown'}  (schema {self.schema_package or '?'})",
            *([f"  test         reconstructed from {self.reconstruction}"]
              if self.reconstruction else []),
            f"  case         {self.case_name}: {self.case_description}",
            f"  equations    {self.equations}",
            f"  outcome      {self.termination or 'unknown (the run did not finish writing)'}",
            f"  duration     {self.duration_s:.2f} s of "
            f"{'test' if self.reconstruction else 'simulated'} time from {self.epoch_utc}",
            f"  chunks       {self.chunks} ({', '.join(self.compression) or 'none'})"
            + (f", {self.damaged_chunks} damaged and skipped" if self.damaged_chunks else ""),
            "  channels",
        ]
        width = max((len(c.topic) for c in self.channels), default=5)
        for c in self.channels:
            lines.append(f"    {c.topic:<{width}}  {c.messages:8d} messages  {c.schema} "
                         f"({c.encoding})")
        lines.append(f"  metadata     {', '.join(self.metadata) or 'none'}")
        lines.append(f"  attachments  {', '.join(self.attachments) or 'none'}")
        return "\n".join(lines)


def info(path: str | Path) -> LogInfo:
    """Summarise a log: channels and message counts, duration, case, complete or truncated."""
    s = scan(path)
    chans = []
    for c in sorted(s.channels.values(), key=lambda c: c.id):
        schema = s.schemas.get(c.schema_id, ("(none)", "", b""))[0]
        chans.append(ChannelInfo(c.topic, schema, c.encoding, int(np.sum(s.msg_channel == c.id))))
    meta = s.metadata
    cv = meta.get("chuteviz", {})
    name = desc = ""
    if "case" in meta:
        try:
            case = tomllib.loads(meta["case"]["toml"])
            name, desc = case.get("name", ""), case.get("description", "")
        except (tomllib.TOMLDecodeError, KeyError, ValueError):
            name = "(unreadable case metadata)"
    times = s.msg_time
    duration = float(times.max() - times.min()) / 1e9 if len(times) else 0.0
    return LogInfo(
        path=s.path, size_bytes=s.size, complete=s.complete, damaged=s.damaged,
        problem=s.problem,
        library=s.library, schema_package=cv.get("schema", ""),
        chuteviz_version=cv.get("version", ""), case_name=name, case_description=desc,
        equations=cv.get("equations", ""), epoch_utc=cv.get("epoch_utc", ""),
        termination=meta.get("run", {}).get("termination", "") if s.ended else "",
        duration_s=duration, chunks=s.chunks, damaged_chunks=s.bad_chunks,
        compression=tuple(sorted(s.compression)), channels=tuple(chans),
        metadata=tuple(meta), attachments=tuple(s.attachments),
        reconstruction=meta.get("reconstruction", {}).get("sources", ""))
