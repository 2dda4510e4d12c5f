"""The HTTP connections the server keeps: each request's head must arrive within a deadline and in at most
``MAX_HEAD_BYTES``, and at most ``max_connections`` are open at once (uvicorn has none of these: a client that
trickles its headers a byte at a time, or hundreds of them, would be kept for good, and llhttp takes headers
of any size). The body's deadline and size are counted by ``api.guards`` as the body is read.

The protocol is uvicorn's httptools one (llhttp, in C): h11, in Python, cost more than the routes
themselves, and capped a bare route at about 1,250 answers a second here against 1,900 (issue 31).
"""

from __future__ import annotations

import asyncio
import json

import httptools
from uvicorn.protocols.http.httptools_impl import HttpToolsProtocol

from services.settings import Settings

MAX_HEAD_BYTES = 64 * 1024
"""A request line and headers larger than this are answered 431 (h11's own bound was 16 KiB)."""
MAX_READ_BYTES = 256 * 1024
"""The most one read of the event loop hands over (asyncio's and uvloop's buffer)."""

_HEAD_TOO_LARGE = (
    b"HTTP/1.1 431 Request Header Fields Too Large\r\ncontent-type: application/json\r\n"
    b"connection: close\r\ncontent-length: 57\r\n\r\n"
    b'{"detail": "the request head is larger than 65536 bytes"}'
)
_TOO_MANY = (
    b"HTTP/1.1 503 Service Unavailable\r\ncontent-type: application/json\r\nretry-after: 5\r\n"
    b"connection: close\r\ncontent-length: 52\r\n\r\n"
    b'{"detail": "too many connections open; retry later"}'
)


def bounded_protocol(settings: Settings) -> type[HttpToolsProtocol]:
    """uvicorn's httptools protocol with the deadlines and bounds of ``settings``.

    The head's size is counted twice over: exactly, from the request line and the headers the parser hands
    over (a head that arrives whole in one read, or pipelined behind a response still going), and from the
    bytes of every read that ends with the head still unfinished (a header that never ends, which the
    parser keeps to itself). The second count may include the end of the previous request's body in the
    same read, so its bound is one read larger. The deadline runs from the end of one exchange (the request
    read and its answer sent) to the next head's end."""

    class BoundedProtocol(HttpToolsProtocol):
        _head_timer: asyncio.TimerHandle | None
        head_timeout = settings.header_timeout_seconds
        max_connections = settings.max_connections

        def connection_made(self, transport) -> None:
            super().connection_made(transport)
            self._head_timer = None
            self._head_bytes = self._unfinished_bytes = 0
            self._in_head = self._in_message = False
            if len(self.connections) > self.max_connections:
                transport.write(_TOO_MANY)
                transport.close()
                return
            self._await_head()

        def _waiting_for_head(self) -> bool:
            return (self.cycle is None or self.cycle.response_complete) and not self._in_message

        def _await_head(self) -> None:
            self._cancel_head_timer()
            self._head_timer = self.loop.call_later(self.head_timeout, self._head_too_slow)

        def _cancel_head_timer(self) -> None:
            timer = getattr(self, "_head_timer", None)
            if timer is not None:
                timer.cancel()
                self._head_timer = None

        def _head_too_slow(self) -> None:
            self._head_timer = None
            if (self._waiting_for_head() or self._in_head) and not self.transport.is_closing():
                self.logger.info("dropped a connection whose request head took over %.0f s", self.head_timeout)
                self.transport.close()

        def _count_head(self, n: int) -> None:
            self._head_bytes += n
            if self._head_bytes > MAX_HEAD_BYTES:
                raise _HeadTooLarge

        def _refuse_head(self) -> None:
            self._cancel_head_timer()
            if not self.transport.is_closing():
                self.transport.write(_HEAD_TOO_LARGE)
                self.transport.close()

        def data_received(self, data: bytes) -> None:
            # uvicorn's own data_received, but a malformed request is told what llhttp found wrong with it
            # ("Transfer-Encoding can't be present with Content-Length", …) instead of a bare 400
            self._unset_keepalive_if_required()
            try:
                self.parser.feed_data(data)
            except httptools.HttpParserCallbackError as exc:
                if isinstance(exc.__context__, _HeadTooLarge):
                    self._refuse_head()
                    return
                self.send_400_response(f"invalid HTTP request: {exc}")
                return
            except httptools.HttpParserError as exc:
                self.send_400_response(f"invalid HTTP request: {exc}")
                return
            except httptools.HttpParserUpgrade:
                if self._should_upgrade():
                    self.handle_websocket_upgrade()
                else:
                    self._unsupported_upgrade_warning()
            if self._in_head and not self.transport.is_closing():  # this read ended inside a head
                self._unfinished_bytes += len(data)
                if self._unfinished_bytes > MAX_HEAD_BYTES + MAX_READ_BYTES:
                    self._refuse_head()

        def send_400_response(self, msg: str) -> None:
            body = json.dumps({"detail": msg}).encode()
            self.transport.write(
                b"HTTP/1.1 400 Bad Request\r\ncontent-type: application/json\r\n"
                b"connection: close\r\ncontent-length: %d\r\n\r\n%s" % (len(body), body)
            )
            self.transport.close()

        def on_message_begin(self) -> None:
            self._in_head = self._in_message = True
            self._head_bytes = self._unfinished_bytes = 0
            super().on_message_begin()

        def on_url(self, url: bytes) -> None:
            self._count_head(len(url))
            super().on_url(url)

        def on_header(self, name: bytes, value: bytes) -> None:
            self._count_head(len(name) + len(value) + 4)
            super().on_header(name, value)

        def on_headers_complete(self) -> None:
            self._in_head = False
            self._cancel_head_timer()  # the head is in: the body's bounds are api.guards'
            super().on_headers_complete()

        def on_message_complete(self) -> None:
            self._in_message = False
            super().on_message_complete()
            if not self.transport.is_closing() and self._waiting_for_head():
                self._await_head()  # answered before its body was all read: the deadline starts now

        def on_response_complete(self) -> None:
            super().on_response_complete()
            if not self.transport.is_closing() and self._waiting_for_head():
                self._await_head()  # the next request on this connection has the same deadline

        def connection_lost(self, exc) -> None:
            self._cancel_head_timer()
            super().connection_lost(exc)

    return BoundedProtocol


class _HeadTooLarge(Exception):
    """Raised inside the parser's callbacks; httptools hands it back as the context of its callback error."""
