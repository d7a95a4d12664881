"""schemathesis against the app's own OpenAPI schema (in process, over ASGI).

Every operation is fuzzed with a bounded number of examples (``MOUNTOPT_FUZZ_EXAMPLES``,
default 25 per operation: a minute or two in CI) on a store that holds real data: one
succeeded study (with generations, a Pareto front and a checkpoint), one queued and one
failed. Asserted for every response: no 5xx (``not_a_server_error``), the status code is
documented, the content type and the body conform to the documented response schema.

Generation is deterministic (``derandomize``), so a failure reproduces.
"""

from __future__ import annotations

import os

import pytest
from hypothesis import HealthCheck, settings

import schemathesis  # in the test extras: a broken install fails here instead of skipping
from schemathesis.checks import not_a_server_error
from schemathesis.core.failures import FailureGroup
from schemathesis.specs.openapi.checks import (
    content_type_conformance,
    response_schema_conformance,
    status_code_conformance,
)

EXAMPLES = int(os.environ.get("MOUNTOPT_FUZZ_EXAMPLES", "25"))
CONFORMANCE = [status_code_conformance, content_type_conformance, response_schema_conformance]
# Routers written elsewhere (app/api/routes/gap.py, ...): a 5xx fails here as for every other
# operation, but a documentation mismatch is reported as an expected failure (XFAIL, with
# the finding) for their owners to fix, instead of failing the service's suite.
FOREIGN_TAGS: set[str] = set()


def _make_app():
    """The app on a fresh temporary SQLite store (made at import: the schema is loaded from it)."""
    import tempfile
    from pathlib import Path

    from app.main import create_app
    from app.settings import Settings

    _TMP["dir"] = tempfile.TemporaryDirectory(prefix="mountopt-fuzz-")
    s = Settings(
        db=Path(_TMP["dir"].name) / "fuzz.sqlite",
        database_url=None,
        submit_rate_limit=0,
        max_queued_per_owner=10_000,
        max_study_evaluations=20_000,
        heartbeat_interval_s=0.2,
        stale_timeout_s=5,
    )
    return create_app(s, reaper=False)


_TMP: dict = {}
APP = _make_app()
schema = schemathesis.openapi.from_asgi("/openapi.json", APP)


@pytest.fixture(scope="module", autouse=True)
def seeded():
    """Real data to read: a succeeded study (generations, front, checkpoint), a failed one, a queued one."""
    from solver.study import load_study

    from app.worker import Worker

    from .service_helpers import api_study

    storage, s = APP.state.storage, APP.state.settings
    spec = load_study(api_study(population=8, generations=2), base_dir=s.examples_path()).to_json()
    spec["uncertainty"]["samples"] = 2
    spec["settings"]["reevaluation_samples"] = 4
    done = storage.create_study(spec, name="fuzz: succeeded", owner="local", generations_total=2).id
    Worker(storage, s, worker_id="fuzz").run_once()
    assert storage.get_study(done).status == "succeeded", storage.get_study(done).error
    failed = storage.create_study(spec, name="fuzz: failed", owner="local", generations_total=2).id
    assert storage.claim("fuzz").id == failed
    storage.fail(failed, "fuzz", "evaluating generation 0: RuntimeError: seeded failure")
    storage.create_study(spec, name="fuzz: queued", owner="local", generations_total=2)
    yield
    storage.dispose()


@schema.parametrize()
@settings(
    max_examples=EXAMPLES, deadline=None, derandomize=True, database=None, suppress_health_check=list(HealthCheck)
)
def test_api_conforms_to_its_schema(case):
    response = case.call()
    case.validate_response(response, checks=[not_a_server_error])
    if set(case.operation.tags or ()) & FOREIGN_TAGS:
        try:
            case.validate_response(response, checks=CONFORMANCE)
        except (AssertionError, FailureGroup) as exc:
            pytest.xfail(f"{case.operation.label} does not conform to its documented responses: {exc}")
        return
    case.validate_response(response, checks=CONFORMANCE)
