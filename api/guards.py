"""Checks every request meets before a route sees it, as one ASGI middleware.

* a request with both Content-Length and Transfer-Encoding is answered 400 (RFC 9112 §6.3);
* HEAD is answered as GET, without the body;
* with a token, a mutating request without it is answered 401 before any of its body is read;
* a body larger than ``max_body_bytes`` is answered 413 at once, from its Content-Length or while it is
  read, counting the bytes that actually arrive; a body that takes longer than ``body_timeout_seconds``
  is answered 408. Nothing is buffered here;
* a server without a token answers only requests whose Host is a loopback name or address: a page on
  another site that rebinds its DNS name to 127.0.0.1 must not reach it (DNS rebinding).

(That a mutating route needs ``Content-Type: application/json`` is checked per route, after routing, so
that a method no route takes still gets 405: ``api.deps.JsonBody``.)
"""

from __future__ import annotations

import asyncio
import hmac
import ipaddress
import json

from starlette.exceptions import HTTPException

from services.settings import Settings


def loopback_host(host: str) -> bool:
    """``host`` as a Host header gives it (with or without a port, IPv6 in brackets) names this machine."""
    name = host.strip().lower()
    if name.startswith("["):
        name = name[1 : name.find("]")] if "]" in name else name
    elif name.count(":") == 1:
        name = name.split(":", 1)[0]
    if name == "localhost" or name.endswith(".localhost"):
        return True
    try:
        return ipaddress.ip_address(name).is_loopback
    except ValueError:
        return False


MUTATING = frozenset({"POST", "PUT", "PATCH", "DELETE"})


def bearer_matches(authorization: str, token: str) -> bool:
    """``Authorization: Bearer <token>`` names ``token`` (compared in constant time)."""
    scheme, _, given = authorization.strip().partition(" ")
    return scheme.lower() == "bearer" and hmac.compare_digest(given.strip().encode(), token.encode())


class RequestGuards:
    def __init__(self, app, settings: Settings) -> None:
        self.app = app
        self.limit = settings.max_body_bytes
        self.body_timeout = settings.body_timeout_seconds
        self.token = settings.api_token.get_secret_value() if settings.api_token is not None else None

    async def __call__(self, scope, receive, send):
        if scope["type"] != "http":
            return await self.app(scope, receive, send)
        headers = {k.lower(): v for k, v in scope.get("headers", [])}
        if self.token is None and not loopback_host(headers.get(b"host", b"").decode("latin-1")):
            return await _answer(
                send,
                400,
                "this server has no token and answers only loopback Host names "
                "(localhost, 127.0.0.1, [::1]); set SWARMEVO_API_TOKEN to serve others",
            )
        length = headers.get(b"content-length")
        if length is not None and b"transfer-encoding" in headers:
            # RFC 9112 §6.3: a request with both is a smuggling attempt or a broken client; never guess
            return await _answer(send, 400, "a request may not carry both Content-Length and Transfer-Encoding")
        if (
            self.token is not None
            and scope["method"] in MUTATING
            and not bearer_matches(headers.get(b"authorization", b"").decode("latin-1"), self.token)
        ):
            # before a byte of the body is read (the route checks again, for its own 401 in the docs)
            return await _answer(send, 401, "missing or wrong bearer token", [(b"www-authenticate", b"Bearer")])
        if length is not None:
            try:
                declared = int(length)
            except ValueError:
                return await _answer(send, 400, "Content-Length is not a number")
            if declared > self.limit:
                return await _answer(
                    send, 413, f"the body has {declared} bytes; at most {self.limit} are read (SWARMEVO_MAX_BODY_BYTES)"
                )
        if scope["method"] == "HEAD":
            # HEAD answers like GET without the body (RFC 9110 9.3.2); the routes declare GET only
            try:
                await self.app({**scope, "method": "GET"}, self._counted(receive), _headers_only(send))
            except _HeadDone:
                pass
            return
        await self.app(scope, self._counted(receive), send)

    def _counted(self, receive):
        """``receive``, counting the body's bytes as they arrive (413 past the limit) within one deadline for
        the whole body (408): nothing is buffered here, the route reads as it goes."""
        seen, deadline, complete = 0, None, False
        loop = asyncio.get_running_loop()

        async def counted():
            nonlocal seen, deadline, complete
            if complete:  # after the body, receive only waits for the client to leave (SSE, downloads)
                return await receive()
            if deadline is None:
                deadline = loop.time() + self.body_timeout
            try:
                message = await asyncio.wait_for(receive(), max(0.0, deadline - loop.time()))
            except TimeoutError:
                raise HTTPException(
                    408,
                    f"the body did not arrive within {self.body_timeout:.0f} s (SWARMEVO_BODY_TIMEOUT_SECONDS)",
                    headers=_CLOSE,
                ) from None
            if message["type"] != "http.request" or not message.get("more_body", False):
                complete = True
            if message["type"] == "http.request":
                seen += len(message.get("body", b""))
                if seen > self.limit:
                    raise HTTPException(
                        413, f"the body has more than {self.limit} bytes (SWARMEVO_MAX_BODY_BYTES)", headers=_CLOSE
                    )
            return message

        return counted


_CLOSE = {"Connection": "close"}


class _HeadDone(Exception):
    """A HEAD response's head is out: the route (an event stream, say) need not produce its body."""


def _headers_only(send):
    async def head(message):
        if message["type"] == "http.response.body":
            await send({"type": "http.response.body", "body": b""})
            raise _HeadDone
        await send(message)

    return head


async def _answer(send, status: int, detail: str, extra: list | None = None) -> None:
    body = json.dumps({"detail": detail}).encode()
    await send(
        {
            "type": "http.response.start",
            "status": status,
            "headers": [
                (b"content-type", b"application/json"),
                (b"content-length", str(len(body)).encode()),
                (b"connection", b"close"),
                *(extra or []),
            ],
        }
    )
    await send({"type": "http.response.body", "body": body})
