"""Argument types and parsing shared by the command groups: each bad value is one line naming it."""

from __future__ import annotations

import argparse
import math
import os
from pathlib import Path

from services.run.presets import parse_overrides  # noqa: F401  (the commands' --set)

MAX_EPISODE_STEPS = 1_000_000  # the presets' bound on an episode (services/run/presets.py)


def non_negative(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a non-negative integer, got {text!r}") from None
    if value < 0:
        raise argparse.ArgumentTypeError(f"expected a non-negative integer, got {value}")
    return value


def positive(text: str) -> int:
    value = non_negative(text)
    if value < 1:
        raise argparse.ArgumentTypeError(f"expected a positive integer, got {value}")
    return value


def episode_steps(text: str) -> int:
    value = positive(text)
    if value > MAX_EPISODE_STEPS:
        raise argparse.ArgumentTypeError(f"expected at most {MAX_EPISODE_STEPS} steps, got {value}")
    return value


def writable_file(text: str) -> Path:
    path = Path(text)
    if not path.parent.is_dir():
        raise argparse.ArgumentTypeError(f"the folder {path.parent} does not exist")
    if path.is_dir():
        raise argparse.ArgumentTypeError(f"{path} is a folder, not a file")
    return path


def add_server_arguments(p: argparse.ArgumentParser, what: str = "") -> None:
    """``--server`` and ``--token``, for a command that talks to a running api."""
    p.add_argument(
        "--server",
        type=server,
        default=os.environ.get("SWARMEVO_SERVER", "http://127.0.0.1:8000"),
        help=f"the api's URL{what} (env SWARMEVO_SERVER)",
    )
    p.add_argument(
        "--token", default=os.environ.get("SWARMEVO_API_TOKEN"), help="bearer token (env SWARMEVO_API_TOKEN)"
    )


def server(text: str) -> str:
    import httpx

    try:
        url = httpx.URL(text)
    except (httpx.InvalidURL, ValueError, TypeError) as exc:
        raise argparse.ArgumentTypeError(f"not a URL: {text!r} ({exc})") from None
    if url.scheme not in ("http", "https") or not url.host:
        raise argparse.ArgumentTypeError(f"expected http://HOST[:PORT] or https://…, got {text!r}")
    return text


def positive_float(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a positive number, got {text!r}") from None
    if not (math.isfinite(value) and value > 0):
        raise argparse.ArgumentTypeError(f"expected a positive number, got {text!r}")
    return value


def add_controller_choice(p: argparse.ArgumentParser) -> None:
    which = p.add_mutually_exclusive_group(required=True)
    which.add_argument("--controller", type=Path, metavar="FILE", help="a controller artefact (SPEC §8)")
    which.add_argument("--scripted", action="store_true", help="the hand-written reference policy")
    p.add_argument("--seed", type=non_negative, required=True, help="layout seed")
    p.add_argument("--steps", type=episode_steps, help="episode length (default: 3000 for a sub-controller, else 6000)")
