"""Engines and schema revisions.

- :func:`make_engine` builds the engine for a URL. SQLite files get WAL mode, a busy
  timeout and foreign keys on every connection (a ``connect`` event), and transactions are
  begun explicitly by SQLAlchemy (a ``begin`` event) so that a write transaction can be
  ``BEGIN IMMEDIATE``: pass ``execution_options(sqlite_begin="IMMEDIATE")``.
- Stored JSON (the generation records) is read with orjson, several times faster than the
  standard library on their long number arrays (:func:`read_json`).
- :func:`alembic_config`, :func:`upgrade`, :func:`current_revision`, :func:`head_revision`
  and :func:`check_at_head` manage the Alembic migrations in ``migrations/``.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import orjson
from sqlalchemy import Engine, create_engine, event
from sqlalchemy.engine import make_url


def _migrations_dir() -> Path:
    # Beside app/ in a checkout and in site-packages alike; else wherever `migrations` imports from.
    beside = Path(__file__).resolve().parent.parent / "migrations"
    if (beside / "env.py").is_file():
        return beside
    import migrations

    for entry in getattr(migrations, "__path__", []):
        if (Path(entry) / "env.py").is_file():
            return Path(entry)
    raise RuntimeError("the mountopt migrations (migrations/env.py) are not installed")


MIGRATIONS_DIR = _migrations_dir()


class DatabaseNotAtHead(RuntimeError):
    """The database schema is older (or newer) than this code; says what to run."""


POOL = dict(pool_size=10, max_overflow=20, pool_timeout=30)


def read_json(text: str | bytes) -> Any:
    """A stored JSON value: orjson, or the standard library for what orjson refuses (NaN and
    Infinity, which this code never writes: storage.json_safe stores them as null)."""
    try:
        return orjson.loads(text)
    except orjson.JSONDecodeError:
        return json.loads(text)


def make_engine(url: str, *, busy_timeout_ms: int = 30_000, echo: bool = False) -> Engine:
    """An engine for ``url``; a SQLite file's parent directory is created if missing.

    The pool holds 10 connections (30 at most), more than the API's worker threads
    (``api_threads``) plus the embedded workers, so a request never waits for a connection.
    PostgreSQL connections are checked before use (``pool_pre_ping``): after a server
    restart the dead ones are replaced instead of failing the next statement.
    """
    parsed = make_url(url)
    if parsed.get_backend_name() == "sqlite":
        database = parsed.database
        if database and database != ":memory:" and not database.startswith("file:"):
            Path(database).expanduser().parent.mkdir(parents=True, exist_ok=True)
        engine = create_engine(
            url,
            echo=echo,
            json_deserializer=read_json,
            connect_args={"check_same_thread": False, "timeout": busy_timeout_ms / 1000},
            **(POOL if database and database != ":memory:" else {}),
        )
        _sqlite_events(engine, busy_timeout_ms)
        return engine
    return create_engine(url, echo=echo, json_deserializer=read_json, pool_pre_ping=True, **POOL)


def _sqlite_events(engine: Engine, busy_timeout_ms: int) -> None:
    @event.listens_for(engine, "connect")
    def _on_connect(dbapi_connection, _record):  # noqa: ANN001
        # Let SQLAlchemy emit BEGIN itself (see _on_begin) instead of pysqlite's implicit one.
        dbapi_connection.isolation_level = None
        cursor = dbapi_connection.cursor()
        cursor.execute("PRAGMA journal_mode=WAL")
        cursor.execute(f"PRAGMA busy_timeout={int(busy_timeout_ms)}")
        cursor.execute("PRAGMA foreign_keys=ON")
        cursor.execute("PRAGMA synchronous=NORMAL")
        cursor.close()

    @event.listens_for(engine, "begin")
    def _on_begin(conn):  # noqa: ANN001
        mode = conn.get_execution_options().get("sqlite_begin", "")
        if mode not in ("", "DEFERRED", "IMMEDIATE", "EXCLUSIVE"):
            raise ValueError(f"sqlite_begin: {mode!r}")
        conn.exec_driver_sql(f"BEGIN {mode}".strip())


# ----------------------------------------------------------------------------- migrations


def alembic_config(url: str | None = None):
    """An Alembic Config pointing at the packaged ``migrations/`` (no alembic.ini needed)."""
    from alembic.config import Config

    cfg = Config(str(MIGRATIONS_DIR / "alembic.ini"))
    cfg.set_main_option("script_location", str(MIGRATIONS_DIR))
    if url is not None:
        cfg.set_main_option("sqlalchemy.url", url.replace("%", "%%"))
    return cfg


def head_revision() -> str:
    from alembic.script import ScriptDirectory

    heads = ScriptDirectory.from_config(alembic_config()).get_heads()
    if len(heads) != 1:
        raise RuntimeError(f"migrations: expected one head, found {heads}")
    return heads[0]


def current_revision(engine: Engine) -> str | None:
    """The revision stamped in the database, or None for an empty (unmigrated) one."""
    from alembic.runtime.migration import MigrationContext

    with engine.connect() as conn:
        return MigrationContext.configure(conn).get_current_revision()


def upgrade(engine: Engine, revision: str = "head") -> None:
    """Apply the migrations up to ``revision`` on the database of ``engine``."""
    from alembic import command

    cfg = alembic_config(engine.url.render_as_string(hide_password=False))
    with engine.begin() as conn:
        cfg.attributes["connection"] = conn
        command.upgrade(cfg, revision)


def check_at_head(engine: Engine) -> None:
    """Raise DatabaseNotAtHead, with the command to run, unless the schema is at head."""
    current, head = current_revision(engine), head_revision()
    if current != head:
        where = engine.url.render_as_string(hide_password=True)
        have = "no mountopt tables (an empty database)" if current is None else f"revision {current}"
        raise DatabaseNotAtHead(
            f"the database {where} has {have}, but this mountopt needs revision {head}: "
            f"run `mountopt db upgrade` (with the same DATABASE_URL) first"
        )
