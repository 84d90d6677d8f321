"""The px4compat tests share the SITL tests' raw pymavlink client."""

import os
import sys

sys.path.insert(0, os.path.join(os.path.dirname(__file__), os.pardir, "sitl"))
