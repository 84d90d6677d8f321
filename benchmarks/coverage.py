"""Run the coverage benchmark: `python benchmarks/coverage.py` (same as `companion bench coverage`)."""

import sys

from companion.cli import main

if __name__ == "__main__":
    sys.exit(main(["bench", "coverage", *sys.argv[1:]]))
