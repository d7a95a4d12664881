"""What every ``mountopt`` subcommand shares: the error form (one line per error, exit 2),
argparse types, input and output paths, and the runner that turns exceptions into exit codes."""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

from .formats import name_readers

EXIT_BAD_INPUT = 2
EXIT_INTERNAL = 70  # sysexits EX_SOFTWARE


class CliError(Exception):
    """A user-facing failure: printed as lines, exit code 2."""

    def __init__(self, lines: list[str]):
        super().__init__("\n".join(lines))
        self.lines = lines


class Parser(argparse.ArgumentParser):
    """argparse with the CLI's error form: one ``mountopt: --flag: reason`` line, exit 2
    (argparse's own form is a usage line plus ``prog: error: argument --flag: reason``)."""

    def error(self, message: str):  # noqa: ANN201 - argparse's signature (it never returns)
        for action in self._actions:  # a missing subcommand: name the choices, not the internal dest
            if isinstance(action, argparse._SubParsersAction) and message.endswith(f"required: {action.dest}"):
                where = self.prog.partition(" ")[2]  # "study" for "mountopt study", "" at the top
                message = (f"{where}: " if where else "") + (
                    f"a command is required: {', '.join(action.choices)} (see {self.prog} --help)"
                )
        self.exit(EXIT_BAD_INPUT, f"mountopt: {message.removeprefix('argument ')}\n")


def _integer(text: str) -> int:
    try:
        return int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not an integer") from None


def positive_int(text: str) -> int:
    """argparse type: an integer ≥ 1 (argparse prints the one-line usage error, exit 2)."""
    value = _integer(text)
    if value < 1:
        raise argparse.ArgumentTypeError(f"{value} must be at least 1")
    return value


def non_negative_int(text: str) -> int:
    """argparse type: an integer ≥ 0."""
    value = _integer(text)
    if value < 0:
        raise argparse.ArgumentTypeError(f"{value} must be at least 0")
    return value


def port_number(text: str) -> int:
    """argparse type: a TCP port, 0..65535 (0: the OS picks a free one)."""
    value = _integer(text)
    if not 0 <= value <= 65535:
        raise argparse.ArgumentTypeError(f"must be 0..65535 (got {value})")
    return value


PROCESSES_PER_CPU = 4  # more processes than this only thrash (and N in the thousands exhausts the machine)


def max_processes() -> int:
    return PROCESSES_PER_CPU * (os.cpu_count() or 1)


def _process_count(text: str, minimum: int) -> int:
    value = _integer(text)
    if value < minimum:
        raise argparse.ArgumentTypeError(f"{value} must be at least {minimum}")
    if value > max_processes():
        raise argparse.ArgumentTypeError(
            f"at most {max_processes()} ({PROCESSES_PER_CPU} × the {os.cpu_count() or 1} "
            f"CPUs of this machine; got {value})"
        )
    return value


def process_count(text: str) -> int:
    """argparse type: local evaluation processes, 1 .. PROCESSES_PER_CPU × the CPU count."""
    return _process_count(text, 1)


def worker_count(text: str) -> int:
    """argparse type: embedded worker processes, 0 .. PROCESSES_PER_CPU × the CPU count."""
    return _process_count(text, 0)


def in_file(path: str, lines: list[str]) -> list[str]:
    """``lines`` about the file ``path``, each prefixed with the path once (loaders name it themselves in some)."""
    return [line if line.startswith(f"{path}:") else f"{path}: {line}" for line in lines]


def pydantic_lines(exc, name_of, reword=lambda reason: reason) -> list[str]:  # noqa: ANN001 - a ValidationError
    """One ``name: reason (got value)`` line per error of ``exc``; ``name_of(loc)`` names the flag or variable
    and ``reword`` may rename the fields a model-wide reason mentions."""
    from models.spec_errors import error_reason

    lines = []
    for err in exc.errors():
        reason = reword(error_reason(err))
        # a reason about a whole object or sequence names its values itself
        shown = "(got " in reason or not err["loc"] or isinstance(err.get("input"), (dict, list, tuple))
        got = "" if shown else f" (got {err['input']!r})"
        lines.append(f"{name_of(err['loc'])}: {reason}{got}")
    return lines


def read_json_input(path: str):
    """The JSON document in the file ``path`` (capped in size, like every loader); CliError otherwise."""
    from models.spec_errors import read_json_file

    try:
        return read_json_file(path)
    except ValueError as exc:
        raise CliError(in_file(path, [str(exc)])) from None
    except RecursionError:
        raise CliError([f"{path}: invalid JSON: nested too deeply"]) from None


def output_dir(flag: str, path: str) -> Path:
    """The output directory ``path``, created now: a bad ``--out`` fails before the computation, not after it."""
    out = Path(path)
    if out.exists() and not out.is_dir():
        raise CliError([f"{flag}: {path} exists and is not a directory"])
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise CliError([f"{flag}: cannot create {path} ({exc.strerror or exc})"]) from None
    if not os.access(out, os.W_OK | os.X_OK):
        raise CliError([f"{flag}: {path} is not writable"])
    return out


def output_file(flag: str, path: str) -> Path:
    """The output file ``path``, checked (not written) before the computation: its directory must exist and be writable."""
    out = Path(path)
    parent = out.parent
    if out.is_dir():
        raise CliError([f"{flag}: {path} is a directory"])
    if not parent.is_dir():
        raise CliError(
            [f"{flag}: {parent} is not a directory" if parent.exists() else f"{flag}: no directory {parent}"]
        )
    if not os.access(parent, os.W_OK | os.X_OK) or (out.exists() and not os.access(out, os.W_OK)):
        raise CliError([f"{flag}: {path} is not writable"])
    return out


def run_command(args: argparse.Namespace) -> int:
    """Run the parsed command: CliError -> its lines and exit 2; any other exception is a bug (exit 70)."""
    try:
        return args.func(args)
    except CliError as exc:
        for line in exc.lines:
            print(f"mountopt: {name_readers(line)}", file=sys.stderr)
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
        print(
            f"mountopt: internal error: {type(exc).__name__}: {exc} (set MOUNTOPT_DEBUG=1 for the traceback)",
            file=sys.stderr,
        )
        return EXIT_INTERNAL
