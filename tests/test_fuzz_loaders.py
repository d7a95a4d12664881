"""Hypothesis fuzz of the system and study loaders: any JSON value either loads or raises
the loader's own validation error, never anything else (no crash, no stack trace)."""

from __future__ import annotations

import copy
import json

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from models.checks import parse_and_check
from models.evaluate import evaluate
from models.layout import batch_from_spec
from models.summary import evaluation_dict
from models.system import SystemFileError
from solver.study import StudyFileError, load_study

from .study_helpers import example_system, small_study

json_scalars = (
    st.none()
    | st.booleans()
    | st.integers(-(10**30), 10**30)
    | st.floats(allow_nan=True, allow_infinity=True)
    | st.text(max_size=20)
)
json_values = st.recursive(
    json_scalars,
    lambda inner: st.lists(inner, max_size=5) | st.dictionaries(st.text(max_size=10), inner, max_size=5),
    max_leaves=20,
)

SYSTEM = example_system()
STUDY = small_study()


def _paths(doc, prefix=()):
    """Every (container, key) location in a JSON document."""
    if isinstance(doc, dict):
        for k, v in doc.items():
            yield prefix + (k,)
            yield from _paths(v, prefix + (k,))
    elif isinstance(doc, list):
        for i, v in enumerate(doc):
            yield prefix + (i,)
            yield from _paths(v, prefix + (i,))


SYSTEM_PATHS = list(_paths(SYSTEM))
STUDY_PATHS = [p for p in _paths(STUDY) if p[0] != "system"]


def _mutate(doc, path, value, delete):
    out = copy.deepcopy(doc)
    target = out
    for key in path[:-1]:
        target = target[key]
    if delete:
        del target[path[-1]]
    else:
        target[path[-1]] = value
    return out


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.sampled_from(SYSTEM_PATHS), json_values, st.booleans())
def test_system_loader_only_raises_validation_errors(path, value, delete):
    data = _mutate(SYSTEM, path, value, delete)
    try:
        spec = parse_and_check(data)
    except SystemFileError as exc:
        assert exc.errors and all(isinstance(e, str) and "\n" not in e for e in exc.errors)
        return
    # A system that loads must evaluate without an exception.
    batch = batch_from_spec(spec)
    evaluation_dict(batch, evaluate(batch))


@settings(max_examples=200, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(json_values)
def test_system_loader_on_arbitrary_json(value):
    try:
        parse_and_check(value)
    except SystemFileError as exc:
        assert exc.errors


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.sampled_from(STUDY_PATHS), json_values, st.booleans())
def test_study_loader_only_raises_validation_errors(path, value, delete):
    data = _mutate(STUDY, path, value, delete)
    try:
        load_study(data)
    except StudyFileError as exc:
        assert exc.errors and all(isinstance(e, str) and "\n" not in e for e in exc.errors)


def test_roundtrip_of_the_study_document():
    study = load_study(copy.deepcopy(STUDY))
    again = load_study(json.loads(json.dumps(study.to_json())))
    assert again.objective_names == study.objective_names and again.variable_paths == study.variable_paths
