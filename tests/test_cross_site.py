"""Cross-site requests and DNS rebinding: foreign Host 421, foreign Origin 403, non-JSON body 415."""

from __future__ import annotations

import json
import threading
import urllib.error
import urllib.request
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer

import pytest
from fastapi.testclient import TestClient

from app.main import create_app
from app.settings import Settings

from .service_helpers import api_study
from .browser_support import browser, page, pytestmark as browser_mark  # noqa: F401 (fixtures)
from .viewer_server import ViewerServer, free_port


def _client(tmp_path, **settings) -> TestClient:
    s = Settings(db=tmp_path / "guard.sqlite", database_url=None, **settings)
    return TestClient(create_app(s, reaper=False), raise_server_exceptions=False)


@pytest.fixture
def client(tmp_path):
    with _client(tmp_path) as c:
        yield c


def _submit(client, **headers):
    return client.post(
        "/api/studies", content=json.dumps(api_study()), headers={"content-type": "application/json", **headers}
    )


def test_a_foreign_origin_may_not_submit_cancel_or_delete(client):
    evil = {"origin": "http://evil.example"}
    refused = _submit(client, **evil)
    assert refused.status_code == 403, refused.text
    assert refused.json()["detail"][0]["path"] == "(Origin)"
    created = _submit(client)
    assert created.status_code == 201, created.text
    sid = created.json()["id"]
    assert client.post(f"/api/studies/{sid}/cancel", headers=evil).status_code == 403
    assert client.delete(f"/api/studies/{sid}", headers=evil).status_code == 403
    assert client.post(f"/api/studies/{sid}/cancel", headers={"origin": "null"}).status_code == 403
    assert client.post(f"/api/studies/{sid}/cancel", headers={"sec-fetch-site": "cross-site"}).status_code == 403
    assert client.get(f"/api/studies/{sid}").json()["status"] == "queued"
    # reads are not state-changing: a foreign Origin may read (CORS keeps the answer from its page)
    assert client.get("/api/studies", headers=evil).status_code == 200


def test_the_servers_own_origin_and_configured_ones_may_write(tmp_path):
    with _client(tmp_path, allowed_origins="https://ui.example, http://localhost:5173") as client:
        assert _submit(client, origin="http://testserver").status_code == 201
        assert _submit(client, origin="http://testserver:80").status_code == 201
        assert _submit(client, origin="https://ui.example").status_code == 201
        assert _submit(client, origin="http://localhost:5173").status_code == 201
        assert _submit(client, origin="http://testserver:8080").status_code == 403
        assert _submit(client, origin="http://ui.example").status_code == 403


def test_json_routes_refuse_other_content_types(client):
    body = json.dumps(api_study())
    for ctype in ("text/plain", "application/x-www-form-urlencoded", "multipart/form-data; boundary=x", None):
        headers = {"content-type": ctype} if ctype else {}
        r = client.post("/api/studies", content=body, headers=headers)
        assert r.status_code == 415, (ctype, r.text)
        assert r.json()["detail"][0]["path"] == "(Content-Type)"
    for path in ("/api/studies/validate", "/api/evaluate", "/api/gap", "/api/ride"):
        assert client.post(path, content="{}", headers={"content-type": "text/plain"}).status_code == 415, path
    ok = client.post("/api/studies", content=body, headers={"content-type": "application/json; charset=utf-8"})
    assert ok.status_code == 201, ok.text


def test_a_foreign_host_is_refused_and_the_loopback_names_are_not(tmp_path):
    with _client(tmp_path, allowed_hosts=[]) as client:
        r = client.get("/api/studies", headers={"host": "evil.example"})
        assert r.status_code == 421, r.text
        assert r.json()["detail"][0]["path"] == "(Host)"
        assert client.get("/healthz", headers={"host": "evil.example:8000"}).status_code == 421
        for host in ("localhost:8000", "127.0.0.1", "[::1]:8000", "LOCALHOST"):
            assert client.get("/api/studies", headers={"host": host}).status_code == 200, host
    with _client(tmp_path, allowed_hosts="mountopt.example,*.lab.example") as client:
        assert client.get("/api/studies", headers={"host": "mountopt.example"}).status_code == 200
        assert client.get("/api/studies", headers={"host": "a.lab.example:443"}).status_code == 200
        assert client.get("/api/studies", headers={"host": "lab.example.evil"}).status_code == 421


def test_the_bound_address_is_an_allowed_host(tmp_path):
    """A server bound to another address than the loopback names answers for that address
    (uvicorn's scope["server"]), and still for no other name."""
    import time

    import uvicorn

    app = create_app(Settings(db=tmp_path / "bound.sqlite", database_url=None), reaper=False)
    port = free_port()
    server = uvicorn.Server(uvicorn.Config(app, host="127.0.0.2", port=port, log_level="warning"))
    thread = threading.Thread(target=server.run, daemon=True)
    thread.start()
    try:
        deadline = time.monotonic() + 30
        while not server.started and time.monotonic() < deadline:
            time.sleep(0.05)
        url = f"http://127.0.0.2:{port}/api/studies"
        assert urllib.request.urlopen(url, timeout=10).status == 200
        req = urllib.request.Request(url, headers={"Host": "rebound.example"})
        with pytest.raises(urllib.error.HTTPError) as err:
            urllib.request.urlopen(req, timeout=10)
        assert err.value.code == 421
    finally:
        server.should_exit = True
        thread.join(30)


# -------------------------------------------------------------------- a real browser

EVIL_PAGE = """<!doctype html><title>elsewhere</title><script>
window.attempt = async (target, init) => {
  try { const r = await fetch(target, init); return r.status; } catch (e) { return "blocked: " + e.message; }
};
</script>"""


@pytest.fixture
def elsewhere():
    """Another origin (another port of 127.0.0.1) serving one page."""

    class Handler(BaseHTTPRequestHandler):
        def do_GET(self):  # noqa: N802
            body = EVIL_PAGE.encode()
            self.send_response(200)
            self.send_header("content-type", "text/html")
            self.send_header("content-length", str(len(body)))
            self.end_headers()
            self.wfile.write(body)

        def log_message(self, *args):  # noqa: ANN002
            pass

    httpd = ThreadingHTTPServer(("127.0.0.1", free_port()), Handler)
    thread = threading.Thread(target=httpd.serve_forever, daemon=True)
    thread.start()
    yield f"http://127.0.0.1:{httpd.server_address[1]}"
    httpd.shutdown()
    httpd.server_close()


@browser_mark
def test_a_page_of_another_origin_cannot_submit_through_the_browser(tmp_path, page, elsewhere):  # noqa: F811
    server = ViewerServer(tmp_path / "browser.sqlite").start()
    try:
        page.goto(elsewhere)
        study = json.dumps(api_study())
        # a "simple" request (no preflight): text/plain body, no-cors, as a form would send it
        status = page.evaluate(
            "([u, b]) => attempt(u, {method: 'POST', mode: 'no-cors', body: b, "
            "headers: {'content-type': 'text/plain'}})",
            [f"{server.url}/api/studies", study],
        )
        assert status == 0  # an opaque answer: the page learns nothing
        page.evaluate("(u) => attempt(u, {method: 'POST', mode: 'no-cors'})", f"{server.url}/api/studies/1/cancel")
        assert server.storage.count_studies() == 0
        # with JSON the browser asks first (preflight) and gets no CORS permission
        status = page.evaluate(
            "([u, b]) => attempt(u, {method: 'POST', body: b, headers: {'content-type': 'application/json'}})",
            [f"{server.url}/api/studies", study],
        )
        assert str(status).startswith("blocked")
        assert server.storage.count_studies() == 0
        # the viewer itself, same origin, still submits
        page.goto(server.url + "/")
        status = page.evaluate(
            "(b) => fetch('/api/studies', {method: 'POST', body: b, headers: "
            "{'content-type': 'application/json'}}).then(r => r.status)",
            study,
        )
        assert status == 201
        assert server.storage.count_studies() == 1
    finally:
        server.stop()
