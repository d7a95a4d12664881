"""OpenAPI documentation of the error answers that several routers share."""

from __future__ import annotations

from typing import Any

from .schemas import ErrorResponse, MessageResponse

AUTH: dict[int | str, dict[str, Any]] = {
    401: {"model": MessageResponse, "description": "a bearer API token is required (auth on)"}
}
WRITE: dict[int | str, dict[str, Any]] = {
    **AUTH,
    403: {"model": MessageResponse, "description": "this API token is read-only"},
}
ERRORS: dict[int | str, dict[str, Any]] = {
    **WRITE,
    422: {"model": ErrorResponse, "description": "invalid input, with field paths"},
    413: {"model": ErrorResponse, "description": "request body too large"},
    429: {
        "model": ErrorResponse,
        "description": "too many submissions (see the Retry-After header)",
        "headers": {
            "Retry-After": {
                "description": "seconds until a submission is accepted again",
                "schema": {"type": "integer"},
            }
        },
    },
}
NOT_FOUND: dict[int | str, dict[str, Any]] = {**AUTH, 404: {"model": MessageResponse, "description": "no such study"}}
