"""The command line: the only place that knows about flags, prints, or sets exit codes."""

from __future__ import annotations

import sys
from typing import Sequence


def main(argv: Sequence[str] | None = None) -> int:
    """The ``chuteviz`` command. Everything it needs is imported here, inside the handler of
    Ctrl-C, so that an interrupt while the libraries load exits quietly (130) too."""
    try:
        from chuteviz.cli.main import main as _main
    except KeyboardInterrupt:
        print("chuteviz: interrupted", file=sys.stderr)
        return 130
    return _main(argv)


def __getattr__(name: str):
    if name == "format_summary":
        from chuteviz.cli.format import format_summary

        return format_summary
    raise AttributeError(name)


__all__ = ["format_summary", "main"]
