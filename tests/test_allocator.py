"""The chunk threads' malloc settings (solver/allocator.py): taken by glibc, set once, by
every thread mapper. Their effect is measured by bench/allocator.py (docs/benchmarks.md)."""

from __future__ import annotations

import platform
import subprocess
import sys

import pytest

from solver import allocator, parallel

glibc = pytest.mark.skipif(
    platform.system() != "Linux" or platform.libc_ver()[0] != "glibc", reason="the settings are glibc's"
)


@glibc
def test_glibc_takes_both_thresholds():
    """mallopt(3) returns 1 on success, 0 on error; asked in a fresh process, where nothing
    has set them yet."""
    code = "from solver import allocator as a; print(a._set_thresholds(), a.keep_freed_memory())"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.split() == ["True", "True"]


def test_the_thresholds_are_set_once_per_process(monkeypatch):
    calls = []
    monkeypatch.setattr(allocator, "_set_thresholds", lambda: calls.append(1) or True)
    allocator.keep_freed_memory.cache_clear()
    try:
        assert allocator.keep_freed_memory() and allocator.keep_freed_memory()
    finally:
        allocator.keep_freed_memory.cache_clear()  # the next call asks glibc again
    assert calls == [1]


def test_every_thread_mapper_keeps_the_freed_memory(monkeypatch):
    calls = []
    monkeypatch.setattr(parallel, "keep_freed_memory", lambda: calls.append(1) or True)
    mapper = parallel.ThreadChunkMapper(2)
    mapper.close()
    assert calls == [1]
