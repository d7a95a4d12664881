"""Alembic migrations: no drift from the ORM, upgrades from the first revision, refusal."""

from __future__ import annotations

import datetime as dt
import os
import subprocess
import sys
from pathlib import Path

import pytest
from alembic.autogenerate import compare_metadata
from alembic.runtime.migration import MigrationContext
from sqlalchemy import inspect, text

from app.db import DatabaseNotAtHead, check_at_head, current_revision, head_revision, make_engine, upgrade
from app.orm import Base
from app.settings import Settings

ROOT = Path(__file__).resolve().parent.parent


def test_there_are_at_least_two_revisions():
    from alembic.script import ScriptDirectory

    from app.db import alembic_config

    revisions = list(ScriptDirectory.from_config(alembic_config()).walk_revisions())
    assert len(revisions) >= 2 and head_revision() == revisions[0].revision


def test_fresh_upgrade_matches_the_orm(db_url):
    engine = make_engine(db_url)
    try:
        upgrade(engine)
        with engine.connect() as conn:
            diff = compare_metadata(MigrationContext.configure(conn, opts={"compare_type": True}), Base.metadata)
        assert diff == [], diff
        check_at_head(engine)
    finally:
        engine.dispose()


def test_upgrade_from_the_first_revision_keeps_data(db_url):
    engine = make_engine(db_url)
    try:
        upgrade(engine, "0001")
        assert current_revision(engine) == "0001"
        assert "api_tokens" not in inspect(engine).get_table_names()
        now = dt.datetime(2026, 1, 1, 12, 0, 0)
        with engine.begin() as conn:
            conn.execute(
                text(
                    "INSERT INTO studies (name, owner, spec, status, progress, generations_total, generations_done, "
                    "n_evals, cancel_requested, attempts, created_at, updated_at) VALUES "
                    "('old', 'local', '{\"a\": 1}', 'queued', 0.0, 3, 0, 0, false, 0, :t, :t)"
                ),
                {"t": now},
            )
        with pytest.raises(DatabaseNotAtHead, match="mountopt db upgrade"):
            check_at_head(engine)
        upgrade(engine)
        assert current_revision(engine) == head_revision()
        assert "api_tokens" in inspect(engine).get_table_names()
        assert "ix_studies_owner_status" in {i["name"] for i in inspect(engine).get_indexes("studies")}

        from app.storage import Storage

        store = Storage(engine)
        (row,), total = store.list_studies()
        assert total == 1 and row.name == "old" and row.spec == {"a": 1}
        assert store.claim("w").id == row.id  # the old row works with the new code
    finally:
        engine.dispose()


def test_the_app_refuses_a_database_not_at_head(tmp_path):
    from app.main import create_app

    url = f"sqlite:///{tmp_path / 'old.sqlite'}"
    engine = make_engine(url)
    upgrade(engine, "0001")
    engine.dispose()
    with pytest.raises(DatabaseNotAtHead) as info:
        create_app(Settings(database_url=url), reaper=False)  # not the embedded default
    assert "0001" in str(info.value) and "mountopt db upgrade" in str(info.value)
    with pytest.raises(DatabaseNotAtHead, match="empty database"):
        create_app(Settings(database_url=f"sqlite:///{tmp_path / 'empty.sqlite'}"), reaper=False)


def test_the_embedded_default_upgrades_itself(tmp_path):
    from app.main import create_app

    db = tmp_path / "embedded.sqlite"
    engine = make_engine(f"sqlite:///{db}")
    upgrade(engine, "0001")
    engine.dispose()
    app = create_app(Settings(db=db, database_url=None), reaper=False)
    assert current_revision(app.state.storage.engine) == head_revision()
    app.state.storage.dispose()


def test_sqlite_runs_in_wal_mode_with_a_busy_timeout(tmp_path):
    engine = make_engine(f"sqlite:///{tmp_path / 'wal.sqlite'}", busy_timeout_ms=1234)
    with engine.connect() as conn:
        assert conn.exec_driver_sql("PRAGMA journal_mode").scalar() == "wal"
        assert conn.exec_driver_sql("PRAGMA busy_timeout").scalar() == 1234
        assert conn.exec_driver_sql("PRAGMA foreign_keys").scalar() == 1
    engine.dispose()


def test_db_upgrade_command(tmp_path):
    db = tmp_path / "cli.sqlite"
    run = [sys.executable, "-m", "app.cli_service", "db"]
    env = {k: v for k, v in os.environ.items() if k not in ("DATABASE_URL", "MOUNTOPT_DATABASE_URL")}
    out = subprocess.run(
        run + ["upgrade", "--db", str(db)], cwd=tmp_path, capture_output=True, text=True, check=True, env=env
    )
    assert "empty -> " + head_revision() in out.stdout
    out = subprocess.run(
        run + ["current", "--db", str(db)], cwd=tmp_path, capture_output=True, text=True, check=True, env=env
    )
    assert "at head" in out.stdout


def test_0005_adds_the_analyses_of_existing_studies_and_drops_them_on_downgrade(db_url):
    """A study stored at 0004 gets sensitivity and what-if jobs after the upgrade; its jobs go
    with it when it is deleted; the downgrade removes only the new table."""
    from alembic import command

    from app.analysis_storage import AnalysisStore
    from app.db import alembic_config
    from app.storage import NotFound, Storage

    engine = make_engine(db_url)
    try:
        upgrade(engine, "0004")
        assert "analyses" not in inspect(engine).get_table_names()
        store = Storage(engine)
        sid = store.create_study({"a": 1}, name="old", owner="ann", generations_total=1).id
        upgrade(engine)
        assert current_revision(engine) == head_revision()
        jobs = AnalysisStore(store)
        job = jobs.create(
            "what-if", sid, owner="ann", design={"source": "nominal"}, x=None, options={"samples": 2, "scales": []}
        )
        assert jobs.claim("w").id == job.id
        jobs.finish(job.id, "w", {"format": "mountopt.what-if/1", "nan": float("nan")})
        assert jobs.get(job.id, study_id=sid, kind="what-if").result == {"format": "mountopt.what-if/1", "nan": None}
        store.delete_study(sid)
        with pytest.raises(NotFound):
            jobs.get(job.id)
        with engine.begin() as conn:
            config = alembic_config(engine.url.render_as_string(hide_password=False))
            config.attributes["connection"] = conn
            command.downgrade(config, "0004")
        assert current_revision(engine) == "0004"
        assert "analyses" not in inspect(engine).get_table_names()
        assert "deleted_studies" in inspect(engine).get_table_names()
    finally:
        engine.dispose()
