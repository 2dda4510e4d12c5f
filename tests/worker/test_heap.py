"""worker.heap.settle, in a process of its own (freezing is for the life of a process)."""

import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]

SCRIPT = r"""
import gc, weakref
from worker.heap import settle
from worker.sim.world import World

class Node:
    pass

def cycle():
    a = Node(); a.me = a
    return a

garbage = cycle(); dead = weakref.ref(garbage); del garbage  # cyclic garbage from before the freeze
alive = cycle()
assert gc.get_freeze_count() == 0
settle()
assert dead() is None, "what was garbage is collected, not frozen"
frozen = gc.get_freeze_count()
assert frozen > 0 and gc.get_freeze_count() == frozen
later = [cycle() for _ in range(10)]
settle()
assert gc.get_freeze_count() == frozen, "a second call does nothing"
# a world made after the freeze is still freed by the collector: its pymunk objects are cycles
world = World(); world.reset(3)
body = weakref.ref(next(iter(world.space.bodies)))
del world
gc.collect()
assert body() is None
print("ok")
"""


def test_settle_collects_then_freezes_once_and_later_worlds_are_still_freed():
    out = subprocess.run([sys.executable, "-c", SCRIPT], cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr[-3000:]
    assert out.stdout.strip() == "ok"
