"""The design page's Sensitivity panel (app/web/js/design/sensitivity.js) in headless
Chromium against a real server holding a finished small study and a worker: the button
queues a job (POST /api/studies/{id}/sensitivity), says where it is while it waits and runs,
and draws S1 and ST of every group of the chosen metric, ranked, with error bars; a refused
request and a failed job are shown as a line. Skips without Chromium as tests/test_viewer.py
does (MOUNTOPT_REQUIRE_BROWSER=1 makes it fail instead)."""

from __future__ import annotations

import json

import pytest

from .browser_support import browser, page, pytestmark  # noqa: F401 (fixtures)
from .viewer_server import run_small_study, serve_for_module


def serve_with_worker(tmp_path_factory, name: str):
    """The body of a module-scoped fixture: a server with a finished small study
    (``.study_id``) and then a worker thread of its own for the page's jobs."""
    from app.worker import WorkerThread

    for srv in serve_for_module(tmp_path_factory, name, submit_rate_limit=0, worker_poll_s=0.2):
        srv.study_id = run_small_study(srv, population=16, generations=3, samples=6)
        worker = WorkerThread(srv.storage, srv.settings)
        worker.start()
        try:
            yield srv
        finally:
            worker.stop(timeout=60)


@pytest.fixture(scope="module")
def server(tmp_path_factory):
    yield from serve_with_worker(tmp_path_factory, "viewer-sensitivity")


def _levels(server) -> dict[str, list[str]]:
    """The study's factor names per level, from the solver (not from the page's answer)."""
    from solver.sensitivity import level_groups, scatter_factors
    from solver.study import load_study

    study = load_study(server.storage.get_study(server.study_id).spec, stored=True)
    return {level: list(dict.fromkeys(names)) for level, names in level_groups(scatter_factors(study)).items()}


def _bars(page) -> dict:
    return page.evaluate(
        """() => {
        const node = document.getElementById("sensitivity-chart");
        return (node.data || []).map((t) => ({name: t.name, type: t.type, orientation: t.orientation,
            y: Array.from(t.y), x: Array.from(t.x), err: t.error_x && t.error_x.visible ? Array.from(t.error_x.array) : null}));
    }"""
    )


def _open(page, server, k=0):
    page.goto(f"{server.url}/design.html?study={server.study_id}&k={k}")
    page.wait_for_selector("body[data-ready]", timeout=60_000)
    assert page.get_attribute("body", "data-ready") == "1", page.inner_text("#page-error")


def test_the_sensitivity_panel_draws_every_group_of_the_chosen_metric(server, page):
    levels = _levels(server)
    _open(page, server)
    assert page.is_visible("#sensitivity")
    button = page.locator("#sensitivity-run")
    assert button.is_enabled()
    button.click()
    page.wait_for_function(
        "() => document.getElementById('sensitivity-run').disabled"
        " && document.getElementById('sensitivity-run').textContent === 'computing…'",
        timeout=10_000,
    )
    page.wait_for_function(
        "() => /^Sensitivity (queued for|running on) a worker/.test(document.getElementById('sensitivity-status').textContent)",
        timeout=10_000,
    )
    page.wait_for_selector("#sensitivity[data-state=done]", timeout=120_000)
    assert button.is_enabled() and button.inner_text() != "computing…"
    assert page.input_value("#sensitivity-level") == "group"
    assert set(page.eval_on_selector_all("#sensitivity-level option", "os => os.map(o => o.value)")) == {
        "group",
        "tolerance",
        "parameter",
    }

    bars = _bars(page)
    assert [b["name"].split(" ")[0] for b in bars] == ["S1", "ST"]
    for b in bars:
        assert b["type"] == "bar" and b["orientation"] == "h"
        assert sorted(b["y"]) == sorted(levels["group"]), b["y"]
        assert b["err"] is not None and len(b["err"]) == len(levels["group"])
    st = [v if v is not None else float("-inf") for v in bars[1]["x"]]
    assert st == sorted(st), "ranked: the largest ST on top (Plotly's last category)"

    # every metric of the menu, by its display name (app/web/js/units.js), not its label
    options = page.eval_on_selector_all("#sensitivity-metric option", "os => os.map(o => o.textContent)")
    assert len(options) >= 2 and not any(o.startswith("tra_index") for o in options), options
    assert "TRA decoupling index" in options
    page.select_option("#sensitivity-metric", index=len(options) - 1)
    assert sorted(_bars(page)[0]["y"]) == sorted(levels["group"])
    page.select_option("#sensitivity-level", "parameter")
    assert sorted(_bars(page)[1]["y"]) == sorted(levels["parameter"])
    assert page.is_hidden("#sensitivity-error")
    assert page.console.unexpected() == []


def test_an_error_is_shown_as_a_line(server, page):
    def busy(route):
        route.fulfill(
            status=429,
            content_type="application/json",
            headers={"Retry-After": "10"},
            body=json.dumps(
                {
                    "detail": [{"path": "(compute)", "msg": "4 computations are running or waiting already"}],
                    "errors": ["(compute): 4 computations are running or waiting already"],
                }
            ),
        )

    page.route("**/api/studies/*/sensitivity", busy)
    _open(page, server)
    page.click("#sensitivity-run")
    page.wait_for_selector("#sensitivity[data-state=error]", timeout=30_000)
    text = page.inner_text("#sensitivity-error")
    assert "4 computations are running" in text, text
    assert page.locator("#sensitivity-run").is_enabled()
    assert page.console.unexpected(allowed_statuses=(429,)) == []


def test_a_queued_job_says_so_until_a_worker_has_computed_it(server, page):
    """The page polls the job: while the API says queued, the status line says how many jobs
    are ahead; then the real answers take it to the chart."""

    def queued(route):
        if route.request.method != "GET":
            return route.fallback()
        job_id = route.request.url.rsplit("/", 1)[1]
        body = {"id": job_id, "kind": "sensitivity", "status": "queued", "progress": "queued", "queued_before": 2}
        route.fulfill(status=200, content_type="application/json", body=json.dumps(body))

    page.route("**/api/studies/*/sensitivity/*", queued)
    _open(page, server)
    page.click("#sensitivity-run")
    page.wait_for_selector("#sensitivity[data-state=queued]", timeout=30_000)
    page.wait_for_function(
        "() => document.getElementById('sensitivity-status').textContent.includes('queued for a worker (2 jobs ahead)')",
        timeout=10_000,
    )
    assert page.locator("#sensitivity-run").is_disabled()
    page.unroute("**/api/studies/*/sensitivity/*")
    page.wait_for_selector("#sensitivity[data-state=done]", timeout=120_000)
    assert len(_bars(page)) == 2
    assert page.console.unexpected() == []


def test_a_failed_job_shows_its_reasons(server, page):
    def failed(route):
        if route.request.method != "GET":
            return route.fallback()
        body = {
            "status": "failed",
            "progress": "failed",
            "errors": ["samples: 1,024 base samples need too many systems"],
        }
        route.fulfill(status=200, content_type="application/json", body=json.dumps(body))

    page.route("**/api/studies/*/sensitivity/*", failed)
    _open(page, server)
    page.click("#sensitivity-run")
    page.wait_for_selector("#sensitivity[data-state=error]", timeout=30_000)
    text = page.inner_text("#sensitivity-error")
    assert "the job failed: samples: 1,024 base samples need too many systems" in text, text
    assert page.locator("#sensitivity-run").is_enabled()
    assert page.console.unexpected() == []
