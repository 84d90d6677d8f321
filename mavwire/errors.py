"""Errors for refused outside input (files, configs, URLs, keys, frames).

Every such error subclasses ``InputError`` so a command line turns it into exit status 2 with
one clear line, never a traceback.
"""

from __future__ import annotations

__all__ = ["InputError", "UrlError", "SigningKeyError"]


class InputError(ValueError):
    """Outside input that is refused; the message names the input and the problem."""


class UrlError(InputError):
    """A MAVLink URL that cannot be used; the message names the URL and the problem."""


class SigningKeyError(InputError):
    """A MAVLink 2 signing key (or its state file) that is missing, unreadable or malformed."""
