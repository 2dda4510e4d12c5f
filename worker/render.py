"""Top-down pictures of trajectories, headless (Pillow), coloured as in the paper's Fig. 7.

Robots are blue while exploring, red while decomposing and green while transporting. Rendering is kept
apart from the physics: it only reads recorded frames.
"""

from __future__ import annotations

import math
from pathlib import Path

from PIL import Image, ImageDraw

from worker.sim.trajectory import Frame, Trajectory

SUBTASK_COLOURS = ((40, 90, 220), (220, 40, 40), (30, 160, 60), (120, 120, 120))  # 3: single network
BACKGROUND = (250, 250, 247)
NEST = (235, 228, 210)
AREA = (255, 226, 200)
RESOURCE = (230, 170, 20)
PACKAGE = (120, 80, 40)
INK = (40, 40, 40)


def draw_frame(traj: Trajectory, frame: Frame, scale: float = 12.0) -> Image.Image:
    c = traj.config
    w, h = int(c.arena_width * scale), int(c.arena_height * scale)
    img = Image.new("RGB", (w, h + 18), BACKGROUND)
    d = ImageDraw.Draw(img)

    def xy(x: float, y: float) -> tuple[float, float]:
        return x * scale, h - y * scale  # y up, as in the paper

    d.rectangle([xy(0, c.arena_height), xy(c.nest_width, 0)], fill=NEST)
    cx, cy = c.decomp_center
    r = c.decomp_radius
    d.ellipse([xy(cx - r, cy + r), xy(cx + r, cy - r)], fill=AREA, outline=(230, 150, 90))
    for y in c.bollard_ys:
        br = max(c.bollard_radius * scale, 1.0)
        px, py = xy(c.nest_width, y)
        d.ellipse([px - br, py - br, px + br, py + br], fill=INK)
    half = c.package_side / 2
    for x, y, a in frame.packages.tolist():
        corners = [
            (x + half * (math.cos(a) * sx - math.sin(a) * sy), y + half * (math.sin(a) * sx + math.cos(a) * sy))
            for sx, sy in ((1, 1), (-1, 1), (-1, -1), (1, -1))
        ]
        d.polygon([xy(*p) for p in corners], fill=PACKAGE)
    rr = max(c.resource_radius * scale, 1.5)
    for x, y in frame.resources.tolist():
        px, py = xy(x, y)
        d.ellipse([px - rr, py - rr, px + rr, py + rr], fill=RESOURCE)
    rb = max(c.robot_radius * scale, 2.0)
    for (x, y, a), task in zip(frame.robots.tolist(), frame.subtask.tolist()):
        colour = SUBTASK_COLOURS[task] if 0 <= task < len(SUBTASK_COLOURS) else INK
        px, py = xy(x, y)
        d.ellipse([px - rb, py - rb, px + rb, py + rb], fill=colour)
        d.line([px, py, px + 1.6 * rb * math.cos(a), py - 1.6 * rb * math.sin(a)], fill=INK, width=1)
    t = frame.step * c.dt
    d.rectangle([0, 0, w - 1, h - 1], outline=INK)
    d.text((4, h + 3), f"{t:.1f} s   collected {frame.collected}   unpacked {frame.unpacked}", fill=INK)
    return img


def snapshot_sheet(traj: Trajectory, panels: int = 6, scale: float = 8.0) -> Image.Image:
    """Up to ``panels`` frames spread over the episode, two rows, like the paper's Fig. 7 (a)–(f)."""
    if not traj.frames:
        raise ValueError("the trajectory has no frames to draw")
    k = min(panels, len(traj.frames))
    picks = [traj.frames[round(i * (len(traj.frames) - 1) / max(k - 1, 1))] for i in range(k)]
    images = [draw_frame(traj, f, scale) for f in picks]
    cols = min(3, k)
    rows = math.ceil(k / cols)
    pw, ph = images[0].size
    sheet = Image.new("RGB", (cols * pw + (cols + 1) * 6, rows * ph + (rows + 1) * 6), (255, 255, 255))
    for i, im in enumerate(images):
        sheet.paste(im, (6 + (i % cols) * (pw + 6), 6 + (i // cols) * (ph + 6)))
    return sheet


def save(traj: Trajectory, out: Path) -> None:
    """A PNG snapshot sheet or an animated GIF, chosen by the file's suffix."""
    suffix = out.suffix.lower()
    if suffix == ".png":
        snapshot_sheet(traj).save(out)
    elif suffix == ".gif":
        if not traj.frames:
            raise ValueError("the trajectory has no frames to draw")
        frames = [draw_frame(traj, f, 8.0) for f in traj.frames]
        ms = max(20, int(1000 * traj.every * traj.config.dt / 4))  # four times real time
        frames[0].save(out, save_all=True, append_images=frames[1:], duration=ms, loop=0, optimize=False)
    else:
        raise ValueError(f"output must end in .png or .gif, got {out.name!r}")
