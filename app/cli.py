"""The ``mountopt`` command line. Bad input exits with code 2 and one line per error."""
from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path

EXIT_BAD_INPUT = 2
EXIT_INTERNAL = 70  # sysexits EX_SOFTWARE


class CliError(Exception):
    """A user-facing failure: printed as lines, exit code 2."""

    def __init__(self, lines: list[str]):
        super().__init__("\n".join(lines))
        self.lines = lines


def positive_int(text: str) -> int:
    """argparse type: an integer ≥ 1 (argparse prints the one-line usage error, exit 2)."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not an integer") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"{value} must be at least 1")
    return value


def _load_system(path: str):
    from models.checks import physical_errors
    from models.system import SystemFileError, load_system_file

    try:
        spec = load_system_file(path)
    except SystemFileError as exc:
        raise CliError([line if line.startswith(f"{path}:") else f"{path}: {line}" for line in exc.errors]) from None
    errors = physical_errors(spec)
    if errors:
        raise CliError([f"{path}: {line}" for line in errors])
    return spec


def cmd_evaluate(args: argparse.Namespace) -> int:
    from models.evaluate import EvaluationSettings, evaluate
    from models.layout import batch_from_spec
    from models.summary import evaluation_dict

    from .textreport import evaluation_text

    spec = _load_system(args.system)
    if args.sweep_points < 2 or args.sweep_points > 10_000:
        raise CliError([f"--sweep-points: must be between 2 and 10000 (got {args.sweep_points})"])
    settings = EvaluationSettings(tra_frequency_hz=args.tra_frequency, sweep_rpm=(args.sweep_from, args.sweep_to, args.sweep_points))
    batch = batch_from_spec(spec)
    summary = evaluation_dict(batch, evaluate(batch, settings))
    if args.json:
        json.dump(summary, sys.stdout, indent=1)
        sys.stdout.write("\n")
    else:
        sys.stdout.write(evaluation_text(spec.name, summary, list(spec.powertrain.crank_axis)))
    return 0


def cmd_study_run(args: argparse.Namespace) -> int:
    from solver.outputs import write_outputs
    from solver.runner import run_study
    from solver.study import StudyFileError, load_study_file

    from .progress import ProgressBar, RunDirectory

    try:
        study = load_study_file(args.study)
    except StudyFileError as exc:
        raise CliError([f"{args.study}: {line}" for line in exc.errors]) from None
    run_dir = RunDirectory(Path(args.out))
    checkpoint = None
    if args.resume:
        checkpoint = run_dir.load_checkpoint()
        if checkpoint is None:
            raise CliError([f"--resume: no checkpoint in {args.out}; run without --resume first"])
    elif run_dir.has_checkpoint():
        raise CliError([f"--out: {args.out} holds a checkpoint of an earlier run; pass --resume or choose another directory"])
    bar = ProgressBar(study, enabled=not args.quiet)

    def on_generation(record, blob):
        run_dir.save_generation(record, blob)
        bar.update(record)

    from solver.parallel import SCHEDULER_ENV, local_mapper, mapper_from_environment

    if args.dask:
        os.environ[SCHEDULER_ENV] = args.dask
    try:
        map_chunks, client = mapper_from_environment()
    except OSError as exc:
        raise CliError([f"--dask / {SCHEDULER_ENV}: cannot reach the Dask scheduler ({exc})"]) from None
    pool = local_mapper(args.processes) if map_chunks is None else None
    try:
        result = run_study(study, checkpoint=checkpoint, on_generation=on_generation, map_chunks=map_chunks or pool,
                           chunk_size=args.chunk_size)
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
    parser = argparse.ArgumentParser(prog="mountopt", description="Robust engine-mount design.")
    sub = parser.add_subparsers(dest="command", required=True)

    ev = sub.add_parser("evaluate", help="evaluate one system file and print the report")
    ev.add_argument("system", help="mountopt.system/1 JSON file")
    ev.add_argument("--json", action="store_true", help="print one JSON object instead of the text report")
    ev.add_argument("--tra-frequency", type=float, default=10.5, help="f_TRA of the decoupling index, Hz (10.5)")
    ev.add_argument("--sweep-from", type=float, default=600.0, help="first engine speed of the sweep, rpm")
    ev.add_argument("--sweep-to", type=float, default=1200.0, help="last engine speed of the sweep, rpm")
    ev.add_argument("--sweep-points", type=int, default=61, help="number of sweep points (61)")
    ev.set_defaults(func=cmd_evaluate)

    study = sub.add_parser("study", help="robust optimisation studies").add_subparsers(dest="study_command", required=True)
    run = study.add_parser("run", help="run a mountopt.study/1 file locally")
    run.add_argument("study", help="mountopt.study/1 JSON file")
    run.add_argument("--out", required=True, help="output directory (pareto.csv, pareto.json, history.json, summary.txt)")
    run.add_argument("--resume", action="store_true", help="continue from the checkpoint in --out")
    run.add_argument("--quiet", action="store_true", help="no progress bar or summary")
    run.add_argument("--dask", metavar="ADDRESS", help="evaluate on this Dask scheduler (default: $DASK_SCHEDULER_ADDRESS)")
    run.add_argument("--chunk-size", type=positive_int, default=None, help="systems per physics call / Dask task (4096)")
    run.add_argument("--processes", type=positive_int, default=None,
                     help="local evaluation processes (default 1: this process, a thread per core; "
                          "N > 1: a pool of N processes)")
    run.set_defaults(func=cmd_study_run)

    from . import cli_gap, cli_ride, cli_service

    cli_service.register(sub)
    cli_ride.register(sub)
    cli_gap.register(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return args.func(args)
    except CliError as exc:
        for line in exc.lines:
            print(f"mountopt: {line}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except BrokenPipeError:  # e.g. `mountopt evaluate ... | head`
        sys.stderr.close()
        return 0
    except KeyboardInterrupt:
        print("mountopt: interrupted", file=sys.stderr)
        return 130
    except Exception as exc:  # a bug, not bad input: one line, the traceback on request
        if os.environ.get("MOUNTOPT_DEBUG"):
            raise
        print(f"mountopt: internal error: {type(exc).__name__}: {exc} (set MOUNTOPT_DEBUG=1 for the traceback)",
              file=sys.stderr)
        return EXIT_INTERNAL


if __name__ == "__main__":
    sys.exit(main())
