"""Running the HTTP service: ``swarmevo api`` (the api alone) and ``swarmevo serve`` (api, coordinator and a
local Ray in one process, the embedded default)."""

from __future__ import annotations

import ipaddress
import logging
import socket
import threading

from services.settings import Settings


def is_loopback(host: str) -> bool:
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        try:
            return all(ipaddress.ip_address(info[4][0]).is_loopback
                       for info in socket.getaddrinfo(host, None))
        except OSError:
            return False


def check_listen(settings: Settings) -> None:
    """The service refuses to listen beyond loopback without a token (ARCHITECTURE.md)."""
    if not is_loopback(settings.host) and settings.api_token is None:
        raise ValueError(f"--host {settings.host} is beyond loopback: set SWARMEVO_API_TOKEN to listen there")


def run_api(settings: Settings, with_coordinator: bool = False, on_started=None) -> None:
    import uvicorn

    from api.app import create_app
    from services.runtime import build_coordinator, open_repository

    check_listen(settings)
    repo = open_repository(settings)
    app = create_app(settings, repo)
    coordinator = None
    if with_coordinator:
        coordinator = build_coordinator(settings)
        threading.Thread(target=coordinator.serve, name="coordinator", daemon=True).start()
    config = uvicorn.Config(app, host=settings.host, port=settings.port, log_level="info", access_log=False)
    server = uvicorn.Server(config)
    logging.getLogger("swarmevo").info("serving on http://%s:%d", settings.host, settings.port)
    try:
        server.run()
    finally:
        if coordinator is not None:
            coordinator.stop.set()
