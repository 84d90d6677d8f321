"""Run the planner benchmark: `python benchmarks/planner.py` (same as `companion bench planner`)."""

import sys

from companion.cli import main

if __name__ == "__main__":
    sys.exit(main(["bench", "planner", *sys.argv[1:]]))
