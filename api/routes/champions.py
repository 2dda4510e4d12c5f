"""/champions: query stored champions, download their artefacts, replay them on a chosen seed."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Literal

from fastapi import APIRouter, Header, Query, Request, Response, status
from fastapi import Path as PathParam
from fastapi.concurrency import run_in_threadpool

from api.deps import Authorized, CacheDep, JsonBody, RepoDep
from api.playback_answers import BUSY, PENDING, answer
from api.schemas import (
    BAD_BODY,
    CONFLICT,
    NOT_FOUND,
    NOT_JSON,
    UNAUTHORIZED,
    ChampionPublic,
    ChampionsPublic,
    ExperimentLiteral,
    FitnessLiteral,
    ReplayCreate,
    ReplayPublic,
    binary,
    text,
)
from api.views import champion_public
from services.playback.jobs import PlaybackKey
from services.playback.replays import replay, replay_video
from storage.codecs import artefact_sha256
from worker import portable_controller as portable_module
from worker.names import Stage

router = APIRouter(prefix="/champions", tags=["champions"])
PORTABLE = Path(portable_module.__file__)
Task = Literal[
    Stage.EXPLORATION, Stage.DECOMPOSITION, Stage.TRANSPORTATION, Stage.ALLOCATION, Stage.SINGLE_A, Stage.SINGLE_B
]


@router.get("", operation_id="champions-list", response_model=ChampionsPublic)
async def list_champions(
    repo: RepoDep,
    cache: CacheDep,
    experiment: Annotated[ExperimentLiteral | None, Query()] = None,
    fitness: Annotated[FitnessLiteral | None, Query()] = None,
    task: Annotated[Task | None, Query()] = None,
    run_id: Annotated[str | None, Query(max_length=36, description="only this run's champions")] = None,
    limit: Annotated[int, Query(ge=1, le=500)] = 50,
    offset: Annotated[int, Query(ge=0, le=1_000_000_000)] = 0,
) -> Response:
    """Ordered by held-out fitness, best first."""
    return await cache.answer(
        f"champions?{experiment}&{fitness}&{task}&{run_id}&{limit}&{offset}",
        lambda: repo.champions(
            experiment=experiment, final_fitness=fitness, stage=task, limit=limit, offset=offset, run_id=run_id
        ),
        lambda page: ChampionsPublic(data=[champion_public(c) for c in page[0]], count=page[1]),
    )


@router.get(
    "/controller.py",
    operation_id="champions-portable-controller",
    response_class=Response,
    responses={200: {"content": text("text/x-python"), "description": "worker/portable_controller.py"}},
)
def portable_controller() -> Response:
    """A numpy-only Python module that runs any artefact downloaded here, without swarmevo installed."""
    return Response(
        PORTABLE.read_text(),
        media_type="text/x-python; charset=utf-8",
        headers={"Content-Disposition": 'attachment; filename="portable_controller.py"'},
    )


@router.get("/{champion_id}", operation_id="champions-get", response_model=ChampionPublic, responses=NOT_FOUND)
async def get_champion(
    champion_id: Annotated[int, PathParam(ge=1, lt=2**63)], repo: RepoDep, cache: CacheDep
) -> Response:
    return await cache.answer(f"champion/{champion_id}", lambda: repo.get_champion(champion_id), champion_public)


@router.get(
    "/{champion_id}/artefact",
    operation_id="champions-artefact",
    responses={200: {"content": {"application/json": {}}}, 304: {"description": "Not modified (ETag)"}, **NOT_FOUND},
)
def artefact(
    champion_id: Annotated[int, PathParam(ge=1, lt=2**63)],
    repo: RepoDep,
    if_none_match: Annotated[str | None, Header()] = None,
) -> Response:
    """The controller artefact of SPEC §8, with an ETag (its SHA-256)."""
    champ = repo.get_champion(champion_id)
    etag = f'"{champ.artefact_sha256}"'
    if if_none_match and etag in [t.strip() for t in if_none_match.split(",")]:
        return Response(status_code=status.HTTP_304_NOT_MODIFIED, headers={"ETag": etag})
    return Response(
        repo.artefact(champ.artefact_sha256),
        media_type="application/json",
        headers={
            "ETag": etag,
            "Content-Disposition": f'attachment; filename="champion-{champion_id}-{champ.stage}.json"',
        },
    )


@router.post(
    "/{champion_id}/replays",
    operation_id="champions-replay",
    response_model=ReplayPublic,
    dependencies=[Authorized, JsonBody],
    responses={**NOT_FOUND, **BAD_BODY, **UNAUTHORIZED, **NOT_JSON, **CONFLICT, **PENDING, **BUSY},
)
async def create_replay(
    champion_id: Annotated[int, PathParam(ge=1, lt=2**63)], body: ReplayCreate, repo: RepoDep, request: Request
) -> Response:
    """Simulate the champion on ``seed``: the trajectory (a frame every ``every`` steps) and the metrics. A
    repeated request is answered from a cache; one that takes longer than the server waits answers 202 with
    the URL to poll (``GET /playbacks/{id}``)."""
    return await _play(request, repo, champion_id, body, "replay")


@router.post(
    "/{champion_id}/videos",
    operation_id="champions-video",
    response_class=Response,
    dependencies=[Authorized, JsonBody],
    responses={
        200: {"content": binary("video/mp4"), "description": "The replay as an MP4 video"},
        **NOT_FOUND,
        **BAD_BODY,
        **UNAUTHORIZED,
        **NOT_JSON,
        **CONFLICT,
        **PENDING,
        **BUSY,
    },
)
async def create_video(
    champion_id: Annotated[int, PathParam(ge=1, lt=2**63)], body: ReplayCreate, repo: RepoDep, request: Request
) -> Response:
    """The same episode as a replay, as an MP4 video: a frame every ``every`` steps at 25 frames per second,
    robots coloured by subtask, the time and the score in a caption. Cached and polled like a replay."""
    return await _play(request, repo, champion_id, body, "video")


async def _play(request: Request, repo, champion_id: int, body: ReplayCreate, kind: str) -> Response:
    champ, document, explorer = await run_in_threadpool(_documents, repo, champion_id)
    key = PlaybackKey(
        kind, champ.artefact_sha256, artefact_sha256(explorer) if explorer else None, body.seed, body.steps, body.every
    )
    make = replay if kind == "replay" else replay_video
    return await answer(
        request,
        key,
        champion_id,
        lambda deadline: make(document, body.seed, body.steps, body.every, explorer, deadline),
    )


def _documents(repo, champion_id: int):
    """The champion, its artefact, and beside a decomposition or transportation champion its run's explorer."""
    champ = repo.get_champion(champion_id)
    document = repo.artefact(champ.artefact_sha256)
    explorer = None
    if champ.stage in (Stage.DECOMPOSITION, Stage.TRANSPORTATION):
        ex = repo.champion_of(champ.run_id, Stage.EXPLORATION)
        explorer = repo.artefact(ex.artefact_sha256) if ex else None
    return champ, document, explorer
