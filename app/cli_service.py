"""Service commands of the ``mountopt`` CLI: ``serve``, ``worker``, ``db`` and ``token``.

``register(subparsers)`` adds them to the main parser (app/cli.py wires it in). Each
command sets ``func`` returning an exit code.

- ``mountopt serve [--host 127.0.0.1] [--port 8000] [--db var/mountopt.sqlite] [--workers 1]
  [--no-worker] [--no-upgrade] [--no-example] [--auth]``: the API with embedded worker
  processes, on SQLite by default (DATABASE_URL selects another database). Applies the
  migrations, submits a small example study when the database is empty, prints the URL.
  ``--auth`` (or ``MOUNTOPT_AUTH=1``) requires bearer API tokens; off by default.
- ``mountopt worker [--max-studies N] [--exit-when-idle]``: one standalone worker process
  on DATABASE_URL (or the SQLite default).
- ``mountopt db upgrade [--db PATH]``, ``mountopt db current``: the schema migrations.
- ``mountopt token create --name N [--read-only]``, ``token list``, ``token revoke --name N``:
  API tokens (app/cli_token.py).
"""

from __future__ import annotations

import argparse
import json
import logging
import re
import signal
import sys
import threading
from pathlib import Path
from typing import Any

from .cli_common import CliError, Parser, port_number, positive_int, process_count, run_command, worker_count
from .cli_database import check_sqlite_file, database_errors, open_checked_storage, service_settings
from .cli_token import register as register_token

EXAMPLE_STUDY = "robust-study.json"
EXAMPLE_SIZE = {"population": 40, "generations": 6, "samples": 8, "reevaluation_samples": 50}


def _logging(verbose: bool = False) -> None:
    logging.basicConfig(
        level=logging.DEBUG if verbose else logging.INFO, format="%(asctime)s %(levelname)s %(name)s: %(message)s"
    )
    if not verbose:
        logging.getLogger("alembic").setLevel(logging.WARNING)


def example_study(settings) -> dict[str, Any]:  # noqa: ANN001
    """The shipped example study, scaled down to finish in seconds, with its system inlined."""
    from solver.study import load_study

    data = json.loads((settings.examples_path() / EXAMPLE_STUDY).read_text(encoding="utf-8"))
    data["name"] = "Example: the shipped robust study at demo size (population 40, 6 generations, 8 samples)"
    data["algorithm"].update(population=EXAMPLE_SIZE["population"], generations=EXAMPLE_SIZE["generations"])
    data["uncertainty"]["samples"] = EXAMPLE_SIZE["samples"]
    data.setdefault("settings", {})["reevaluation_samples"] = EXAMPLE_SIZE["reevaluation_samples"]
    return load_study(data, base_dir=settings.examples_path()).to_json()


def submit_example_if_empty(storage, settings) -> int | None:  # noqa: ANN001
    if storage.count_studies():
        return None
    spec = example_study(settings)
    row = storage.create_study(
        spec, name=spec["name"], owner=settings.default_owner, generations_total=spec["algorithm"]["generations"]
    )
    return row.id


def cmd_serve(args: argparse.Namespace) -> int:
    import uvicorn

    from .main import create_app, freeze_heap

    _logging(args.verbose)
    settings = service_settings(args)
    storage = open_checked_storage(args, settings, upgrade=not args.no_upgrade)
    if not args.no_example:
        example = settings.examples_path() / EXAMPLE_STUDY
        if not example.is_file():  # MOUNTOPT_EXAMPLES_DIR may hold other files: serve anyway
            print(
                f"mountopt: no example study {example} to submit (MOUNTOPT_EXAMPLES_DIR); serving without it",
                file=sys.stderr,
                flush=True,
            )
        elif (sid := submit_example_if_empty(storage, settings)) is not None:
            print(f"mountopt: submitted the example study as study {sid}", flush=True)
    if settings.auth:
        print("mountopt: auth is on: every /api request needs 'Authorization: Bearer <token>'", flush=True)
        if not storage.list_tokens():
            print(
                "mountopt: there are no API tokens yet: create one with `mountopt token create --name NAME`",
                file=sys.stderr,
                flush=True,
            )
    workers = 0 if args.no_worker else args.workers
    # The embedded workers are child processes at a lower priority with one kernel thread
    # each, not threads: a study's numpy work would otherwise hold the API's interpreter lock
    # and queue requests behind it (docs/benchmarks.md, "Load test"). They die with this process.
    app = create_app(settings, storage=storage, workers=0)

    class Server(uvicorn.Server):
        async def startup(self, sockets=None):  # noqa: ANN001
            await super().startup(sockets)
            if self.started:
                port = args.port
                for server in getattr(self, "servers", []):
                    for sock in server.sockets:
                        port = sock.getsockname()[1]
                        break
                host = "127.0.0.1" if args.host in ("0.0.0.0", "") else args.host
                print(f"mountopt serving on http://{host}:{port}", flush=True)

    server = Server(
        uvicorn.Config(
            app,
            host=args.host,
            port=args.port,
            log_level="info" if args.verbose else "warning",
            timeout_keep_alive=settings.keep_alive_s,
            backlog=settings.backlog,
            limit_concurrency=settings.max_connections,
        )
    )
    children = [_spawn_worker(settings, args.verbose) for _ in range(workers)]
    freeze_heap()
    try:
        server.run()
    finally:
        _stop_workers(children)
        storage.dispose()
    return 0


def _die_with_parent() -> None:
    """In the child: nice 10, and SIGTERM when the parent dies (Linux prctl PR_SET_PDEATHSIG)."""
    import ctypes
    import os

    os.nice(10)
    try:
        ctypes.CDLL("libc.so.6", use_errno=True).prctl(1, signal.SIGTERM)
    except (OSError, AttributeError):  # not Linux: the worker outlives a killed parent
        pass


def _spawn_worker(settings, verbose: bool):  # noqa: ANN001
    import subprocess

    import os

    argv = [sys.executable, "-m", "app.cli", "worker", "--processes", "1"] + (["--verbose"] if verbose else [])
    if not settings.database_url:  # otherwise the child reads the same DATABASE_URL
        argv += ["--db", str(Path(settings.db).resolve())]
    # One compiled-kernel thread per embedded worker: the API keeps a core for itself.
    env = {**os.environ, "NUMBA_NUM_THREADS": os.environ.get("NUMBA_NUM_THREADS", "1")}
    return subprocess.Popen(argv, env=env, preexec_fn=_die_with_parent, cwd=Path(__file__).resolve().parent.parent)


def _stop_workers(children) -> None:  # noqa: ANN001
    """SIGTERM: each worker finishes its generation and hands its study back to the queue."""
    import subprocess

    for child in children:
        child.terminate()
    for child in children:
        try:
            child.wait(timeout=60)
        except subprocess.TimeoutExpired:
            child.kill()


def cmd_worker(args: argparse.Namespace) -> int:
    from .worker import StudyRunner, Worker

    _logging(args.verbose)
    settings = service_settings(args)
    storage = open_checked_storage(args, settings)  # only the embedded SQLite default upgrades itself
    runner = StudyRunner(args.processes)
    worker = Worker(storage, settings, run=runner)

    def _stop(signum, _frame):  # noqa: ANN001
        logging.getLogger("mountopt.worker").info("signal %s: stopping after this generation", signum)
        worker.stop()

    if threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGTERM, _stop)
        signal.signal(signal.SIGINT, _stop)
    print(
        f"mountopt worker {worker.worker_id} on {storage.engine.url.render_as_string(hide_password=True)}", flush=True
    )
    try:
        worker.serve(max_studies=args.max_studies, exit_when_idle=args.exit_when_idle)
    finally:
        runner.close()
        storage.dispose()
    return 0


def _known_revisions() -> list[str]:
    from alembic.script import ScriptDirectory

    from .db import alembic_config

    return sorted(r.revision for r in ScriptDirectory.from_config(alembic_config()).walk_revisions())


def _check_revision(revision: str) -> None:
    """Refuse a plain revision name the migrations do not have before the database is touched
    (Alembic's relative forms such as ``+1`` are left to Alembic)."""
    known = _known_revisions()
    if re.fullmatch(r"\w+", revision) and revision not in (*known, "head", "heads", "base"):
        raise CliError([f"revision: no migration {revision!r} (known: {', '.join(known)}, head)"])


def _upgrade(engine, revision: str) -> None:  # noqa: ANN001
    from alembic.util import CommandError

    from .db import upgrade

    try:
        upgrade(engine, revision)
    except CommandError as exc:  # e.g. a relative revision past the head
        raise CliError([f"revision: {exc} (known: {', '.join(_known_revisions())}, head)"]) from None


def cmd_db(args: argparse.Namespace) -> int:
    from .db import current_revision, head_revision, make_engine

    settings = service_settings(args)
    if args.db_command == "upgrade":
        _check_revision(args.revision)
    check_sqlite_file(args, settings, must_exist=args.db_command == "current")  # `current` must not create it
    with database_errors(args, settings):
        engine = make_engine(settings.url, busy_timeout_ms=settings.sqlite_busy_timeout_ms)
    try:
        where = engine.url.render_as_string(hide_password=True)
        if args.db_command == "upgrade":
            with database_errors(args, settings):
                before = current_revision(engine)
            _upgrade(engine, args.revision)
            after = current_revision(engine)
            note = (
                ""
                if before != after or args.revision in ("head", "heads")
                else " (nothing to do: mountopt does not downgrade)"
            )
            print(f"mountopt: {where}: {before or 'empty'} -> {after}{note}")
        else:
            with database_errors(args, settings):
                current = current_revision(engine)
            head = head_revision()
            state = "at head" if current == head else f"head is {head}: run `mountopt db upgrade`"
            print(f"{where}: {current or 'empty'} ({state})")
    finally:
        engine.dispose()
    return 0


def register(subparsers) -> None:  # noqa: ANN001
    """Add ``serve``, ``worker`` and ``db`` to the ``mountopt`` subparsers."""
    serve = subparsers.add_parser("serve", help="start the API with an embedded worker (SQLite by default)")
    serve.add_argument("--host", default="127.0.0.1", help="interface to listen on (127.0.0.1)")
    serve.add_argument("--port", type=port_number, default=8000, help="port, 0..65535 (8000; 0 picks a free one)")
    serve.add_argument("--db", help="SQLite file of the embedded default (var/mountopt.sqlite)")
    serve.add_argument(
        "--workers",
        type=worker_count,
        default=1,
        help="embedded worker processes (1; 0 is --no-worker; at most 4 × the CPU count)",
    )
    serve.add_argument("--no-worker", action="store_true", help="no embedded worker (run `mountopt worker`s)")
    serve.add_argument("--no-upgrade", action="store_true", help="do not apply migrations; refuse an old schema")
    serve.add_argument("--no-example", action="store_true", help="do not submit the example study to an empty database")
    serve.add_argument(
        "--auth", action="store_true", help="require bearer API tokens (also MOUNTOPT_AUTH=1; default off: single user)"
    )
    serve.add_argument("-v", "--verbose", action="store_true")
    serve.set_defaults(func=cmd_serve)

    worker = subparsers.add_parser("worker", help="run a worker process (uses DATABASE_URL)")
    worker.add_argument("--db", help="SQLite file when DATABASE_URL is not set")
    worker.add_argument(
        "--max-studies",
        type=positive_int,
        default=None,
        help="exit after this many studies or model-gap runs (at least 1)",
    )
    worker.add_argument("--exit-when-idle", action="store_true", help="exit when the queue is empty")
    worker.add_argument(
        "--processes",
        type=process_count,
        default=None,
        help="local evaluation processes (default 1: in the worker process, a thread per core; "
        "N > 1: a pool of N processes; at most 4 × the CPU count)",
    )
    worker.add_argument("-v", "--verbose", action="store_true")
    worker.set_defaults(func=cmd_worker)

    dbp = subparsers.add_parser("db", help="database schema migrations")
    dbsub = dbp.add_subparsers(dest="db_command", required=True)
    up = dbsub.add_parser("upgrade", help="apply the migrations (to head)")
    up.add_argument("revision", nargs="?", default="head")
    up.add_argument("--db", help="SQLite file when DATABASE_URL is not set")
    up.set_defaults(func=cmd_db)
    cur = dbsub.add_parser("current", help="show the database's revision")
    cur.add_argument("--db", help="SQLite file when DATABASE_URL is not set")
    cur.set_defaults(func=cmd_db)

    register_token(subparsers)


def main(argv: list[str] | None = None) -> int:
    """Stand-alone entry: python -m app.cli_service ... (the same errors and exit codes as ``mountopt``)."""
    parser = Parser(prog="mountopt")
    register(parser.add_subparsers(dest="command", required=True))
    return run_command(parser.parse_args(argv))


if __name__ == "__main__":
    sys.exit(main())
