"""swarmevo's version, read from the installed package's metadata (pyproject.toml is its one source)."""

from importlib.metadata import PackageNotFoundError, version

try:
    SWARMEVO_VERSION = version("swarmevo")
except PackageNotFoundError:  # a checkout on PYTHONPATH alone: artefacts record the version, so refuse
    raise ImportError("swarmevo is not installed: run `pip install -e .` in the checkout (or `make run`)") from None
