"""`mountopt ride` (app/cli_ride.py) and `POST /api/ride` (app/api/routes/ride.py)."""

import argparse
import json
import math
from pathlib import Path

import pytest

from app import cli_ride

from .service_helpers import make_client

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


def _small_scenario(tmp_path=None):
    sc = json.loads((EXAMPLES / "ride-seed001-rem-vs-hem.json").read_text())
    sc["simulation"].update({"duration": 2.0, "warmup": 0.5, "fs": 500.0})
    return sc


def _run_cli(argv):
    from app.cli_common import run_command  # bad input: its lines on stderr, exit 2

    parser = argparse.ArgumentParser(prog="mountopt")
    sub = parser.add_subparsers(dest="command", required=True)
    cli_ride.register(sub)
    return run_command(parser.parse_args(argv))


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


def test_cli_says_each_case_and_turns_a_wide_table(tmp_path, capsys):
    sc = _small_scenario()
    sc["cases"] = [{**c, "name": f"{c['name']} #{i}"} for i in range(3) for c in sc["cases"]]  # 6 cases
    f = tmp_path / "sc.json"
    f.write_text(json.dumps(sc))
    assert _run_cli(["ride", str(f)]) == 0
    out, err = capsys.readouterr()
    names = [c["name"] for c in sc["cases"]]
    assert err.splitlines() == [f"ride: case {i + 1}/6: {n}" for i, n in enumerate(names)]
    # six columns side by side would be wider than 100 characters: one row per case instead
    lines = out.splitlines()
    assert lines[2].split() == ["case", "awb", "awphi", "awteta", "ab", "aphi", "ateta"]
    assert [line.rsplit(None, 6)[0] for line in lines[4:]] == names
    assert max(len(line) for line in lines[2:]) <= 100
    assert _run_cli(["ride", str(f), "--quiet"]) == 0
    assert capsys.readouterr().err == ""


def test_cli_bad_input_exit_2_one_line_per_error(tmp_path, capsys):
    sc = _small_scenario()
    sc["simulation"]["fs"] = 10.0
    sc["vehicle"]["body"]["mass"] = -1
    f = tmp_path / "bad.json"
    f.write_text(json.dumps(sc))
    assert _run_cli(["ride", str(f)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    # two cases (REM, HEM), two errors each
    assert f"mountopt: {f}: cases[0].vehicle.body.mass: must be > 0 (got -1)" in err
    assert sum("simulation.fs" in e for e in err) == 2 and len(err) == 4
    assert "Traceback" not in "".join(err)


def test_cli_missing_file_and_bad_json(tmp_path, capsys):
    assert _run_cli(["ride", str(tmp_path / "nope.json")]) == 2
    f = tmp_path / "x.json"
    f.write_text("{not json")
    assert _run_cli(["ride", str(f)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err[0].endswith("nope.json: could not read (No such file or directory)")
    assert err[1].startswith(f"mountopt: {f}: line 1 column 2: invalid JSON: "), err


@pytest.fixture(scope="module")
def client(tmp_path_factory):
    """The real app (auth off) on its own SQLite file: POST /api/ride asks who calls."""
    with make_client(tmp_path_factory.mktemp("ride-api"), upgrade=True, raise_server_exceptions=True) as c:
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
    assert r.status_code == 422 and r.json()["detail"][0]["path"] == "example"
    sc = _small_scenario()
    sc["mounts"] = "REM"
    sc["mount_sets"]["REM"][1]["k"] = "stiff"
    r = client.post("/api/ride", json=sc)
    assert r.status_code == 422
    # the example's cases re-resolve the mount set, so the error is reported per case
    assert "cases[0].mounts[1].k: must be a finite number" in r.json()["errors"]
    assert r.json()["detail"][0] == {"path": "cases[0].mounts[1].k", "msg": "must be a finite number"}
    r = client.post("/api/ride", json={"format": "mountopt.ride/1", "model": "bicycle"})
    assert r.status_code == 422 and r.json()["errors"] == [
        "model: must be 'full_vehicle' or 'quarter_car' (got 'bicycle')"
    ]


def test_api_quarter_car_small_grid(client):
    sc = json.loads((EXAMPLES / "ride-seed000-quarter-car.json").read_text())
    sc["excitation"] = {"amplitudes_m": [2e-4], "omega_rad_s": {"start": 10, "stop": 50, "step": 5}}
    sc["mounts"] = sc["mounts"][:2]
    r = client.post("/api/ride", json=sc)
    assert r.status_code == 200
    t = r.json()["table"]
    assert [row["case"] for row in t] == ["case1 elastomer", "case2 hydraulic, standard decoupler"]


def test_api_refuses_a_stiff_quarter_car_by_its_cost(client):
    # A tyre of 1e12 N/m: RK45 would step at the wheel-hop rate, 1.3e5 rad/s, for hours; the
    # cost counts those steps (models/ride/quarter_car.py fastest_rate), so it is refused at once.
    sc = json.loads((EXAMPLES / "ride-seed000-quarter-car.json").read_text())
    sc["vehicle"]["k_t"] = 1e12
    r = client.post("/api/ride", json=sc)
    assert r.status_code == 422, r.text
    assert "needs 1.29e+09 time steps over its cases, more than max_ride_steps = 1e+07" in r.json()["errors"][0]


def test_api_refuses_nan_and_costly_scenarios_naming_the_field(tmp_path):
    with make_client(
        tmp_path, upgrade=True, raise_server_exceptions=True, max_ride_steps=60_000, submit_rate_limit=3
    ) as c:
        sc = _small_scenario()
        raw = json.dumps(sc).replace('"duration": 2.0', '"duration": NaN')
        r = c.post("/api/ride", content=raw, headers={"content-type": "application/json"})
        assert r.status_code == 422 and r.json()["errors"] == ["simulation.duration: must be a finite number (got NaN)"]
        # the small scenario: 2 cases × (0.5 + 2) s × 500 Hz = 2500 steps; the example 100,000
        r = c.post("/api/ride", json={"example": "ride-seed001-rem-vs-hem.json"})
        assert r.status_code == 422
        assert r.json()["detail"][0]["path"] == "simulation.duration"
        assert "needs 1e+05 time steps over its cases, more than max_ride_steps = 6e+04" in r.json()["errors"][0]
        # every request counts towards the submission rate: the fourth in the window is refused
        assert c.post("/api/ride", json=sc).status_code == 200
        r = c.post("/api/ride", json=sc)
        assert r.status_code == 429 and "submit_rate_limit = 3" in r.json()["errors"][0] and r.headers["Retry-After"]


def test_examples_dir_setting_serves_ride_and_gap_examples(tmp_path):
    """MOUNTOPT_EXAMPLES_DIR (the Docker image sets it) is where every examples route looks."""
    folder = tmp_path / "examples"
    folder.mkdir()
    (folder / "ride-only.json").write_text(json.dumps({**_small_scenario(), "name": "the only ride"}))
    measurement = json.loads((EXAMPLES / "measurement-nominal.json").read_text())
    measurement["system"] = json.loads((EXAMPLES / measurement["system"]).read_text())
    (folder / "measurement-only.json").write_text(json.dumps(measurement))
    with make_client(tmp_path, upgrade=True, raise_server_exceptions=True, examples_dir=folder) as c:
        assert [e["file"] for e in c.get("/api/ride/examples").json()["examples"]] == ["ride-only.json"]
        assert c.get("/api/gap/examples").json() == {"examples": ["only"]}
        r = c.post("/api/ride", json={"example": "ride-only.json"})
        assert r.status_code == 200 and [row["case"] for row in r.json()["table"]] == ["REM 1400 rpm", "HEM 1400 rpm"]
        r = c.post("/api/ride", json={"example": "ride-seed000-quarter-car.json"})
        assert r.status_code == 422 and r.json()["detail"][0]["path"] == "example"
        assert c.post("/api/gap", json={"example": "only"}).status_code == 202
        assert c.post("/api/gap", json={"example": "nominal"}).status_code == 422
