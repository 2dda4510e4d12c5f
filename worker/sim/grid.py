"""A uniform grid over the arena, rebuilt each step, so that large swarms compare each object only with
what lies in the nine cells around it instead of with everything.

The grid is a counting sort: cell c holds ``items[start[c]:start[c + 1]]``, in increasing index order.
A cell's side is at least the largest range any query asks (``side`` of the caller), so whatever lies
within that range of a point is in the point's cell or one of its eight neighbours. Which objects are
compared changes, never the arithmetic of a comparison, so a caller gets the bits of the all-pairs loop.
"""

from __future__ import annotations

from worker.jit import kernel


@kernel(inline=True)
def shape(side, width, height):
    """Columns and rows of a grid of cells ``side`` wide over a ``width`` × ``height`` arena."""
    return int(width / side) + 1, int(height / side) + 1


@kernel(inline=True)
def cell(x, inv, cells):
    """The column (or row) of coordinate ``x``, clamped to the grid; NaN goes to 0 (it is never in range)."""
    t = x * inv
    if t >= 0.0 and t < cells:
        return int(t)
    return cells - 1 if t >= cells else 0


@kernel(inline=True)
def index(x, y, inv, gw, gh):
    """The cell of point (x, y): row-major, clamped as ``cell``."""
    return cell(y, inv, gh) * gw + cell(x, inv, gw)


@kernel(inline=True)
def sort_into_cells(cell_of, start, items):
    """``items`` and ``start`` from each object's cell (``cell_of``, −1: left out), objects in index order."""
    start[:] = 0
    for j in range(cell_of.shape[0]):
        if cell_of[j] >= 0:
            start[cell_of[j] + 1] += 1
    for c in range(start.shape[0] - 1):
        start[c + 1] += start[c]
    for j in range(cell_of.shape[0]):  # start[c] runs ahead while filling, then is moved back
        c = cell_of[j]
        if c >= 0:
            items[start[c]] = j
            start[c] += 1
    for c in range(start.shape[0] - 1, 0, -1):
        start[c] = start[c - 1]
    start[0] = 0


@kernel(inline=True)
def rows_around(cy, gh):
    """The rows (first, past the last) of the 3 × 3 cells around row ``cy``, fewer at an edge."""
    return max(cy - 1, 0), min(cy + 2, gh)


@kernel(inline=True)
def row_run(start, gw, row, cx):
    """``items[lo:hi]``: the objects of the (up to) three cells around column ``cx`` in ``row``, one run,
    since a row's cells are consecutive."""
    return start[row * gw + max(cx - 1, 0)], start[row * gw + min(cx + 2, gw)]


@kernel(inline=True)
def around(x, y, inv, gw, gh, start, items, out):
    """The objects in the 3 × 3 cells around (x, y) into ``out``; returns how many."""
    cx = cell(x, inv, gw)
    r0, r1 = rows_around(cell(y, inv, gh), gh)
    m = 0
    for row in range(r0, r1):
        lo, hi = row_run(start, gw, row, cx)
        for t in range(lo, hi):
            out[m] = items[t]
            m += 1
    return m


@kernel(inline=True)
def pairs_around(cell_of, gw, gh, start, items):
    """How many (object, neighbour-cell object) pairs the grid leaves to compare: the work of a grid pass,
    against n² for all pairs. Counted a cell at a time (the objects of one cell share their nine cells, and
    ``items`` holds them side by side), which saves the divisions and row runs of all but one of them."""
    total = 0
    s = 0
    while s < start[start.shape[0] - 1]:  # the objects binned (those left out are not in items)
        c = cell_of[items[s]]
        cx = c % gw
        r0, r1 = rows_around(c // gw, gh)
        seen = 0
        for row in range(r0, r1):
            lo, hi = row_run(start, gw, row, cx)
            seen += hi - lo
        here = start[c + 1] - start[c]
        total += here * seen
        s += here
    return total
