"""The service's settings: one pydantic-settings object, built once at the edge and passed in.

Flags override environment variables (``SWARMEVO_DATABASE_URL``, ``SWARMEVO_ARTEFACT_DIR``,
``SWARMEVO_API_TOKEN``, ``RAY_ADDRESS``), which override the defaults.
"""

from __future__ import annotations

from pathlib import Path

from pydantic import AliasChoices, Field, SecretStr, field_validator
from pydantic_settings import BaseSettings, SettingsConfigDict


class Settings(BaseSettings):
    model_config = SettingsConfigDict(env_prefix="SWARMEVO_", frozen=True, extra="forbid")

    database_url: str = "sqlite:///var/swarmevo.db"
    """SQLite file shared by the api and the coordinator."""
    artefact_dir: Path = Path("var/artefacts")
    """Where champion artefacts are also written as files."""
    api_token: SecretStr | None = None
    """Bearer token for mutating routes; required to listen beyond loopback."""
    ray_address: str | None = Field(default=None, validation_alias=AliasChoices("RAY_ADDRESS", "ray_address"))
    """An existing Ray cluster to join; unset starts a local Ray."""
    ray_node_ip: str | None = None
    """This machine's address as a Ray node, when it cannot be detected (several nodes on one machine)."""
    host: str = "127.0.0.1"
    port: int = Field(default=8000, ge=1, le=65535)
    workers: int | None = Field(default=None, ge=1)
    """Local Ray workers (CPUs); None: all CPUs."""
    lease_seconds: float = Field(default=30.0, gt=0)
    """How long a coordinator's claim on a run lasts without a heartbeat."""
    max_runs: int = Field(default=2, ge=1)
    """Runs one coordinator executes at once."""

    @field_validator("database_url")
    @classmethod
    def _sqlite_only(cls, v: str) -> str:
        if not v.startswith("sqlite:///"):
            raise ValueError(f"must be a sqlite:/// URL, got {v!r}")
        return v


def settings_from(**flags) -> Settings:
    """Settings from the environment with the given flags (None: not given) on top."""
    return Settings(**{k: v for k, v in flags.items() if v is not None})
