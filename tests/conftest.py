import os

import pytest

os.environ.setdefault("RAY_USAGE_STATS_ENABLED", "0")
os.environ.setdefault("RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER", "0")


@pytest.fixture
def local_ray():
    """A fresh local Ray on loopback; ``start(cpus)`` (re)starts it with that many worker CPUs."""
    import ray

    from services.evaluators import connect_ray

    def start(cpus: int):
        if ray.is_initialized():
            ray.shutdown()
        connect_ray(cpus)
        return ray

    yield start
    if ray.is_initialized():
        ray.shutdown()
