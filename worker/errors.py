"""The exception tree of swarmevo.

    SwarmEvoError                 root: catch this to catch anything swarmevo raises on purpose
    ├── ConfigError               a configuration value is impossible; ``field`` names it
    ├── PlacementError            a layout cannot be placed within the attempt budget (a ConfigError)
    ├── ArtefactError             a controller artefact is malformed; ``field`` names the bad entry
    │   └── SensorVersionError    it was evolved on another SPEC version's observation (v1)
    └── ReplayError               a stored champion cannot be replayed (a champion it needs is missing)

Errors carry the offending field so that CLIs and HTTP routes can report it without parsing messages.
"""

from __future__ import annotations

ECHO_LIMIT = 200
"""Characters of a client's input an error message may repeat back."""


def shown(value) -> str:
    """``repr(value)`` for an error message, cut to ECHO_LIMIT characters: a reply never echoes a huge input."""
    r = repr(value)
    if len(r) <= ECHO_LIMIT:
        return r
    size = f"{len(value)} characters" if isinstance(value, str) else f"{len(r)} characters as written"
    return f"{r[:ECHO_LIMIT]}… ({size})"


def clipped(name: str) -> str:
    """A name from a client (an override's key) cut to ECHO_LIMIT characters."""
    return name if len(name) <= ECHO_LIMIT else f"{name[:ECHO_LIMIT]}…"


class SwarmEvoError(Exception):
    """Root of every error swarmevo raises deliberately."""


class _FieldError(SwarmEvoError, ValueError):
    """An error about one named field; picklable, so it survives a trip through Ray."""

    def __init__(self, field: str, message: str) -> None:
        super().__init__(f"{field}: {message}")
        self.field = field
        self.message = message

    def __reduce__(self):
        return type(self), (self.field, self.message)


class ConfigError(_FieldError):
    """A configuration value is out of range or inconsistent with another."""


class PlacementError(ConfigError):
    """Objects cannot be placed: the arena is too crowded for the requested counts and gaps."""


class ArtefactError(_FieldError):
    """A controller artefact does not follow the swarmevo.controller/1 format."""


class SensorVersionError(ArtefactError):
    """The artefact was evolved on the observation of SPEC v1, which v2 changed (SPEC §2)."""


class ReplayError(SwarmEvoError):
    """A stored champion cannot be replayed as it is: what it replays beside is not stored."""
