"""``GET /api/gap/{id}/overlays``: the measured phasors against the model before and after,
per channel, for the viewer's interactive charts (app/api/routes/gap.py, solver/gap/report.py
``overlay_phasors``), checked on a run of a shipped example against its own report."""

from __future__ import annotations

import json
import time
from pathlib import Path

import numpy as np
import pytest

from .service_helpers import make_client

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "measurement-compact-inertia.json"


@pytest.fixture(scope="module")
def client(tmp_path_factory):
    with make_client(
        tmp_path_factory.mktemp("gap-overlays"), workers=1, upgrade=True, worker_poll_s=0.1, submit_rate_limit=0
    ) as c:
        yield c


@pytest.fixture(scope="module")
def run(client):
    """A finished run of the compact-inertia example: (id, report)."""
    r = client.post("/api/gap", json={"example": "compact-inertia"})
    assert r.status_code == 202, r.text
    deadline = time.time() + 120
    while time.time() < deadline:
        job = client.get(f"/api/gap/{r.json()['id']}").json()
        if job["status"] in ("done", "failed"):
            assert job["status"] == "done", job
            return job["id"], job["report"]
        time.sleep(0.2)
    raise AssertionError("the run did not finish")


def phasors(series: dict) -> np.ndarray:
    return np.asarray(series["magnitude"]) * np.exp(1j * np.radians(series["phase_deg"]))


def test_the_overlays_are_the_reports_with_their_phases(client, run):
    run_id, report = run
    r = client.get(f"/api/gap/{run_id}/overlays")
    assert r.status_code == 200 and r.headers["content-type"] == "application/json"
    body = r.json()
    assert body["format"] == "mountopt.gap-overlays/1" and body["phase_reference"] == "known"
    measurement = json.loads(EXAMPLE.read_text())
    assert body["rpm"] == measurement["sweep"]["rpm"]
    assert body["frequency_hz"] == pytest.approx([2 * r / 60 for r in body["rpm"]])
    assert [c["channel"] for c in body["channels"]] == [o["channel"] for o in report["overlays"]]
    for ch, ov, raw in zip(body["channels"], report["overlays"], measurement["channels"]):
        assert ch["unit"] == ov["unit"] and ch["quantity"] == raw["quantity"] and not ch["magnitude_only"]
        assert ch["measured"]["noise"] == pytest.approx(ov["noise"], rel=1e-12)
        for key in ("measured", "before", "after"):
            assert ch[key]["magnitude"] == pytest.approx(ov[key], rel=1e-12)
        # the measured phases are the file's phasors
        assert phasors(ch["measured"]) == pytest.approx(np.array(raw["re"]) + 1j * np.array(raw["im"]), rel=1e-9)
    # the phases are the fitted models': χ² of the phasors is the report's, before and after
    for key in ("before", "after"):
        chi2 = sum(
            float(
                np.sum(np.abs(phasors(c["measured"]) - phasors(c[key])) ** 2 / np.asarray(c["measured"]["noise"]) ** 2)
            )
            for c in body["channels"]
        )
        assert chi2 == pytest.approx(report[key]["chi2"], rel=1e-6)
    assert report["after"]["chi2"] < report["before"]["chi2"]


def test_a_magnitude_only_channel_has_no_phases(client):
    body = json.loads(EXAMPLE.read_text())
    first = body["channels"][0]
    first["magnitude"] = np.abs(np.array(first.pop("re")) + 1j * np.array(first.pop("im"))).tolist()
    body["name"] = "compact-inertia, first channel magnitude only"
    r = client.post("/api/gap", json=body)
    assert r.status_code == 202, r.text
    deadline = time.time() + 120
    while (job := client.get(f"/api/gap/{r.json()['id']}").json())["status"] not in ("done", "failed"):
        assert time.time() < deadline, "the run did not finish"
        time.sleep(0.2)
    assert job["status"] == "done", job
    body = client.get(f"/api/gap/{job['id']}/overlays").json()
    ch, rest = body["channels"][0], body["channels"][1:]
    assert ch["magnitude_only"] and all(ch[k]["phase_deg"] is None for k in ("measured", "before", "after"))
    assert ch["measured"]["magnitude"] == pytest.approx(first["magnitude"], rel=1e-12)
    for key in ("before", "after"):  # the model as the noise model compares it: sqrt(|m|² + σ²)
        assert ch[key]["magnitude"] == pytest.approx(job["report"]["overlays"][0][key], rel=1e-12)
    assert all(c["measured"]["phase_deg"] is not None and not c["magnitude_only"] for c in rest)


def test_the_overlays_wait_for_the_run_and_name_an_unknown_one(client, run):
    assert client.get(f"/api/gap/{'0' * 24}/overlays").status_code == 404
    client.app.state.threads[0].worker.stop()  # nothing runs from here on (the module's last test)
    client.app.state.threads[0].join(30)
    queued = client.post("/api/gap", json={"example": "compact-inertia"}).json()["id"]
    r = client.get(f"/api/gap/{queued}/overlays")
    assert r.status_code == 409 and r.json()["detail"][0]["path"] == "id"
    assert "not done" in r.json()["errors"][0]
