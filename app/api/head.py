"""HEAD as GET without the body (RFC 9110 §9.3.2), for every route.

FastAPI's API routes answer only the methods they declare, so ``HEAD /api/studies`` (an
uptime check, ``curl -I``) was a 405 or a 404. This middleware hands a HEAD request on as
a GET and sends the GET's status and headers (Content-Length included) with an empty body.
"""

from __future__ import annotations


class HeadAsGetMiddleware:
    """Pure ASGI: a HEAD request runs as GET; the response body is dropped."""

    def __init__(self, app):  # noqa: ANN001
        self.app = app

    async def __call__(self, scope, receive, send):  # noqa: ANN001
        if scope["type"] != "http" or scope["method"] != "HEAD":
            return await self.app(scope, receive, send)

        async def without_body(message):  # noqa: ANN001
            if message["type"] == "http.response.body":
                if message.get("more_body", False):
                    return  # the rest of a streamed body: nothing of it goes out
                message = {"type": "http.response.body", "body": b"", "more_body": False}
            await send(message)

        await self.app({**scope, "method": "GET"}, receive, without_body)
