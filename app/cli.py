"""The ``mountopt`` command line. Bad input exits with code 2 and one line per error."""

from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path

from . import cli_gap, cli_ride, cli_sensitivity, cli_service
from .cli_common import (
    PROCESSES_PER_CPU,
    CliError,
    Parser,
    in_file,
    output_dir,
    positive_int,
    process_count,
    pydantic_lines,
    run_command,
)


def _load_system(path: str):
    from models.checks import physical_errors
    from models.system import SystemFileError, load_system_file

    try:
        spec = load_system_file(path)
    except SystemFileError as exc:
        raise CliError(in_file(path, exc.errors)) from None
    errors = physical_errors(spec)
    if errors:
        raise CliError(in_file(path, errors))
    return spec


_EVALUATE_FLAGS = {
    ("tra_frequency_hz",): "--tra-frequency",
    ("sweep_rpm", 0): "--sweep-from",
    ("sweep_rpm", 1): "--sweep-to",
    ("sweep_rpm", 2): "--sweep-points",
}


def evaluation_settings(args: argparse.Namespace):
    """The evaluate flags, checked as ``POST /api/evaluate`` checks its settings (one definition:
    ``models.evaluate.EvaluateSettings``, which imports no web framework)."""
    from pydantic import ValidationError

    from models.evaluate import EvaluateSettings, EvaluationSettings

    try:
        checked = EvaluateSettings(
            tra_frequency_hz=args.tra_frequency, sweep_rpm=(args.sweep_from, args.sweep_to, args.sweep_points)
        )
    except ValidationError as exc:
        raise CliError(
            pydantic_lines(exc, lambda loc: _EVALUATE_FLAGS.get(tuple(loc), "--sweep-from/--sweep-to"))
        ) from None
    return EvaluationSettings(tra_frequency_hz=checked.tra_frequency_hz, sweep_rpm=tuple(checked.sweep_rpm))


def cmd_evaluate(args: argparse.Namespace) -> int:
    from models.evaluate import evaluate
    from models.layout import batch_from_spec
    from models.summary import evaluation_dict

    from .storage import json_safe
    from .textreport import evaluation_text

    settings = evaluation_settings(args)
    spec = _load_system(args.system)
    batch = batch_from_spec(spec)
    summary = evaluation_dict(batch, evaluate(batch, settings))
    if args.json:  # strict JSON, as the API writes it: a non-finite value is null
        json.dump(json_safe(summary), sys.stdout, indent=1, allow_nan=False)
        sys.stdout.write("\n")
    else:
        sys.stdout.write(evaluation_text(spec.name, summary, list(spec.powertrain.crank_axis)))
    return 0


def _checkpoint_to_resume(run_dir, out: str, document: dict):  # noqa: ANN001 - a RunDirectory
    """The checkpoint of ``run_dir``, loaded, if it belongs to the study ``document``
    (``Study.to_json()``; a raised ``algorithm.generations`` is allowed), and whether to record
    the study: not in a run directory from before the study was recorded (no check there)."""
    from solver.runner import CheckpointError, load_checkpoint

    from .progress import study_differences

    blob = run_dir.load_checkpoint()
    if blob is None:
        raise CliError([f"--resume: no checkpoint in {out}; run without --resume first"])
    try:
        saved = run_dir.saved_study()
    except (OSError, ValueError) as exc:
        raise CliError(
            [f"--resume: {run_dir.study_path} is unreadable ({exc}): run without --resume into a new --out"]
        ) from None
    if saved is not None:
        saved = _as_recorded(saved)
    if saved is not None and (differences := study_differences(saved, document)):
        shown = ", ".join(differences[:6]) + (f", and {len(differences) - 6} more" if len(differences) > 6 else "")
        raise CliError(
            [
                f"--resume: the checkpoint in {out} is of a different study ({shown}): run it with its own "
                f"study file ({run_dir.study_path}; a field a file leaves out takes today's default, so write "
                "the recorded value) or choose another --out"
            ]
        )
    try:
        checkpoint = load_checkpoint(blob)
    except CheckpointError as exc:
        raise CliError(
            [f"--resume: {run_dir.checkpoint_path} is unreadable ({exc}): run without --resume into a new --out"]
        ) from None
    return checkpoint, saved is not None


def _as_recorded(saved: dict) -> dict:
    """The recorded study with the fields it left out filled as they ran then (a search it
    names none of ran plain NSGA-II; solver/study.py ``StudySpec._resolve_search``)."""
    from solver.study import StudyFileError, load_study

    try:
        return load_study(saved, stored=True).to_json()
    except StudyFileError:
        return saved  # compared as written: the differences then say what is off


def cmd_study_run(args: argparse.Namespace) -> int:
    from solver.outputs import write_outputs
    from solver.runner import run_study
    from solver.study import StudyFileError, load_study_file

    from .progress import ProgressBar, RunDirectory

    try:
        study = load_study_file(args.study)
    except StudyFileError as exc:
        raise CliError(in_file(args.study, exc.errors)) from None
    run_dir = RunDirectory(output_dir("--out", args.out))
    document = study.to_json()
    checkpoint = None
    record_study = not args.resume
    if args.resume:
        checkpoint, record_study = _checkpoint_to_resume(run_dir, args.out, document)
    elif run_dir.has_checkpoint():
        raise CliError(
            [f"--out: {args.out} holds a checkpoint of an earlier run; pass --resume or choose another directory"]
        )
    bar = ProgressBar(study, enabled=not args.quiet)

    def on_generation(record, blob):
        run_dir.save_generation(record, blob)
        bar.update(record)

    from solver.parallel import SCHEDULER_ENV, local_mapper, mapper_from_environment

    if args.dask:
        os.environ[SCHEDULER_ENV] = args.dask
    if os.environ.get(SCHEDULER_ENV) and not args.quiet:  # a refused address takes the 30 s timeout to say so
        print(
            f"mountopt: connecting to the Dask scheduler {os.environ[SCHEDULER_ENV]} (gives up after 30 s)",
            file=sys.stderr,
            flush=True,
        )
    try:
        map_chunks, client = mapper_from_environment()
    except (OSError, ValueError) as exc:  # unreachable, or not an address at all ("bogus")
        flag = "--dask" if args.dask else SCHEDULER_ENV
        raise CliError([f"{flag}: cannot reach the Dask scheduler {os.environ[SCHEDULER_ENV]!r} ({exc})"]) from None
    pool = local_mapper(args.processes) if map_chunks is None else None
    if record_study:  # last before the run: a raised algorithm.generations is recorded once it applies
        run_dir.save_study(document)
    try:
        result = run_study(
            study,
            checkpoint=checkpoint,
            on_generation=on_generation,
            map_chunks=map_chunks or pool,
            chunk_size=args.chunk_size,
        )
    finally:
        if client is not None:
            client.close()
        if pool is not None:
            pool.close()
    bar.close()
    result.history = run_dir.history()  # the whole run, also across resumes
    write_outputs(Path(args.out), study, result)
    if not args.quiet:
        sys.stdout.write((Path(args.out) / "summary.txt").read_text())
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = Parser(prog="mountopt", description="Robust engine-mount design.")
    sub = parser.add_subparsers(dest="command", required=True)

    ev = sub.add_parser("evaluate", help="evaluate one system file and print the report")
    ev.add_argument("system", help="mountopt.system/1 JSON file")
    ev.add_argument("--json", action="store_true", help="print one JSON object instead of the text report")
    ev.add_argument("--tra-frequency", type=float, default=10.5, help="f_TRA of the decoupling index, Hz (10.5)")
    ev.add_argument("--sweep-from", type=float, default=600.0, help="first engine speed of the sweep, rpm")
    ev.add_argument("--sweep-to", type=float, default=1200.0, help="last engine speed of the sweep, rpm")
    ev.add_argument("--sweep-points", type=int, default=61, help="number of sweep points (61)")
    ev.set_defaults(func=cmd_evaluate)

    study = sub.add_parser("study", help="robust optimisation studies").add_subparsers(
        dest="study_command", required=True
    )
    run = study.add_parser("run", help="run a mountopt.study/1 file locally")
    run.add_argument("study", help="mountopt.study/1 JSON file")
    run.add_argument(
        "--out", required=True, help="output directory (pareto.csv, pareto.json, history.json, summary.txt)"
    )
    run.add_argument(
        "--resume",
        action="store_true",
        help="continue from the checkpoint in --out, with the study of that run (its copy: "
        "--out/study-resolved.json); only algorithm.generations may differ, raised, to run "
        "on for more generations (also after the run finished)",
    )
    run.add_argument("--quiet", action="store_true", help="no progress bar or summary")
    run.add_argument(
        "--dask", metavar="ADDRESS", help="evaluate on this Dask scheduler (default: $DASK_SCHEDULER_ADDRESS)"
    )
    run.add_argument(
        "--chunk-size",
        type=positive_int,
        default=None,
        help="most systems per physics call / Dask task (4096; in this process at most 1024)",
    )
    run.add_argument(
        "--processes",
        type=process_count,
        default=None,
        help="local evaluation processes (default 1: this process, a thread per core; "
        f"N > 1: a pool of N processes; at most {PROCESSES_PER_CPU} × the CPU count)",
    )
    run.set_defaults(func=cmd_study_run)

    cli_service.register(sub)
    cli_ride.register(sub)
    cli_gap.register(sub)
    cli_sensitivity.register(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    return run_command(build_parser().parse_args(argv))


if __name__ == "__main__":
    sys.exit(main())
