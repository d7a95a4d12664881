"""The viewer with auth on (``mountopt serve --auth``) in Debian's Chromium (headless): the
token bar of app/web/js/token.js appears on a 401, keeps the token in the tab's
sessionStorage, and sends it with every request of the page, also with links (the HTML
report, downloads); each token sees its own studies and model-gap runs only
(docs/operations.md, Access). Without /usr/bin/chromium these tests skip, unless
MOUNTOPT_REQUIRE_BROWSER=1 (CI).
"""

from __future__ import annotations

import json

import pytest

from app.gap_storage import GapRunStore

from .browser_support import browser, page, pytestmark  # noqa: F401 (fixtures)
from .conftest import requires_solver
from .viewer_server import serve_for_module, store_fake_study

pytestmark = [pytestmark, requires_solver]


@pytest.fixture(scope="module")
def server(tmp_path_factory):
    yield from serve_for_module(tmp_path_factory, "viewer-auth", workers=1, worker_poll_s=0.1, auth=True)


@pytest.fixture(scope="module")
def tokens(server):
    return {"ann": server.storage.create_token("ann"), "bob": server.storage.create_token("bob")}


def enter_token(page, token: str) -> None:
    page.wait_for_selector("#token-bar", timeout=30_000)
    page.fill("#token-input", token)
    with page.expect_navigation():
        page.click("#token-bar button[type=submit]")


def test_the_list_asks_for_a_token_and_then_shows_only_its_owners_studies(page, server, tokens):
    anns = store_fake_study(server.storage, n_designs=40, generations=2, owner="ann")
    store_fake_study(server.storage, n_designs=40, generations=2, seed=1, owner="bob")
    page.goto(server.url + "/")
    page.wait_for_selector("#token-bar", timeout=30_000)
    assert page.inner_text("#token-reason") == "This server requires an API token."
    assert page.is_hidden("#token-forget")
    enter_token(page, tokens["ann"])
    page.wait_for_selector("#studies tbody tr[data-status]", timeout=30_000)
    rows = page.eval_on_selector_all("#studies tbody tr[data-status]", "rs => rs.map((r) => r.textContent)")
    assert len(rows) == 1 and "fake study" in rows[0]  # ann's study only, not bob's
    assert page.query_selector("#token-bar") is None  # accepted: no bar
    # the study's own page loads its stored population through /viewer/... with the token too
    page.goto(f"{server.url}/study.html?id={anns}")
    page.wait_for_selector("body[data-ready]", timeout=60_000)
    assert page.query_selector("#token-bar") is None
    assert page.console.unexpected(allowed_statuses=(401,)) == []


def test_a_refused_token_is_said_so_and_can_be_forgotten(page, server, tokens):
    page.goto(server.url + "/")
    enter_token(page, "mt_not-a-token")
    page.wait_for_function(
        "(document.getElementById('token-reason') || {}).textContent === 'The server refused this API token.'",
        timeout=30_000,
    )
    with page.expect_navigation():
        page.click("#token-forget")
    page.wait_for_selector("#token-bar", timeout=30_000)
    assert page.inner_text("#token-reason") == "This server requires an API token."
    assert page.evaluate("sessionStorage.getItem('mountopt.token')") is None
    assert page.console.unexpected(allowed_statuses=(401,)) == []


def test_a_model_gap_run_with_a_token_and_its_download(page, server, tokens):
    page.goto(f"{server.url}/gap.html")
    enter_token(page, tokens["bob"])
    page.select_option("#example", "compact-inertia")
    page.click("#run")
    page.wait_for_function("document.getElementById('verdict').dataset.verdict", timeout=120_000)
    run_id = page.evaluate("new URLSearchParams(window.location.search).get('run')")
    stored = GapRunStore(server.storage).get(run_id)  # the run belongs to bob's token
    assert stored.owner == "bob" and page.get_attribute("#verdict", "data-verdict") == stored.report["verdict"]
    # a link cannot send a header: token.js fetches the file and hands over the blob
    with page.expect_download() as download:
        page.click("#system-link")
    path = download.value.path()
    assert json.loads(open(path, encoding="utf-8").read()) == stored.report["updated_system"]
    listed = page.eval_on_selector_all("#runs tr[data-run]", "rs => rs.map((r) => r.dataset.run)")
    assert listed == [run_id]
    assert page.console.unexpected(allowed_statuses=(401,)) == []
