"""A database that can be read but not written: /healthz says so (503 with the reason), and
writes say that retrying will not help, on SQLite (an immutable file) and PostgreSQL (a
read-only database)."""

from __future__ import annotations

import json
import shutil
import subprocess

import pytest
from fastapi.testclient import TestClient

from app.main import create_app
from app.settings import Settings

from .service_helpers import api_study

JSON = {"content-type": "application/json"}


def _check_refused_plainly(client: TestClient) -> None:
    health = client.get("/healthz")
    assert health.status_code == 503, health.text
    detail = health.json()["detail"]
    assert "cannot be written" in detail and "retrying will not help" in detail, detail
    r = client.post("/api/studies", content=json.dumps(api_study()), headers=JSON)
    assert r.status_code == 503, r.text
    assert "retrying will not help" in r.json()["detail"] and "try again" not in r.json()["detail"]
    assert client.get("/api/studies").status_code == 200  # reads still work


@pytest.mark.skipif(shutil.which("chattr") is None, reason="needs chattr")
def test_an_immutable_sqlite_file(tmp_path):
    db = tmp_path / "ro.sqlite"
    settings = Settings(db=db, database_url=None)
    with TestClient(create_app(settings, reaper=False), raise_server_exceptions=False) as client:
        assert client.get("/healthz").status_code == 200
    for suffix in ("-wal", "-shm"):
        (tmp_path / f"ro.sqlite{suffix}").unlink(missing_ok=True)
    if subprocess.run(["chattr", "+i", str(db)], capture_output=True).returncode != 0:
        pytest.skip("chattr +i is not supported here")
    try:
        with TestClient(create_app(settings, reaper=False), raise_server_exceptions=False) as client:
            _check_refused_plainly(client)
    finally:
        subprocess.run(["chattr", "-i", str(db)], check=True)


@pytest.mark.postgres
def test_a_read_only_postgres_database(pg_url, tmp_path):
    import psycopg
    from sqlalchemy.engine import make_url

    settings = Settings(db=tmp_path / "unused.sqlite", database_url=pg_url)
    with TestClient(create_app(settings, reaper=False, upgrade=True), raise_server_exceptions=False) as client:
        assert client.get("/healthz").status_code == 200
    url = make_url(pg_url)
    with psycopg.connect(url.set(drivername="postgresql").render_as_string(hide_password=False), autocommit=True) as c:
        c.execute(f'ALTER DATABASE "{url.database}" SET default_transaction_read_only = on')
    with TestClient(create_app(settings, reaper=False), raise_server_exceptions=False) as client:
        _check_refused_plainly(client)
