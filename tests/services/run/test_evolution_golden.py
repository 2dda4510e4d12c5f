"""Not one bit of an evolution changes: two smoke runs reproduce every champion and every generation."""

import json

import pytest

from tests.services.run.golden.evolution import PATH, RUNS, run_case

GOLDEN = json.loads(PATH.read_text())


@pytest.mark.parametrize("name", sorted(RUNS))
def test_golden_evolutions_are_bit_identical(name):
    assert run_case(name) == GOLDEN[name]
