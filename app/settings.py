"""The one settings object of the service (pydantic-settings).

Every field can be set from the environment with the prefix ``MOUNTOPT_`` (for example
``MOUNTOPT_DB=/srv/mountopt.sqlite`` or ``MOUNTOPT_MAX_QUEUED_PER_OWNER=5``). The database
URL is read from ``DATABASE_URL`` (or ``MOUNTOPT_DATABASE_URL``): when it is set it selects
that database (PostgreSQL: ``postgresql+psycopg://user:pass@host:5432/dbname``), otherwise
the embedded default, a SQLite file at ``db`` (``var/mountopt.sqlite`` under the working
directory), is used.

Limits (requests past them get 413 or 422 naming the limit):

- ``max_body_bytes``: the largest request body accepted (413 past it);
- ``max_study_evaluations``: population × samples × generations of one study;
- ``max_queued_per_owner``: queued studies one owner may have waiting at once (the owner
  is the API token's name when auth is on, so this is per token; 422 past it);
- ``max_gap_runs_per_owner``: model-gap runs one owner may have queued or running at once
  (429 past it);
- ``max_analyses_per_owner``: sensitivity and what-if jobs one owner may have queued or
  running at once (429 past it);
- ``submit_rate_limit`` per ``submit_rate_window_s``: study, model-gap, analysis and ride submissions
  one token (one owner) may make in a sliding window, counted in each API process (429 with
  ``Retry-After`` past it; 0 turns the limit off);
- ``max_ride_steps``: integration time steps of one ``POST /api/ride`` scenario, summed
  over its cases (``models.ride.scenario.time_steps``; 422 past it): how long one ride may
  take.
- ``ride_workers``, ``max_pending_rides``: rides run in a pool of processes of their own
  (app/compute.py), never on the threads that serve the API; at most ``max_pending_rides``
  run or wait at once per API process (429 past it).

Access: ``auth`` (``MOUNTOPT_AUTH=1`` or ``mountopt serve --auth``) requires a bearer API
token on every ``/api`` request; off (the embedded single-user default), every caller is
``default_owner`` and sees and may change every study.

Cross-site guard: ``allowed_hosts`` (``MOUNTOPT_ALLOWED_HOSTS=a.example,b.example``) are the
``Host`` names answered besides the bound address and the loopback names; ``allowed_origins``
the origins besides the server's own that may send state-changing requests
(app/api/guard.py).

Server (``mountopt serve``): ``keep_alive_s``, ``backlog`` and ``max_connections`` are
uvicorn's keep-alive timeout, listen backlog and concurrency limit (503 past it);
``body_timeout_s`` the longest wait for the next part of a request body (408 past it).
docs/operations.md, "Server settings and load", says when each matters.

Workers: ``heartbeat_interval_s`` is how often a running study's heartbeat is written;
a running study whose heartbeat is older than ``stale_timeout_s`` is requeued (its
checkpoints kept) and resumes from its last checkpoint on the next worker.
"""

from __future__ import annotations

from functools import lru_cache
from pathlib import Path

from typing import Annotated

from pydantic import AliasChoices, DirectoryPath, Field, field_validator, model_validator
from pydantic_settings import BaseSettings, NoDecode, SettingsConfigDict

DEFAULT_DB = Path("var") / "mountopt.sqlite"


class Settings(BaseSettings):
    model_config = SettingsConfigDict(env_prefix="MOUNTOPT_", extra="ignore")

    database_url: str | None = Field(
        default=None,
        validation_alias=AliasChoices("DATABASE_URL", "MOUNTOPT_DATABASE_URL"),
        description="SQLAlchemy URL; postgresql+psycopg://... selects PostgreSQL. Unset: SQLite at `db`.",
    )
    db: Path = Field(default=DEFAULT_DB, description="SQLite file of the embedded default")
    sqlite_busy_timeout_ms: int = Field(default=30_000, ge=0)

    max_body_bytes: int = Field(default=4 * 1024 * 1024, ge=1024)
    max_study_evaluations: int = Field(
        default=2_000_000, ge=1, description="limit of population × samples × generations"
    )
    max_queued_per_owner: int = Field(default=20, ge=1)
    max_gap_runs_per_owner: int = Field(default=4, ge=1, description="model-gap runs queued or running per owner")
    max_analyses_per_owner: int = Field(
        default=8, ge=1, description="sensitivity and what-if jobs queued or running per owner"
    )
    max_page_size: int = Field(default=200, ge=1)
    max_ride_steps: int = Field(
        default=10_000_000, ge=1000, description="integration time steps of one POST /api/ride scenario (all cases)"
    )
    submit_rate_limit: int = Field(
        default=30, ge=0, description="submissions per token per submit_rate_window_s (0: unlimited)"
    )
    submit_rate_window_s: float = Field(default=60.0, gt=0)

    heartbeat_interval_s: float = Field(default=5.0, gt=0)
    stale_timeout_s: float = Field(default=60.0, gt=0)
    worker_poll_s: float = Field(default=1.0, gt=0, description="idle worker's wait between claims")
    api_threads: int = Field(
        default=16, ge=1, le=1000, description="threads serving the API's blocking handlers (database reads)"
    )
    # The HTTP server (`mountopt serve`, uvicorn): docs/operations.md, "Server settings".
    keep_alive_s: float = Field(
        default=5.0, gt=0, le=3600, description="an idle keep-alive connection is closed after this many seconds"
    )
    backlog: int = Field(default=2048, ge=1, le=65535, description="connections the kernel queues before accept")
    max_connections: int | None = Field(
        default=None, ge=1, description="connections and requests at once past which new ones get 503 (unset: no limit)"
    )
    body_timeout_s: float = Field(
        default=30.0, gt=0, le=3600, description="the longest wait for the next part of a request body (408 past it)"
    )
    ride_workers: int = Field(
        default=1, ge=1, le=64, description="processes that run POST /api/ride scenarios (app/compute.py)"
    )
    max_pending_rides: int = Field(
        default=4, ge=1, le=1000, description="rides running or waiting at once per API process (429 past it)"
    )

    # API tokens: off in the single-user embedded default.
    auth: bool = Field(default=False, description="require bearer API tokens")
    default_owner: str = "local"

    # Cross-site guard (app/api/guard.py): comma-separated in the environment.
    allowed_hosts: Annotated[list[str], NoDecode] = Field(
        default_factory=list,
        description="Host names answered besides the bound address, localhost, 127.0.0.1 "
        "and [::1] (`*.example.org` matches subdomains, `*` any host)",
    )
    allowed_origins: Annotated[list[str], NoDecode] = Field(
        default_factory=list,
        description="origins (scheme://host[:port]) besides the server's own that may send state-changing requests",
    )

    examples_dir: DirectoryPath | None = Field(default=None, description="shipped examples (default: the package's)")

    @field_validator("allowed_hosts", "allowed_origins", mode="before")
    @classmethod
    def _comma_list(cls, value):  # noqa: ANN001, ANN206
        if isinstance(value, str):
            return [part.strip() for part in value.split(",") if part.strip()]
        return value

    @model_validator(mode="after")
    def _timeouts(self) -> "Settings":
        if self.stale_timeout_s <= self.heartbeat_interval_s:
            raise ValueError("stale_timeout_s must be larger than heartbeat_interval_s")
        return self

    @property
    def embedded(self) -> bool:
        """True for the embedded default (no DATABASE_URL): a local SQLite file."""
        return not self.database_url

    @property
    def url(self) -> str:
        """The SQLAlchemy URL in force."""
        if self.database_url:
            url = self.database_url
            # Plain postgres URLs (as compose files write them) mean psycopg 3 here.
            for prefix in ("postgres://", "postgresql://"):
                if url.startswith(prefix):
                    return "postgresql+psycopg://" + url[len(prefix) :]
            return url
        return f"sqlite:///{self.db}"

    def examples_path(self) -> Path:
        if self.examples_dir is not None:
            return self.examples_dir
        from solver.system_reference import EXAMPLES_DIR

        return Path(EXAMPLES_DIR)


@lru_cache(maxsize=1)
def get_settings() -> Settings:
    """The process-wide settings, read once from the environment."""
    return Settings()
