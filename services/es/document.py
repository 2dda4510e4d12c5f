"""The ES state as one versioned, opaque document: what the database stores, beside the strategy's name.

A document is a numpy ``.npz`` archive (read with ``allow_pickle=False``): ``format`` names this layout,
``strategy`` the strategy that wrote it, then the common part of the state and whatever arrays the strategy
adds. Storage never looks inside; ``decode`` refuses a document of another format or strategy by name.
"""

from __future__ import annotations

import io
import math
import zipfile
from typing import Any

import numpy as np

from services.es.state import ESParams, ESState, frozen_array
from worker.errors import SwarmEvoError

FORMAT = "swarmevo.es-state/1"
_SCALARS = ("generation", "best_sigma", "best_fitness", "best_generation")


class StateDocumentError(SwarmEvoError):
    """A stored ES state cannot be read: another format, another strategy, or damaged bytes."""


def encode(strategy: str, state: ESState, extra: dict[str, np.ndarray] | None = None) -> bytes:
    buf = io.BytesIO()
    arrays: dict[str, Any] = dict(
        format=np.array(FORMAT),
        strategy=np.array(strategy),
        parents=state.parents,
        sigmas=state.sigmas,
        best_genome=state.best_genome,
        generation=np.array(state.generation, dtype=np.int64),
        best_sigma=np.array(state.best_sigma),
        best_fitness=np.array(state.best_fitness),
        best_generation=np.array(state.best_generation, dtype=np.int64),
        **(extra or {}),
    )
    np.savez(buf, **arrays)
    return buf.getvalue()


def decode(document: bytes, strategy: str, params: ESParams) -> tuple[ESState, dict[str, np.ndarray]]:
    """The common state and the strategy's own arrays; the shapes are checked against ``params``."""
    try:
        with np.load(io.BytesIO(document), allow_pickle=False) as z:
            arrays = {k: z[k] for k in z.files}
    except (ValueError, OSError, zipfile.BadZipFile, EOFError) as exc:
        raise StateDocumentError(f"a stored ES state is not readable ({exc})") from None
    fmt = str(arrays.pop("format", ""))
    if fmt != FORMAT:
        raise StateDocumentError(f"a stored ES state has format {fmt!r}; this version reads {FORMAT!r}")
    written_by = str(arrays.pop("strategy", ""))
    if written_by != strategy:
        raise StateDocumentError(f"a stored ES state was written by strategy {written_by!r}, not {strategy!r}")
    parents, sigmas, best = arrays.pop("parents"), arrays.pop("sigmas"), arrays.pop("best_genome")
    if parents.shape != (params.mu, params.n) or sigmas.shape != (params.mu,) or best.shape != (params.n,):
        raise StateDocumentError(f"a stored ES state has parents {parents.shape}, expected ({params.mu}, {params.n})")
    scalars = {k: arrays.pop(k).item() for k in _SCALARS}
    best_fitness = float(scalars["best_fitness"])
    state = ESState(
        int(scalars["generation"]),
        frozen_array(parents),
        frozen_array(sigmas),
        frozen_array(best),
        float(scalars["best_sigma"]),
        best_fitness if not math.isnan(best_fitness) else -math.inf,
        int(scalars["best_generation"]),
    )
    return state, arrays
