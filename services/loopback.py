"""Keep Ray on loopback and quiet (README, 'Loopback only').

Ray reads these variables when it is imported, so every entry point imports this module first.
"""

import os

os.environ.setdefault("RAY_USAGE_STATS_ENABLED", "0")
os.environ.setdefault("RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER", "0")
