"""The study page's progress bar (viewer issue "The study page has no progress bar"): while
a study is queued or running, a labelled ``<progress>`` and a line naming the phase
(queued; generation k of n, k the stored generations; re-evaluating the final front, with
an indeterminate bar), updated in place as the page polls; gone once the study ends.

Headless Chromium against a real server (tests/viewer_server.py) on a temporary SQLite
file; the studies are written through the storage layer (FakeStudy), no worker runs.
"""

from __future__ import annotations

import pytest

from .browser_support import browser, page, pytestmark  # noqa: F401 (fixtures)
from .viewer_server import FakeStudy, serve_for_module, small_study


@pytest.fixture(scope="module")
def server(tmp_path_factory):
    yield from serve_for_module(tmp_path_factory, "viewer-progress")


def open_study(page, server, study_id: int) -> None:
    page.goto(f"{server.url}/study.html?id={study_id}")
    page.wait_for_selector("body[data-ready]", timeout=60_000)
    assert page.get_attribute("body", "data-ready") == "1", page.inner_text("#summary")


def bar(page):
    """The study's progress bar, found by its role and accessible name."""
    return page.get_by_role("progressbar", name="Progress")


def bar_value(page) -> str | None:
    """The bar's value attribute: None for an indeterminate bar."""
    return page.get_attribute("#study-progress", "value")


def test_a_running_study_shows_its_generation_then_the_reevaluation_then_no_bar(page, server):
    fake = FakeStudy(server.storage, population=8, generations=3, seed=11)
    fake.record(1)
    api = server.get_json(f"/api/studies/{fake.id}")
    assert api["status"] == "running" and api["generations_done"] == 1 and api["generations_total"] == 3
    open_study(page, server, fake.id)

    # one generation of three stored: generation 1 of 3 done, the second being evaluated
    assert bar(page).is_visible()
    phase = page.inner_text("#progress-phase")
    assert phase.startswith("generation 1 of 3 done, generation 2 being evaluated · 33 %"), phase
    if api["eta_s"] is not None:  # the API's estimate, as the list writes it
        assert " · ETA " in phase
    assert bar_value(page) == "33"
    assert page.evaluate("document.getElementById('study-progress').position") == pytest.approx(0.33)
    page.evaluate("window.__marker = 'still the same page'")

    # every generation stored while it still runs: the worker re-evaluates the final front
    fake.record(2)
    fake.record(3)
    page.wait_for_function(
        "document.getElementById('progress-phase').textContent.includes('re-evaluating the final front')",
        timeout=30_000,
    )
    assert page.inner_text("#progress-phase") == "all 3 generations done: re-evaluating the final front"
    assert bar(page).is_visible()
    assert bar_value(page) is None  # indeterminate: no percentage to give
    assert page.evaluate("document.getElementById('study-progress').position") == -1
    assert "ETA" not in page.inner_text("#progress-phase")
    assert page.evaluate("window.__marker") == "still the same page"  # in place, not reloaded

    # the end: no bar, the summary gives the final status
    fake.finish()
    page.wait_for_selector("#progress-box[hidden]", state="attached", timeout=30_000)
    assert page.get_by_role("progressbar").count() == 0
    page.wait_for_function("document.getElementById('summary').textContent.includes('status succeeded')")
    assert page.evaluate("window.__marker") == "still the same page"
    assert page.console.unexpected() == []


def test_a_running_study_before_its_first_generation(page, server):
    fake = FakeStudy(server.storage, population=8, generations=3, seed=12)
    open_study(page, server, fake.id)
    assert bar(page).is_visible() and bar_value(page) == "0"
    assert page.inner_text("#progress-phase") == "generation 1 of 3 being evaluated · 0 %"
    fake.end("cancelled")
    page.wait_for_selector("#progress-box[hidden]", state="attached", timeout=30_000)
    assert "status cancelled" in page.inner_text("#summary")
    assert page.console.unexpected() == []


def test_a_queued_study_says_so_and_loses_the_bar_when_cancelled(page, server):
    status, body = server.post_json("/api/studies", small_study(population=8, generations=2, samples=2))
    assert status == 201, body
    open_study(page, server, body["id"])  # no worker in this module: it stays queued
    assert bar(page).is_visible() and bar_value(page) == "0"
    assert page.inner_text("#progress-phase").startswith("queued")
    assert "running" not in page.inner_text("#summary")
    server.post_json(f"/api/studies/{body['id']}/cancel", {})
    page.wait_for_selector("#progress-box[hidden]", state="attached", timeout=30_000)
    assert "status cancelled" in page.inner_text("#summary")
    assert page.console.unexpected() == []


def test_a_finished_study_has_no_bar(page, server):
    fake = FakeStudy(server.storage, population=8, generations=1, seed=13)
    fake.record(1)
    fake.finish()
    open_study(page, server, fake.id)
    assert page.is_hidden("#progress-box")
    assert page.get_by_role("progressbar").count() == 0
    assert page.console.unexpected() == []
