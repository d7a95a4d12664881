"""A design as a system file: GET /api/studies/{id}/designs/{k}/system.json (and the same for
any stored design), on a real API with its own SQLite file and a small study run to the end.

The file must be a mountopt.system/1 document that parse_system accepts, hold the design's
variables at their paths, and evaluate (library and `mountopt evaluate`) to exactly the
nominal results the design page shows.
"""

from __future__ import annotations

import json
import re
import subprocess
import sys

import numpy as np
import pytest

from .conftest import requires_solver
from .study_helpers import ROOT
from .service_helpers import api_study, make_client

pytestmark = requires_solver

# The nominal figures the design page shows, as paths into the evaluation document.
NOMINAL = [
    ("tra", "index"),
    ("tra", "angle_to_crank_deg"),
    ("modes", "bounce_hz"),
    ("response", "chassis_ke_rms"),
    ("response", "points", "LHSF", "accel_db", "z"),
    ("response", "points", "RHSF", "accel_db", "z"),
    ("max_mount_deflection_m",),
    ("max_rotation_deg",),
]


@pytest.fixture(scope="module")
def finished(tmp_path_factory):
    """A client on its own SQLite file, with one small study run to the end in process."""
    from app.worker import Worker

    with make_client(tmp_path_factory.mktemp("export")) as client:
        r = client.post("/api/studies", json=api_study())
        assert r.status_code == 201, r.text
        sid = r.json()["id"]
        Worker(client.app.state.storage, client.app.state.settings).serve(exit_when_idle=True)
        assert client.get(f"/api/studies/{sid}").json()["status"] == "succeeded"
        yield client, sid


def value_at(document: dict, path: str):
    """The number at a design-variable path (``mounts.LHM.k0[2]``: list items by name)."""
    node = document
    for part in path.split("."):
        key, *indices = re.findall(r"[^\[\]]+", part)
        node = next(item for item in node if item.get("name") == key) if isinstance(node, list) else node[key]
        for i in indices:
            node = node[int(i)]
    return node


def pick(doc: dict, keys: tuple) -> float:
    for k in keys:
        doc = doc[k]
    return doc


def softening_axes(x: dict, mount: str) -> list[int]:
    """Local axes of a rubber mount where the design's fmax < k0·lmax."""
    return [
        a
        for a in range(3)
        if x[f"mounts.{mount}.fmax[{a}]"] < x[f"mounts.{mount}.k0[{a}]"] * x[f"mounts.{mount}.lmax[{a}]"]
    ]


def exportable(client, sid):
    """The Pareto designs by k, with the answer of their system.json."""
    designs = client.get(f"/api/studies/{sid}/pareto").json()["designs"]
    return [(d, client.get(f"/api/studies/{sid}/designs/{d['k']}/system.json")) for d in designs]


def test_unknown_designs_are_404(finished):
    client, sid = finished
    r = client.get(f"/api/studies/{sid}/designs/999/system.json")
    assert r.status_code == 404 and r.json()["detail"] == f"study {sid} has no Pareto design 999"
    assert client.get("/api/studies/999/designs/0/system.json").status_code == 404
    r = client.get(f"/api/studies/{sid}/generations/1/designs/12/system.json")  # population 12: 0..11
    assert r.status_code == 404 and "has 12 designs, no design 12" in r.json()["detail"]
    assert client.get(f"/api/studies/{sid}/generations/9/designs/0/system.json").status_code == 404


def test_the_file_holds_the_design_and_evaluates_to_its_nominal_results(finished):
    from models.evaluate import EvaluationSettings, evaluate
    from models.layout import batch_from_spec
    from models.summary import evaluation_dict
    from models.system import parse_system

    client, sid = finished
    answers = exportable(client, sid)
    ok = [(d, r) for d, r in answers if r.status_code == 200]
    assert ok, [r.json() for _, r in answers]
    spec = client.get(f"/api/studies/{sid}/spec").json()
    for design, r in ok:
        k = design["k"]
        assert r.headers["content-disposition"] == f'attachment; filename="study-{sid}-design-{k}-system.json"'
        assert r.headers["content-type"].startswith("application/json")
        document = r.json()
        assert document["format"] == "mountopt.system/1"
        assert document["name"] == f"{spec['system']['name']} · Pareto design {k} of study {sid}"
        paths = [v["path"] for v in spec["design_variables"]]
        assert len(paths) == 30 and set(design["x"]) == set(paths)
        for path in paths:
            assert value_at(document, path) == design["x"][path], path  # the very float, not a rounding
        # everything else is the study's system
        for path in ("powertrain.mass", "engine.idle_rpm", "mounts.LTR.position[0]", "mounts.LHM.n[0]"):
            assert value_at(document, path) == value_at(spec["system"], path)
        detail = client.get(f"/api/studies/{sid}/designs/{k}").json()
        system = parse_system(document)
        batch = batch_from_spec(system)
        s = spec["settings"]
        again = evaluation_dict(
            batch, evaluate(batch, EvaluationSettings(s["tra_frequency_hz"], tuple(s["sweep_rpm"])))
        )
        for keys in NOMINAL:
            assert pick(again, keys) == pytest.approx(pick(detail["evaluation"], keys), rel=1e-9, abs=1e-12), keys
        np.testing.assert_allclose(
            again["modes"]["frequencies_hz"], detail["evaluation"]["modes"]["frequencies_hz"], rtol=1e-9
        )


def test_mountopt_evaluate_reads_the_downloaded_file(finished, tmp_path):
    client, sid = finished
    design, r = next((d, r) for d, r in exportable(client, sid) if r.status_code == 200)
    path = tmp_path / "design.json"
    path.write_bytes(r.content)
    out = subprocess.run(
        [sys.executable, "-m", "app.cli", "evaluate", str(path), "--json"],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert out.returncode == 0, out.stderr
    shown = client.get(f"/api/studies/{sid}/designs/{design['k']}").json()["evaluation"]
    printed = json.loads(out.stdout)
    for keys in NOMINAL:
        assert pick(printed, keys) == pytest.approx(pick(shown, keys), rel=1e-9, abs=1e-12), keys


def test_a_softening_design_is_written_with_its_law_marked_as_meant(finished):
    """A study may search fmax < k0·lmax (a softening law); the file says it is meant
    (``"softening": true``, docs/design.md: refused only "when a softening curve was not meant")."""
    client, sid = finished
    record = client.get(f"/api/studies/{sid}/generations?offset=0&limit=1").json()[0]["record"]
    paths = client.get(f"/api/studies/{sid}").json()["variable_paths"]
    written = {"softening": 0, "plain": 0}
    for i, row in enumerate(record["X"]):
        x = dict(zip(paths, row))
        soft = {m: bool(softening_axes(x, m)) for m in ("LHM", "RHM")}
        r = client.get(f"/api/studies/{sid}/generations/1/designs/{i}/system.json")
        if r.status_code == 200:
            assert (
                r.headers["content-disposition"] == f'attachment; filename="study-{sid}-gen-1-design-{i}-system.json"'
            )
            document = r.json()
            assert all(value_at(document, p) == x[p] for p in paths)
            mounts = {m["name"]: m for m in document["mounts"]}
            assert {m: mounts[m].get("softening", False) for m in soft} == soft
            written["softening" if any(soft.values()) else "plain"] += 1
        else:  # a valid file that mountopt evaluate would refuse: a load case without equilibrium
            assert r.status_code == 409 and all(d["path"].startswith("load_cases[") for d in r.json()["detail"]), r.text
    assert written["softening"] > 0 and written["plain"] > 0, written
