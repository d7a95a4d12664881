"""``Server-Timing: app;dur=<ms>`` on every HTTP response (pure ASGI middleware).

The duration runs from the request's arrival in the app to the start of its response, so a
client can tell the time the app spent (database, rendering, waiting for a thread) from
time lost before the app saw the request or after it answered (network, scheduling, the
client itself). Browsers show it in their developer tools; bench/load.py records it.
"""

from __future__ import annotations

import time


class ServerTimingMiddleware:
    def __init__(self, app):  # noqa: ANN001
        self.app = app

    async def __call__(self, scope, receive, send):  # noqa: ANN001
        if scope["type"] != "http":
            return await self.app(scope, receive, send)
        started = time.perf_counter()

        async def timed_send(message):  # noqa: ANN001
            if message["type"] == "http.response.start":
                ms = (time.perf_counter() - started) * 1000.0
                message = {
                    **message,
                    "headers": [*message.get("headers", ()), (b"server-timing", f"app;dur={ms:.2f}".encode())],
                }
            await send(message)

        return await self.app(scope, receive, timed_send)
