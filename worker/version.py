"""swarmevo's version, read from the installed package's metadata (pyproject.toml is its one source)."""

from importlib.metadata import version

SWARMEVO_VERSION = version("swarmevo")
