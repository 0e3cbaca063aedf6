"""The command line: the only place that knows about flags, prints, or sets exit codes."""

from __future__ import annotations

import os
import sys
from typing import Sequence

#: numpy advises the kernel to back every array of 4 MB or more with transparent huge pages.
#: Where the kernel then compacts memory synchronously to find them (THP ``defrag`` set to
#: ``madvise``, the common default, with fragmented memory), the first touch of such an array
#: can stall for a tenth of a second or more (numpy/numpy#31590); the advice also stays on
#: the heap memory for later allocations. Measured on the test VM: a fresh 23 MB np.zeros
#: written 134-214 ms against 10-15 ms without the advice, and one first ``simulate`` in
#: four 210 ms against 19-26 ms. chuteviz's large arrays are written once, front to back, so
#: huge pages buy them little: the command turns the advice off (numpy's own switch, read
#: when numpy is imported) unless the user set it. The library, imported by others, leaves
#: numpy alone.
_HUGEPAGE_SWITCH = "NUMPY_MADVISE_HUGEPAGE"


def main(argv: Sequence[str] | None = None) -> int:
    """The ``chuteviz`` command. Everything it needs is imported, and its parser built,
    inside the handler of Ctrl-C, so that an interrupt while the libraries load or the flags
    are parsed exits quietly (130) too."""
    if "numpy" not in sys.modules:  # numpy reads the switch once, when it is imported
        os.environ.setdefault(_HUGEPAGE_SWITCH, "0")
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
