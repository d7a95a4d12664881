"""``python3 tasks.py screenshots``: it runs the browser tests that take the viewer's
screenshots, and only those, with MOUNTOPT_REGENERATE=1 (and Chromium required), and every
screenshot the docs show is one that they write."""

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
    modules = {node.split("::")[0] for node in argv[3:-1]}
    assert modules == {"tests/test_viewer.py", "tests/test_viewer_gap.py", "tests/test_viewer_ride.py"}
    assert "tests/test_viewer.py::test_clicking_a_point_opens_its_detail_with_the_api_frequencies" in argv
    assert env["MOUNTOPT_REGENERATE"] == "1" and env["MOUNTOPT_REQUIRE_BROWSER"] == "1"
    assert "screenshots changed in docs/screenshots/: none" in capsys.readouterr().out


def test_every_screenshot_the_docs_show_is_taken_by_a_test():
    shown = set()
    for doc in [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]:  # read only
        shown |= set(re.findall(r"screenshots/([\w-]+\.png)", doc.read_text(encoding="utf-8")))
    taken = set()
    for node in tasks.screenshot_tests():
        module, name = node.split("::")
        source = (ROOT / module).read_text(encoding="utf-8")
        body = source[source.index(f"def {name}(") :].split("\ndef ", 1)[0]
        taken |= set(re.findall(r'"([\w-]+\.png)"', body))
    assert shown and shown <= taken, shown - taken
    assert all((tasks.SCREENSHOTS / name).is_file() for name in shown)
