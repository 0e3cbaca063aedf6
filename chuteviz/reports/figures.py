"""matplotlib, when installed (the ``plots`` extra), without pyplot and its global state.

The reports draw on :class:`matplotlib.figure.Figure` objects, which save to PNG through
matplotlib's Agg canvas on their own. Nothing here selects a backend or imports
``matplotlib.pyplot``, so calling chuteviz from a notebook or a GUI application leaves the
caller's backend and open figures alone.
"""

from __future__ import annotations

#: One look for every chuteviz figure, applied inside :meth:`_Figures.style` only (the
#: caller's rcParams are restored afterwards).
STYLE = {
    "font.size": 10, "axes.titlesize": 10.5, "axes.labelsize": 10, "legend.fontsize": 8,
    "xtick.labelsize": 9, "ytick.labelsize": 9, "figure.titlesize": 12,
    "axes.grid": True, "grid.alpha": 0.3, "grid.linewidth": 0.6,
    "legend.framealpha": 0.9, "legend.edgecolor": "0.8",
    "axes.formatter.useoffset": False, "axes.formatter.limits": (-4, 5),
    "savefig.dpi": 120, "savefig.bbox": "tight", "image.cmap": "viridis",
    "lines.linewidth": 1.6,
}


def plain_log(axis) -> None:
    """Label a log axis at 1, 2 and 5 times the powers of ten in plain numbers (0.1, 0.2,
    0.5), and leave the other minor ticks unlabelled: matplotlib's default writes every
    minor tick as "3 x 10^-1", and neighbours overlap."""
    from matplotlib.ticker import FuncFormatter, LogLocator, NullFormatter

    axis.set_major_locator(LogLocator(base=10, subs=(1.0, 2.0, 5.0)))
    axis.set_major_formatter(FuncFormatter(lambda v, _: f"{v:g}"))
    axis.set_minor_locator(LogLocator(base=10, subs=(3.0, 4.0, 6.0, 7.0, 8.0, 9.0)))
    axis.set_minor_formatter(NullFormatter())


def nice_ticks(lo: float, hi: float, n: int = 8):
    """Round tick values (1, 2, 2.5, 5 x 10^k) covering [lo, hi], inside it."""
    from matplotlib.ticker import MaxNLocator

    ticks = MaxNLocator(nbins=n, steps=[1, 2, 2.5, 5, 10]).tick_values(lo, hi)
    return ticks[(ticks >= lo - 1e-12 * abs(hi - lo)) & (ticks <= hi + 1e-12 * abs(hi - lo))]


class _Figures:
    """The two pyplot calls the reports use, on stand-alone Figures, and their style."""

    def __init__(self, matplotlib):
        self.rcParams = matplotlib.rcParams
        self._mpl = matplotlib

    def style(self):
        """A context in which figures are drawn and saved with :data:`STYLE`."""
        return self._mpl.rc_context(STYLE)

    @staticmethod
    def subplots(nrows: int = 1, ncols: int = 1, *, figsize=None, layout=None, **kw):
        from matplotlib.figure import Figure

        fig = Figure(figsize=figsize, layout=layout)
        return fig, fig.subplots(nrows, ncols, **kw)

    @staticmethod
    def save(fig, path):
        """Save at the style's resolution, trimmed to the drawing; returns the path."""
        fig.savefig(path)
        return path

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
