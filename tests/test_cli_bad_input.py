"""Bad input on the command line: one ``mountopt: flag-or-file: reason`` line, exit 2, never
a traceback or an "internal error" (exit 70). In-process calls of the real entry point, tiny
inputs; where a bad flag must fail before any work, the work is replaced by a trap."""

from __future__ import annotations

import json
import os
import resource
import subprocess
import sys
from pathlib import Path

import pytest

from app.cli import main
from app.cli_common import PROCESSES_PER_CPU, max_processes

from .study_helpers import ROOT, example_system, small_study

EXAMPLES = ROOT / "examples"
SYSTEM = EXAMPLES / "fwd-diesel-i4.json"
MEASUREMENT = EXAMPLES / "measurement-compact-inertia.json"
RIDE = EXAMPLES / "ride-seed001-rem-vs-hem.json"


def run(argv, capsys) -> tuple[int, str, str]:
    try:
        code = main([str(a) for a in argv])
    except SystemExit as exc:  # argparse refuses a flag before any command runs
        code = exc.code
    out = capsys.readouterr()
    return code, out.out, out.err


def assert_refused(result, *lines: str) -> None:
    code, _, err = result
    assert "Traceback" not in err and "internal error" not in err, err
    assert err.splitlines() == [f"mountopt: {line}" for line in lines], err
    assert code == 2


def _trap(*_args, **_kwargs):
    raise AssertionError("the computation ran although a flag was bad")


@pytest.fixture()
def sqlite_env(monkeypatch):
    """No DATABASE_URL or MOUNTOPT_* variables from the caller: --db selects the database."""
    for name in list(os.environ):
        if name == "DATABASE_URL" or name.startswith("MOUNTOPT_"):
            monkeypatch.delenv(name)
    return monkeypatch


@pytest.fixture()
def a_file(tmp_path) -> Path:
    path = tmp_path / "ok.json"
    path.write_text("{}")
    return path


# --- argparse: one line, the flag named -------------------------------------------------


def test_argparse_errors_are_one_line(capsys):
    assert_refused(run(["evaluate"], capsys), "the following arguments are required: system")
    # a missing subcommand names the choices (argparse named its internal dest, "study_command")
    assert_refused(
        run([], capsys),
        "a command is required: evaluate, study, serve, worker, db, token, ride, gap, "
        "synth-measurement, sensitivity, what-if (see mountopt --help)",
    )
    assert_refused(run(["study"], capsys), "study: a command is required: run (see mountopt study --help)")
    assert_refused(run(["db"], capsys), "db: a command is required: upgrade, current (see mountopt db --help)")


@pytest.fixture()
def no_service(monkeypatch):
    """serve and worker replaced by traps: a flag that slips through fails the test instead of
    starting a server, or a worker with a pool of 100000 processes."""
    monkeypatch.setattr("app.cli_service.cmd_serve", _trap)
    monkeypatch.setattr("app.cli_service.cmd_worker", _trap)
    monkeypatch.setattr("solver.runner.run_study", _trap)


@pytest.mark.parametrize("port", ["-1", "70000"])
def test_serve_port_out_of_range(no_service, tmp_path, capsys, port):
    assert_refused(
        run(["serve", "--port", port, "--db", tmp_path / "x.sqlite", "--no-worker"], capsys),
        f"--port: must be 0..65535 (got {port})",
    )


def test_serve_workers_must_not_be_negative(no_service, capsys):
    assert_refused(run(["serve", "--workers", "-3"], capsys), "--workers: -3 must be at least 0")


@pytest.mark.parametrize("command", [["study", "run", "s.json", "--out", "o"], ["worker", "--exit-when-idle"]])
def test_processes_are_capped(no_service, capsys, command):
    assert_refused(
        run([*command, "--processes", "100000"], capsys),
        f"--processes: at most {max_processes()} ({PROCESSES_PER_CPU} × the {os.cpu_count()} CPUs "
        "of this machine; got 100000)",
    )


def test_worker_max_studies_must_be_positive(no_service, capsys):
    assert_refused(
        run(["worker", "--max-studies", "-1", "--exit-when-idle"], capsys), "--max-studies: -1 must be at least 1"
    )


# --- study run: --out and --dask ----------------------------------------------------------


@pytest.fixture()
def study_file(tmp_path) -> Path:
    path = tmp_path / "study.json"
    path.write_text(json.dumps(small_study(population=8, generations=1, samples=2)))
    return path


def test_study_out_that_is_a_file_or_under_a_file(study_file, a_file, capsys, monkeypatch):
    monkeypatch.setattr("solver.runner.run_study", _trap)
    assert_refused(
        run(["study", "run", study_file, "--out", a_file, "--quiet"], capsys),
        f"--out: {a_file} exists and is not a directory",
    )
    assert_refused(
        run(["study", "run", study_file, "--out", a_file / "sub", "--quiet"], capsys),
        f"--out: cannot create {a_file / 'sub'} (Not a directory)",
    )


def test_study_bad_dask_address(study_file, tmp_path, capsys, monkeypatch):
    monkeypatch.setenv("DASK_SCHEDULER_ADDRESS", "")  # restored after the test (the command sets it)
    monkeypatch.setattr("solver.runner.run_study", _trap)
    assert_refused(
        run(["study", "run", study_file, "--out", tmp_path / "o", "--dask", "bogus", "--quiet"], capsys),
        "--dask: cannot reach the Dask scheduler 'bogus' (missing port number in address 'bogus')",
    )
    # without --quiet it says first what it waits for: a refused address takes the 30 s timeout
    code, _, err = run(["study", "run", study_file, "--out", tmp_path / "o2", "--dask", "bogus"], capsys)
    assert code == 2 and err.splitlines()[0] == "mountopt: connecting to the Dask scheduler bogus (gives up after 30 s)"


# --- the database and the settings ----------------------------------------------------------


def test_db_that_is_a_directory_or_not_sqlite(sqlite_env, tmp_path, a_file, capsys):
    assert_refused(
        run(["db", "current", "--db", tmp_path], capsys), f"--db: {tmp_path} is a directory, not a SQLite database file"
    )
    for command in (["db", "current"], ["db", "upgrade"], ["token", "list"], ["worker", "--exit-when-idle"]):
        assert_refused(run([*command, "--db", a_file], capsys), f"--db: {a_file} is not a SQLite database")
    assert_refused(run(["db", "upgrade", "--db", a_file / "x.sqlite"], capsys), f"--db: {a_file} is not a directory")


def test_db_current_of_a_missing_file_says_so_and_creates_nothing(sqlite_env, tmp_path, capsys):
    db = tmp_path / "nowhere" / "x.sqlite"
    assert_refused(
        run(["db", "current", "--db", db], capsys), f"--db: {db} does not exist (`mountopt db upgrade` creates it)"
    )
    assert not db.parent.exists()


def test_db_upgrade_to_an_unknown_revision(sqlite_env, tmp_path, capsys):
    from app.cli_service import _known_revisions

    db = tmp_path / "x.sqlite"
    assert_refused(
        run(["db", "upgrade", "nonsense", "--db", db], capsys),
        f"revision: no migration 'nonsense' (known: {', '.join(_known_revisions())}, head)",
    )
    assert not db.exists()


def test_unsupported_database_url(sqlite_env, capsys):
    sqlite_env.setenv("DATABASE_URL", "bogus://x")
    assert_refused(
        run(["db", "current"], capsys),
        "DATABASE_URL: unsupported database 'bogus' (use sqlite:///FILE or "
        "postgresql+psycopg://USER:PASSWORD@HOST/NAME)",
    )


def test_worker_with_an_unsupported_database_url(sqlite_env, capsys):
    sqlite_env.setenv("DATABASE_URL", "bogus://x")
    code, _, err = run(["worker", "--exit-when-idle"], capsys)
    assert code == 2 and err.splitlines()[-1].startswith("mountopt: DATABASE_URL: unsupported database 'bogus'")
    assert "Traceback" not in err and "internal error" not in err


def test_invalid_settings_name_the_environment_variable(sqlite_env, tmp_path, capsys):
    db = tmp_path / "x.sqlite"
    sqlite_env.setenv("MOUNTOPT_MAX_PAGE_SIZE", "abc")
    sqlite_env.setenv("MOUNTOPT_AUTH", "maybe")
    assert_refused(
        run(["serve", "--db", db, "--no-worker"], capsys),
        "MOUNTOPT_MAX_PAGE_SIZE: must be a valid integer, unable to parse string as an integer (got 'abc')",
        "MOUNTOPT_AUTH: must be a valid boolean, unable to interpret input (got 'maybe')",
    )
    sqlite_env.delenv("MOUNTOPT_MAX_PAGE_SIZE")
    sqlite_env.delenv("MOUNTOPT_AUTH")
    sqlite_env.setenv("MOUNTOPT_STALE_TIMEOUT_S", "1")
    assert_refused(
        run(["token", "list", "--db", db], capsys),
        "settings: MOUNTOPT_STALE_TIMEOUT_S must be larger than MOUNTOPT_HEARTBEAT_INTERVAL_S",
    )
    sqlite_env.delenv("MOUNTOPT_STALE_TIMEOUT_S")
    # was an OSError from the first examples route, after the server had started
    sqlite_env.setenv("MOUNTOPT_EXAMPLES_DIR", str(tmp_path / "nowhere"))
    assert_refused(
        run(["serve", "--db", db, "--no-worker"], capsys),
        f"MOUNTOPT_EXAMPLES_DIR: path does not point to a directory (got '{tmp_path / 'nowhere'}')",
    )
    assert not db.exists()


def test_token_name_with_control_characters(sqlite_env, tmp_path, capsys):
    db = tmp_path / "x.sqlite"
    assert_refused(
        run(["token", "create", "--name", "a\nb", "--db", db], capsys),
        "--name: must not contain control characters (U+000A at character 1)",
    )
    assert not db.exists()


# --- evaluate ------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "flags, line",
    [
        (["--tra-frequency", "nan"], "--tra-frequency: must be a finite number (got nan)"),
        (["--tra-frequency", "-1"], "--tra-frequency: must be > 0 (got -1.0)"),
        (["--tra-frequency", "0"], "--tra-frequency: must be > 0 (got 0.0)"),
        (["--sweep-from", "-600"], "--sweep-from: must be > 0 (got -600.0)"),
        (["--sweep-to", "inf"], "--sweep-to: must be a finite number (got inf)"),
        (["--sweep-to", "1e300"], "--sweep-to: must be <= 100000 (got 1e+300)"),
        (
            ["--sweep-from", "1200", "--sweep-to", "600"],
            "--sweep-from/--sweep-to: the first speed must be below the last (got 1200 and 600)",
        ),
    ],
)
def test_evaluate_settings_are_checked_as_the_api_checks_them(capsys, flags, line):
    assert_refused(run(["evaluate", SYSTEM, *flags, "--json"], capsys), line)


def test_evaluate_json_is_strict(capsys, monkeypatch):
    monkeypatch.setattr(
        "models.summary.evaluation_dict", lambda batch, ev: {"index": float("nan"), "f": [float("inf")]}
    )
    code, out, err = run(["evaluate", SYSTEM, "--json"], capsys)
    assert code == 0, err
    assert json.loads(out, parse_constant=lambda c: pytest.fail(f"non-strict JSON: {c}")) == {
        "index": None,
        "f": [None],
    }


# --- synth-measurement ----------------------------------------------------------------------


def synth(tmp_path, capsys, *flags, system=SYSTEM):
    return run(["synth-measurement", system, *flags, "--out", tmp_path / "m.json"], capsys)


@pytest.mark.parametrize(
    "effect, line",
    [
        ('{"type": "flexible_body"}', "--effect.frequency_hz: field required"),
        ('{"type": "tuned_absorber"}', "--effect.at: field required"),
        ('{"type": "force_component"}', "--effect.position: field required"),
        ("x" * 300, "--effect: invalid JSON: Expecting value (column 1)"),
        ("[" * 100_000, "--effect: invalid JSON: nested too deeply"),
    ],
)
def test_synth_effect_errors_name_the_field(tmp_path, capsys, effect, line):
    assert_refused(synth(tmp_path, capsys, "--effect", effect), line)


def test_synth_seed_names_the_seed(tmp_path, capsys):
    assert_refused(synth(tmp_path, capsys, "--seed", "-1"), "--seed: -1 must be at least 0")


def test_synth_bad_truth_is_named_and_nothing_is_written(tmp_path, capsys):
    assert_refused(synth(tmp_path, capsys, "--truth", tmp_path), f"--truth: {tmp_path} is a directory")
    assert not (tmp_path / "m.json").exists()


def test_synth_unknown_magnitude_only_channel(tmp_path, capsys):
    assert_refused(
        synth(tmp_path, capsys, "--compact", "--magnitude-only", "LHM_pt_z", "NOPE"),
        "--magnitude-only: no channel 'NOPE' (channels: LHM_pt_z, LHM_body_z, F_LHM_w, RHM_pt_z, "
        "RHM_body_z, F_RHM_w, LTR_pt_z, LTR_body_z, F_LTR_axial, UTR_pt_z, UTR_body_z, F_UTR_axial)",
    )


def test_synth_refuses_a_physically_impossible_system(tmp_path, capsys):
    from models.checks import physical_errors
    from models.system import parse_system

    data = example_system()
    data["mounts"] = [data["mounts"][2]]  # one rod cannot carry a powertrain
    rod = tmp_path / "rod.json"
    rod.write_text(json.dumps(data))
    errors = physical_errors(parse_system(data))
    assert errors and "cannot carry the powertrain" in errors[0]
    assert_refused(synth(tmp_path, capsys, system=rod), *[f"{rod}: {e}" for e in errors])
    assert not (tmp_path / "m.json").exists()


def test_synth_writes_strict_json_or_nothing(tmp_path, capsys, monkeypatch):
    nan_measurement = {"channels": [{"re": [float("nan")]}], "sweep": {"rpm": [600.0]}}
    monkeypatch.setattr("solver.gap.synth.synthesize", lambda *a, **k: nan_measurement)
    assert_refused(
        synth(tmp_path, capsys),
        f"{SYSTEM}: the simulated measurement is not finite (NaN or infinity); "
        "check the system's masses, stiffnesses and positions",
    )
    assert not (tmp_path / "m.json").exists()


# --- gap and ride ---------------------------------------------------------------------------


def test_gap_missing_file_names_the_path_once(tmp_path, capsys):
    missing = tmp_path / "nope.json"
    assert_refused(
        run(["gap", missing, "--out", tmp_path / "g"], capsys), f"{missing}: could not read (No such file or directory)"
    )


def test_gap_bad_out_fails_before_the_workflow(tmp_path, a_file, capsys, monkeypatch):
    monkeypatch.setattr("solver.gap.workflow.run_gap", _trap)
    assert_refused(
        run(["gap", MEASUREMENT, "--out", a_file / "x"], capsys),
        f"--out: cannot create {a_file / 'x'} (Not a directory)",
    )


def test_ride_bad_out_fails_before_the_simulation(a_file, capsys, monkeypatch):
    monkeypatch.setattr("models.ride.scenario.run_scenario", _trap)
    assert_refused(run(["ride", RIDE, "--out", a_file], capsys), f"--out: {a_file} exists and is not a directory")


def test_ride_deeply_nested_json(tmp_path, capsys):
    deep = tmp_path / "deep.json"
    deep.write_text("[" * 100_000)
    assert_refused(run(["ride", deep], capsys), f"{deep}: invalid JSON: nested too deeply")


def _address_space_limit():
    limit = 2_000_000_000  # an unbounded read of /dev/zero dies with MemoryError, not the machine
    resource.setrlimit(resource.RLIMIT_AS, (limit, limit))


def test_ride_reads_at_most_the_file_size_cap():
    from models.spec_fields import MAX_FILE_BYTES

    out = subprocess.run(
        [sys.executable, "-m", "app.cli", "ride", "/dev/zero"],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=120,
        preexec_fn=_address_space_limit,
    )
    assert "Traceback" not in out.stderr and "internal error" not in out.stderr
    assert out.stderr.splitlines() == [f"mountopt: /dev/zero: could not read (larger than {MAX_FILE_BYTES} bytes)"]
    assert out.returncode == 2


# --- a document of another format --------------------------------------------------------------

STUDY = EXAMPLES / "robust-study.json"


@pytest.mark.parametrize(
    "argv, given, readers",
    [
        (
            ["evaluate", STUDY],
            STUDY,
            "mountopt.study/1 document, not a mountopt.system/1 one: "
            "`mountopt study run` and POST /api/studies read it",
        ),
        (
            ["study", "run", SYSTEM, "--out", "{tmp}/o"],
            SYSTEM,
            "mountopt.system/1 document, not a "
            "mountopt.study/1 one: `mountopt evaluate` and POST /api/evaluate read it",
        ),
        (
            ["gap", RIDE, "--out", "{tmp}/o"],
            RIDE,
            "mountopt.ride/1 document, not a mountopt.measurement/1 one: `mountopt ride` and POST /api/ride read it",
        ),
        (
            ["ride", MEASUREMENT],
            MEASUREMENT,
            "mountopt.measurement/1 document, not a mountopt.ride/1 one: `mountopt gap` and POST /api/gap read it",
        ),
    ],
)
def test_another_format_is_named_in_one_line(argv, given, readers, tmp_path):
    # `python -m app.cli`, as a subprocess: run as __main__ the module once raised a CliError
    # that its own handler (another class object) did not catch: "internal error", exit 70.
    argv = [str(a).replace("{tmp}", str(tmp_path)) for a in argv]
    out = subprocess.run(
        [sys.executable, "-m", "app.cli", *argv], cwd=ROOT, capture_output=True, text=True, timeout=300
    )
    assert out.stderr.splitlines() == [f"mountopt: {given}: format: this is a {readers}"], out.stderr
    assert out.returncode == 2
