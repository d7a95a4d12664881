"""Shared Playwright set-up for the viewer tests: Debian's Chromium, headless.

Without /usr/bin/chromium (or the playwright package) the browser tests skip, unless
MOUNTOPT_REQUIRE_BROWSER=1 (CI), when they fail. Test modules import ``pytestmark`` and the
``browser`` and ``page`` fixtures from here.
"""

from __future__ import annotations

import os
from pathlib import Path

import pytest

CHROMIUM = Path("/usr/bin/chromium")
REQUIRE = os.environ.get("MOUNTOPT_REQUIRE_BROWSER") == "1"
# The flags this machine needs: no sandbox as root, no GPU, no background network traffic.
ARGS = [
    "--no-sandbox",
    "--disable-gpu",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--no-first-run",
]
VIEWPORT = {"width": 1280, "height": 800}


def _browser_missing() -> str | None:
    if not CHROMIUM.exists():
        return f"{CHROMIUM} is missing (apt-get install chromium)"
    try:
        import playwright.sync_api  # noqa: F401
    except ImportError:
        return "the playwright python package is missing"
    return None


_missing = _browser_missing()
if _missing and REQUIRE:
    pytest.fail(f"MOUNTOPT_REQUIRE_BROWSER=1 but {_missing}", pytrace=False)
pytestmark = pytest.mark.skipif(_missing is not None, reason=_missing or "")


@pytest.fixture(scope="module")
def browser():
    from playwright.sync_api import sync_playwright

    with sync_playwright() as p:
        b = p.chromium.launch(executable_path=str(CHROMIUM), headless=True, args=ARGS)
        try:
            yield b
        finally:
            b.close()


class Console:
    """Console errors and uncaught exceptions of one page."""

    def __init__(self, page):
        self.errors: list[str] = []
        page.on("console", lambda m: self.errors.append(m.text) if m.type == "error" else None)
        page.on("pageerror", lambda e: self.errors.append(f"uncaught: {e}"))

    def unexpected(self, allowed_statuses: tuple[int, ...] = ()) -> list[str]:
        allowed = [f"status of {s} " for s in allowed_statuses]
        return [
            e for e in self.errors if not (e.startswith("Failed to load resource") and any(a in e for a in allowed))
        ]


@pytest.fixture
def page(browser):
    context = browser.new_context(viewport=VIEWPORT, accept_downloads=True)
    pg = context.new_page()
    pg.console = Console(pg)
    try:
        yield pg
    finally:
        context.close()


# A desktop and a phone, as the layout tests size their pages.
SIZES = {"desktop": {"width": 1440, "height": 900}, "phone": {"width": 390, "height": 844}}


def sized_context(browser, size: str):  # noqa: ANN001
    """A browser context of SIZES[size]; a phone's is mobile and has touch."""
    phone = size == "phone"
    return browser.new_context(viewport=SIZES[size], is_mobile=phone, has_touch=phone)


@pytest.fixture(params=list(SIZES))
def sized_page(request, browser):
    """A page at each of SIZES, with ``.console`` (Console) and ``.errors`` (uncaught exceptions)."""
    context = sized_context(browser, request.param)
    pg = context.new_page()
    pg.console = Console(pg)
    errors: list[str] = []
    pg.on("pageerror", lambda e: errors.append(str(e)))
    pg.errors = errors
    try:
        yield pg
    finally:
        context.close()


def serve_small_study(tmp_path_factory, name: str, *, worker: bool = False, **server):  # noqa: ANN001
    """The body of a module-scoped server fixture: a server (tests/viewer_server.py) holding a
    finished small study (``.study_id``: 16 designs × 3 generations, 6 samples); with
    ``worker`` also a worker thread of its own for the jobs the pages queue (sensitivity,
    what-if, model-gap runs)."""
    from app.worker import WorkerThread

    from .viewer_server import run_small_study, serve_for_module

    if worker:
        server = {"submit_rate_limit": 0, "worker_poll_s": 0.2, **server}
    for srv in serve_for_module(tmp_path_factory, name, **server):
        srv.study_id = run_small_study(srv, population=16, generations=3, samples=6)
        thread = WorkerThread(srv.storage, srv.settings) if worker else None
        if thread is not None:
            thread.start()
        try:
            yield srv
        finally:
            if thread is not None:
                thread.stop(timeout=60)


@pytest.fixture(scope="module")
def study_server(tmp_path_factory):
    """A server with a finished small study (serve_small_study), one per test module."""
    yield from serve_small_study(tmp_path_factory, "viewer-study")
