"""The service's settings: one pydantic-settings object, built once at the edge and passed in.

Flags override environment variables (``SWARMEVO_DATABASE_URL``, ``SWARMEVO_ARTEFACT_DIR``,
``SWARMEVO_API_TOKEN``, ``RAY_ADDRESS``), which override the defaults.
"""

from __future__ import annotations

from pathlib import Path

from pydantic import AliasChoices, Field, SecretStr, ValidationError, field_validator, model_validator
from pydantic_settings import BaseSettings, SettingsConfigDict

from worker.errors import ConfigError


class Settings(BaseSettings):
    model_config = SettingsConfigDict(env_prefix="SWARMEVO_", frozen=True, extra="forbid")

    database_url: str = "sqlite:///var/swarmevo.db"
    """The database the api and the coordinator share: a SQLite file, or a PostgreSQL URL."""
    artefact_dir: Path | None = None
    """Where champion artefacts are also written as files; unset: ``artefacts`` beside the database
    (``artefacts_folder``)."""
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
    busy_timeout_seconds: float | None = Field(default=None, gt=0, le=3600)
    """How long one of the coordinator's statements waits for another process's lock before the coordinator
    backs off and tries again (services/run/patience.py). Below half the lease, so that a heartbeat that
    waits this long still renews the lease before it runs out; None: 5 s, or a third of a shorter lease."""
    max_runs: int = Field(default=2, ge=1)
    """Runs one coordinator executes at once."""
    stage_cache: bool = True
    """A stage that another run in the database has evolved with the same plan, seed, frozen champions, world
    and software is copied from it, not evolved again (services/run/stage_cache.py)."""
    max_streams: int = Field(default=64, ge=1)
    """Server-Sent Event streams open at once; one more gets 503 with Retry-After."""
    max_body_bytes: int = Field(default=1_048_576, ge=1024)
    """Largest request body the api reads; a larger one gets 413 before it is parsed."""
    header_timeout_seconds: float = Field(default=10.0, gt=0, le=600)
    """How long a connection may take to send a request's head; a slower one is dropped."""
    body_timeout_seconds: float = Field(default=30.0, gt=0, le=3600)
    """How long a request's whole body may take to arrive; a slower one gets 408."""
    max_connections: int = Field(default=256, ge=1, le=100_000)
    """HTTP connections open at once; one more is answered 503 and closed."""
    max_playbacks: int = Field(default=2, ge=1, le=64)
    """Replays and videos admitted at once (they simulate one at a time); one more gets 503 with Retry-After."""
    playback_wait_seconds: float = Field(default=8.0, ge=0, le=60)
    """How long a replay or video request waits for its result before it answers 202 with a URL to poll."""
    playback_time_limit_seconds: float = Field(default=120.0, gt=0, le=3600)
    """How long one replay or video may take before it is stopped."""
    max_run_world_steps: int = Field(default=20_000_000_000, ge=1)
    """Most world steps one submitted run may take (training and held-out), counted in steps of the paper's
    30 robots (a step of N robots counts N/30); the paper preset's largest trial, a single network, is 6.0·10⁹."""

    @property
    def artefacts_folder(self) -> Path:
        """SWARMEVO_ARTEFACT_DIR, else an ``artefacts`` folder beside the SQLite database the user named
        (``var/artefacts`` for a PostgreSQL one, which is no file here)."""
        if self.artefact_dir is not None:
            return self.artefact_dir
        if self.database_url.startswith("sqlite:///"):
            return Path(self.database_url[len("sqlite:///") :].partition("?")[0]).parent / "artefacts"
        return Path("var/artefacts")

    @property
    def coordinator_busy_timeout_seconds(self) -> float:
        return self.busy_timeout_seconds or min(5.0, self.lease_seconds / 3)

    @model_validator(mode="after")
    def _busy_within_the_lease(self):
        if self.busy_timeout_seconds is not None and self.busy_timeout_seconds >= self.lease_seconds / 2:
            raise ValueError(
                f"busy_timeout_seconds ({self.busy_timeout_seconds:g}) must be below half of "
                f"lease_seconds ({self.lease_seconds:g}): a heartbeat that waits that long on a lock "
                "would let the lease run out"
            )
        return self

    @field_validator("api_token")
    @classmethod
    def _not_blank(cls, v: SecretStr | None) -> SecretStr | None:
        if v is not None and not v.get_secret_value().strip():
            raise ValueError(
                "is blank: set a real token (python3 -c 'import secrets; print(secrets.token_urlsafe(32))') "
                "or leave SWARMEVO_API_TOKEN unset"
            )
        return v

    @field_validator("database_url")
    @classmethod
    def _sqlite_or_postgres(cls, v: str) -> str:
        if not v.startswith(("sqlite:///", "postgresql://", "postgresql+psycopg://")):
            raise ValueError(
                f"must be a sqlite:/// file or a postgresql:// (psycopg 3) URL, got {v.split('@')[-1]!r}"
            )  # never the part that may hold a password
        return v


def settings_from(**flags) -> Settings:
    """Settings from the environment with the given flags (None: not given) on top; a bad value is one
    ConfigError naming the setting (as its environment variable) and what is wrong, never echoing it."""
    try:
        return Settings(**{k: v for k, v in flags.items() if v is not None})
    except ValidationError as exc:
        first = exc.errors()[0]
        name = ".".join(str(p) for p in first["loc"])
        message = first["msg"].removeprefix("Value error, ")
        more = f" (and {exc.error_count() - 1} more)" if exc.error_count() > 1 else ""
        raise ConfigError(f"{name} (SWARMEVO_{name.upper()})" if name else "settings", message + more) from None
