"""Run the fault benchmark: `python benchmarks/faults.py` (same as `companion bench faults`)."""

import sys

from companion.cli import main

if __name__ == "__main__":
    sys.exit(main(["bench", "faults", *sys.argv[1:]]))
