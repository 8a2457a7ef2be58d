"""The exceptions neckid raises on purpose.

Every error a user can cause (a bad pose, a bad config, a tampered model folder)
is a :class:`NeckidError`. The CLI turns exactly these into one line on stderr
and exit status 2; anything else is a bug and keeps its traceback.
"""

from __future__ import annotations

__all__ = ["NeckidError", "InputError", "ConfigError", "OutOfDomainWarning"]


class NeckidError(Exception):
    """Base class of the errors a user can cause and fix."""


class InputError(NeckidError, ValueError):
    """A value is outside its allowed range (names the value and the limit)."""


class ConfigError(NeckidError, ValueError):
    """A configuration file or key is missing or invalid (names the key and value)."""


class OutOfDomainWarning(UserWarning):
    """A learned model is asked for a pose or payload outside what it was trained on.

    Deployment turns it into a refusal (``--strict``)."""
