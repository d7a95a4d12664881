"""The mountopt command line, run as a user runs it: real processes, real files."""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import time
from pathlib import Path


from .service_helpers import mountopt
from .study_helpers import ROOT, small_study

EXAMPLE = ROOT / "examples" / "fwd-diesel-i4.json"


def test_evaluate_prints_the_report():
    out = mountopt("evaluate", EXAMPLE)
    assert out.returncode == 0, out.stderr
    for heading in ("On-ground modes", "Torque roll axis", "Load cases", "Idle response", "<- bounce"):
        assert heading in out.stdout


def test_evaluate_json_has_the_documented_keys():
    out = mountopt("evaluate", EXAMPLE, "--json")
    doc = json.loads(out.stdout)
    assert len(doc["modes"]["frequencies_hz"]) == 6 and len(doc["modes"]["energy_fraction"]) == 6
    assert doc["modes"]["frequencies_hz"] == sorted(doc["modes"]["frequencies_hz"])
    for key in ("bounce_hz",):
        assert key in doc["modes"]
    assert len(doc["tra"]["direction"]) == 3 and "index" in doc["tra"]
    case = doc["load_cases"]["full load 1st gear"]
    assert len(case["rotation_rad"]) == 3 and len(case["translation_m"]) == 3
    assert set(case["mount_deflection_m"]) == {"LHM", "RHM", "LTR", "UTR"}
    assert set(doc["response"]["points"]["LHSF"]["accel_db"]) == {"x", "y", "z"}
    assert len(doc["response"]["sweep"]["rpm"]) == len(doc["response"]["sweep"]["chassis_ke"]) == 61
    assert doc["max_mount_deflection_m"] > 0 and doc["max_rotation_deg"] > 0 and doc["response"]["chassis_ke_rms"] > 0


def test_bad_system_file_exits_2_with_one_line_per_error(tmp_path):
    data = json.loads(EXAMPLE.read_text())
    data["powertrain"]["mass"] = -1
    data["mounts"][0]["axes"]["w"] = [1, 0, 0]
    data["surprise"] = True
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps(data))
    out = mountopt("evaluate", bad)
    assert out.returncode == 2 and out.stdout == ""
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 3 and "Traceback" not in out.stderr
    assert any("powertrain.mass" in l for l in lines) and any("mounts[0].axes" in l for l in lines)
    assert any("surprise: unknown field" in l for l in lines)


def test_singular_mounting_is_refused(tmp_path):
    data = json.loads(EXAMPLE.read_text())
    data["mounts"] = [data["mounts"][2]]  # one rod cannot carry a powertrain
    bad = tmp_path / "rod.json"
    bad.write_text(json.dumps(data))
    out = mountopt("evaluate", bad)
    assert out.returncode == 2 and "cannot carry the powertrain" in out.stderr


def test_broken_json_and_missing_file(tmp_path):
    broken = tmp_path / "broken.json"
    broken.write_text('{"format": ')
    for path in (broken, tmp_path / "missing.json"):
        out = mountopt("evaluate", path)
        assert out.returncode == 2 and len(out.stderr.strip().splitlines()) == 1 and "Traceback" not in out.stderr


def _write_study(tmp_path, **kwargs) -> Path:
    path = tmp_path / "study.json"
    path.write_text(json.dumps(small_study(**kwargs)))
    return path


def test_study_run_writes_its_outputs(tmp_path):
    out = mountopt("study", "run", _write_study(tmp_path), "--out", tmp_path / "run")
    assert out.returncode == 0, out.stderr
    for name in ("pareto.csv", "pareto.json", "history.json", "summary.txt", "checkpoint.pkl"):
        assert (tmp_path / "run" / name).is_file()
    assert "gen   4/4" in out.stderr and "eval/s" in out.stderr and "HV" in out.stderr and "ETA" in out.stderr
    pareto = json.loads((tmp_path / "run" / "pareto.json").read_text())
    history = json.loads((tmp_path / "run" / "history.json").read_text())
    assert [h["generation"] for h in history] == [1, 2, 3, 4]
    rows = (tmp_path / "run" / "pareto.csv").read_text().splitlines()
    assert len(rows) == len(pareto["pareto"]) + 1 and "reevaluated:tra_index.mean" in rows[0]


def test_study_bad_input_exits_2(tmp_path):
    data = small_study()
    data["design_variables"][0]["path"] = "mounts.NOPE.k0[0]"
    path = tmp_path / "bad-study.json"
    path.write_text(json.dumps(data))
    out = mountopt("study", "run", path, "--out", tmp_path / "run")
    assert out.returncode == 2 and "design_variables[0].path: unknown path" in out.stderr
    assert len(out.stderr.strip().splitlines()) == 1


def test_kill_9_mid_run_then_resume_gives_the_uninterrupted_front(tmp_path):
    study = _write_study(tmp_path, population=48, generations=8, samples=16)
    reference = mountopt("study", "run", study, "--out", tmp_path / "ref", "--quiet")
    assert reference.returncode == 0, reference.stderr
    run = tmp_path / "killed"
    proc = subprocess.Popen(
        [sys.executable, "-m", "app.cli", "study", "run", str(study), "--out", str(run), "--quiet"],
        cwd=ROOT,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    deadline = time.time() + 300
    while time.time() < deadline:
        history = run / "history.jsonl"
        if history.is_file() and len(history.read_text().splitlines()) >= 3:
            break
        time.sleep(0.02)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    done = len((run / "history.jsonl").read_text().splitlines())
    assert done < 8, "the run finished before it could be killed"
    resumed = mountopt("study", "run", study, "--out", run, "--resume", "--quiet")
    assert resumed.returncode == 0, resumed.stderr
    a = json.loads((tmp_path / "ref" / "pareto.json").read_text())
    b = json.loads((run / "pareto.json").read_text())
    assert a["pareto"] == b["pareto"]
    history = json.loads((run / "history.json").read_text())
    assert [h["generation"] for h in history] == list(range(1, 9))


def test_run_directory_appends_and_survives_a_torn_line(tmp_path):
    """history.jsonl is appended once per generation; after a crash a torn last line is
    skipped and a generation written again (by the resumed run) counts once, the last one."""
    from app.progress import RunDirectory
    from solver.recorder import GenerationRecord

    def record(gen: int, hv: float) -> GenerationRecord:
        return GenerationRecord(
            generation=gen,
            n_evals=4 * gen,
            n_systems=8 * gen,
            elapsed_s=0.1 * gen,
            hypervolume=hv,
            feasible=1,
            population=4,
            redraws=0,
            X=[[0.5]],
            F=[[1.0]],
            G=[[0.0]],
            rank=[0],
        )

    run = RunDirectory(tmp_path / "out")
    run.save_generation(record(1, 0.1), b"ck1")
    run.save_generation(record(2, 0.2), b"ck2")
    assert len(run.history_path.read_text().splitlines()) == 2  # appended, not rewritten
    with open(run.history_path, "a") as fh:  # a crash in the middle of appending generation 3
        fh.write('{"generation": 3, "n_evals": 12, "elap')
    run.save_generation(record(2, 0.25), b"ck2b")  # the resumed run writes generation 2 again
    history = run.history()
    assert [(h.generation, h.hypervolume) for h in history] == [(1, 0.1), (2, 0.25)]
    assert run.load_checkpoint() == b"ck2b"
