"""User-facing errors.

Everything a user can get wrong (a malformed case file, a non-physical value, an altitude
outside an atmosphere model, a bad CSV) raises a :class:`ChutevizError` whose message is one
line that names the field and says how to fix it. ``chuteviz.cli`` is the only place that
turns these into a printed message and exit code 2; library callers get the exception.
"""

from __future__ import annotations


class ChutevizError(Exception):
    """Base class of every error caused by user input rather than by a bug."""


class CaseError(ChutevizError):
    """A case file or override is invalid. The message starts with the key path."""

    def __init__(self, key: str, problem: str, source: str | None = None):
        self.key = key
        self.problem = problem
        self.source = source
        where = f"{source}: " if source else ""
        super().__init__(f"{where}{key}: {problem}")


class OutputExistsError(ChutevizError):
    """An output exists and replacing it was not asked for (``overwrite``/``force``).

    The message says what is there; ``force_action`` is what forcing would do, for the CLI
    to offer as ``--force``.
    """

    def __init__(self, path, what: str = "already exists", force_action: str = "overwrite it"):
        self.path = path
        self.force_action = force_action
        super().__init__(f"{path} {what}")


class DataFileError(ChutevizError):
    """A data file (aerodynamic table, atmosphere profile, overlay CSV) is invalid."""


class AtmosphereRangeError(ChutevizError):
    """An altitude lies outside the range over which an atmosphere model is defined."""


class IntegrationError(ChutevizError):
    """The simulation could not be carried to the ground (step-size collapse, NaN, limits)."""
