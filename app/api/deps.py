"""FastAPI dependencies: the store, a session, the settings and the caller.

The trivial ones are ``async def``: FastAPI runs a sync dependency in the threadpool, one
hop per dependency per request, which under load costs more than the request itself.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass
from typing import Annotated

from fastapi import Depends, HTTPException, Path, Request
from fastapi.concurrency import run_in_threadpool
from sqlalchemy.orm import Session

from ..settings import Settings
from ..storage import Storage


async def get_storage(request: Request) -> Storage:
    return request.app.state.storage


async def get_settings(request: Request) -> Settings:
    return request.app.state.settings


INT32_MAX = 2**31 - 1  # ids are 32-bit INTEGER columns on PostgreSQL
StudyId = Annotated[int, Path(ge=1, le=INT32_MAX, description="the study's id")]
DesignK = Annotated[int, Path(ge=0, le=INT32_MAX, description="the Pareto design's index k")]
GenerationN = Annotated[int, Path(ge=1, le=INT32_MAX, description="the generation, from 1")]
DesignI = Annotated[int, Path(ge=0, le=INT32_MAX, description="the design's index in that generation's population")]

StorageDep = Annotated[Storage, Depends(get_storage)]
SettingsDep = Annotated[Settings, Depends(get_settings)]


def get_session(storage: StorageDep) -> Iterator[Session]:
    """One read transaction for the request (on SQLite a deferred BEGIN: no write lock)."""
    with storage.session(write=False) as session:
        yield session


SessionDep = Annotated[Session, Depends(get_session)]


@dataclass(frozen=True)
class Principal:
    """Who calls. ``owner`` None means every study is visible (auth off: single user)."""

    name: str
    owner: str | None
    read_only: bool = False


async def get_principal(request: Request, storage: StorageDep, settings: SettingsDep) -> Principal:
    """The caller: with auth off the single user (sees every study); with auth on the
    owner of the bearer token (401 without a known one)."""
    if not settings.auth:
        return Principal(name=settings.default_owner, owner=None)
    header = request.headers.get("authorization", "")
    scheme, _, token = header.partition(" ")
    if scheme.lower() != "bearer" or not token.strip():
        raise HTTPException(401, "a bearer API token is required", headers={"WWW-Authenticate": "Bearer"})
    row = await run_in_threadpool(storage.find_token, token.strip())
    if row is None:
        raise HTTPException(401, "unknown API token", headers={"WWW-Authenticate": "Bearer"})
    return Principal(name=row.name, owner=row.name, read_only=row.read_only)


PrincipalDep = Annotated[Principal, Depends(get_principal)]


async def get_writer(principal: PrincipalDep) -> Principal:
    if principal.read_only:
        raise HTTPException(403, "this API token is read-only")
    return principal


WriterDep = Annotated[Principal, Depends(get_writer)]
