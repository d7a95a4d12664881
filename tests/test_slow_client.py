"""A client that stops sending its body mid-way gets 408 after body_timeout_s, instead of
holding its connection and its handler for ever."""

from __future__ import annotations

import socket
import time

from .viewer_server import ViewerServer


def _rest_of_response(s: socket.socket, received: bytes) -> bytes:
    """Headers and body may come in separate segments: read until Content-Length is met."""
    while b"\r\n\r\n" not in received:
        chunk = s.recv(65536)
        if not chunk:
            return received
        received += chunk
    head, _, body = received.partition(b"\r\n\r\n")
    length = next(
        (int(line.split(b":", 1)[1]) for line in head.split(b"\r\n") if line.lower().startswith(b"content-length:")), 0
    )
    while len(body) < length:
        chunk = s.recv(65536)
        if not chunk:
            break
        body += chunk
    return head + b"\r\n\r\n" + body


def test_a_body_that_stops_coming_gets_408(tmp_path):
    server = ViewerServer(tmp_path / "slow.sqlite", body_timeout_s=1.0).start()
    try:
        with socket.create_connection(("127.0.0.1", server.port), timeout=30) as s:
            s.sendall(
                b"POST /api/studies HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Type: application/json\r\n"
                b'Content-Length: 1000\r\n\r\n{"format": '
            )
            t0 = time.monotonic()
            first = s.recv(65536)
            waited = time.monotonic() - t0
            answer = _rest_of_response(s, first).decode("latin-1")
        assert answer.startswith("HTTP/1.1 408"), answer[:200]
        assert "body_timeout_s" in answer
        assert 0.9 <= waited < 10, waited
        assert server.storage.count_studies() == 0
    finally:
        server.stop()
