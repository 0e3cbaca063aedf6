"""Imported by the benchmarks before numpy: numpy without its huge-page advice, as the
``chuteviz`` command runs it (``chuteviz/cli/__init__.py`` says why and what it measured).
Run a benchmark with ``NUMPY_MADVISE_HUGEPAGE=1`` to time numpy's default instead."""

import os

os.environ.setdefault("NUMPY_MADVISE_HUGEPAGE", "0")
