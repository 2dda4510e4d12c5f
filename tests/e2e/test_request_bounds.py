"""The request path counts what it reads, over raw sockets against a real ``swarmevo api``: a request with
both Content-Length and Transfer-Encoding gets 400; a chunked body is cut with 413 at the limit while the
server's memory stays flat; with a token, nothing is read before the 401; slow heads and slow bodies are
dropped within their deadlines; a head beyond 64 KiB gets 431; connections beyond the bound get 503."""

from __future__ import annotations

import socket
import subprocess
import time
from pathlib import Path

import pytest

from tests.e2e.processes import BIN, Processes, api_healthy, environment, free_port, wait_until

TOKEN = "bounds-token"
LIMITS = {
    "SWARMEVO_HEADER_TIMEOUT_SECONDS": "2",
    "SWARMEVO_BODY_TIMEOUT_SECONDS": "2",
    "SWARMEVO_MAX_CONNECTIONS": "40",
    "SWARMEVO_MAX_STREAMS": "2",
}


@pytest.fixture(scope="module")
def servers(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("bounds")
    url = f"sqlite:///{tmp / 'b.db'}"
    subprocess.run([str(BIN / "swarmevo"), "db", "upgrade", "--database-url", url], check=True, env=environment())
    procs = Processes(tmp)
    out = {}
    try:
        for name, extra in (("open", {}), ("guarded", {"SWARMEVO_API_TOKEN": TOKEN})):
            port = free_port()
            proc = procs.start(
                name,
                [str(BIN / "swarmevo"), "api", "--database-url", url, "--port", str(port)],
                env=environment(**LIMITS, **extra),
            )
            out[name] = (port, proc.pid)
        for port, _ in out.values():
            wait_until(lambda port=port: api_healthy(f"http://127.0.0.1:{port}/api/v1"), 60, 0.25, "the api")
        yield out
    finally:
        procs.stop()


def _connect(port: int) -> socket.socket:
    s = socket.create_connection(("127.0.0.1", port), timeout=10)
    s.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
    return s


def _head(path: str, *lines: str) -> bytes:
    return (
        "\r\n".join([f"POST /api/v1{path} HTTP/1.1", "Host: 127.0.0.1", "Content-Type: application/json", *lines])
        + "\r\n\r\n"
    ).encode()


def _reply(s: socket.socket, timeout: float = 10) -> bytes:
    s.settimeout(timeout)
    data = b""
    try:
        while not _complete(data):
            chunk = s.recv(65536)
            if not chunk:
                break
            data += chunk
    except (TimeoutError, ConnectionResetError):
        pass
    return data


def _complete(data: bytes) -> bool:
    head, sep, body = data.partition(b"\r\n\r\n")
    if not sep:
        return False
    for line in head.lower().split(b"\r\n"):
        if line.startswith(b"content-length:"):
            return len(body) >= int(line.split(b":")[1])
    return True


def _status(reply: bytes) -> int:
    return int(reply.split(b" ", 2)[1]) if reply.startswith(b"HTTP/1.1 ") else 0


def _rss_kb(pid: int) -> int:
    """Resident memory of the server and its children (the api is one process)."""
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1])
    return 0


def _closed(s: socket.socket) -> bool:
    s.settimeout(0.05)
    try:
        return s.recv(1) == b""
    except TimeoutError:
        return False
    except OSError:
        return True


@pytest.mark.slow
def test_content_length_with_transfer_encoding_gets_400(servers):
    port, _ = servers["open"]
    with _connect(port) as s:
        s.sendall(_head("/runs", "Content-Length: 10", "Transfer-Encoding: chunked") + b"a\r\n0123456789\r\n0\r\n\r\n")
        reply = _reply(s)
    assert _status(reply) == 400 and b"Transfer-Encoding can't be present with Content-Length" in reply, reply


@pytest.mark.slow
def test_a_chunked_body_is_cut_at_the_limit_and_memory_stays_flat(servers):
    port, pid = servers["open"]
    before = _rss_kb(pid)
    chunk = b" " * 65536
    frame = f"{len(chunk):x}\r\n".encode() + chunk + b"\r\n"
    sent = 0
    with _connect(port) as s:
        s.sendall(_head("/runs", "Transfer-Encoding: chunked"))
        try:
            while sent < 256 * 2**20:  # the 256 MB the issue sent; the server must stop reading at 1 MiB
                s.sendall(frame)
                sent += len(chunk)
        except (BrokenPipeError, ConnectionResetError):
            pass
        reply = _reply(s)
    after = _rss_kb(pid)
    print(f"chunked body: {sent / 2**20:.1f} MiB sent before the server closed; RSS {before} -> {after} kB")
    assert _status(reply) == 413, reply[:200]
    assert sent < 64 * 2**20, sent
    assert after - before < 30_000, (before, after)


@pytest.mark.slow
def test_with_a_token_nothing_is_read_before_the_401(servers):
    port, _ = servers["guarded"]
    with _connect(port) as s:
        # the head alone, with a body announced but never sent: the 401 must come without waiting for it
        s.sendall(_head("/runs", "Transfer-Encoding: chunked"))
        t0 = time.monotonic()
        reply = _reply(s, timeout=5)
    assert _status(reply) == 401 and time.monotonic() - t0 < 1.5, reply[:200]
    with _connect(port) as s:
        s.sendall(_head("/runs", "Content-Length: 900000"))
        reply = _reply(s, timeout=5)
    assert _status(reply) == 401


@pytest.mark.slow
def test_slow_heads_are_dropped_within_the_deadline(servers):
    port, _ = servers["open"]
    head = b"GET /api/v1/health HTTP/1.1\r\nHost: 127.0.0.1\r\nX-Slow: "
    clients = [_connect(port) for _ in range(30)]
    t0 = time.monotonic()
    try:
        kept = 0.0
        while time.monotonic() - t0 < 8:
            for c in clients:
                try:
                    c.send(head if time.monotonic() - t0 < 0.1 else b"a")  # then a byte of X-Slow a round
                except OSError:
                    pass
            if all(_closed(c) for c in clients):
                kept = time.monotonic() - t0
                break
            time.sleep(0.2)
        print(f"30 trickling clients all dropped after {kept:.1f} s (header deadline 2 s)")
        assert 0 < kept < 5, kept
    finally:
        for c in clients:
            c.close()
    assert api_healthy(f"http://127.0.0.1:{port}/api/v1")


@pytest.mark.slow
def test_a_slow_body_gets_408(servers):
    port, _ = servers["open"]
    with _connect(port) as s:
        s.sendall(_head("/runs", "Content-Length: 100") + b'{"experiment": ')
        t0 = time.monotonic()
        reply = _reply(s, timeout=10)
    assert _status(reply) == 408 and time.monotonic() - t0 < 5, reply[:200]


@pytest.mark.slow
def test_a_head_beyond_64_kib_gets_431_and_the_server_stays_responsive(servers):
    port, _ = servers["open"]
    s = _connect(port)
    try:  # 100 headers of 1 KiB, the head never ended: the server answers and closes before it is all sent
        s.sendall(
            b"GET /api/v1/names HTTP/1.1\r\nHost: 127.0.0.1\r\n"
            + b"".join(f"X-Filler-{i}: {'a' * 1024}\r\n".encode() for i in range(100))
        )
    except (BrokenPipeError, ConnectionResetError):
        pass
    reply = _reply(s, timeout=5)
    s.close()
    assert _status(reply) == 431 and b"larger than 65536 bytes" in reply, reply[:200]
    for head in (  # whole in one read, and one header that never ends (which the parser keeps to itself)
        b"GET /api/v1/names HTTP/1.1\r\nHost: 127.0.0.1\r\nX-Big: " + b"c" * 70_000 + b"\r\n\r\n",
        b"GET /api/v1/names HTTP/1.1\r\nHost: 127.0.0.1\r\nX-Endless: " + b"d" * 400_000,
    ):
        s = _connect(port)
        try:
            s.sendall(head)
        except (BrokenPipeError, ConnectionResetError):
            pass
        reply = _reply(s, timeout=5)
        s.close()
        assert _status(reply) == 431, reply[:200]
    with _connect(port) as small:  # a large but bounded head is answered
        small.sendall(b"GET /api/v1/names HTTP/1.1\r\nHost: 127.0.0.1\r\nX-Fine: " + b"b" * 8000 + b"\r\n\r\n")
        assert _status(_reply(small)) == 200


def test_connections_beyond_the_bound_get_503(servers):
    port, _ = servers["open"]
    idle = [_connect(port) for _ in range(40)]
    try:
        time.sleep(0.3)
        extra = _connect(port)
        reply = _reply(extra, timeout=5)
        extra.close()
        assert _status(reply) == 503 and b"too many connections" in reply, reply[:200]
    finally:
        for c in idle:
            c.close()
    wait_until(lambda port=port: api_healthy(f"http://127.0.0.1:{port}/api/v1"), 10, 0.2, "the api again")


@pytest.mark.slow
def test_an_event_stream_outlives_the_body_deadline_and_head_does_not_hold_one(servers):
    import httpx

    port, _ = servers["open"]
    base = f"http://127.0.0.1:{port}/api/v1"
    run = httpx.post(f"{base}/runs", json={"experiment": "single-a", "fitness": "F2", "preset": "smoke"}).json()
    with httpx.stream("GET", f"{base}/runs/{run['id']}/events", params={"poll": 0.2}, timeout=10) as r:
        assert r.status_code == 200
        time.sleep(4)  # twice the body deadline; then the run's end must still reach this stream
        httpx.post(f"{base}/runs/{run['id']}/cancel", json={})
        text = b"".join(r.iter_raw()).decode()
    assert "event: end" in text and "CANCELLED" in text, text[-500:]
    run = httpx.post(f"{base}/runs", json={"experiment": "single-a", "fitness": "F2", "preset": "smoke"}).json()
    for _ in range(3):  # more HEADs than the 2 stream slots: each gives its slot back at once
        t0 = time.monotonic()
        head = httpx.head(f"{base}/runs/{run['id']}/events", timeout=10)
        assert head.status_code == 200 and head.content == b"" and time.monotonic() - t0 < 2
        assert "text/event-stream" in head.headers["content-type"]
    with httpx.stream("GET", f"{base}/runs/{run['id']}/events", timeout=10) as r:
        assert r.status_code == 200
