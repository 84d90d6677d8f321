"""`companion layout`: print the Foxglove layout that shows a flight (``> survey.json``, then
Foxglove: Layouts, Import from file). It shows the channels of ``companion run --live`` and of
``flight.mcap`` alike."""

from __future__ import annotations

import argparse
import sys

from companion.live.layout import layout_json


def add_arguments(parser: argparse.ArgumentParser) -> None:
    del parser  # no options


def main(args: argparse.Namespace) -> int:
    sys.stdout.write(layout_json())
    return 0
