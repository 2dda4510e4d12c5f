"""An episode as an MP4 video (H.264), drawn like the replay pictures: robots coloured by subtask (Fig. 7),
with the time and the score in a caption under the arena. imageio-ffmpeg ships its own ffmpeg."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from worker.render import draw_frame
from worker.sim.trajectory import Trajectory

FPS = 25
SCALE = 8.0  # pixels per metre: 480 × 338 for the paper's arena


def _even(image: np.ndarray) -> np.ndarray:
    """H.264 in yuv420p needs even sides: pad the last row or column with the background if odd."""
    h, w = image.shape[:2]
    return np.pad(image, ((0, h % 2), (0, w % 2), (0, 0)), mode="edge")


def save_mp4(traj: Trajectory, out: Path, fps: int = FPS, deadline: float = float("inf")) -> int:
    """Write one video frame per recorded frame; returns the number of frames written. Past ``deadline``
    (time.monotonic) it stops with PlaybackTimeout."""
    import time

    import imageio.v2 as imageio

    from services.playback.jobs import PlaybackTimeout

    if not traj.frames:
        raise ValueError("the trajectory has no frames to draw")
    with imageio.get_writer(
        out,
        format="FFMPEG",
        mode="I",
        fps=fps,
        codec="libx264",
        pixelformat="yuv420p",
        macro_block_size=1,
        ffmpeg_log_level="error",
    ) as writer:
        for frame in traj.frames:
            if time.monotonic() > deadline:
                raise PlaybackTimeout(
                    "the video was stopped while it was drawn: it took longer than this server "
                    "allows (SWARMEVO_PLAYBACK_TIME_LIMIT_SECONDS)"
                )
            writer.append_data(_even(np.asarray(draw_frame(traj, frame, SCALE))))
    return len(traj.frames)


def mp4_bytes(traj: Trajectory, fps: int = FPS, deadline: float = float("inf")) -> bytes:
    import tempfile

    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "replay.mp4"
        save_mp4(traj, path, fps, deadline)
        return path.read_bytes()
