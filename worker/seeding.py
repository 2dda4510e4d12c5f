"""The one seeding helper: every random draw in swarmevo comes from a generator made here.

Streams are derived from a root seed and a key path (SPEC §6: stage, generation, offspring, episode), so a
draw never depends on how many workers ran or in which order. There is no global random state.
"""

from __future__ import annotations

import numpy as np


def seed_sequence(seed: int, *key: int) -> np.random.SeedSequence:
    """The SeedSequence for ``seed`` refined by the integer ``key`` path."""
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ValueError(f"seed must be a non-negative integer, got {seed!r}")
    for k in key:
        if isinstance(k, bool) or not isinstance(k, (int, np.integer)) or k < 0:
            raise ValueError(f"seed key parts must be non-negative integers, got {key!r}")
    return np.random.SeedSequence(int(seed), spawn_key=tuple(int(k) for k in key))


def generator(seed: int, *key: int) -> np.random.Generator:
    """A PCG64 generator for ``seed`` and ``key``."""
    return np.random.Generator(np.random.PCG64(seed_sequence(seed, *key)))


def derived_seed(seed: int, *key: int) -> int:
    """A 32-bit seed of its own for ``seed`` and ``key`` (an episode's layout seed, handed to a worker)."""
    return int(seed_sequence(seed, *key).generate_state(1, dtype=np.uint32)[0])


# Sub-streams of one episode, so that e.g. the coverage samples never shift the layout.
LAYOUT_STREAM = 0
COVERAGE_STREAM = 1
POLICY_STREAM = 2
FAILURE_STREAM = 3
"""Which robots fail (SPEC §10), apart from the layout, so a failure condition keeps the episode's layout."""
SENSOR_NOISE_STREAM = 4
ACTUATOR_NOISE_STREAM = 5
