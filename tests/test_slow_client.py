"""A client that stops sending its body mid-way gets 408 after body_timeout_s, instead of
holding its connection and its handler for ever."""
from __future__ import annotations

import socket
import time

from .viewer_server import ViewerServer


def test_a_body_that_stops_coming_gets_408(tmp_path):
    server = ViewerServer(tmp_path / "slow.sqlite", body_timeout_s=1.0).start()
    try:
        with socket.create_connection(("127.0.0.1", server.port), timeout=30) as s:
            s.sendall(b"POST /api/studies HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Type: application/json\r\n"
                      b"Content-Length: 1000\r\n\r\n{\"format\": ")
            t0 = time.monotonic()
            answer = s.recv(65536).decode("latin-1")
            waited = time.monotonic() - t0
        assert answer.startswith("HTTP/1.1 408"), answer[:200]
        assert "body_timeout_s" in answer
        assert 0.9 <= waited < 10, waited
        assert server.storage.count_studies() == 0
    finally:
        server.stop()
