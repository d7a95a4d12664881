"""Stop requests inside a generation: :func:`check` between the pieces of work.

A generation of a large study takes minutes (population × samples physics calls, or a
surrogate's inner search of hundreds of generations); a cancel or a shutdown that waited
for its end waited that long. :func:`run_study` installs its ``should_stop`` for the thread
that drives the run (:func:`stop_checks`); the evaluator calls :func:`check` between its
physics chunks (or waves of them) and the surrogate between its inner generations, and
:class:`StopRequested` ends the generation at once. Nothing of a generation cut short is
kept: the run resumes from the checkpoint of the last finished one, exactly as it would
have run on.
"""

from __future__ import annotations

import threading
from collections.abc import Callable, Iterator
from contextlib import contextmanager


class StopRequested(Exception):
    """``should_stop()`` turned true inside a generation."""


_local = threading.local()


@contextmanager
def stop_checks(should_stop: Callable[[], bool]) -> Iterator[None]:
    """Make :func:`check` ask ``should_stop`` in this thread for the block."""
    previous = getattr(_local, "should_stop", None)
    _local.should_stop = should_stop
    try:
        yield
    finally:
        _local.should_stop = previous


def check() -> None:
    """Raise StopRequested if this thread's run was asked to stop."""
    should_stop = getattr(_local, "should_stop", None)
    if should_stop is not None and should_stop():
        raise StopRequested
