"""matplotlib, when installed (the ``plots`` extra), without pyplot and its global state.

The reports draw on :class:`matplotlib.figure.Figure` objects, which save to PNG through
matplotlib's Agg canvas on their own. Nothing here selects a backend or imports
``matplotlib.pyplot``, so calling chuteviz from a notebook or a GUI application leaves the
caller's backend and open figures alone.
"""

from __future__ import annotations


class _Figures:
    """The two pyplot calls the reports use, on stand-alone Figures."""

    def __init__(self, matplotlib):
        self.rcParams = matplotlib.rcParams

    @staticmethod
    def subplots(nrows: int = 1, ncols: int = 1, *, figsize=None, layout=None, **kw):
        from matplotlib.figure import Figure

        fig = Figure(figsize=figsize, layout=layout)
        return fig, fig.subplots(nrows, ncols, **kw)

    @staticmethod
    def close(fig) -> None:
        """Nothing to release: a Figure that is not registered with pyplot is freed when it
        goes out of scope."""


def pyplot():
    """A pyplot-like ``subplots``/``close``/``rcParams`` on stand-alone Figures, or None
    without matplotlib (figures are then skipped and the reports say so)."""
    try:
        import matplotlib
    except ImportError:
        return None
    return _Figures(matplotlib)
