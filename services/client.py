"""The HTTP client behind ``swarmevo submit|status|runs|champions|download``."""

from __future__ import annotations

import json
from pathlib import Path
from urllib.parse import quote

import httpx

from worker.controllers import artefact as artefacts
from worker.errors import SwarmEvoError


class ApiError(SwarmEvoError):
    pass


class Client:
    def __init__(self, server: str, token: str | None = None, timeout: float = 30.0) -> None:
        headers = {"Authorization": f"Bearer {token}"} if token else {}
        self.http = httpx.Client(base_url=server.rstrip("/") + "/api/v1", headers=headers, timeout=timeout)

    def _call(self, method: str, path: str, missing: str | None = None, **kw) -> httpx.Response:
        try:
            r = self.http.request(method, path, **kw)
        except httpx.HTTPError as exc:
            raise ApiError(f"cannot reach {self.http.base_url}: {exc}") from None
        if r.status_code == 404 and missing:
            raise ApiError(missing)
        if r.status_code >= 400:
            try:
                detail = r.json().get("detail")
            except ValueError:
                detail = r.text
            raise ApiError(f"HTTP {r.status_code}: {_detail(detail)}")
        return r

    def submit(self, body: dict) -> dict:
        return self._call("POST", "/runs", json=body).json()

    def run(self, run_id: str) -> dict:
        # one path segment whatever the id holds: "../champions" must not become another route
        r = self._call("GET", f"/runs/{quote(run_id, safe='')}", missing=f"no run {run_id!r} on this server")
        body = r.json()
        if not isinstance(body, dict) or body.get("id") != run_id:
            raise ApiError(f"no run {run_id!r} on this server")
        return body

    def generations(self, run_id: str, after: int = -1, limit: int = 1000) -> dict:
        return self._call(
            "GET",
            f"/runs/{quote(run_id, safe='')}/generations",
            missing=f"no run {run_id!r} on this server",
            params={"after": after, "limit": limit},
        ).json()

    def runs(self, **params) -> dict:
        return self._call("GET", "/runs", params={k: v for k, v in params.items() if v is not None}).json()

    def champions(self, **params) -> dict:
        return self._call("GET", "/champions", params={k: v for k, v in params.items() if v is not None}).json()

    def download(self, champion_id: int, out: Path) -> artefacts.Artefact:
        text = self._call("GET", f"/champions/{champion_id}/artefact").text
        art = artefacts.loads(text)  # refuse to write something that is not a valid artefact
        out.write_text(text, encoding="utf-8")
        return art


def _detail(detail) -> str:
    """An error's detail in one line: a validation error as ``where: what`` (its path, e.g.
    body.document.tree.children[1].fitness), anything else as it came."""
    if isinstance(detail, str):
        return detail
    if isinstance(detail, list) and all(isinstance(d, dict) and "loc" in d and "msg" in d for d in detail):

        def where(loc) -> str:
            out = ""
            for part in loc:
                out += f"[{part}]" if isinstance(part, int) else (f".{part}" if out else str(part))
            return out

        return "; ".join(f"{where(d['loc'])}: {d['msg']}" for d in detail)
    return json.dumps(detail)
