"""Errors raised at the edges for bad outside input (files, configs, arguments, frames).

Every such error subclasses ``InputError`` so the command line can turn it into exit status 2
with one clear line, never a traceback.
"""

from __future__ import annotations

__all__ = ["InputError", "MapError"]


class InputError(ValueError):
    """Outside input that is refused; the message names the input and the problem."""


class MapError(InputError):
    """An uncertainty map that is refused (NaN, negative, wrong shape, zero mass, ...)."""
