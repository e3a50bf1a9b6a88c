"""Exceptions raised by cdpr-tmd.

Every error caused by a bad parameter names the configuration key it belongs to
(for example ``tmd.mass``) and the allowed range, so the same message serves the
Python API and the command line (which turns it into exit status 2).
"""

from __future__ import annotations


class CdprTmdError(Exception):
    """Base class of every error raised on purpose by cdpr-tmd."""


class ConfigError(CdprTmdError, ValueError):
    """A configuration value is missing, of the wrong type or out of range.

    Parameters
    ----------
    key : str
        Dotted configuration key, e.g. ``"robot.platform_mass"``.
    message : str
        What is wrong and what is allowed.
    """

    def __init__(self, key: str, message: str) -> None:
        self.key = key
        self.message = message
        super().__init__(f"{key}: {message}")

    def __reduce__(self):
        """Pickled by its key and message (``reproduce``'s partner process sends its
        errors back: :mod:`cdpr_tmd.workflows.partner`)."""
        return (type(self), (self.key, self.message))


class ConfigTypeError(ConfigError, TypeError):
    """A value or an argument of the wrong type (e.g. ``simulate("paper")``): a
    :class:`ConfigError` naming it and what is allowed, and also a :class:`TypeError`.
    """


class PoseError(ConfigError):
    """The platform pose is outside the workspace (platform leaves the frame or a
    cable length reaches zero)."""


class ResultsFileError(CdprTmdError):
    """A results file is corrupted, foreign, or belongs to another study."""
