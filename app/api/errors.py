"""Error responses, strict JSON bodies and the exception handlers.

Every bad request gets a 4xx with field paths, never a 500:

- 413 when the body is larger than ``max_body_bytes`` (Content-Length or streamed), 408
  when its next part takes longer than ``body_timeout_s`` to arrive;
- 422 ``{"detail": [{"path", "msg"}], "errors": ["path: msg"]}`` for broken JSON, NaN and
  ±Infinity (rejected with their path), text that breaks the text rule (a lone surrogate or
  NUL anywhere, models/text.py), unknown keys, impossible physics, limits, bad
  query parameters;
- 401 without a valid bearer token (auth on), 403 for a write with a read-only token;
- 421 for a foreign ``Host``, 403 for a write from a foreign ``Origin``, 415 for a body that
  is not JSON (app/api/guard.py);
- 404 for unknown studies (and for other owners' studies) and unknown ``/api`` paths, 405
  with ``Allow`` for a known path with another method, 409 for a transition the study's
  state forbids;
- 429 with ``Retry-After`` past the submission rate limit (naming the limit);
- 503 while the database is unreachable ("try again"), or when it cannot be written at all
  (a read-only file or server: the answer says that retrying will not help).
"""

from __future__ import annotations

import asyncio
import json
import logging
import math
from typing import Any

from fastapi import FastAPI, Request
from fastapi.exceptions import RequestValidationError
from fastapi.exception_handlers import http_exception_handler
from fastapi.responses import JSONResponse
from starlette.requests import ClientDisconnect
from starlette.responses import Response
from starlette.routing import Match
from starlette.exceptions import HTTPException as StarletteHTTPException
from sqlalchemy.exc import DBAPIError, OperationalError

from models.text import document_text_errors, utf8

from ..formats import name_readers
from ..storage import IllegalTransition, NotFound, QuotaExceeded, json_safe, read_only_reason
from .limits import RateLimited

log = logging.getLogger("mountopt.api")


class SafeJSONResponse(JSONResponse):
    """JSON with non-finite floats as null (strict JSON, as browsers' JSON.parse needs)."""

    def render(self, content: Any) -> bytes:
        return dumps(content)


def dumps(content: Any) -> bytes:
    """Compact strict JSON as UTF-8; text stored before the text rule (lone surrogates) is
    sent with U+FFFD in their place, not turned into a 500."""
    return utf8(json.dumps(json_safe(content), ensure_ascii=False, allow_nan=False, separators=(",", ":")))


READ_ONLY_ADVICE = (
    "the database cannot be written ({reason}): retrying will not help; the store must be made "
    "writable (file permissions or attributes, a read-only server or mount)"
)


class ApiError(Exception):
    """A client error with ``"path: reason"`` lines."""

    def __init__(self, status: int, lines: list[str], headers: dict[str, str] | None = None):
        super().__init__("; ".join(lines))
        self.status, self.lines, self.headers = status, list(lines), dict(headers or {})


class BodyTooLarge(Exception):
    def __init__(self, limit: int):
        super().__init__(limit)
        self.limit = limit


def split_line(line: str) -> tuple[str, str]:
    """``"a.b[2]: must be > 0"`` -> ``("a.b[2]", "must be > 0")``."""
    path, sep, msg = line.partition(": ")
    if not sep or " " in path.strip("() ") and not path.startswith("("):
        return "(top level)", line
    return path, msg


def error_body(lines: list[str]) -> dict[str, Any]:
    items = [dict(zip(("path", "msg"), split_line(name_readers(line)))) for line in lines]
    return {"detail": items, "errors": [f"{i['path']}: {i['msg']}" for i in items]}


def error_response(status: int, lines: list[str]) -> SafeJSONResponse:
    return SafeJSONResponse(error_body(lines), status_code=status)


# ---------------------------------------------------------------------- JSON bodies


class _Constant:
    def __init__(self, token: str):
        self.token = token


def _path(parts: list[str | int]) -> str:
    out = ""
    for part in parts:
        out += f"[{part}]" if isinstance(part, int) else (f".{part}" if out else str(part))
    return out or "(top level)"


def _non_finite(value: Any, parts: list[str | int], found: list[str], limit: int = 20) -> None:
    if len(found) >= limit:
        return
    if isinstance(value, _Constant) or (isinstance(value, float) and not math.isfinite(value)):
        token = value.token if isinstance(value, _Constant) else repr(value)
        found.append(f"{_path(parts)}: must be a finite number (got {token})")
    elif isinstance(value, dict):
        for k, v in value.items():
            _non_finite(v, parts + [k], found, limit)
    elif isinstance(value, list):
        for i, v in enumerate(value):
            _non_finite(v, parts + [i], found, limit)


def parse_json(raw: bytes, *, prefix: str = "") -> Any:
    """Decode a request body strictly; ApiError(422) with the path of every NaN/Infinity."""
    if not raw.strip():
        raise ApiError(422, ["(top level): empty body: a JSON object is required"])
    try:
        text = raw.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise ApiError(422, [f"(top level): invalid JSON: not UTF-8 ({exc.reason} at byte {exc.start})"]) from None
    try:
        data = json.loads(text, parse_constant=_Constant)
    except json.JSONDecodeError as exc:
        raise ApiError(422, [f"(top level): invalid JSON at line {exc.lineno} column {exc.colno}: {exc.msg}"]) from None
    except RecursionError:
        raise ApiError(422, ["(top level): invalid JSON: nested too deeply"]) from None
    except ValueError as exc:  # e.g. an integer with too many digits
        raise ApiError(422, [f"(top level): invalid JSON: {exc}"]) from None
    found: list[str] = []
    try:
        _non_finite(data, [prefix] if prefix else [], found)
    except RecursionError:
        raise ApiError(422, ["(top level): invalid JSON: nested too deeply"]) from None
    if found:
        raise ApiError(422, found)
    if bad_text := document_text_errors(data, [prefix] if prefix else []):
        raise ApiError(422, bad_text)  # the one text rule (models/text.py), for every route's body
    return data


async def read_json(request: Request, limit: int) -> Any:
    """Read the body (at most ``limit`` bytes, else 413) and decode it strictly."""
    declared = request.headers.get("content-length")
    if declared is not None and declared.isdigit() and int(declared) > limit:
        raise BodyTooLarge(limit)
    chunks, size = [], 0
    async for chunk in request.stream():
        size += len(chunk)
        if size > limit:
            raise BodyTooLarge(limit)
        chunks.append(chunk)
    return parse_json(b"".join(chunks))


class BodyTimeout(Exception):
    def __init__(self, seconds: float):
        super().__init__(seconds)
        self.seconds = seconds


class BodyLimitMiddleware:
    """Pure ASGI: refuse bodies over ``limit`` bytes with 413 (declared or streamed), and a
    body whose next piece takes longer than ``timeout_s`` to arrive with 408 (a slow client
    would otherwise hold its connection and its handler for ever)."""

    def __init__(self, app, limit: int, timeout_s: float | None = None):  # noqa: ANN001
        self.app, self.limit, self.timeout_s = app, limit, timeout_s

    async def __call__(self, scope, receive, send):  # noqa: ANN001
        if scope["type"] != "http":
            return await self.app(scope, receive, send)
        for name, value in scope.get("headers", ()):
            if name == b"content-length":
                try:
                    too_big = int(value) > self.limit
                except ValueError:
                    too_big = False
                if too_big:
                    response = _too_large(self.limit)
                    return await response(scope, receive, send)
        seen, complete = 0, False

        async def limited_receive():
            nonlocal seen, complete
            if complete or self.timeout_s is None:
                message = await receive()  # after the body: a disconnect, whenever it comes
            else:
                try:
                    message = await asyncio.wait_for(receive(), self.timeout_s)
                except asyncio.TimeoutError:
                    raise BodyTimeout(self.timeout_s) from None
            if message["type"] == "http.request":
                seen += len(message.get("body", b""))
                complete = not message.get("more_body", False)
                if seen > self.limit:
                    raise BodyTooLarge(self.limit)
            return message

        return await self.app(scope, limited_receive, send)


def _too_large(limit: int) -> SafeJSONResponse:
    return error_response(
        413, [f"(body): request body larger than the limit max_body_bytes = {limit} bytes (MOUNTOPT_MAX_BODY_BYTES)"]
    )


# ------------------------------------------------------------------------ handlers


def _loc_path(loc: tuple) -> str:
    parts = list(loc)
    if parts and parts[0] == "body":
        parts = parts[1:]
    return _path(parts)


def install_handlers(app: FastAPI) -> None:
    @app.exception_handler(ApiError)
    async def _api_error(_request: Request, exc: ApiError):
        response = error_response(exc.status, exc.lines)
        response.headers.update(exc.headers)
        return response

    @app.exception_handler(BodyTooLarge)
    async def _too_big(_request: Request, exc: BodyTooLarge):
        return _too_large(exc.limit)

    @app.exception_handler(BodyTimeout)
    async def _slow_body(request: Request, exc: BodyTimeout):
        log.info("a body was not sent in time on %s %s", request.method, request.url.path)
        return error_response(
            408,
            [
                f"(body): no part of the request body for {exc.seconds:g} s, the limit "
                "body_timeout_s (MOUNTOPT_BODY_TIMEOUT_S)"
            ],
        )

    @app.exception_handler(RequestValidationError)
    async def _validation(_request: Request, exc: RequestValidationError):
        from models.spec_errors import error_reason

        lines = [f"{_loc_path(tuple(err.get('loc', ())))}: {error_reason(err)}" for err in exc.errors()]
        return error_response(422, lines or ["(top level): invalid request"])

    @app.exception_handler(StarletteHTTPException)
    async def _http(request: Request, exc: StarletteHTTPException):
        # FastAPI's own body parser (routes with a Body parameter) answers an unparsable body
        # with 400; every other route of this API says 422 with the path: do the same.
        if exc.status_code == 400 and exc.detail == "There was an error parsing the body":
            return error_response(422, ["(top level): invalid JSON: the body could not be parsed"])
        return await http_exception_handler(request, exc)

    @app.exception_handler(NotFound)
    async def _not_found(_request: Request, exc: NotFound):
        return SafeJSONResponse({"detail": str(exc)}, status_code=404)

    @app.exception_handler(QuotaExceeded)
    async def _quota(_request: Request, exc: QuotaExceeded):
        return error_response(422, [f"(owner): {exc} (MOUNTOPT_MAX_QUEUED_PER_OWNER)"])

    @app.exception_handler(RateLimited)
    async def _rate(_request: Request, exc: RateLimited):
        response = error_response(
            429,
            [
                f"(rate): too many submissions: the limit submit_rate_limit = {exc.limit} per "
                f"submit_rate_window_s = {exc.window_s:g} s (MOUNTOPT_SUBMIT_RATE_LIMIT) is reached for "
                f"{exc.key!r}; retry in {exc.retry_after} s"
            ],
        )
        response.headers["Retry-After"] = str(exc.retry_after)
        return response

    @app.exception_handler(IllegalTransition)
    async def _conflict(_request: Request, exc: IllegalTransition):
        return SafeJSONResponse({"detail": str(exc)}, status_code=409)

    @app.exception_handler(DBAPIError)
    async def _db_down(request: Request, exc: DBAPIError):
        if (reason := read_only_reason(exc)) is not None:
            log.error("database cannot be written, on %s %s: %s", request.method, request.url.path, reason)
            return SafeJSONResponse({"detail": READ_ONLY_ADVICE.format(reason=reason)}, status_code=503)
        if not isinstance(exc, OperationalError):  # a bug, as the generic handler says
            log.exception("unhandled database error on %s %s", request.method, request.url.path)
            return SafeJSONResponse({"detail": f"internal error: {type(exc).__name__}"}, status_code=500)
        log.error("database error on %s %s: %s", request.method, request.url.path, exc)
        return SafeJSONResponse({"detail": "the database is unavailable; try again"}, status_code=503)

    @app.exception_handler(ClientDisconnect)
    async def _gone(request: Request, _exc: ClientDisconnect):
        # the client left mid-body (a short Content-Length, a dropped connection): nobody
        # reads the answer, and it is no error of the server
        log.info("client disconnected while sending %s %s", request.method, request.url.path)
        return Response(status_code=400)

    @app.exception_handler(Exception)
    async def _internal(request: Request, exc: Exception):  # pragma: no cover - a bug
        log.exception("unhandled error on %s %s", request.method, request.url.path)
        return SafeJSONResponse({"detail": f"internal error: {type(exc).__name__}"}, status_code=500)


_ALL_METHODS = ["GET", "POST", "PUT", "PATCH", "DELETE", "OPTIONS"]  # HEAD: see below


def install_api_fallback(app: FastAPI) -> None:
    """Answer an ``/api`` request no route takes: 405 with ``Allow`` when the path exists
    with other methods, else 404. Add it after the API routes and before the viewer's static
    mount at ``/``, which would otherwise answer both (404 for a GET, 405 "GET, HEAD" else)."""

    @app.api_route("/api/{rest:path}", methods=_ALL_METHODS, include_in_schema=False)
    async def _api_fallback(request: Request) -> JSONResponse:
        path = request.scope["path"]
        routes = app.router.routes
        before = routes[: next(i for i, r in enumerate(routes) if getattr(r, "endpoint", None) is _api_fallback)]
        allowed = [
            m for m in _ALL_METHODS if any(r.matches({**request.scope, "method": m})[0] == Match.FULL for r in before)
        ]
        if "GET" in allowed:  # app.api.head answers HEAD wherever GET is answered
            allowed.insert(allowed.index("GET") + 1, "HEAD")
        if allowed:
            allow = ", ".join(allowed)
            return JSONResponse(
                {"detail": f"{request.method} is not allowed on {path} (allowed: {allow})"},
                status_code=405,
                headers={"Allow": allow},
            )
        return JSONResponse({"detail": f"no API path {path} (see /docs)"}, status_code=404)
