#!/usr/bin/env python3
"""Set-up-free entry point: ``python3 tasks.py serve``, ``test``, ``lint`` or ``screenshots``.

Creates ``.venv`` beside this file on first use, installs mountopt with its test extras
into it, then runs the command inside it. Only Python 3.11+ and a package index are needed.
``screenshots`` runs the browser tests that take the viewer's screenshots (only those) with
``MOUNTOPT_REGENERATE=1``, so that they write docs/screenshots/ (tests/artifacts.py), and
needs Chromium at /usr/bin/chromium (tests/browser_support.py).
"""

from __future__ import annotations

import ast
import os
import subprocess
import sys
import venv
from pathlib import Path

ROOT = Path(__file__).resolve().parent
VENV = ROOT / ".venv"
BIN = VENV / ("Scripts" if os.name == "nt" else "bin")
STAMP = VENV / ".mountopt-installed"
SCREENSHOTS = ROOT / "docs" / "screenshots"


def ensure_env() -> None:
    if not (BIN / "python").exists():
        print("tasks: creating .venv", flush=True)
        venv.EnvBuilder(with_pip=True).create(VENV)
    pyproject = ROOT / "pyproject.toml"
    if not STAMP.exists() or STAMP.stat().st_mtime < pyproject.stat().st_mtime:
        print("tasks: installing mountopt and its dependencies into .venv", flush=True)
        subprocess.check_call([str(BIN / "python"), "-m", "pip", "install", "-q", "--upgrade", "pip"])
        subprocess.check_call([str(BIN / "python"), "-m", "pip", "install", "-q", "-e", f"{ROOT}[test]"])
        # numba compiles the physics kernels on their first call and caches them: do it here,
        # said, rather than in a first study that seems to hang
        print("tasks: compiling the numerical kernels once (about a minute; cached afterwards)", flush=True)
        subprocess.call(
            [str(BIN / "mountopt"), "evaluate", str(ROOT / "examples" / "fwd-diesel-i4.json")],
            cwd=ROOT,
            stdout=subprocess.DEVNULL,
        )
        # and the inner search of the default (surrogate-assisted) search
        subprocess.call(
            [str(BIN / "python"), "-c", "from solver.surrogate import compile_inner_kernels; compile_inner_kernels()"],
            cwd=ROOT,
        )
        STAMP.touch()


def screenshot_tests() -> list[str]:
    """The tests that take docs/screenshots/, as pytest node ids: in the modules that write
    there through tests/artifacts.py, each test function that saves a screenshot."""
    ids = []
    for path in sorted((ROOT / "tests").glob("test_*.py")):
        source = path.read_text(encoding="utf-8")
        if 'artifact_dir("docs/screenshots")' not in source:
            continue
        for node in ast.parse(source).body:
            if isinstance(node, ast.FunctionDef) and node.name.startswith("test_"):
                if "screenshot(path=" in (ast.get_source_segment(source, node) or ""):
                    ids.append(f"{path.relative_to(ROOT).as_posix()}::{node.name}")
    return ids


def screenshots(rest: list[str]) -> int:
    # without Chromium the browser tests would skip and write nothing: fail instead
    env = {**os.environ, "MOUNTOPT_REGENERATE": "1", "MOUNTOPT_REQUIRE_BROWSER": "1"}
    before = {p.name: p.read_bytes() for p in SCREENSHOTS.glob("*.png")}
    code = subprocess.call([str(BIN / "python"), "-m", "pytest", *screenshot_tests(), *rest], cwd=ROOT, env=env)
    changed = sorted(p.name for p in SCREENSHOTS.glob("*.png") if before.get(p.name) != p.read_bytes())
    print(f"tasks: screenshots changed in docs/screenshots/: {', '.join(changed) or 'none'}", flush=True)
    return code


def main() -> int:
    if len(sys.argv) < 2 or sys.argv[1] not in ("serve", "test", "lint", "screenshots", "mountopt"):
        print(
            "usage: python3 tasks.py serve [ARGS] | test [PYTEST ARGS] | lint | screenshots [PYTEST ARGS] | mountopt ARGS",
            file=sys.stderr,
        )
        return 2
    ensure_env()
    command, rest = sys.argv[1], sys.argv[2:]
    if command == "lint":
        # ruff and mypy as configured in pyproject.toml; every step runs, the worst code returns
        steps = [["ruff", "check", "."], ["ruff", "format", "--check", "."], ["mypy"]]
        return max(subprocess.call([str(BIN / step[0]), *step[1:]], cwd=ROOT) for step in steps)
    if command == "screenshots":
        return screenshots(rest)
    if command == "test":
        argv = [str(BIN / "python"), "-m", "pytest", *rest]
    elif command == "serve":
        argv = [str(BIN / "mountopt"), "serve", *rest]
    else:
        argv = [str(BIN / "mountopt"), *rest]
    return subprocess.call(argv, cwd=ROOT)


if __name__ == "__main__":
    sys.exit(main())
