"""``/docs`` in Debian's Chromium with every request beyond the server refused, as on a
machine without internet: FastAPI's default page loads Swagger UI from cdn.jsdelivr.net and
stayed blank ("SwaggerUIBundle is not defined"); app/main.py serves the fastapi-offline
package's copy instead. Without /usr/bin/chromium this skips, unless
MOUNTOPT_REQUIRE_BROWSER=1 (CI).
"""

from __future__ import annotations

from urllib.parse import urlsplit

import pytest

from .browser_support import browser, page, pytestmark  # noqa: F401 (fixtures)
from .viewer_server import serve_for_module


@pytest.fixture(scope="module")
def server(tmp_path_factory):
    yield from serve_for_module(tmp_path_factory, "api-docs")


def test_the_api_docs_render_offline(page, server):
    refused = []

    def only_the_server(route):
        if urlsplit(route.request.url).netloc == urlsplit(server.url).netloc:
            route.continue_()
        else:
            refused.append(route.request.url)
            route.abort()

    page.route("**/*", only_the_server)
    page.goto(server.url + "/docs")
    page.wait_for_selector(".opblock-summary", timeout=30_000)
    summaries = page.eval_on_selector_all(".opblock-summary-description", "es => es.map((e) => e.textContent)")
    assert "Evaluate one system at once" in summaries and "Run a ride scenario" in summaries, summaries
    assert refused == []
    page.goto(server.url + "/redoc")
    assert page.url == server.url + "/docs"
