"""Running the HTTP service: ``swarmevo api`` (the api alone) and ``swarmevo serve`` (api, coordinator and a
local Ray in one process, the embedded default). These live in ``api`` because they build the app, and
services may not import api (ARCHITECTURE.md)."""

from __future__ import annotations

import ipaddress
import logging
import socket
import threading

from services.settings import Settings
from worker.errors import ConfigError
from worker.names import Experiment, FinalFitness, PresetName


def is_loopback(host: str) -> bool:
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        try:
            return all(ipaddress.ip_address(info[4][0]).is_loopback for info in socket.getaddrinfo(host, None))
        except OSError:
            return False


def check_listen(settings: Settings) -> None:
    """The service refuses to listen beyond loopback without a token (ARCHITECTURE.md)."""
    if not is_loopback(settings.host) and settings.api_token is None:
        raise ValueError(f"--host {settings.host} is beyond loopback: set SWARMEVO_API_TOKEN to listen there")


DEMO_OVERRIDES = {"generations": 25, "lam": 8, "steps_subtask": 600, "steps_full": 1500}
"""A composite F2 run that takes a few minutes on two cores: long enough to watch, short enough to finish."""


def bind(host: str, port: int) -> socket.socket:
    """The listening socket, made before anything is queued or claimed: a port in use must fail first."""
    family = socket.AF_INET6 if ":" in host else socket.AF_INET
    # proto named: asyncio sets TCP_NODELAY only on sockets whose proto is IPPROTO_TCP, and the connections
    # accepted here inherit it. With proto 0, Nagle's algorithm held every answer's body behind its head
    # until the client's delayed ACK, some 40 ms: 300 answers a second from an idle server (issue 31).
    sock = socket.socket(family, socket.SOCK_STREAM, socket.IPPROTO_TCP)
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
    try:
        sock.bind((host, port))
    except OSError as exc:
        sock.close()
        raise ConfigError("port", f"cannot listen on {host}:{port}: {exc.strerror}") from None
    return sock


def run_api(settings: Settings, with_coordinator: bool = False, demo: bool = False) -> None:
    import uvicorn

    from api.app import BUSY_TIMEOUT_MS, create_app
    from api.connections import bounded_protocol
    from services.run.runtime import build_coordinator, open_repository

    check_listen(settings)
    sock = bind(settings.host, settings.port)
    repo = open_repository(settings, BUSY_TIMEOUT_MS)  # the coordinator thread has its own, patient engine
    app = create_app(settings, repo)
    log = logging.getLogger("swarmevo")
    if demo:
        from services.run.experiment import ExperimentSpec
        from services.run.references import import_champions, shipped_files
        from services.run.submit import submit

        # What evolution reaches at the small preset, beside the demo's smoke-sized run (idempotent).
        imported = import_champions(repo, shipped_files())
        if imported:
            log.info(
                "reference champions: %d (%d new) from %s",
                len(imported),
                sum(i.created for i in imported),
                imported[0].path.parent,
            )
        run = submit(
            repo,
            ExperimentSpec.make(Experiment.COMPOSITE, FinalFitness.F2, PresetName.SMOKE, 1, DEMO_OVERRIDES),
            "demo",
        )
        log.info("demo run %s queued", run.id)
    coordinator = None
    if with_coordinator:
        coordinator = build_coordinator(settings, check=False)  # the api's open_repository checked the file
        loop = threading.Thread(target=coordinator.serve, name="coordinator", daemon=True)
        loop.start()
        app.state.service_problem = lambda: (
            coordinator.health.problem()
            or (
                None
                if loop.is_alive() or coordinator.stop.is_set()
                else "the coordinator has stopped (the server's log says why)"
            )
        )
    config = uvicorn.Config(
        app,
        host=settings.host,
        port=settings.port,
        log_level="info",
        access_log=False,
        http=bounded_protocol(settings),
        loop="uvloop",
    )  # its own head deadline and connection bound
    server = uvicorn.Server(config)
    log.info("dashboard at http://%s:%d/  (api at /api/v1, docs at /api/v1/docs)", settings.host, settings.port)
    try:
        server.run(sockets=[sock])
    finally:
        if coordinator is not None:
            coordinator.stop.set()
