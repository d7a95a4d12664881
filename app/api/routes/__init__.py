"""Every router of the HTTP API, in one :data:`api_router` (included before the static mount at /)."""

from __future__ import annotations

from fastapi import APIRouter

from . import evaluate, examples, gap, health, ride, sensitivity, studies, viewer

api_router = APIRouter()
for _module in (studies, evaluate, examples, health, ride, gap, viewer, sensitivity):
    api_router.include_router(_module.router)

__all__ = ["api_router"]
