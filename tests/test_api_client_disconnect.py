"""A client that leaves in the middle of its request body is no server error: uvicorn's real
HTTP stack (a short Content-Length, then the socket closed) reached the catch-all handler,
which logged 'unhandled error' with a traceback."""

from __future__ import annotations

import logging
import socket
import time

from .viewer_server import ViewerServer


def test_a_body_cut_short_is_logged_as_a_disconnect_not_an_error(tmp_path, caplog):
    server = ViewerServer(tmp_path / "db.sqlite").start()
    try:
        with caplog.at_level(logging.INFO, logger="mountopt.api"):
            with socket.create_connection(("127.0.0.1", server.port), timeout=10) as s:
                s.sendall(
                    b"POST /api/studies HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Type: application/json\r\n"
                    b'Content-Length: 1000\r\n\r\n{"format": '
                )
                time.sleep(0.3)  # the route is reading the body when the client goes
            deadline = time.monotonic() + 10
            while not any("disconnected" in r.getMessage() for r in caplog.records) and time.monotonic() < deadline:
                time.sleep(0.05)
        api = [r for r in caplog.records if r.name == "mountopt.api"]
        assert [r.getMessage() for r in api] == ["client disconnected while sending POST /api/studies"]
        assert all(r.levelno < logging.WARNING for r in api)
        assert server.get_json("/healthz")["status"] == "ok"
    finally:
        server.stop()
