"""`mountopt ride` (app/cli_ride.py) and `POST /api/ride` (app/ride_routes.py)."""
import argparse
import json
import math

import pytest
from fastapi.testclient import TestClient

from app import cli_ride, ride_routes
from app.main import create_app
from app.settings import Settings


def _small_scenario(tmp_path=None):
    sc = json.loads((ride_routes.EXAMPLES_DIR / "ride-seed001-rem-vs-hem.json").read_text())
    sc["simulation"].update({"duration": 2.0, "warmup": 0.5, "fs": 500.0})
    return sc


def _run_cli(argv):
    parser = argparse.ArgumentParser(prog="mountopt")
    sub = parser.add_subparsers(dest="command", required=True)
    cli_ride.register(sub)
    args = parser.parse_args(argv)
    return args.func(args)


def test_cli_prints_cases_side_by_side_and_writes_outputs(tmp_path, capsys):
    f = tmp_path / "sc.json"
    f.write_text(json.dumps(_small_scenario()))
    rc = _run_cli(["ride", str(f), "--out", str(tmp_path / "out")])
    out = capsys.readouterr().out
    assert rc == 0
    header = [line for line in out.splitlines() if line.startswith("measure")][0]
    assert "REM 1400 rpm" in header and "HEM 1400 rpm" in header
    assert any(line.startswith("awb") for line in out.splitlines())
    res = json.loads((tmp_path / "out" / "result.json").read_text())
    assert len(res["cases"]) == 2
    names = sorted(p.name for p in (tmp_path / "out").iterdir())
    assert "00_REM_1400_rpm_time.csv" in names and "01_HEM_1400_rpm_psd.csv" in names


def test_cli_bad_input_exit_2_one_line_per_error(tmp_path, capsys):
    sc = _small_scenario()
    sc["simulation"]["fs"] = 10.0
    sc["vehicle"]["body"]["mass"] = -1
    f = tmp_path / "bad.json"
    f.write_text(json.dumps(sc))
    assert _run_cli(["ride", str(f)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    # two cases (REM, HEM), two errors each
    assert f"mountopt: {f}: cases[0].vehicle.body.mass: must be > 0, got -1" in err
    assert sum("simulation.fs" in e for e in err) == 2 and len(err) == 4
    assert "Traceback" not in "".join(err)


def test_cli_missing_file_and_bad_json(tmp_path, capsys):
    assert _run_cli(["ride", str(tmp_path / "nope.json")]) == 2
    f = tmp_path / "x.json"
    f.write_text("{not json")
    assert _run_cli(["ride", str(f)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err[0].endswith("no such file") and "invalid JSON at line 1" in err[1]


@pytest.fixture(scope="module")
def client(tmp_path_factory):
    """The real app (auth off) on its own SQLite file: POST /api/ride asks who calls."""
    settings = Settings(db=tmp_path_factory.mktemp("ride-api") / "ride.sqlite", database_url=None)
    with TestClient(create_app(settings, upgrade=True, reaper=False)) as c:
        yield c


def test_api_examples_lists_ride_files(client):
    r = client.get("/api/ride/examples")
    assert r.status_code == 200
    files = [e["file"] for e in r.json()["examples"]]
    assert "ride-seed001-rem-vs-hem.json" in files and "ride-seed000-quarter-car.json" in files
    assert all(f.startswith("ride-") for f in files)


def test_api_runs_scenario_with_decimated_series(client):
    sc = _small_scenario()
    sc["outputs"] = {"psd": True, "time_histories": True}
    r = client.post("/api/ride", json=sc)
    assert r.status_code == 200
    body = json.loads(r.text)  # strict JSON: parse_constant would fail on NaN below
    json.loads(r.text, parse_constant=lambda c: (_ for _ in ()).throw(ValueError(c)))
    assert [row["case"] for row in body["table"]] == ["REM 1400 rpm", "HEM 1400 rpm"]
    for c in body["cases"]:
        assert all(len(v) <= 500 for v in c["psd"].values())
        assert all(len(v) <= 2000 for v in c["time"].values())
        assert len(c["time"]["t"]) > 100
        assert math.isfinite(c["rms"]["awb"])


def test_api_example_by_name_and_422_paths(client):
    r = client.post("/api/ride", json={"example": "no-such.json"})
    assert r.status_code == 422 and r.json()["detail"][0]["loc"] == ["body", "example"]
    sc = _small_scenario()
    sc["mounts"] = "REM"
    sc["mount_sets"]["REM"][1]["k"] = "stiff"
    r = client.post("/api/ride", json=sc)
    assert r.status_code == 422
    # the example's cases re-resolve the mount set, so the error is reported per case
    assert "cases[0].mounts[1].k: must be a finite number" in r.json()["errors"]
    assert r.json()["detail"][0]["loc"] == ["body", "cases", 0, "mounts", 1, "k"]
    r = client.post("/api/ride", json={"format": "mountopt.ride/1", "model": "bicycle"})
    assert r.status_code == 422 and r.json()["errors"] == ["model: must be 'full_vehicle' or 'quarter_car', got 'bicycle'"]


def test_api_quarter_car_small_grid(client):
    sc = json.loads((ride_routes.EXAMPLES_DIR / "ride-seed000-quarter-car.json").read_text())
    sc["excitation"] = {"amplitudes_m": [2e-4], "omega_rad_s": {"start": 10, "stop": 50, "step": 5}}
    sc["mounts"] = sc["mounts"][:2]
    r = client.post("/api/ride", json=sc)
    assert r.status_code == 200
    t = r.json()["table"]
    assert [row["case"] for row in t] == ["case1 elastomer", "case2 hydraulic, standard decoupler"]
