"""schemathesis against the app's own OpenAPI schema (in process, over ASGI).

Every operation is fuzzed with a bounded number of examples (``MOUNTOPT_FUZZ_EXAMPLES``,
default 25 per operation: a minute or two in CI) on a store that holds real data: one
succeeded study (with generations, a Pareto front and a checkpoint), one queued and one
failed. Asserted for every response: no 5xx (``not_a_server_error``), the status code is
documented, the content type and the body conform to the documented response schema.

A second test sends positive (schema-valid) bodies to the routes with a request body
(``MOUNTOPT_ACCEPTANCE_EXAMPLES``, default 12 per operation) and allows a 422 only for a rule
the published schema cannot carry (schemathesis's ST202, each refusal explained).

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
        # a shipped ride example (POST /api/ride {"example": ...}) runs for tens of seconds:
        # refused at its cost, so that every request stays within the client's timeout
        max_ride_steps=20_000,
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


# ---------------------------------------------------------------- positive-data acceptance
#
# A schema-valid body that the service refuses (schemathesis's ST202) is refused for a rule
# the published schema cannot carry, never for one it could: each 422 line of a schema-valid
# body must match one of these, the rules of docs/operations.md, "Rules the schema cannot
# carry". A line that matches none is a rule to publish (models/..., app/main._openapi).
ACCEPTANCE_EXAMPLES = int(os.environ.get("MOUNTOPT_ACCEPTANCE_EXAMPLES", "12"))
BODY_ROUTES = r"^/api/(studies(/validate|/\{study_id\}/(sensitivity|what-if))?|evaluate|ride|gap)$"
CANNOT_CARRY = {
    "physics of a rigid body (symmetric, positive definite, triangle inequality)": r"inertia\b.*(symmetric|positive "
    r"definite|principal moments|triangle inequality|did not converge)",
    "a direction of non-zero length": r"must be a non-zero direction",
    "perpendicular mount axes": r"axes: u and w are (parallel|not perpendicular)",
    "a stiffening force law (fmax >= k0·lmax)": r"fmax < k0\*lmax gives a softening law",
    "names unique in their list": r"duplicate name|is named twice|listed twice|each axis at most once",
    "one value below another": r"must be below the last|first speed .* must be below|must be < max|lower limit must "
    r"be below|needs start <= stop|must be shorter than simulation.duration|sweep\.rpm: must be strictly increasing",
    "one value per engine speed (the lengths of two lists)": r"^channels\[\d+\]\.(re|im|magnitude|noise_std): must "
    r"(have|be a number or) one value per rpm",
    "a phasor's modulus, of re and im together": r"^channels\[\d+\]\.(re|im): values up to .* are not a measured "
    r"phasor",
    "a name that must exist elsewhere in the document or the system": r"(no mount|no point|no mount, point or "
    r"suspension corner|unknown path|matches no parameter|names mount set|which mount_sets does not define|is "
    r"already a mount name|is a powertrain point|is a rod: use|is a rubber mount: use|is fitted on axis|must be "
    r"between 1 and \d+|names no scattered parameter|unknown field .* in the path|^channels\[\d+\]\.point: point .* is "
    r"on the (powertrain|chassis), not the)",
    "a design or a scatter that the system's own values bound": r"design_variables\[\d+\]|a scatter of",
    "mounts that carry the powertrain, and the physical checks": r"^system\.(?!name|notes)|^(mounts|powertrain|"
    r"chassis|engine|load_cases|points|suspension|effects)\b.*(singular|static|equilibri|working point|carry|"
    r"deflect|mode)",
    "a budget: a product of sizes": r"exceeds the (.* )?limit|more than [\d.e+,]+|time steps|GiB|integrations|samples per "
    r"track|at most \d+ mounts|too many locations \(at most \d+ points",
    "a frequency that the time step must resolve": r"is not below fs/2",
    "a road speed from engine speed and gear": r"km/h at operating\.rpm",
    "a fitted curve finite over the frequencies": r"parameters missing or invalid for form|K\(w\) must be in",
    "an integer written with a decimal point (JSON Schema's integer admits 2.0)": r"must be (an integer|a "
    r"non-negative integer|1 or 2|a valid integer)|design: must be 'nominal' or a design number",
    "a stored study's final front": r"design .*Pareto front|has no final front|final Pareto front of study \d+ has",
    "the errors past the first 100, counted": r"^(system: )?\(top level\): .*\d+ more errors not shown$",
    "a run whose numbers overflow the integration": r"^simulation: the run failed",
}


def _unexplained(lines: list[str]) -> list[str]:
    import re

    rules = [re.compile(p) for p in CANNOT_CARRY.values()]
    return [line for line in lines if not any(rule.search(line) for rule in rules)]


def _schema_valid(case) -> bool:
    """``case``'s body is valid against its published schema, by schemathesis's own validator
    (its generator reads ``\\p{C}`` more loosely and draws a few characters the schema refuses)."""
    import jsonschema_rs

    openapi = APP.openapi()
    body = openapi["paths"][case.operation.path]["post"]["requestBody"]["content"]["application/json"]["schema"]
    return jsonschema_rs.validator_for({**body, "components": openapi["components"]}).is_valid(case.body)


acceptance = schemathesis.openapi.from_asgi("/openapi.json", APP).include(path_regex=BODY_ROUTES, method="POST")
acceptance.config.generation.update(modes=[schemathesis.GenerationMode.POSITIVE])


@acceptance.parametrize()
@settings(
    max_examples=ACCEPTANCE_EXAMPLES,
    deadline=None,
    derandomize=True,
    database=None,
    suppress_health_check=list(HealthCheck),
)
def test_a_schema_valid_body_is_refused_only_for_a_rule_no_schema_can_carry(case):
    """schemathesis's positive-data acceptance (ST202), each refusal explained: a schema-valid
    body gets a 2xx, or 401/404/409/429 (a study that does not exist, a full queue), or a 422
    whose every line is a rule of CANNOT_CARRY."""
    response = case.call()
    case.validate_response(response, checks=[not_a_server_error])
    if response.status_code == 422 and _schema_valid(case):
        lines = response.json()["errors"]
        assert _unexplained(lines) == [], f"{case.operation.label}: schema-valid body refused for {lines}"
    elif response.status_code != 422:
        assert response.status_code < 300 or response.status_code in (401, 404, 409, 413, 429), response.text
