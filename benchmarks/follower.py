"""Run the follower benchmark: `python benchmarks/follower.py` (same as `companion bench follower`)."""

import sys

from companion.cli import main

if __name__ == "__main__":
    sys.exit(main(["bench", "follower", *sys.argv[1:]]))
