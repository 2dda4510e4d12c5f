"""Checks every request meets before a route sees it, as one ASGI middleware.

* a body larger than ``max_body_bytes`` is answered 413 at once, from its Content-Length or while it is
  read, never parsed;
* a server without a token answers only requests whose Host is a loopback name or address: a page on
  another site that rebinds its DNS name to 127.0.0.1 must not reach it (DNS rebinding).

(That a mutating route needs ``Content-Type: application/json`` is checked per route, after routing, so
that a method no route takes still gets 405: ``api.deps.JsonBody``.)
"""

from __future__ import annotations

import ipaddress
import json

from services.settings import Settings


def loopback_host(host: str) -> bool:
    """``host`` as a Host header gives it (with or without a port, IPv6 in brackets) names this machine."""
    name = host.strip().lower()
    if name.startswith("["):
        name = name[1:name.find("]")] if "]" in name else name
    elif name.count(":") == 1:
        name = name.split(":", 1)[0]
    if name == "localhost" or name.endswith(".localhost"):
        return True
    try:
        return ipaddress.ip_address(name).is_loopback
    except ValueError:
        return False


class RequestGuards:
    def __init__(self, app, settings: Settings) -> None:
        self.app = app
        self.limit = settings.max_body_bytes
        self.tokenless = settings.api_token is None

    async def __call__(self, scope, receive, send):
        if scope["type"] != "http":
            return await self.app(scope, receive, send)
        headers = {k.lower(): v for k, v in scope.get("headers", [])}
        if self.tokenless and not loopback_host(headers.get(b"host", b"").decode("latin-1")):
            return await _answer(send, 400, "this server has no token and answers only loopback Host names "
                                            "(localhost, 127.0.0.1, [::1]); set SWARMEVO_API_TOKEN to serve others")
        length = headers.get(b"content-length")
        if length is not None:
            try:
                declared = int(length)
            except ValueError:
                return await _answer(send, 400, "Content-Length is not a number")
            if declared > self.limit:
                return await _answer(send, 413, f"the body has {declared} bytes; at most {self.limit} are read "
                                                "(SWARMEVO_MAX_BODY_BYTES)")
            return await self.app(scope, receive, send)
        # No Content-Length (a chunked body): read it here, stopping one chunk past the limit, then hand it on.
        chunks, seen = [], 0
        while True:
            message = await receive()
            if message["type"] != "http.request":
                return  # the client went away
            chunks.append(message.get("body", b""))
            seen += len(chunks[-1])
            if seen > self.limit:
                return await _answer(send, 413, f"the body has more than {self.limit} bytes (SWARMEVO_MAX_BODY_BYTES)")
            if not message.get("more_body", False):
                break
        body = b"".join(chunks)
        sent = False

        async def replay():
            nonlocal sent
            if sent:
                return await receive()
            sent = True
            return {"type": "http.request", "body": body, "more_body": False}

        await self.app(scope, replay, send)


async def _answer(send, status: int, detail: str) -> None:
    body = json.dumps({"detail": detail}).encode()
    await send({"type": "http.response.start", "status": status,
                "headers": [(b"content-type", b"application/json"), (b"content-length", str(len(body)).encode())]})
    await send({"type": "http.response.body", "body": body})
