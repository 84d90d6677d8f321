"""``python -m companion.cli``: the ``companion`` command."""

import sys

from companion.cli.main import main

sys.exit(main())
