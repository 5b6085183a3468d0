"""The one exception family of cinav.

Every error that a user can cause (bad input arrays, bad files, bad configuration) is a
:class:`CinavError`; the command line turns it into one line on stderr and exit code 1.
"""

from __future__ import annotations

__all__ = ["CinavError", "ConfigError", "DatasetError", "InputError"]


class CinavError(Exception):
    """Base class of every error raised on purpose by cinav."""


class InputError(CinavError, ValueError):
    """An argument (usually an array) does not have the shape, dtype or values expected.

    Subclasses :class:`ValueError` too, so that scikit-learn style callers that catch
    ``ValueError`` keep working.
    """


class DatasetError(CinavError):
    """A file or folder does not hold what its format requires."""


class ConfigError(CinavError, ValueError):
    """A configuration value is out of range or of the wrong kind."""
