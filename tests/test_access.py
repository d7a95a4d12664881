"""Access control with bearer API tokens, on SQLite and PostgreSQL.

401 without a (valid) token, 403 for a write with a read-only token, 404 for another
owner's study, tokens hashed at rest (checked on the database row), the queued quota and
the submission rate limit per token, and auth off (the single-user default).
"""

from __future__ import annotations

import hashlib
import os
import subprocess
import sys
from pathlib import Path

import pytest
from fastapi.testclient import TestClient
from sqlalchemy import text

from app.db import make_engine, upgrade
from app.gap_storage import GapRunStore
from app.storage import Storage

from .conftest import requires_solver
from .service_helpers import make_client

ROOT = Path(__file__).resolve().parent.parent


def _client(db_url: str, **settings) -> TestClient:
    return make_client(db_url, upgrade=True, **{"auth": True, **settings})


def bearer(token: str) -> dict[str, str]:
    return {"authorization": f"Bearer {token}"}


@pytest.fixture
def client(db_url):
    with _client(db_url, max_queued_per_owner=2, submit_rate_limit=4, submit_rate_window_s=60) as c:
        yield c


@pytest.fixture
def tokens(client):
    storage: Storage = client.app.state.storage
    return {
        "ann": storage.create_token("ann"),
        "bob": storage.create_token("bob"),
        "reader": storage.create_token("reader", read_only=True),
    }


def _study_of(client, owner: str) -> int:
    storage: Storage = client.app.state.storage
    return storage.create_study(
        {"name": f"{owner}'s", "design_variables": []}, name=f"{owner}'s", owner=owner, generations_total=2
    ).id


STUDY_READS = [
    "",
    "/spec",
    "/generations",
    "/generations?summary=true",
    "/pareto",
    "/export.csv",
    "/export.json",
    "/designs/0",
]


def test_401_without_or_with_a_bad_token(client, tokens, small_study):
    sid = _study_of(client, "ann")
    for headers in (
        {},
        {"authorization": "Bearer"},
        {"authorization": "Basic YW5uOnB3"},
        bearer("mt_not-a-token"),
        bearer(tokens["ann"] + "x"),
    ):
        r = client.get("/api/studies", headers=headers)
        assert r.status_code == 401, (headers, r.text)
        assert r.headers["www-authenticate"] == "Bearer"
        for suffix in STUDY_READS:
            assert client.get(f"/api/studies/{sid}{suffix}", headers=headers).status_code == 401
        assert client.post("/api/studies", json=small_study, headers=headers).status_code == 401
        assert client.post(f"/api/studies/{sid}/cancel", headers=headers).status_code == 401
        assert client.delete(f"/api/studies/{sid}", headers=headers).status_code == 401
        assert client.post("/api/evaluate", json={"system": "fwd-diesel-i4.json"}, headers=headers).status_code == 401
    assert client.get("/healthz").status_code == 200  # liveness probes need no token
    assert client.get(f"/api/studies/{sid}", headers=bearer(tokens["ann"])).status_code == 200


def test_a_revoked_token_is_refused_at_once(client, tokens):
    assert client.get("/api/studies", headers=bearer(tokens["bob"])).status_code == 200
    assert client.app.state.storage.revoke_token("bob")
    assert client.get("/api/studies", headers=bearer(tokens["bob"])).status_code == 401


@requires_solver
def test_403_for_writes_with_a_read_only_token(client, tokens, small_study):
    ro = bearer(tokens["reader"])
    assert client.post("/api/studies", json=small_study, headers=ro).status_code == 403
    own = _study_of(client, "reader")  # even its own studies (made by an admin) are read-only to it
    assert client.get(f"/api/studies/{own}", headers=ro).status_code == 200
    assert client.post(f"/api/studies/{own}/cancel", headers=ro).status_code == 403
    assert client.delete(f"/api/studies/{own}", headers=ro).status_code == 403
    assert client.get(f"/api/studies/{own}", headers=ro).json()["status"] == "queued"  # nothing happened
    assert client.get("/api/studies", headers=ro).status_code == 200
    assert client.post("/api/studies", json=small_study, headers=bearer(tokens["ann"])).status_code == 201


def test_404_for_another_owners_study(client, tokens):
    ann, bob = bearer(tokens["ann"]), bearer(tokens["bob"])
    sid = _study_of(client, "ann")
    for suffix in STUDY_READS:
        r = client.get(f"/api/studies/{sid}{suffix}", headers=bob)
        assert r.status_code == 404, (suffix, r.text)
        assert "ann" not in r.text
    assert client.post(f"/api/studies/{sid}/cancel", headers=bob).status_code == 404
    assert client.delete(f"/api/studies/{sid}", headers=bob).status_code == 404
    assert client.get("/api/studies", headers=bob).json()["total"] == 0  # not even listed
    # the same answer as for a study that does not exist: no probing for ids
    missing = client.get(f"/api/studies/{sid + 1000}", headers=bob)
    assert missing.status_code == 404
    assert client.get(f"/api/studies/{sid}", headers=ann).status_code == 200
    page = client.get("/api/studies", headers=ann).json()
    assert page["total"] == 1 and page["items"][0]["owner"] == "ann"
    assert client.post(f"/api/studies/{sid}/cancel", headers=ann).status_code == 202


GAP_EXAMPLE = {"example": "compact-inertia"}


@requires_solver
def test_model_gap_runs_and_ride_need_a_token_and_belong_to_it(client, tokens):
    """The feature routers honour auth as the study API does (docs/operations.md, Access)."""
    ann, bob, ro = bearer(tokens["ann"]), bearer(tokens["bob"]), bearer(tokens["reader"])
    for headers in ({}, bearer("mt_not-a-token")):
        assert client.post("/api/gap", json=GAP_EXAMPLE, headers=headers).status_code == 401
        assert client.get("/api/gap", headers=headers).status_code == 401
        assert (
            client.post("/api/ride", json={"example": "ride-seed000-quarter-car.json"}, headers=headers).status_code
            == 401
        )
    assert client.post("/api/gap", json=GAP_EXAMPLE, headers=ro).status_code == 403
    assert client.get("/api/gap/examples").status_code == 200  # shipped files: public
    r = client.post("/api/gap", json=GAP_EXAMPLE, headers=ann)
    assert r.status_code == 202, r.text
    run_id = r.json()["id"]
    assert GapRunStore(client.app.state.storage).get(run_id).owner == "ann"
    for suffix in ("", "/report.html", "/system.json"):
        r = client.get(f"/api/gap/{run_id}{suffix}", headers=bob)
        assert r.status_code == 404 and "ann" not in r.text, suffix
    assert client.delete(f"/api/gap/{run_id}", headers=bob).status_code == 404
    assert client.get("/api/gap", headers=bob).json()["total"] == 0
    assert client.get("/api/gap", headers=ann).json()["items"][0]["id"] == run_id
    assert client.get(f"/api/gap/{run_id}", headers=ann).json()["status"] == "queued"  # no worker here
    assert client.delete(f"/api/gap/{run_id}", headers=ro).status_code == 403
    assert client.delete(f"/api/gap/{run_id}", headers=ann).status_code == 204


@requires_solver
def test_studies_belong_to_the_token_that_submitted_them(client, tokens, small_study):
    r = client.post("/api/studies", json=small_study, headers=bearer(tokens["ann"]))
    assert r.status_code == 201, r.text
    sid = r.json()["id"]
    assert client.app.state.storage.get_study(sid).owner == "ann"
    assert client.get(f"/api/studies/{sid}", headers=bearer(tokens["bob"])).status_code == 404


def test_tokens_are_hashed_at_rest(client, tokens):
    engine = client.app.state.storage.engine
    with engine.connect() as conn:
        rows = [dict(r._mapping) for r in conn.execute(text("SELECT * FROM api_tokens ORDER BY name"))]
    assert [r["name"] for r in rows] == ["ann", "bob", "reader"]
    for row in rows:
        raw = tokens[row["name"]]
        assert row["token_hash"] == hashlib.sha256(raw.encode()).hexdigest()
        dumped = repr(row)
        assert raw not in dumped and raw[3:] not in dumped and raw[3:20] not in dumped
    assert [bool(r["read_only"]) for r in rows] == [False, False, True]
    # and nowhere else in the database either
    with engine.connect() as conn:
        for table in ("studies", "generations", "pareto_designs", "checkpoints", "design_details"):
            for r in conn.execute(text(f"SELECT * FROM {table}")):
                assert all(t not in repr(tuple(r)) for t in tokens.values())


def test_token_cli_prints_the_token_once_and_stores_its_hash(db_url, tmp_path):
    env = {**os.environ, "DATABASE_URL": db_url}
    engine = make_engine(db_url)
    upgrade(engine)
    cmd = [sys.executable, "-m", "app.cli_service", "token"]
    out = subprocess.run(
        cmd + ["create", "--name", "ci", "--read-only"],
        env=env,
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert out.returncode == 0, out.stderr
    token = out.stdout.strip()
    assert token.startswith("mt_") and len(token) > 40 and "shown only this once" in out.stderr
    again = subprocess.run(
        cmd + ["create", "--name", "ci"], env=env, cwd=tmp_path, capture_output=True, text=True, timeout=60
    )
    assert again.returncode == 2 and "exists" in again.stderr
    listed = subprocess.run(cmd + ["list"], env=env, cwd=tmp_path, capture_output=True, text=True, timeout=60)
    assert "ci\tread-only" in listed.stdout and token not in listed.stdout
    with engine.connect() as conn:
        row = conn.execute(text("SELECT token_hash, read_only FROM api_tokens WHERE name = 'ci'")).one()
    assert row.token_hash == hashlib.sha256(token.encode()).hexdigest() and row.read_only
    found = Storage(engine).find_token(token)
    assert found is not None and found.name == "ci" and found.last_used_at is not None
    gone = subprocess.run(
        cmd + ["revoke", "--name", "ci"], env=env, cwd=tmp_path, capture_output=True, text=True, timeout=60
    )
    assert gone.returncode == 0 and Storage(engine).find_token(token) is None
    engine.dispose()


@requires_solver
def test_queued_quota_is_per_token(client, tokens, small_study):
    for name in ("ann", "bob"):
        for _ in range(2):
            assert client.post("/api/studies", json=small_study, headers=bearer(tokens[name])).status_code == 201
    r = client.post("/api/studies", json=small_study, headers=bearer(tokens["ann"]))
    assert r.status_code == 422 and "max_queued_per_owner" in r.text


@requires_solver
def test_submission_rate_limit_is_per_token_with_retry_after(client, tokens, small_study):
    ann = bearer(tokens["ann"])
    codes = [client.post("/api/studies", json={"bad": 1}, headers=ann).status_code for _ in range(4)]
    assert codes == [422] * 4  # invalid submissions count too: validating costs
    r = client.post("/api/studies", json=small_study, headers=ann)
    assert r.status_code == 429, r.text
    assert 1 <= int(r.headers["retry-after"]) <= 60
    assert "submit_rate_limit = 4" in r.text and "MOUNTOPT_SUBMIT_RATE_LIMIT" in r.text
    assert client.post("/api/studies", json=small_study, headers=bearer(tokens["bob"])).status_code == 201
    assert client.get("/api/studies", headers=ann).status_code == 200  # reads are not limited


def test_rate_limiter_window_slides():
    from app.api.limits import RateLimited, RateLimiter

    now = [0.0]
    limiter = RateLimiter(2, 10.0, clock=lambda: now[0])
    limiter.hit("a")
    now[0] = 4.0
    limiter.hit("a")
    with pytest.raises(RateLimited) as exc:
        limiter.hit("a")
    assert exc.value.retry_after == 6
    limiter.hit("b")
    now[0] = 10.5
    limiter.hit("a")  # the first hit left the window
    with pytest.raises(RateLimited):
        limiter.hit("a")
    RateLimiter(0, 1.0).hit("x")  # 0: unlimited


@requires_solver
def test_auth_off_is_the_single_user_default(tmp_path, small_study):
    with make_client(tmp_path, raise_server_exceptions=True) as c:
        r = c.post("/api/studies", json=small_study)
        assert r.status_code == 201
        sid = r.json()["id"]
        assert c.app.state.storage.get_study(sid).owner == "local"
        other = _study_of(c, "someone-else")  # e.g. made while auth was on: visible when off
        assert c.get(f"/api/studies/{other}").status_code == 200
        assert c.get("/api/studies").json()["total"] == 2
        assert c.delete(f"/api/studies/{other}").status_code == 204
