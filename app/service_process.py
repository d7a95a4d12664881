"""How scripts and tests start the service as a user does: the ``mountopt`` command of this
interpreter, a ``mountopt serve`` process on a free port and its URL, a small study to submit.

bench/load.py (and the benches that import it), .ci/smoke.py and tests/service_helpers.py
start their real service processes through this module; the service itself never imports it.
"""

from __future__ import annotations

import copy
import json
import os
import queue
import re
import subprocess
import sys
import threading
import time
from functools import lru_cache
from pathlib import Path
from typing import IO, Any

ROOT = Path(__file__).resolve().parent.parent
EXAMPLE_STUDY = ROOT / "examples" / "robust-study.json"
#: The line ``mountopt serve`` prints once it listens (app/cli_service.py); group 1 is the URL.
URL_LINE = re.compile(r"mountopt serving on (http://[\w.\-]+:\d+)")
#: Seconds ``mountopt serve`` may take to print its URL.
START_TIMEOUT_S = 60.0
#: Variables that would point a started service at the caller's database or tokens.
CALLER_SETTINGS = ("DATABASE_URL", "MOUNTOPT_DATABASE_URL", "MOUNTOPT_AUTH")


class ServeFailed(RuntimeError):
    """``mountopt serve`` exited, or printed no URL in time; the message ends with its output's tail."""


def cli_command() -> list[str]:
    """The ``mountopt`` command of the running interpreter: the script beside it (a venv's
    ``bin/mountopt``) if there is one, else ``python -m app.cli``."""
    script = Path(sys.executable).parent / "mountopt"
    return [str(script)] if script.is_file() else [sys.executable, "-m", "app.cli"]


def service_env(**overrides: str) -> dict[str, str]:
    """This process's environment without :data:`CALLER_SETTINGS` (a started service gets
    its own store and no tokens), with ``overrides`` on top."""
    env = {k: v for k, v in os.environ.items() if k not in CALLER_SETTINGS}
    env.update(overrides)
    return env


def start_serve(
    args: list[str],
    *,
    env: dict[str, str],
    cwd: Path,
    log: Path,
    timeout_s: float = START_TIMEOUT_S,
) -> tuple[subprocess.Popen[str], str]:
    """``mountopt serve --port 0 ARGS`` in ``cwd`` with ``env``, its stderr written to the file
    ``log``: the process and its URL (``http://host:port``) once it serves.

    From then on a daemon thread drains its stdout, so the server never blocks on a full pipe.
    Raises :class:`ServeFailed`, the process killed, when it exits or prints no URL within
    ``timeout_s`` seconds.
    """
    with open(log, "w") as stderr:  # the child holds its own copy of the file
        proc = subprocess.Popen(
            [*cli_command(), "serve", "--port", "0", *args],
            cwd=cwd,
            env=env,
            stdout=subprocess.PIPE,
            stderr=stderr,
            text=True,
        )
    assert proc.stdout is not None
    # ("line", text) for each line before the URL, then ("url", url), or ("eof", "")
    events: queue.Queue[tuple[str, str]] = queue.Queue()
    threading.Thread(target=_read_until_url, args=(proc.stdout, events), daemon=True).start()
    deadline = time.monotonic() + timeout_s
    printed: list[str] = []
    while True:
        try:
            kind, text = events.get(timeout=max(0.0, deadline - time.monotonic()))
        except queue.Empty:
            raise _failed(proc, f"printed no URL within {timeout_s:g} s", printed, log) from None
        if kind == "url":
            return proc, text
        if kind == "eof":
            try:
                code = proc.wait(max(1.0, deadline - time.monotonic()))
            except subprocess.TimeoutExpired:
                raise _failed(proc, "closed its output without a URL", printed, log) from None
            raise _failed(proc, f"exited with {code}", printed, log)
        printed.append(text)


def _read_until_url(stdout: IO[str], events: queue.Queue[tuple[str, str]]) -> None:
    for line in stdout:
        match = URL_LINE.search(line)
        if match:
            events.put(("url", match.group(1)))
            for _ in stdout:  # drained to the end, unread
                pass
            return
        events.put(("line", line))
    events.put(("eof", ""))


def _failed(proc: subprocess.Popen[str], what: str, printed: list[str], log: Path) -> ServeFailed:
    if proc.poll() is None:
        proc.kill()
        proc.wait()
    out = "".join(printed)[-500:]
    tail = log.read_text(errors="replace")[-2000:] if log.is_file() else ""
    said = f"; it printed {out!r}" if out else ""
    return ServeFailed(f"`mountopt serve` {what}{said} (last log lines of {log}: {tail!r})")


@lru_cache(maxsize=1)
def _example_study() -> dict[str, Any]:
    data: dict[str, Any] = json.loads(EXAMPLE_STUDY.read_text(encoding="utf-8"))
    return data


def small_study(
    name: str,
    *,
    population: int,
    generations: int,
    samples: int,
    seed: int,
    reevaluation_samples: int = 16,
    **algorithm: Any,
) -> dict[str, Any]:
    """The shipped study (examples/robust-study.json, its system by name) named ``name`` at a
    small budget: ``population`` designs × ``generations`` × ``samples`` uncertainty samples,
    ``reevaluation_samples`` for the final front; ``algorithm`` overrides more algorithm fields.
    A fresh copy each call."""
    data = copy.deepcopy(_example_study())
    data["name"] = name
    data["algorithm"].update(population=population, generations=generations, seed=seed, **algorithm)
    data["uncertainty"]["samples"] = samples
    data.setdefault("settings", {})["reevaluation_samples"] = reevaluation_samples
    return data


def non_dominated(front: list[list[float]]) -> bool:
    """No point of ``front`` (one list of objective values per design, all minimised) is
    dominated by another."""
    for i, a in enumerate(front):
        for j, b in enumerate(front):
            if i != j and all(x <= y for x, y in zip(a, b)) and any(x < y for x, y in zip(a, b)):
                return False
    return True
