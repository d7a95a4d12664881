"""The file formats' reference in docs/ keeps up with the schemas, and the repository stands
alone.

Every field of the study, system and measurement schemas (pydantic models, walked through
their nested models, unions and lists) has a ``Field(description=...)``, which the API's
``/docs`` page shows, and is named in docs/ as code (in backticks). No file cites the design
document that used to live outside the repository, and every relative link between the
docs resolves.
"""

from __future__ import annotations

import re
import typing
from pathlib import Path

import pytest
from pydantic import BaseModel

from models.system import SystemSpec
from solver.gap.measurement import MeasurementFile
from solver.study import StudySpec

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"  # read only
SCHEMAS = {"study": StudySpec, "system": SystemSpec, "measurement": MeasurementFile}


def _models(annotation: object) -> list[type[BaseModel]]:
    """The pydantic models an annotation refers to (through Annotated, unions, lists, dicts)."""
    if isinstance(annotation, type) and issubclass(annotation, BaseModel):
        return [annotation]
    return [m for arg in typing.get_args(annotation) for m in _models(arg)]


def _fields(root: type[BaseModel]) -> list[tuple[str, str, object]]:
    """(model name, field name, FieldInfo) of the root model and every model it contains."""
    seen: set[type[BaseModel]] = set()
    todo, out = [root], []
    while todo:
        model = todo.pop()
        if model in seen:
            continue
        seen.add(model)
        for name, info in model.model_fields.items():
            out.append((model.__name__, name, info))
            todo.extend(_models(info.annotation))
    return out


def _docs_code() -> str:
    text = "\n".join(p.read_text(encoding="utf-8") for p in sorted(DOCS.glob("*.md")))
    return "\n".join(re.findall(r"`([^`\n]+)`", text))


@pytest.mark.parametrize("schema", sorted(SCHEMAS))
def test_every_schema_field_has_a_description(schema):
    missing = [f"{model}.{name}" for model, name, info in _fields(SCHEMAS[schema]) if not info.description]
    assert not missing, f"fields without Field(description=...): {missing}"


@pytest.mark.parametrize("schema", sorted(SCHEMAS))
def test_every_schema_field_is_named_in_docs(schema):
    code = _docs_code()
    missing = sorted(
        {
            f"{model}.{name}"
            for model, name, _ in _fields(SCHEMAS[schema])
            if not re.search(rf"(?<![\w]){re.escape(name)}(?![\w])", code)
        }
    )
    assert not missing, f"fields named nowhere in docs/*.md (as `code`): {missing}"


def test_the_descriptions_reach_the_openapi_schema():
    from app.main import create_app

    spec = create_app().openapi()["components"]["schemas"]
    assert spec["StudySpec"]["properties"]["design_variables"].get("description")


def _repository_text_files():
    skip = {".git", ".venv", "node_modules", "__pycache__"}
    for path in ROOT.rglob("*"):
        if (
            path.is_file()
            and not skip & set(path.relative_to(ROOT).parts)
            and path.suffix in (".py", ".md", ".toml", ".json", ".yml", ".yaml", ".ini", ".html", ".js", ".sh", "")
        ):
            yield path


def test_nothing_cites_the_design_document_outside_the_repository():
    here = Path(__file__).name
    bad = [
        str(p.relative_to(ROOT))
        for p in _repository_text_files()
        if p.name != here and re.search(r"DESIGN\.md|\.\./shared/", p.read_text(encoding="utf-8", errors="replace"))
    ]
    assert not bad, f"cite a file outside the repository: {bad}"


def test_relative_links_in_the_docs_resolve():
    broken = []
    for page in [ROOT / "README.md", *sorted(DOCS.glob("*.md"))]:
        for target in re.findall(r"\]\(([^)#\s]+)(?:#[^)]*)?\)", page.read_text(encoding="utf-8")):
            if "://" not in target and not (page.parent / target).exists():
                broken.append(f"{page.relative_to(ROOT)} -> {target}")
    assert not broken, broken
