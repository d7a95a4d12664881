"""Shared fixtures: throwaway databases on SQLite and PostgreSQL, the API client, a small study.

``db_url`` is parametrised over a SQLite file and the real PostgreSQL server; each test
gets its own fresh database (``CREATE DATABASE mt_<random>``), dropped afterwards.
PostgreSQL is found at ``DATABASE_URL_TEST`` or ``postgresql+psycopg://postgres@127.0.0.1:5432/test``.
Without it the PostgreSQL cases skip, unless ``MOUNTOPT_REQUIRE_POSTGRES=1`` (CI), where
they fail.
"""

from __future__ import annotations

import importlib.util
import os
import uuid

import pytest

PG_ADMIN_URL = os.environ.get("DATABASE_URL_TEST", "postgresql+psycopg://postgres@127.0.0.1:5432/test")

# The service tests run the solver. A missing or renamed solver module is an error of the
# whole run (collection fails), never a silent skip of every test that needs it.
_SOLVER = ("solver.study", "solver.runner", "solver.details")
_missing = [m for m in _SOLVER if importlib.util.find_spec(m) is None]
if _missing:
    raise ImportError(f"the service tests need {', '.join(_missing)}, which cannot be found")
#: Marks a test that runs the solver (select or deselect them with ``-m solver``).
requires_solver = pytest.mark.solver


def _require_postgres() -> bool:
    return os.environ.get("MOUNTOPT_REQUIRE_POSTGRES", "") not in ("", "0", "false", "no")


def _pg_admin_conninfo() -> str:
    from sqlalchemy.engine import make_url

    url = make_url(PG_ADMIN_URL)
    return url.set(drivername="postgresql").render_as_string(hide_password=False)


@pytest.fixture(scope="session")
def postgres_available() -> bool:
    try:
        import psycopg

        with psycopg.connect(_pg_admin_conninfo(), connect_timeout=3):
            return True
    except Exception as exc:  # noqa: BLE001
        if _require_postgres():
            pytest.fail(
                f"PostgreSQL is required (MOUNTOPT_REQUIRE_POSTGRES=1) but unreachable at {PG_ADMIN_URL}: {exc}"
            )
        return False


@pytest.fixture
def pg_url(postgres_available):
    """A fresh PostgreSQL database for one test; dropped afterwards."""
    if not postgres_available:
        pytest.skip(f"PostgreSQL not reachable at {PG_ADMIN_URL}")
    import psycopg
    from sqlalchemy.engine import make_url

    name = f"mt_{uuid.uuid4().hex[:12]}"
    with psycopg.connect(_pg_admin_conninfo(), autocommit=True) as conn:
        conn.execute(f'CREATE DATABASE "{name}"')
    url = make_url(PG_ADMIN_URL).set(drivername="postgresql+psycopg", database=name)
    try:
        yield url.render_as_string(hide_password=False)
    finally:
        with psycopg.connect(_pg_admin_conninfo(), autocommit=True) as conn:
            conn.execute(f'DROP DATABASE IF EXISTS "{name}" WITH (FORCE)')


@pytest.fixture
def sqlite_url(tmp_path):
    return f"sqlite:///{tmp_path / 'mountopt.sqlite'}"


@pytest.fixture(params=["sqlite", pytest.param("postgres", marks=pytest.mark.postgres)])
def db_url(request):
    """A fresh, empty database URL: a SQLite file, then the real PostgreSQL."""
    if request.param == "sqlite":
        return request.getfixturevalue("sqlite_url")
    return request.getfixturevalue("pg_url")


@pytest.fixture
def storage(db_url):
    """A Storage on a fresh database migrated to head."""
    from app.db import make_engine, upgrade
    from app.storage import Storage

    engine = make_engine(db_url)
    upgrade(engine)
    store = Storage(engine)
    yield store
    engine.dispose()


@pytest.fixture
def client(tmp_path):
    """The API on a fresh SQLite file: auth off, no embedded worker. A module that needs
    other settings defines its own ``client`` with :func:`tests.service_helpers.make_client`."""
    from .service_helpers import make_client

    with make_client(tmp_path) as c:
        yield c


@pytest.fixture
def small_study() -> dict:
    """The shipped study at an API-test budget (:func:`tests.service_helpers.api_study`)."""
    from .service_helpers import api_study

    return api_study()


def at_once(db_url: str, n: int, work) -> list:
    """``work(storage, i)`` in ``n`` threads released together, each on a Storage of its own
    engine and pool (as separate processes would be); their results (an exception raised by
    ``work`` is returned in its place)."""
    import threading

    from app.db import make_engine
    from app.storage import Storage

    results: list = [None] * n
    barrier = threading.Barrier(n)

    def run(i: int) -> None:
        engine = make_engine(db_url)
        try:
            store = Storage(engine)
            barrier.wait()
            results[i] = work(store, i)
        except Exception as exc:  # noqa: BLE001 - handed back to the test
            results[i] = exc
        finally:
            engine.dispose()

    threads = [threading.Thread(target=run, args=(i,)) for i in range(n)]
    for t in threads:
        t.start()
    for t in threads:
        t.join(30)
    return results
