"""The viewer's binary populations (``GET /viewer/studies/{id}/population``,
app/api/routes/viewer.py) and the JSON reader of stored records (app/db.py ``read_json``).

References: the columns are checked against values written out by hand in the test, and the
endpoint against the stored records themselves, read back through the storage layer, on
SQLite and PostgreSQL alike (``db_url``).
"""

from __future__ import annotations

import json
from types import SimpleNamespace

import numpy as np
import pytest
from fastapi.testclient import TestClient

from app.db import read_json
from app.main import create_app
from app.settings import Settings
from app.api.routes.viewer import population_columns

from .viewer_server import store_fake_study

NAN = np.nan


def columns(body: bytes, n: int) -> np.ndarray:
    return np.frombuffer(body, dtype="<f8").reshape(-1, n)


def test_columns_by_hand_with_ragged_and_missing_values():
    generations = [
        SimpleNamespace(
            generation=0,
            record={"F": [[1.0, None], [2.0, 3.0]], "X": [[0.5]], "G": [[0.0, -1.0], [1.0]], "rank": [0, None]},
        ),
        SimpleNamespace(generation=1, record={"F": [[4.0, 5.0, 6.0]], "rank": []}),
        SimpleNamespace(generation=2, record=None),
    ]
    body, layout = population_columns(generations)
    assert layout == {"n": 3, "objectives": 3, "variables": 1, "constraints": 2}
    # per design: generation, index, feasible (every g <= 0; a missing g is NaN: not feasible), rank
    # (null or missing → -1), F (3), X (1), G (2); missing values NaN
    expected = np.array(
        [
            [0, 0, 1, 0, 1.0, NAN, NAN, 0.5, 0.0, -1.0],
            [0, 1, 0, -1, 2.0, 3.0, NAN, NAN, 1.0, NAN],
            [1, 0, 0, -1, 4.0, 5.0, 6.0, NAN, NAN, NAN],
        ]
    ).T
    np.testing.assert_array_equal(columns(body, 3), expected)


def test_columns_without_constraints_are_all_feasible_and_empty_is_empty():
    body, layout = population_columns(
        [SimpleNamespace(generation=4, record={"F": [[1.0], [2.0]], "X": [[1, 2], [3, 4]]})]
    )
    assert layout == {"n": 2, "objectives": 1, "variables": 2, "constraints": 0}
    np.testing.assert_array_equal(columns(body, 2), np.array([[4, 0, 1, -1, 1.0, 1, 2], [4, 1, 1, -1, 2.0, 3, 4]]).T)
    assert population_columns([]) == (b"", {"n": 0, "objectives": 0, "variables": 0, "constraints": 0})


def test_endpoint_returns_the_stored_records(storage, tmp_path):
    study_id = store_fake_study(storage, n_designs=120, generations=4)
    app = create_app(Settings(db=tmp_path / "unused.sqlite", database_url=None), storage=storage, reaper=False)
    with TestClient(app) as client:
        response = client.get(f"/viewer/studies/{study_id}/population")
        assert response.status_code == 200
        assert client.get(f"/viewer/studies/{study_id + 99}/population").status_code == 404
        # ids outside the 32-bit column are refused at the path, as on /api/studies/{id}
        for bad in ("0", "-1", str(2**31), str(2**63)):
            r = client.get(f"/viewer/studies/{bad}/population")
            assert r.status_code == 422 and r.json()["detail"][0]["path"] == "path.study_id", (bad, r.text)
    layout = dict(kv.split("=") for kv in response.headers["x-mountopt-layout"].split(";"))
    n, n_obj, n_var = int(layout["n"]), int(layout["objectives"]), int(layout["variables"])
    got = columns(response.content, n)
    stored = storage.generations(study_id)
    records = [g.record for g in stored]
    assert n == 120 and [n_obj, n_var] == [len(records[0]["F"][0]), len(records[0]["X"][0])]
    np.testing.assert_array_equal(got[0], np.repeat([g.generation for g in stored], 30))
    np.testing.assert_array_equal(got[1], np.tile(np.arange(30), 4))
    np.testing.assert_array_equal(got[4 : 4 + n_obj].T, np.vstack([r["F"] for r in records]))
    np.testing.assert_array_equal(got[4 + n_obj : 4 + n_obj + n_var].T, np.vstack([r["X"] for r in records]))


@pytest.mark.parametrize("text", ['{"F": [[1.5, -2e-300, 12345678901234567], [null, 0.1]]}', "[]", '"x"'])
def test_read_json_equals_the_standard_library(text):
    assert read_json(text) == json.loads(text)
    assert read_json(text.encode()) == json.loads(text)


def test_read_json_reads_what_only_the_standard_library_reads():
    value = read_json('{"hv": NaN, "g": [Infinity, -Infinity]}')  # orjson refuses these tokens
    assert np.isnan(value["hv"]) and value["g"] == [np.inf, -np.inf]
