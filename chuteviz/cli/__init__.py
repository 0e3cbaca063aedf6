"""The command line: the only place that knows about flags, prints, or sets exit codes."""

from chuteviz.cli.format import format_summary
from chuteviz.cli.main import main

__all__ = ["format_summary", "main"]
