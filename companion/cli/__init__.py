"""The ``companion`` command line; one module per sub-command (see ``main``)."""

from companion.cli.main import _join_negative_pairs, build_parser, main

__all__ = ["main", "build_parser", "_join_negative_pairs"]
