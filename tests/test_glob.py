"""Parameter globs (models/layout.py ``glob_match``), as docs/study-file.md defines them:
``*`` one path segment, ``**`` any run of them, ``?`` one segment character, a trailing
index optional; and a cost linear in the pattern, whatever it holds."""

from __future__ import annotations

import time

import pytest

from models.layout import glob_match


@pytest.mark.parametrize(
    ("pattern", "path", "expected"),
    [
        ("mounts[*].k0", "mounts[0].k0[2]", True),  # a trailing index may be left out
        ("mounts[*].k0[2]", "mounts[0].k0[2]", True),
        ("mounts[*].k0[1]", "mounts[0].k0[2]", False),
        ("mounts[?].beta", "mounts[3].beta", True),
        ("mounts[?].beta", "mounts[12].beta", False),  # ? is one character
        ("*", "mounts[0].k0", False),  # * does not cross a '.' or a bracket
        ("**", "mounts[0].k0", True),
        ("**.k0", "mounts[0].k0[2]", True),
        ("mounts[1*].loss*", "mounts[12].loss_angle_deg", True),
        ("engine.centre", "engine.centre[1]", True),
        ("engine.centr", "engine.centre[1]", False),
    ],
)
def test_glob_semantics(pattern, path, expected):
    assert glob_match(pattern, path) is expected


def test_a_pattern_of_many_wildcards_is_answered_at_once():
    # nested wildcards as one regular expression backtrack exponentially on a miss: nine
    # '**' segments took seconds on one name
    t0 = time.perf_counter()
    for _ in range(100):
        assert not glob_match("**." * 12 + "zz", "mounts[0].position[0]." + "a." * 30)
        assert not glob_match("*a" * 20, "a" * 60 + "b")
    assert time.perf_counter() - t0 < 1.0
