"""The command line: the only place that knows about flags, prints, or sets exit codes."""

from __future__ import annotations

import sys
from typing import Sequence


def main(argv: Sequence[str] | None = None) -> int:
    """The ``chuteviz`` command. Everything it needs is imported, and its parser built,
    inside the handler of Ctrl-C, so that an interrupt while the libraries load or the flags
    are parsed exits quietly (130) too."""
    try:
        from chuteviz.cli.main import main as _main

        return _main(argv)
    except KeyboardInterrupt:
        print("chuteviz: interrupted", file=sys.stderr)
        return 130


def __getattr__(name: str):
    if name == "format_summary":
        from chuteviz.cli.format import format_summary

        return format_summary
    raise AttributeError(name)


__all__ = ["format_summary", "main"]
