"""The HTTP connections the server keeps: each request's head must arrive within a deadline, and at most
``max_connections`` are open at once (uvicorn has neither: a client that trickles its headers a byte at a
time, or hundreds of them, would be kept for good). The body's deadline and size are counted by
``api.guards`` as the body is read.
"""

from __future__ import annotations

import h11
from uvicorn.protocols.http.h11_impl import H11Protocol

from services.settings import Settings

_TOO_MANY = (b"HTTP/1.1 503 Service Unavailable\r\ncontent-type: application/json\r\nretry-after: 5\r\n"
             b"connection: close\r\ncontent-length: 52\r\n\r\n"
             b'{"detail": "too many connections open; retry later"}')


def bounded_protocol(settings: Settings) -> type[H11Protocol]:
    """uvicorn's h11 protocol with the deadlines and bounds of ``settings``."""

    class BoundedH11Protocol(H11Protocol):
        head_timeout = settings.header_timeout_seconds
        max_connections = settings.max_connections

        def connection_made(self, transport) -> None:
            super().connection_made(transport)
            self._head_timer = None
            if len(self.connections) > self.max_connections:
                transport.write(_TOO_MANY)
                transport.close()
                return
            self._await_head()

        def _waiting_for_head(self) -> bool:
            return self.cycle is None or self.cycle.response_complete

        def _await_head(self) -> None:
            self._cancel_head_timer()
            self._head_timer = self.loop.call_later(self.head_timeout, self._head_too_slow)

        def _cancel_head_timer(self) -> None:
            if getattr(self, "_head_timer", None) is not None:
                self._head_timer.cancel()
                self._head_timer = None

        def _head_too_slow(self) -> None:
            self._head_timer = None
            if self._waiting_for_head() and not self.transport.is_closing():  # the head never completed
                self.logger.info("dropped a connection whose request head took over %.0f s", self.head_timeout)
                try:
                    self.conn.send(h11.ConnectionClosed())
                except h11.LocalProtocolError:
                    pass
                self.transport.close()

        def data_received(self, data: bytes) -> None:
            super().data_received(data)
            if self._head_timer is not None and not self._waiting_for_head():
                self._cancel_head_timer()  # a new request's head is complete

        def on_response_complete(self) -> None:
            super().on_response_complete()
            if not self.transport.is_closing():
                self._await_head()  # the next request on this connection has the same deadline

        def connection_lost(self, exc) -> None:
            self._cancel_head_timer()
            super().connection_lost(exc)

    return BoundedH11Protocol
