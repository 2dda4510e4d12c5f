"""Ray tests against the world's shapes, written to agree with Chipmunk's own segment queries.

A ray is the segment a→b; each test returns the fraction t ∈ [0, 1] of the first hit, or NO_HIT. As in
Chipmunk's ``cpShapeSegmentQuery``, a ray that starts inside (or on) a shape hits it at t = 0: an IR
sensor pressed against an obstacle reads 0. pymunk's ``segment_query_first``
stays the oracle in the tests (SPEC §9.4).
"""

from __future__ import annotations

import math

from worker.jit import kernel

NO_HIT = 2.0


@kernel(inline=True)
def ray_circle(ax, ay, bx, by, cx, cy, r):
    # Chipmunk's CircleSegmentQuery, term for term, so the results agree to rounding. Every term is
    # computed and the case picked at the end, without a branch, so that a caller's loop over rays runs in
    # SIMD lanes; a negative det's root is NaN, and NaN fails the range test, as it failed det >= 0.
    dax = ax - cx
    day = ay - cy
    dbx = bx - cx
    dby = by - cy
    dada = dax * dax + day * day
    dadb = dax * dbx + day * dby
    dbdb = dbx * dbx + dby * dby
    qa = dada - 2.0 * dadb + dbdb
    qb = dadb - dada
    det = qb * qb - qa * (dada - r * r)
    t = (-qb - math.sqrt(det)) / qa
    crossed = (det >= 0.0) & (0.0 <= t) & (t <= 1.0)
    inside = dada <= r * r
    return 0.0 if inside else (t if crossed else NO_HIT)


@kernel(inline=True)
def _slab(start, step, half, t_enter, t_exit):
    """One axis of the box's slab test: the ray's ``start`` and ``step`` along it in the box's frame.
    Returns (missed: parallel to the slab and outside it, and the entry and exit times so far)."""
    if step == 0.0:
        return abs(start) > half, t_enter, t_exit
    t1 = (-half - start) / step
    t2 = (half - start) / step
    if t1 > t2:
        t1, t2 = t2, t1
    return False, max(t_enter, t1), min(t_exit, t2)


@kernel(inline=True)
def ray_box(ax, ay, bx, by, cx, cy, cos_a, sin_a, half):
    """A square of half side ``half`` centred at (cx, cy), rotated by the angle with cos/sin given."""
    rx = ax - cx
    ry = ay - cy
    lx = cos_a * rx + sin_a * ry
    ly = -sin_a * rx + cos_a * ry
    dx = bx - ax
    dy = by - ay
    ldx = cos_a * dx + sin_a * dy
    ldy = -sin_a * dx + cos_a * dy
    if abs(lx) <= half and abs(ly) <= half:
        return 0.0
    missed, t_enter, t_exit = _slab(lx, ldx, half, -1e300, 1e300)
    if missed:
        return NO_HIT
    missed, t_enter, t_exit = _slab(ly, ldy, half, t_enter, t_exit)
    if missed:
        return NO_HIT
    if t_enter <= t_exit and 0.0 <= t_enter <= 1.0:
        return t_enter
    return NO_HIT


@kernel(inline=True)
def ray_arena(ax, ay, bx, by, width, height):
    """The inner faces of the four walls: the planes x = 0, x = width, y = 0, y = height."""
    if ax <= 0.0 or ax >= width or ay <= 0.0 or ay >= height:
        return 0.0  # the ray starts inside a wall
    best = NO_HIT
    if bx < ax and ax >= 0.0:
        t = ax / (ax - bx)
        if t <= 1.0 and t < best:
            best = t
    if bx > ax and ax <= width:
        t = (width - ax) / (bx - ax)
        if t <= 1.0 and t < best:
            best = t
    if by < ay and ay >= 0.0:
        t = ay / (ay - by)
        if t <= 1.0 and t < best:
            best = t
    if by > ay and ay <= height:
        t = (height - ay) / (by - ay)
        if t <= 1.0 and t < best:
            best = t
    return best
