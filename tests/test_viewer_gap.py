"""The model-gap page (app/web/gap.html) in Debian's Chromium (headless, python playwright)
against a real server (tests/viewer_server.py: uvicorn on a free port, temporary SQLite).

The page's verdict, effects, deformation test and overlays are compared with the API's own
report for the same example (a direct POST /api/gap and GET /api/gap/{id}); a stored run
comes back from the list and by its address (docs/screenshots/gap.png). Without
/usr/bin/chromium (or playwright) these tests skip, unless MOUNTOPT_REQUIRE_BROWSER=1 (CI).
"""

from __future__ import annotations

import json
import urllib.error
from pathlib import Path

import pytest

from .artifacts import artifact_dir
from .browser_support import browser, page, pytestmark  # noqa: F401 (fixtures)
from .viewer_server import finished_gap_run, serve_for_module

ROOT = Path(__file__).resolve().parent.parent


@pytest.fixture(scope="module")
def server(tmp_path_factory):
    # one embedded worker thread runs the queued model-gap runs
    yield from serve_for_module(tmp_path_factory, "gap-viewer", workers=1, worker_poll_s=0.1)


def api_report(server, example: str) -> dict:
    return finished_gap_run(server, example)[1]


@pytest.fixture(scope="module")
def stored_runs(server):
    """Two finished runs of the compact-inertia example: (id, report) each."""
    return [finished_gap_run(server, "compact-inertia") for _ in range(2)]


def only_expected_console_errors(page) -> list[str]:
    """The console errors other than the browser's own lines for refused or aborted requests."""
    return [e for e in page.console.errors if not e.startswith("Failed to load resource")]


def show_run(page, server, run_id: str) -> None:
    page.goto(f"{server.url}/gap.html?run={run_id}")
    page.wait_for_function("document.getElementById('verdict').dataset.verdict", timeout=60_000)


def run_example(page, server, example: str):
    page.goto(f"{server.url}/gap.html?example={example}")
    page.wait_for_function("document.getElementById('verdict').dataset.verdict", timeout=120_000)


def test_page_lists_the_examples_and_is_linked(page, server):
    page.goto(server.url + "/")
    link = page.wait_for_selector("header.top a[href='/gap.html']")
    assert "gap" in link.inner_text().lower()
    page.goto(f"{server.url}/gap.html")
    page.wait_for_function("document.querySelectorAll('#example option').length > 1", timeout=30_000)
    options = page.eval_on_selector_all("#example option", "os => os.map((o) => o.value).filter(Boolean)")
    assert options == server.get_json("/api/gap/examples")["examples"]
    assert sorted(options) == sorted(
        p.stem.removeprefix("measurement-") for p in (ROOT / "examples").glob("measurement-*.json")
    )
    assert page.is_hidden("#result")
    assert page.console.unexpected() == []


def test_absorber_example_shows_the_verdict_the_deformation_test_and_the_overlays(page, server):
    report = api_report(server, "absorber")
    run_example(page, server, "absorber")
    assert page.get_attribute("#verdict", "data-verdict") == report["verdict"]
    # the statistics are in the details block; the verdict sentence gives the reason
    effects = page.evaluate("document.getElementById('gap-stats').textContent")
    first = report["effects"][0]
    assert f"({first['label']}): ΔBIC" in effects
    assert report["unexplained"]["reason"] in page.inner_text("#verdict")
    # its first fit is a body mode (the absorber's best library stand-in): the page gives its
    # deformation test with the API's numbers
    assert first["type"] == "body_mode"
    d = first["deformation"]
    assert f"on {d['dof']} degrees of freedom" in effects
    shown = float(effects.split("p = ")[1].split(" ")[0])
    assert shown == pytest.approx(d["p_value"], rel=0.05)
    # the parameter table: one row per API parameter (its raw name kept in data-name), in
    # display units (mode shapes in mm), and which the data leave unidentified
    rows = page.eval_on_selector_all(
        "#effects .scroll-x:first-of-type table tr[data-name]",
        "rs => rs.map((r) => [r.dataset.name, ...[...r.cells].map((c) => c.textContent)])",
    )
    assert [r[0] for r in rows] == list(first["parameters"])
    assert [r[5] for r in rows] == [
        "" if p["identified"] else "not identified (1σ ≥ |value|)" for p in first["parameters"].values()
    ]
    units = {r[0].split(".")[0]: r[4] for r in rows}
    assert units["frequency_hz"] == "Hz" and units["participation"] == "mm"
    assert {"Hz", "m", ""} <= {p["unit"] for p in first["parameters"].values()}
    # the overlay chart's menu has one line per channel, led by the channel's name
    page.wait_for_function("document.getElementById('overlay').data?.length > 0", timeout=30_000)
    labels = page.eval_on_selector_all("#overlay-channel option", "os => os.map((o) => o.textContent.split(':')[0])")
    assert labels == [o["channel"] for o in report["overlays"]]
    assert page.console.unexpected() == []


def test_a_picked_example_shows_its_file_and_runs_as_edited(page, server):
    page.goto(f"{server.url}/gap.html")
    page.wait_for_selector("#example option[value='compact-inertia']", state="attached", timeout=30_000)
    page.select_option("#example", "compact-inertia")
    page.wait_for_function("document.getElementById('measurement').value.startsWith('{')", timeout=30_000)
    shown = json.loads(page.input_value("#measurement"))
    assert shown == server.get_json("/api/examples/measurement-compact-inertia.json")
    assert page.inner_text("label[for=measurement]") == "Measurement JSON"
    # edited, it runs as the edited text: the stored run has the edited name
    page.fill("#measurement", json.dumps({**shown, "name": "edited in the page"}))
    page.click("#run")
    page.wait_for_function("document.getElementById('verdict').dataset.verdict", timeout=120_000)
    run_id = page.evaluate("new URLSearchParams(window.location.search).get('run')")
    assert server.get_json(f"/api/gap/{run_id}")["name"] == "edited in the page"
    assert page.console.unexpected() == []


def test_bad_measurement_shows_the_field_and_reason(page, server):
    page.goto(f"{server.url}/gap.html")
    page.fill("#measurement", '{"format": "mountopt.measurement/1", "name": "x"}')
    page.click("#run")
    page.wait_for_selector("#gap-errors li", timeout=30_000)
    errors = page.eval_on_selector_all("#gap-errors li", "ls => ls.map((l) => l.textContent)")
    status, body = server.post_json("/api/gap", {"format": "mountopt.measurement/1", "name": "x"})
    assert status == 422
    assert errors == body["errors"]
    assert page.console.unexpected(allowed_statuses=(422,)) == []


def test_a_stored_run_comes_back_from_the_list_and_by_its_address(page, server):
    run_example(page, server, "compact-inertia")
    run_id = page.evaluate("new URLSearchParams(window.location.search).get('run')")
    job = server.get_json(f"/api/gap/{run_id}")  # the address names the stored run
    assert job["status"] == "done" and page.get_attribute("#verdict", "data-verdict") == job["report"]["verdict"]
    assert page.get_attribute("#system-link", "href") == f"/api/gap/{run_id}/system.json"
    # a fresh page lists the stored runs as the API does, newest first
    page.goto(f"{server.url}/gap.html")
    page.wait_for_selector(f"#runs tr[data-run='{run_id}']", timeout=30_000)
    listed = page.eval_on_selector_all("#runs tr[data-run]", "rs => rs.map((r) => r.dataset.run)")
    assert listed == [item["id"] for item in server.get_json("/api/gap?limit=20")["items"]]
    page.click(f"#runs tr[data-run='{run_id}'] a")
    page.wait_for_function("document.getElementById('verdict').dataset.verdict", timeout=30_000)
    assert page.get_attribute("#verdict", "data-verdict") == job["report"]["verdict"]
    effects = page.evaluate("document.getElementById('gap-stats').textContent")
    assert f"({job['report']['effects'][0]['label']}): ΔBIC" in effects
    assert page.console.unexpected() == []
    page.wait_for_function("document.getElementById('overlay').data?.length > 0", timeout=30_000)  # in the picture
    page.screenshot(path=str(artifact_dir("docs/screenshots") / "gap.png"), full_page=True)


def test_the_updated_system_starts_a_study(page, server):
    """The gap page's link loads the shipped study on the run's updated system, which the
    server accepts and stores with the named effect (the optimisation on the corrected model)."""
    run_example(page, server, "compact-inertia")
    run_id = page.evaluate("new URLSearchParams(window.location.search).get('run')")
    system = server.get_json(f"/api/gap/{run_id}/system.json")
    page.click("#study-link")
    page.wait_for_function("document.getElementById('study-json').value.includes('powertrain_inertia')", timeout=30_000)
    assert f"updated by model-gap run {run_id} (added: powertrain_inertia)" in page.inner_text("#form-status")
    doc = json.loads(page.input_value("#study-json"))
    assert doc["system"] == system and doc["format"] == "mountopt.study/1"
    page.click("#submit")
    page.wait_for_selector("#form-status a[href^='/study.html?id=']", timeout=30_000)
    study_id = int(page.get_attribute("#form-status a", "href").split("=")[1])
    spec = server.get_json(f"/api/studies/{study_id}/spec")
    assert [e["type"] for e in spec["system"]["effects"]] == ["powertrain_inertia"]
    assert spec["system"]["effects"] == system["effects"]
    server.post_json(f"/api/studies/{study_id}/cancel", {})  # it need not run here
    assert page.console.unexpected() == []


def test_a_run_is_deleted_from_the_list(page, server):
    api_report(server, "compact-inertia")
    run = server.get_json("/api/gap?limit=1")["items"][0]  # the newest: that run
    page.goto(f"{server.url}/gap.html")
    page.wait_for_selector(f"#runs tr[data-run='{run['id']}']", timeout=30_000)
    page.once("dialog", lambda dialog: dialog.accept())
    page.click(f"#runs tr[data-run='{run['id']}'] button")
    page.wait_for_selector(f"#runs tr[data-run='{run['id']}']", state="detached", timeout=30_000)
    assert page.inner_text("#status") == f"run {run['id']} deleted"
    try:
        server.get_json(f"/api/gap/{run['id']}")
        raise AssertionError("the deleted run is still there")
    except urllib.error.HTTPError as exc:
        assert exc.code == 404
    assert page.console.unexpected() == []


def test_a_submission_that_gets_no_answer_is_reported_and_can_be_repeated(page, server):
    posts = []

    def refuse(route):
        if route.request.method != "POST":
            return route.continue_()
        posts.append(route.request.post_data)
        if len(posts) == 1:
            return route.abort()  # the network fails
        return route.fulfill(status=502, content_type="text/html", body="<html><body>Bad gateway</body></html>")

    page.route(lambda url: url.endswith("/api/gap"), refuse)
    page.goto(f"{server.url}/gap.html")
    page.wait_for_function("document.querySelectorAll('#example option').length > 1", timeout=30_000)
    page.select_option("#example", "compact-inertia")
    # two clicks in one go: the button is disabled by the first, so one submission only
    page.evaluate("(() => { const b = document.getElementById('run'); b.click(); b.click(); })()")
    page.wait_for_function("document.getElementById('status').textContent.startsWith('Not run')", timeout=30_000)
    assert len(posts) == 1 and json.loads(posts[0]) == {"example": "compact-inertia"}
    assert page.inner_text("#status") == "Not run: could not reach the server (Failed to fetch)."
    assert "errors" in page.get_attribute("#status", "class")
    assert page.is_enabled("#run")  # free again for another try
    page.click("#run")  # a proxy answers with its own HTML page
    page.wait_for_function("document.getElementById('status').textContent.includes('502')", timeout=30_000)
    assert len(posts) == 2
    assert page.inner_text("#status") == "Not run: could not reach the server (HTTP 502)."
    assert page.eval_on_selector_all("#gap-errors li", "ls => ls.length") == 0  # no "{}" or raw HTML
    assert page.is_hidden("#result")
    assert only_expected_console_errors(page) == []


def test_a_failed_poll_says_so_and_tries_again(page, server, stored_runs):
    run_id, report = stored_runs[0]
    polls = []

    def flaky(route):
        polls.append(route.request.url)
        if len(polls) == 1:
            return route.abort()
        if len(polls) == 2:
            return route.fulfill(status=500, content_type="text/plain", body="Internal Server Error")
        return route.continue_()

    page.route(lambda url: url.endswith(f"/api/gap/{run_id}"), flaky)
    page.goto(f"{server.url}/gap.html?run={run_id}")
    page.wait_for_function("document.getElementById('status').textContent.includes('trying again')", timeout=30_000)
    assert (
        page.inner_text("#status") == f"run {run_id}: could not reach the server (Failed to fetch); trying again in 1 s"
    )
    assert "errors" in page.get_attribute("#status", "class")
    page.wait_for_function("document.getElementById('status').textContent.includes('HTTP 500')", timeout=30_000)
    assert page.inner_text("#status") == f"run {run_id}: could not reach the server (HTTP 500); trying again in 2 s"
    # the third poll gets through: the run's report, as the API has it
    page.wait_for_function("document.getElementById('verdict').dataset.verdict", timeout=30_000)
    assert len(polls) == 3
    assert page.get_attribute("#verdict", "data-verdict") == report["verdict"]
    assert page.inner_text("#status").startswith(f"run {run_id}: done")
    assert only_expected_console_errors(page) == []


def test_deleting_the_run_on_screen_removes_it_from_the_page_and_the_address(page, server, stored_runs):
    (other, _), (shown, report) = stored_runs
    show_run(page, server, shown)
    assert page.get_attribute("#html-link", "href") == f"/api/gap/{shown}/report.html"
    page.wait_for_selector(f"#runs tr[data-run='{other}']", timeout=30_000)
    page.on("dialog", lambda dialog: dialog.accept())
    # another run: the one on screen stays
    page.click(f"#runs tr[data-run='{other}'] button")
    page.wait_for_selector(f"#runs tr[data-run='{other}']", state="detached", timeout=30_000)
    assert page.is_visible("#result") and page.get_attribute("#verdict", "data-verdict") == report["verdict"]
    assert page.evaluate("window.location.search") == f"?run={shown}"
    # the run on screen: its result, its links and its address go with it
    page.click(f"#runs tr[data-run='{shown}'] button")
    page.wait_for_selector(f"#runs tr[data-run='{shown}']", state="detached", timeout=30_000)
    assert page.inner_text("#status") == f"run {shown} deleted"
    assert page.is_hidden("#result")
    assert page.evaluate("window.location.search") == ""
    links = page.eval_on_selector_all("#result a", "as => as.map((a) => a.getAttribute('href'))")
    assert links and not any(shown in href for href in links)
    listed = page.eval_on_selector_all("#runs tr[data-run]", "rs => rs.map((r) => r.dataset.run)")
    assert listed == [item["id"] for item in server.get_json("/api/gap?limit=20")["items"]]
    assert shown not in listed and other not in listed
    page.reload()  # the address names nothing: no "404" on reload
    page.wait_for_selector("#runs tr, #runs-empty:not([hidden])", timeout=30_000)
    assert page.inner_text("#status") == "" and page.is_hidden("#result")
    assert page.console.unexpected() == []


def test_an_unknown_example_in_the_address_is_named(page, server):
    page.goto(f"{server.url}/gap.html?example=nonexistent")
    page.wait_for_function("document.getElementById('status').textContent !== ''", timeout=30_000)
    assert page.inner_text("#status") == 'Unknown example "nonexistent": pick one from the list.'
    assert page.console.unexpected() == []


def test_a_result_does_not_scroll_sideways_on_a_phone(browser, server):
    # the effect's parameter table was wider than a 390 px screen: it scrolls in its own box
    context = browser.new_context(viewport={"width": 390, "height": 844}, is_mobile=True, has_touch=True)
    page = context.new_page()
    try:
        show_run(page, server, finished_gap_run(server, "compact-inertia")[0])  # its own: other tests delete theirs
        assert page.evaluate("document.querySelector('#effects table').closest('.scroll-x') !== null")
        assert page.evaluate("document.documentElement.scrollWidth") <= 390
    finally:
        context.close()
