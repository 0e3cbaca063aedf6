"""MCAP telemetry: the archive format of every chuteviz run (``chuteviz.v2``).

The contract is documented in docs/telemetry.md. The writer streams while the simulation
integrates (:class:`McapWriter` is a sink for :func:`chuteviz.simulate`); the reader rebuilds
the trajectory, tolerating files cut short or damaged (every CRC is checked).

>>> from chuteviz import telemetry
>>> traj = telemetry.read_mcap("recordings/coning-20.mcap")       # doctest: +SKIP
"""

from chuteviz.telemetry.channels import CHANNELS, TF_TOPIC
from chuteviz.telemetry.container import EmptyLogError, McapError, is_mcap_file
from chuteviz.telemetry.export import export
from chuteviz.telemetry.info import LogInfo, info
from chuteviz.telemetry.reader import (
    Log,
    damage_summary,
    read_log,
    read_mcap,
    read_reconstruction,
)
from chuteviz.telemetry.writer import McapWriter, write_mcap, write_reconstruction_mcap

__all__ = ["CHANNELS", "TF_TOPIC", "EmptyLogError", "Log", "LogInfo", "McapError", "McapWriter",
           "damage_summary", "export", "info", "is_mcap_file", "read_log", "read_mcap",
           "read_reconstruction", "write_mcap", "write_reconstruction_mcap"]
