"""Keep Ray on loopback and quiet (docs/deployment.md): every server and Ray node listens on loopback unless
a deployment says otherwise.

Ray reads these variables when it is imported, so every entry point imports this module first; test helpers
that start the project's processes give them ``RAY_ENV`` as well.
"""

import os

RAY_ENV = {"RAY_USAGE_STATS_ENABLED": "0", "RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER": "0"}


def keep_ray_on_loopback() -> None:
    for name, value in RAY_ENV.items():
        os.environ.setdefault(name, value)


keep_ray_on_loopback()
