"""``python3 tasks.py screenshots``: it runs the browser tests that take the viewer's
screenshots with MOUNTOPT_REGENERATE=1 (and Chromium required), and every screenshot the
docs show is one of them writes."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
import tasks  # noqa: E402 (tasks.py, beside the tests' package)


def test_the_command_runs_the_screenshot_tests_regenerating(monkeypatch, capsys):
    calls = []

    def call(argv, cwd, env):
        calls.append((argv, env))
        return 0

    monkeypatch.setattr(subprocess, "call", call)
    assert tasks.screenshots(["-x"]) == 0
    ((argv, env),) = calls
    assert argv[1:3] == ["-m", "pytest"] and argv[-1] == "-x"
    assert set(argv[3:-1]) == {"tests/test_viewer.py", "tests/test_viewer_gap.py", "tests/test_viewer_ride.py"}
    assert env["MOUNTOPT_REGENERATE"] == "1" and env["MOUNTOPT_REQUIRE_BROWSER"] == "1"
    assert "screenshots changed in docs/screenshots/: none" in capsys.readouterr().out


def test_every_screenshot_the_docs_show_is_taken_by_a_test():
    shown = set()
    for doc in [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]:  # read only
        shown |= set(re.findall(r"screenshots/([\w-]+\.png)", doc.read_text(encoding="utf-8")))
    sources = "".join((ROOT / t).read_text(encoding="utf-8") for t in tasks.screenshot_tests())
    taken = set(re.findall(r'"([\w-]+\.png)"', sources))
    assert shown and shown <= taken, shown - taken
    assert all((tasks.SCREENSHOTS / name).is_file() for name in shown)
