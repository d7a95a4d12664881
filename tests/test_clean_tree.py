"""A test run leaves the tracked files alone: the screenshots and the model-gap timing that
tests write go to a temporary folder unless MOUNTOPT_REGENERATE=1 (tests/artifacts.py)."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from .artifacts import REGENERATE, ROOT, artifact_dir

TESTS = Path(__file__).resolve().parent


@pytest.mark.skipif(REGENERATE, reason="MOUNTOPT_REGENERATE=1 writes the tracked copies on purpose")
def test_artifacts_go_outside_the_work_tree():
    for relative in ("docs/screenshots", "tests/data/gap"):
        assert ROOT not in artifact_dir(relative).parents


def test_no_test_writes_into_docs_or_tests_data_directly():
    """Screenshots and data files are written through artifact_dir, never into the tree."""
    offenders = []
    for path in TESTS.glob("*.py"):
        for n, line in enumerate(path.read_text(encoding="utf-8").splitlines(), 1):
            # a path into the tree that a test only reads says so: "# read only"
            if (
                re.search(r'ROOT\s*/\s*"(docs|tests)"', line)
                and not line.lstrip().startswith("#")
                and "# read only" not in line
            ):
                offenders.append(f"{path.name}:{n}: {line.strip()}")
    assert not offenders, offenders
