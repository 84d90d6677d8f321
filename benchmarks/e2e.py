"""Run the end-to-end benchmark: `python benchmarks/e2e.py` (same as `companion bench e2e`)."""

import sys

from companion.cli import main

if __name__ == "__main__":
    sys.exit(main(["bench", "e2e", *sys.argv[1:]]))
