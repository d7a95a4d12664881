"""The FastAPI application factory.

``create_app(settings)`` opens the store, checks the schema revision (the embedded SQLite
default upgrades itself; any other database must be at head, or the app refuses to start
with the command to run), mounts the routers of ``app/api/routes/``, the OpenAPI docs at ``/docs``
and the browser viewer from ``app/web/`` at ``/`` when that directory exists (the mount comes
last, so every route above wins over a file of the same path). The lifespan starts
``workers`` embedded worker threads and a reaper thread that requeues stale studies.

For uvicorn: ``uvicorn --factory app.main:app_from_env`` (settings from the environment).
"""

from __future__ import annotations

import copy
import json
import logging
import threading
from contextlib import asynccontextmanager
from pathlib import Path
from typing import Any

from fastapi import FastAPI
from fastapi.openapi.utils import get_openapi
from fastapi.responses import RedirectResponse

from . import db
from .api.routes import api_router
from .api.limits import RateLimiter
from .api.errors import BodyLimitMiddleware, SafeJSONResponse, install_api_fallback, install_handlers
from .api.guard import CrossSiteGuard
from .api.head import HeadAsGetMiddleware
from .api.timing import ServerTimingMiddleware
from .api.schemas import ErrorResponse, EvaluateRequest, MessageResponse
from .analysis_storage import AnalysisStore
from .compute import ComputePool
from .settings import Settings, get_settings
from .gap_storage import GapRunStore
from .storage import Storage
from .worker import WorkerThread

log = logging.getLogger("mountopt.api")

WEB_DIR = Path(__file__).resolve().parent / "web"


def open_storage(settings: Settings, *, upgrade: bool | None = None) -> Storage:
    """The store of ``settings``; upgrades the schema when asked (default: embedded only)."""
    engine = db.make_engine(settings.url, busy_timeout_ms=settings.sqlite_busy_timeout_ms)
    try:
        if upgrade if upgrade is not None else settings.embedded:
            db.upgrade(engine)
        db.check_at_head(engine)
    except Exception:
        engine.dispose()
        raise
    return Storage(engine)


class _Reaper(threading.Thread):
    """Requeues studies, model-gap runs and analyses whose worker went silent, every heartbeat
    interval."""

    def __init__(self, storage: Storage, settings: Settings):
        super().__init__(name="stale-reaper", daemon=True)
        self.storage, self.settings, self.stop_event = storage, settings, threading.Event()

    def run(self) -> None:
        while not self.stop_event.wait(self.settings.heartbeat_interval_s):
            try:
                for sid in self.storage.requeue_stale(self.settings.stale_timeout_s):
                    log.warning("requeued stale study %s", sid)
                for run_id in GapRunStore(self.storage).requeue_stale(self.settings.stale_timeout_s):
                    log.warning("requeued stale model-gap run %s", run_id)
                for job_id in AnalysisStore(self.storage).requeue_stale(self.settings.stale_timeout_s):
                    log.warning("requeued stale analysis %s", job_id)
            except Exception:  # noqa: BLE001
                log.warning("stale requeue failed", exc_info=True)


def _openapi(app: FastAPI) -> dict[str, Any]:
    if app.openapi_schema:
        return app.openapi_schema
    # a copy: the steps below change it in place, and it holds the routes' own openapi_extra
    schema = copy.deepcopy(
        get_openapi(title=app.title, version=app.version, description=app.description, routes=app.routes)
    )
    components = schema.setdefault("components", {}).setdefault("schemas", {})
    from models.spec_fields import standard_bounds
    from models.system import SystemSpec
    from solver.gap.measurement import MeasurementFile
    from solver.study import StudySpec
    from solver.system_reference import shipped_systems

    from .api.routes.gap import GAP_EXAMPLE_REQUEST

    for model in (StudySpec, SystemSpec, MeasurementFile, EvaluateRequest, ErrorResponse, MessageResponse):
        s = model.model_json_schema(ref_template="#/components/schemas/{model}")
        for def_name, d in s.pop("$defs", {}).items():
            components.setdefault(def_name, d)
        components.setdefault(model.__name__, s)
    components["GapExampleRequest"] = copy.deepcopy(GAP_EXAMPLE_REQUEST)
    _publish_example_names(schema, app.state.settings.examples_path())
    # A system named by file name, or the whole document: published with the system's own
    # schema, not as any object (the validators refuse what the schema would let through).
    # The API reads no file but the shipped systems: their file names are all a name can be,
    # and a study's or a measurement's may leave out .json (solver/system_reference.py).
    shipped = shipped_systems(app.state.settings.examples_path())
    short = sorted({*shipped, *(n.removesuffix(".json") for n in shipped)})
    for owner, names in (("StudySpec", short), ("MeasurementFile", short), ("EvaluateRequest", shipped)):
        field = components[owner]["properties"]["system"]
        components[owner]["properties"]["system"] = {
            "anyOf": [{"type": "string", "enum": names}, {"$ref": "#/components/schemas/SystemSpec"}],
            **{k: v for k, v in field.items() if k in ("description", "title")},
        }
    standard_bounds(schema)
    _publish_text_rule(schema)
    _document_errors(schema)
    if '"#/components/schemas/HTTPValidationError"' not in json.dumps(schema["paths"]):
        for unused in ("HTTPValidationError", "ValidationError"):
            components.pop(unused, None)
    app.openapi_schema = schema
    return schema


def _publish_example_names(schema: dict[str, Any], folder: Path) -> None:
    """``{"example": name}`` of POST /api/gap and POST /api/ride: the names of the shipped
    examples are all the name can be (the schema is built once, from the folder as it is)."""
    from .api.routes.gap import example_names

    gap = schema["components"]["schemas"]["GapExampleRequest"]
    gap["properties"] = {"example": {**gap["properties"]["example"], "enum": example_names(folder)}}
    body = schema["paths"]["/api/ride"]["post"]["requestBody"]["content"]["application/json"]["schema"]
    for alternative in body["anyOf"]:
        if set(alternative.get("properties", {})) == {"example"}:
            alternative["properties"] = {
                "example": {"type": "string", "enum": sorted(p.name for p in folder.glob("ride-*.json"))}
            }


def _publish_text_rule(schema: dict[str, Any]) -> None:
    """Every string and object key of a request body keeps the text rule (models/text.py: no
    NUL), which the service checks over the whole document: give each string schema of the
    request bodies without a pattern of its own models.text.TEXT_PATTERN, and each object
    whose keys are free (a map) a ``propertyNames`` of it. Response schemas keep theirs."""
    from models.text import TEXT_PATTERN

    components = schema.get("components", {}).get("schemas", {})
    seen: set[str] = set()

    def walk(node: Any) -> None:
        if isinstance(node, list):
            for item in node:
                walk(item)
            return
        if not isinstance(node, dict):
            return
        ref = node.get("$ref")
        if isinstance(ref, str) and ref.startswith("#/components/schemas/"):
            name = ref.rsplit("/", 1)[1]
            if name not in seen and name in components:
                seen.add(name)
                walk(components[name])
        if node.get("type") == "string" and not {"pattern", "enum", "const"} & node.keys():
            node["pattern"] = TEXT_PATTERN
        free_keys = isinstance(node.get("additionalProperties"), dict) or (
            node.get("type") == "object" and "properties" not in node and node.get("additionalProperties") is not False
        )
        if free_keys and "pattern" not in node.get("propertyNames", {}):
            node["propertyNames"] = {**node.get("propertyNames", {}), "pattern": TEXT_PATTERN}
        for key, value in node.items():
            if key not in ("$ref", "propertyNames"):
                walk(value)

    for item in schema.get("paths", {}).values():
        for op in item.values():
            if isinstance(op, dict):
                walk(op.get("requestBody", {}).get("content", {}))


OWN_TAGS = {"studies", "evaluate", "examples", "health"}


def _document_errors(schema: dict[str, Any]) -> None:
    """Make every operation's error responses say what the handlers really send.

    FastAPI documents 422 as its own HTTPValidationError; the app-wide handler of request
    validation errors answers with ErrorResponse (field paths) instead. The operations of
    this package's routers send only that; other routers (ride, gap) may also send their own
    ``{"detail": [{"loc", "msg", "type"}]}``, so theirs documents both. Every operation may
    also answer 503 while the database is unreachable, and one with a body 413 past
    max_body_bytes.
    """
    ref = {"$ref": "#/components/schemas/ErrorResponse"}
    error = {"application/json": {"schema": ref}}
    message = {"application/json": {"schema": {"$ref": "#/components/schemas/MessageResponse"}}}
    for path, item in schema.get("paths", {}).items():
        for method, op in item.items():
            if not isinstance(op, dict) or "responses" not in op:
                continue
            responses = op["responses"]
            if "422" in responses:
                ours = set(op.get("tags", [])) & OWN_TAGS
                old = responses["422"].get("content", {}).get("application/json", {}).get("schema")
                if ours or not old:
                    responses["422"] = {"description": "invalid input, with field paths", "content": error}
                elif old != ref:
                    responses["422"] = {
                        "description": responses["422"].get("description", "invalid input"),
                        "content": {"application/json": {"schema": {"anyOf": [ref, old]}}},
                    }
            if "requestBody" in op:
                responses.setdefault("413", {"description": "request body too large", "content": error})
                responses.setdefault("415", {"description": "the body is not application/json", "content": error})
            responses.setdefault("503", {"description": "the database is unavailable; try again", "content": message})


def create_app(
    settings: Settings | None = None,
    *,
    storage: Storage | None = None,
    workers: int = 0,
    upgrade: bool | None = None,
    reaper: bool = True,
    worker_kwargs: dict[str, Any] | None = None,
) -> FastAPI:
    """The API app. Raises app.db.DatabaseNotAtHead on a database that is not at head."""
    settings = settings or get_settings()
    own_storage = storage is None
    store = storage or open_storage(settings, upgrade=upgrade)

    @asynccontextmanager
    async def lifespan(app: FastAPI):
        # Few threads for the blocking handlers: under load 40 threads fighting for the GIL
        # (and the connection pool) serve fewer requests, later, than 16.
        import anyio.to_thread

        anyio.to_thread.current_default_thread_limiter().total_tokens = settings.api_threads
        threads: list[threading.Thread] = []
        if reaper:
            threads.append(_Reaper(store, settings))
        threads += [WorkerThread(store, settings, **(worker_kwargs or {})) for _ in range(workers)]
        for t in threads:
            t.start()
        app.state.threads = threads
        try:
            yield
        finally:
            for t in threads:
                if isinstance(t, WorkerThread):
                    t.worker.stop()
                else:
                    t.stop_event.set()
            for t in threads:
                t.join(timeout=30)
            app.state.compute.shutdown()
            if own_storage:
                store.dispose()

    app = FastAPI(
        title="mountopt",
        version="0.1.0",
        lifespan=lifespan,
        default_response_class=SafeJSONResponse,
        docs_url=None,
        redoc_url=None,  # FastAPI's pages load their scripts from a CDN: served locally below
        description="Robust engine-mount design: submit NSGA-II studies with Monte Carlo objectives, follow "
        "them, and read their Pareto fronts. Bad input gets 422 (or 413) with field paths.",
    )
    app.state.settings = settings
    app.state.storage = store
    app.state.submit_limiter = RateLimiter(settings.submit_rate_limit, settings.submit_rate_window_s)
    app.state.compute = ComputePool(settings.ride_workers, settings.max_pending_rides)
    install_handlers(app)
    app.add_middleware(BodyLimitMiddleware, limit=settings.max_body_bytes, timeout_s=settings.body_timeout_s)
    app.add_middleware(HeadAsGetMiddleware)
    app.add_middleware(CrossSiteGuard, allowed_hosts=settings.allowed_hosts, allowed_origins=settings.allowed_origins)
    app.add_middleware(ServerTimingMiddleware)  # outermost: times everything inside
    app.include_router(api_router)
    install_api_fallback(app)
    app.openapi = lambda: _openapi(app)  # type: ignore[method-assign]
    _serve_api_docs(app)

    if WEB_DIR.is_dir():
        from fastapi.staticfiles import StaticFiles

        app.mount("/", StaticFiles(directory=WEB_DIR, html=True), name="web")
    else:

        @app.get("/", include_in_schema=False)
        def _root() -> RedirectResponse:
            return RedirectResponse("/docs")

    return app


def _serve_api_docs(app: FastAPI) -> None:
    """``/docs``: Swagger UI from the fastapi-offline package's copy of its scripts, so it works
    offline (FastAPI's own page loads them from a CDN: blank without internet); ``/redoc``
    sends there. Only the package's files are used, not its app class."""
    from pathlib import Path

    import fastapi_offline
    from fastapi.openapi.docs import get_swagger_ui_html
    from fastapi.staticfiles import StaticFiles

    assets = Path(fastapi_offline.__file__).parent / "static"
    app.mount("/docs-assets", StaticFiles(directory=assets), name="docs-assets")

    @app.get("/docs", include_in_schema=False)
    def _docs():  # noqa: ANN202
        return get_swagger_ui_html(
            openapi_url=app.openapi_url,
            title="mountopt API",
            swagger_js_url="/docs-assets/swagger-ui-bundle.js",
            swagger_css_url="/docs-assets/swagger-ui.css",
            swagger_favicon_url="/docs-assets/favicon.png",
        )

    @app.get("/redoc", include_in_schema=False)
    def _redoc() -> RedirectResponse:  # ReDoc fetches its logo from cdn.redoc.ly: one page is enough
        return RedirectResponse("/docs")


def freeze_heap() -> None:
    """Import what the request handlers import lazily (the solver's study loader, the
    physics), then move the whole heap out of the cyclic collector's reach (gc.freeze).

    Otherwise every full collection walks numpy, scipy, numba, pydantic and SQLAlchemy:
    40-70 ms every ~4 s under 200 requests/s, which is the API's latency tail
    (bench/load.py, docs/benchmarks.md).
    """
    import gc

    import models.checks  # noqa: F401
    import models.evaluate  # noqa: F401
    import models.summary  # noqa: F401
    import solver.details  # noqa: F401
    import solver.study  # noqa: F401

    gc.collect()
    gc.freeze()


def app_from_env() -> FastAPI:
    """Factory for ``uvicorn --factory app.main:app_from_env`` (no embedded worker)."""
    app = create_app(get_settings())
    freeze_heap()
    return app
