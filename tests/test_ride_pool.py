"""Rides run in a process pool of their own (app/compute.py), never on the API's threads;
and a ride refuses unknown fields, at the top level, nested and in a case's ``set``."""

from __future__ import annotations

import copy
import json
import statistics
import threading
import time
import urllib.request

import pytest

from .viewer_server import EXAMPLES, ViewerServer

JSON = {"content-type": "application/json"}


def _long_ride(seconds_of_road: float = 120.0) -> dict:
    """A full-vehicle ride; 120 s of road integrate for about 10 s on one core of the CI machine."""
    scenario = json.loads((EXAMPLES / "ride-seed001-rem-vs-hem.json").read_text())
    scenario["simulation"] = {**scenario.get("simulation", {}), "duration": seconds_of_road}
    return scenario


def _post(url: str, body: dict) -> tuple[int, dict]:
    req = urllib.request.Request(url, data=json.dumps(body).encode(), headers=JSON, method="POST")
    try:
        with urllib.request.urlopen(req, timeout=600) as r:
            return r.status, json.loads(r.read())
    except urllib.error.HTTPError as e:
        return e.code, json.loads(e.read())


def test_reads_stay_fast_while_two_rides_run(tmp_path):
    # two API threads: before, two rides held both and every read waited for them
    server = ViewerServer(tmp_path / "rides.sqlite", api_threads=2, ride_workers=2, submit_rate_limit=0).start()
    try:
        results: list[tuple[int, dict]] = []
        rides = [
            threading.Thread(target=lambda: results.append(_post(f"{server.url}/api/ride", _long_ride())))
            for _ in range(2)
        ]
        t0 = time.monotonic()
        for t in rides:
            t.start()
        deadline = time.monotonic() + 60
        while server.app.state.compute.pending < 2 and time.monotonic() < deadline:
            time.sleep(0.02)
        assert server.app.state.compute.pending == 2, results  # both rides are in the pool
        latencies = []
        while any(t.is_alive() for t in rides) and len(latencies) < 200:
            start = time.perf_counter()
            with urllib.request.urlopen(f"{server.url}/api/studies", timeout=30) as r:
                assert r.status == 200
            latencies.append(time.perf_counter() - start)
            time.sleep(0.02)
        for t in rides:
            t.join(600)
        assert [status for status, _ in results] == [200, 200], results
        assert len(latencies) >= 20, (len(latencies), time.monotonic() - t0)
        # generous for a loaded CI machine: before the pool, reads took seconds (bench/rides.py measures)
        assert max(latencies) < 1.0 and statistics.median(latencies) < 0.1, sorted(latencies)[-5:]
    finally:
        server.stop()


def test_rides_past_the_pending_limit_get_429(tmp_path):
    server = ViewerServer(tmp_path / "busy.sqlite", ride_workers=1, max_pending_rides=1, submit_rate_limit=0).start()
    try:
        first: list[tuple[int, dict]] = []
        t = threading.Thread(target=lambda: first.append(_post(f"{server.url}/api/ride", _long_ride())))
        t.start()
        deadline = time.monotonic() + 30
        while server.app.state.compute.pending == 0 and time.monotonic() < deadline:
            time.sleep(0.05)
        req = urllib.request.Request(
            f"{server.url}/api/ride", data=json.dumps(_long_ride(1.0)).encode(), headers=JSON, method="POST"
        )
        with pytest.raises(urllib.error.HTTPError) as err:
            urllib.request.urlopen(req, timeout=60)
        assert err.value.code == 429
        assert err.value.headers["Retry-After"]
        assert "max_pending_rides" in json.loads(err.value.read())["errors"][0]
        t.join(600)
        assert first[0][0] == 200
    finally:
        server.stop()


def test_unknown_ride_fields_are_refused(tmp_path):
    from fastapi.testclient import TestClient

    from app.main import create_app
    from app.settings import Settings

    base = json.loads((EXAMPLES / "ride-seed001-speed-table.json").read_text())
    quarter = json.loads((EXAMPLES / "ride-seed000-quarter-car.json").read_text())
    with TestClient(
        create_app(Settings(db=tmp_path / "r.sqlite", database_url=None), reaper=False), raise_server_exceptions=False
    ) as client:
        cases = []
        for mutate, path in [
            (lambda d: d.update(zzz=1), "zzz"),
            (lambda d: d["simulation"].update(durration=3), "simulation.durration"),
            (lambda d: d["vehicle"]["body"].update(mas=1), "vehicle.body.mas"),
            (lambda d: d["cases"][0]["set"].update({"operating.rppm": 1}), "cases[0].set.operating.rppm"),
            (lambda d: d["cases"][0].update(sett={}), "cases[0].sett"),
        ]:
            cases.append((base, mutate, path))
        cases.append((quarter, lambda d: d["mounts"][0].update(kk=1), "mounts[0].kk"))
        cases.append((quarter, lambda d: d["excitation"].update(amplitude=1), "excitation.amplitude"))
        for section in ("simulation", "excitation"):  # were a 500 (TypeError merging the defaults)
            cases.append((quarter, lambda d, k=section: d.update({k: []}), section))
        cases.append((base, lambda d: d.update(outputs="psd"), "outputs"))
        for original, mutate, path in cases:
            doc = copy.deepcopy(original)
            mutate(doc)
            r = client.post("/api/ride", content=json.dumps(doc), headers=JSON)
            assert r.status_code == 422, (path, r.text)
            assert [d["path"] for d in r.json()["detail"]] == [path]
            assert r.json()["detail"][0]["msg"].startswith(("unknown field", "must be an object"))
        r = client.post("/api/ride", json={"example": "ride-seed000-quarter-car.json", "zzz": 1})
        assert r.status_code == 422 and "zzz" in [d["path"] for d in r.json()["detail"]]
        schema = client.get("/openapi.json").json()["paths"]["/api/ride"]["post"]["requestBody"]
        variants = schema["content"]["application/json"]["schema"]["anyOf"]
        assert all(v["additionalProperties"] is False for v in variants)
        assert variants[0]["properties"]["simulation"]["additionalProperties"] is False


def test_shapes_the_validators_missed_are_422_not_500():
    from app.compute import run_ride

    quarter = json.loads((EXAMPLES / "ride-seed000-quarter-car.json").read_text())
    for mutate, path in [
        (lambda d: d["simulation"].update(method={}), "simulation.method"),
        (lambda d: d["mounts"][0].update(seed000=[1]), "mounts[0].seed000"),
    ]:
        doc = copy.deepcopy(quarter)
        doc.setdefault("simulation", {})
        mutate(doc)
        outcome, errors = run_ride(doc, 10**9)
        assert outcome == "errors" and errors[0].startswith(path), errors
