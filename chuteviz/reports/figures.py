"""matplotlib, when installed (the ``plots`` extra), with a file-only backend."""

from __future__ import annotations


def pyplot():
    """``matplotlib.pyplot`` on the Agg backend, or None without matplotlib (figures are
    then skipped and the reports say so)."""
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        return None
    return plt
