"""Dependencies: settings, repository and auth, as Annotated aliases (overridable in tests)."""

from __future__ import annotations

import hmac
from typing import Annotated

from fastapi import Depends, HTTPException, Request, status
from fastapi.security import HTTPAuthorizationCredentials, HTTPBearer

from api.read_cache import ReadCache
from services.settings import Settings
from storage.repository import Repository

_bearer = HTTPBearer(auto_error=False)


# The getters are coroutines: FastAPI runs a plain function dependency in a worker thread, a hop that cost
# more than what these do.
async def get_settings(request: Request) -> Settings:
    return request.app.state.settings


async def get_repo(request: Request) -> Repository:
    return request.app.state.repo


async def get_read_cache(request: Request) -> ReadCache:
    return request.app.state.read_cache


SettingsDep = Annotated[Settings, Depends(get_settings)]
RepoDep = Annotated[Repository, Depends(get_repo)]
CacheDep = Annotated[ReadCache, Depends(get_read_cache)]


async def require_token(
    settings: SettingsDep, credentials: Annotated[HTTPAuthorizationCredentials | None, Depends(_bearer)]
) -> None:
    """Mutating routes need ``Authorization: Bearer <token>`` when a token is configured."""
    if settings.api_token is None:
        return
    expected = settings.api_token.get_secret_value().encode()
    given = credentials.credentials.encode() if credentials else b""
    if credentials is None or not hmac.compare_digest(given, expected):  # constant time
        raise HTTPException(
            status.HTTP_401_UNAUTHORIZED, "missing or wrong bearer token", headers={"WWW-Authenticate": "Bearer"}
        )


Authorized = Depends(require_token)


async def require_json(request: Request) -> None:
    """A mutating route takes ``Content-Type: application/json`` only: an HTML form on another site can post
    only form encodings, so it cannot submit or cancel runs (cross-site request forgery)."""
    kind = request.headers.get("content-type", "").split(";")[0].strip().lower()
    if kind != "application/json":
        raise HTTPException(
            status.HTTP_415_UNSUPPORTED_MEDIA_TYPE,
            f"{request.method} needs Content-Type: application/json, got {kind or 'none'}",
        )


JsonBody = Depends(require_json)

RETRY_AFTER_S = 5


def service_problem(request: Request) -> str | None:
    """What keeps the service from going on right now (a busy or full database, a stopped coordinator)."""
    return request.app.state.service_problem()


def require_service(request: Request) -> None:
    """Submissions wait while the coordinator cannot write: 503 with Retry-After, naming the cause."""
    problem = service_problem(request)
    if problem:
        raise HTTPException(
            status.HTTP_503_SERVICE_UNAVAILABLE,
            f"the service cannot take runs now: {problem}",
            headers={"Retry-After": str(RETRY_AFTER_S)},
        )


Serving = Depends(require_service)


def _query_names(dependant) -> set[str]:
    names = {p.alias for p in dependant.query_params}
    for sub in dependant.dependencies:
        names |= _query_names(sub)
    return names


async def known_query_only(request: Request) -> None:
    """Every route refuses a query parameter it does not take: a misspelt filter (``?experimant=``) would
    otherwise be ignored, and the answer taken for a filtered one."""
    route = request.scope.get("route")
    dependant = getattr(route, "dependant", None)
    if dependant is None or not request.query_params:
        return
    takes = _query_names(dependant)
    unknown = sorted(set(request.query_params) - takes)
    if unknown:
        from fastapi.exceptions import RequestValidationError

        shown = ", ".join(sorted(takes)) or "none"
        raise RequestValidationError(
            [
                {
                    "loc": ["query", name],
                    "type": "extra_forbidden",
                    "msg": f"unknown query parameter; this route takes: {shown}",
                }
                for name in unknown
            ]
        )
