"""Errors raised at the edges for bad outside input (files, configs, arguments, frames).

Every such error subclasses ``InputError`` (from the shared wire package, so the companion and
the stub refuse input the same way) and the command line turns it into exit status 2 with one
clear line, never a traceback.
"""

from __future__ import annotations

from mavwire.errors import InputError

__all__ = ["InputError", "MapError"]


class MapError(InputError):
    """An uncertainty map that is refused (NaN, negative, wrong shape, zero mass, ...)."""
