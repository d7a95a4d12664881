"""Request and response schemas of the API (pydantic), kept apart from the ORM rows."""

from __future__ import annotations

import datetime as dt
from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field

from models.evaluate import EvaluateSettings  # noqa: F401 - the request schema's settings
from models.system import SystemReference

from ..states import StudyStatus

MaybeFloat = float | None


class ErrorItem(BaseModel):
    path: str = Field(description="field path in the request, e.g. design_variables[3].lower")
    msg: str


class ErrorResponse(BaseModel):
    detail: list[ErrorItem]
    errors: list[str] = Field(description="the same as 'path: msg' lines")


class MessageResponse(BaseModel):
    detail: str


class StudyCreated(BaseModel):
    id: int
    name: str
    status: StudyStatus
    url: str


class StudyValidated(BaseModel):
    """A study that would be accepted: what it will run."""

    valid: bool = True
    name: str
    variables: int
    objectives: list[str]
    constraints: list[str]
    population: int
    generations: int
    samples: int


class StudySummary(BaseModel):
    model_config = ConfigDict(from_attributes=True)

    id: int
    name: str
    owner: str
    status: StudyStatus
    progress: float = Field(description="completed fraction of the generations, 0..1")
    generations_done: int
    generations_total: int
    n_evals: int = Field(description="robust design evaluations of the run so far (each is `samples` systems)")
    hypervolume: MaybeFloat = Field(description="normalised hypervolume of the latest generation")
    error: str | None
    cancel_requested: bool
    attempts: int
    created_at: dt.datetime
    updated_at: dt.datetime
    started_at: dt.datetime | None
    finished_at: dt.datetime | None


class StudyListItem(StudySummary):
    """A study of the list, with the estimate the list shows for a running one."""

    eta_s: MaybeFloat = Field(default=None, description="estimated seconds to completion (running studies)")


class StudyListPage(BaseModel):
    items: list[StudyListItem]
    total: int
    limit: int
    offset: int


class GenerationSummary(BaseModel):
    generation: int
    hypervolume: MaybeFloat
    feasible: int
    n_evals: int = Field(description="robust design evaluations of the run up to this generation (cumulative)")
    elapsed_s: float
    created_at: dt.datetime


class StudyPublic(StudySummary):
    worker_id: str | None
    heartbeat_at: dt.datetime | None
    population: int | None = None
    samples: int | None = None
    algorithm: str | None = Field(
        default=None, description="the search, e.g. 'nsga2' or 'nsga2 with quadratic surrogates (20 inner generations)'"
    )
    objective_names: list[str] = []
    constraint_names: list[str] = []
    variable_paths: list[str] = []
    history: list[GenerationSummary] = Field(default=[], description="hypervolume history, one item per generation")
    eta_s: MaybeFloat = Field(default=None, description="estimated seconds to completion (running studies)")


class GenerationPublic(GenerationSummary):
    record: dict[str, Any] | None = Field(
        default=None, description="the solver's generation record: X, F, G, rank, ..."
    )


class ParetoDesignPublic(BaseModel):
    k: int
    feasible: bool
    x: dict[str, MaybeFloat]
    objectives: dict[str, MaybeFloat]
    constraints: dict[str, MaybeFloat] = {}
    reevaluated: dict[str, MaybeFloat] = {}


class ParetoPublic(BaseModel):
    study_id: int
    status: StudyStatus
    source: Literal["final", "latest_generation", "none"] = Field(
        description="final: the re-evaluated front of a finished study; latest_generation: the rank-0 designs "
        "of the newest stored generation of a study still running"
    )
    generation: int | None
    objective_names: list[str]
    constraint_names: list[str]
    variable_paths: list[str]
    designs: list[ParetoDesignPublic]


class ParetoExport(BaseModel):
    study_id: int
    name: str
    status: StudyStatus
    objective_names: list[str]
    constraint_names: list[str]
    variable_paths: list[str]
    designs: list[ParetoDesignPublic] = Field(description="the final front (empty until the study succeeded)")


class CancelPublic(BaseModel):
    id: int
    status: StudyStatus
    cancel_requested: bool


class ExamplePublic(BaseModel):
    file: str
    format: str | None
    name: str | None
    kind: Literal["system", "study", "measurement", "other"]


class EvaluateRequest(BaseModel):
    """Either this wrapper or a bare ``mountopt.system/1`` document."""

    model_config = ConfigDict(extra="forbid")

    system: SystemReference = Field(description="a system document, or the file name of a shipped example")
    settings: EvaluateSettings = EvaluateSettings()


class EvaluatePublic(BaseModel):
    name: str
    settings: EvaluateSettings
    evaluation: dict[str, Any]


class HealthPublic(BaseModel):
    status: Literal["ok"]
    database: str
    revision: str | None
    queued: int
    running: int
