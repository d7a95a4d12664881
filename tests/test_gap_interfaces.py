"""The model-gap CLI (exit codes, one line per error) and the /api/gap job API (runs in the
store, run by a real worker)."""

from __future__ import annotations

import copy
import json
import time
from pathlib import Path

import pytest

from app import cli_gap
from app.cli import main as cli_main
from app.gap_storage import GapRunStore

from .service_helpers import make_client

ROOT = Path(__file__).resolve().parents[1]
EXAMPLE = ROOT / "examples" / "measurement-compact-inertia.json"
SYSTEM = ROOT / "examples" / "fwd-diesel-i4.json"


def run_cli(argv, capsys):
    code = cli_main(argv)  # the real `mountopt` entry point
    out = capsys.readouterr()
    return code, out.out, out.err


def test_cli_gap_writes_the_report(tmp_path, capsys):
    code, out, err = run_cli(["gap", str(EXAMPLE), "--out", str(tmp_path / "out")], capsys)
    assert code == 0, err
    assert "verdict: effect — powertrain_inertia" in out
    for name in ("report.json", "system-updated.json", "report.html"):
        assert (tmp_path / "out" / name).is_file()
    report = json.loads((tmp_path / "out" / "report.json").read_text())
    assert report["effect"]["main"]["value"] == pytest.approx(1.15, rel=0.1)


def test_cli_gap_bad_input_exit_2_one_line_each(tmp_path, capsys):
    data = json.loads(EXAMPLE.read_text())
    data["channels"][0]["point"] = "NOWHERE"
    data["channels"][1]["noise_std"] = -1
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps(data))
    code, out, err = run_cli(["gap", str(bad), "--out", str(tmp_path / "o")], capsys)
    assert code == 2
    lines = err.strip().splitlines()
    assert lines == [
        f"mountopt: {bad}: channels[0].point: no point or mount 'NOWHERE' (points: LHSF, RHSF; mounts: LHM, RHM, LTR, UTR)",
        f"mountopt: {bad}: channels[1].noise_std: must be > 0 (got -1.0)",
    ]
    assert "Traceback" not in err
    code, _, err = run_cli(["gap", str(tmp_path / "missing.json"), "--out", str(tmp_path / "o")], capsys)
    assert code == 2 and err.startswith("mountopt: ") and "could not read" in err
    (tmp_path / "notjson.json").write_text("{")
    code, _, err = run_cli(["gap", str(tmp_path / "notjson.json"), "--out", str(tmp_path / "o")], capsys)
    assert code == 2 and "invalid JSON" in err and len(err.strip().splitlines()) == 1


def test_cli_synth_measurement(tmp_path, capsys):
    out = tmp_path / "m.json"
    effect = '{"type": "bracket_compliance", "mount": "RHM", "stiffness": 8e5}'
    code, text, err = run_cli(
        [
            "synth-measurement",
            str(SYSTEM),
            "--effect",
            effect,
            "--noise",
            "0.02",
            "--seed",
            "3",
            "--out",
            str(out),
            "--truth",
            str(tmp_path / "truth.json"),
        ],
        capsys,
    )
    assert code == 0, err
    data = json.loads(out.read_text())
    assert data["format"] == "mountopt.measurement/1" and len(data["channels"]) == 38
    assert "bracket" not in out.read_text()
    assert json.loads((tmp_path / "truth.json").read_text())["effect"]["mount"] == "RHM"
    (tmp_path / "eff.json").write_text(
        '{"type": "tuned_absorber", "at": "LHSF", "mass": 10, "frequency_hz": 30, "damping_ratio": 0.05}'
    )
    code, _, err = run_cli(
        [
            "synth-measurement",
            str(SYSTEM),
            "--effect",
            "@" + str(tmp_path / "eff.json"),
            "--compact",
            "--out",
            str(out),
        ],
        capsys,
    )
    assert code == 0, err and len(json.loads(out.read_text())["channels"]) == 12


@pytest.mark.parametrize(
    "args, expected",
    [
        (
            ["--effect", '{"type": "mount_stiffness_scale", "mount": "NOPE", "scale": 2}'],
            "mountopt: --effect.mount: no mount 'NOPE'",
        ),
        (
            ["--effect", '{"type": "mount_stiffness_scale", "mount": "LHM", "scale": -2}'],
            "mountopt: --effect.scale: must be > 0",
        ),
        (["--effect", "{not json"], "mountopt: --effect: invalid JSON"),
        # the generator's own kinds are named too, not only the library's
        (
            ["--effect", '{"type": "warp_drive"}'],
            "mountopt: --effect.type: unknown effect type 'warp_drive' (the library's: "
            "frequency_stiffening, mount_stiffness_scale, damping, hydraulic_mount, bracket_compliance, body_mode, "
            "powertrain_inertia, excitation, extra_path; richer or outside it: flexible_body, tuned_absorber, force_component)\n",
        ),
        (["--noise", "-1"], "mountopt: --noise: must be > 0"),
    ],
)
def test_cli_synth_bad_input(tmp_path, capsys, args, expected):
    code, _, err = run_cli(["synth-measurement", str(SYSTEM), *args, "--out", str(tmp_path / "m.json")], capsys)
    assert code == 2
    assert err.startswith(expected), err
    assert "Traceback" not in err


def test_register_adds_both_commands():
    import argparse

    parser = argparse.ArgumentParser(prog="mountopt")
    cli_gap.register(parser.add_subparsers(dest="command"))
    assert parser.parse_args(["gap", "m.json", "--out", "d"]).func is cli_gap.cmd_gap
    assert parser.parse_args(["synth-measurement", "s.json", "--out", "f"]).func is cli_gap.cmd_synth


@pytest.fixture()
def client(tmp_path):
    """The real app on its own SQLite file, with one embedded worker thread that runs the jobs."""
    with make_client(
        tmp_path,
        workers=1,
        upgrade=True,
        raise_server_exceptions=True,
        worker_poll_s=0.1,
        max_gap_runs_per_owner=2,
        submit_rate_limit=0,
    ) as c:
        yield c


def wait(client, job_id, timeout=120):
    t0 = time.time()
    while time.time() - t0 < timeout:
        r = client.get(f"/api/gap/{job_id}")
        assert r.status_code == 200
        if r.json()["status"] in ("done", "failed"):
            return r.json()
        time.sleep(0.2)
    raise AssertionError("job did not finish")


def test_api_job_from_example_and_body(client):
    examples = client.get("/api/gap/examples").json()["examples"]
    assert "compact-inertia" in examples and "hydraulic" in examples
    r = client.post("/api/gap", json={"example": "compact-inertia"})
    assert r.status_code == 202 and r.headers["location"] == f"/api/gap/{r.json()['id']}"
    job = wait(client, r.json()["id"])
    assert job["status"] == "done" and job["report"]["verdict"] == "effect"
    assert job["report"]["effect"]["type"] == "powertrain_inertia"
    html = client.get(f"/api/gap/{job['id']}/report.html")
    assert html.status_code == 200 and html.headers["content-type"].startswith("text/html") and "<svg" in html.text
    body = json.loads(EXAMPLE.read_text())  # the file itself, system by name (examples/)
    r = client.post("/api/gap", json=body)
    assert r.status_code == 202
    assert wait(client, r.json()["id"])["report"]["verdict"] == "effect"


def test_api_bad_input_422_with_paths(client):
    body = json.loads(EXAMPLE.read_text())
    bad = copy.deepcopy(body)
    bad["channels"][2]["mount"] = "XYZ"
    bad["sweep"]["rpm"][0] = -1
    r = client.post("/api/gap", json=bad)
    assert r.status_code == 422
    paths = [d["path"] for d in r.json()["detail"]]
    assert "sweep.rpm[0]" in paths
    bad = copy.deepcopy(body)
    bad["channels"][2]["mount"] = "XYZ"
    r = client.post("/api/gap", json=bad)
    assert r.status_code == 422 and r.json()["detail"][0]["path"] == "channels[2].mount"
    r = client.post("/api/gap", content=b'{"format": NaN}', headers={"content-type": "application/json"})
    assert r.status_code == 422 and "NaN" in r.json()["errors"][0]
    r = client.post("/api/gap", json={"example": "nope"})
    assert r.status_code == 422 and r.json()["detail"][0]["path"] == "example"
    bad = copy.deepcopy(body)
    bad["system"] = "/etc/passwd"
    r = client.post("/api/gap", json=bad)
    assert r.status_code == 422 and r.json()["detail"][0]["path"] == "system"
    assert client.get("/api/gap/unknown").status_code == 404
    assert client.get("/api/gap/unknown/report.html").status_code == 404


def test_api_runs_are_stored_listed_and_deleted(client):
    r = client.post("/api/gap", json={"example": "compact-inertia"})
    job = wait(client, r.json()["id"])
    row = GapRunStore(client.app.state.storage).get(job["id"])  # the store holds the run and its report
    assert row.status == "done" and row.report["verdict"] == job["report"]["verdict"] == "effect"
    # the example names its system by file; the stored run holds it inline (reruns use it)
    assert row.measurement["system"] == json.loads(SYSTEM.read_text())
    page = client.get("/api/gap").json()
    assert page["total"] == 1 and page["items"][0]["id"] == job["id"] and page["items"][0]["verdict"] == "effect"
    assert "report" not in page["items"][0]
    system = client.get(f"/api/gap/{job['id']}/system.json")
    assert system.status_code == 200 and system.json() == job["report"]["updated_system"]
    assert [e["type"] for e in system.json()["effects"]] == ["powertrain_inertia"]
    assert client.delete(f"/api/gap/{job['id']}").status_code == 204
    assert client.get(f"/api/gap/{job['id']}").status_code == 404
    assert client.delete(f"/api/gap/{job['id']}").status_code == 404


def test_api_pending_runs_are_bounded_per_owner(client):
    store = GapRunStore(client.app.state.storage)
    body = json.loads(EXAMPLE.read_text())
    client.app.state.threads[0].worker.stop()  # nothing runs: the runs stay queued
    client.app.state.threads[0].join(30)
    ids = [client.post("/api/gap", json=body).json()["id"] for _ in range(2)]  # max_gap_runs_per_owner = 2
    r = client.post("/api/gap", json=body)
    assert r.status_code == 429 and r.json()["detail"][0]["path"] == "(owner)"
    assert "max_gap_runs_per_owner = 2" in r.json()["errors"][0]
    assert client.get(f"/api/gap/{ids[0]}/report.html").status_code == 409
    assert client.get(f"/api/gap/{ids[0]}/system.json").status_code == 409
    assert [store.get(i).status for i in ids] == ["queued", "queued"]


def test_viewer_page_is_self_contained():
    html = (ROOT / "app" / "web" / "gap.html").read_text()
    js = (ROOT / "app" / "web" / "gap.js").read_text()
    assert '<script type="module" src="/gap.js"></script>' in html and "/api/gap" in js
    # nothing from elsewhere: Plotly is the server's own copy (GET /vendor/plotly.min.js)
    assert '<script src="/vendor/plotly.min.js"></script>' in html and "://" not in html + js
