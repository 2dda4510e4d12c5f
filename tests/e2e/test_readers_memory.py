"""Eight clients polling /generations and eight SSE streams on a paper-sized run (500 generations, 427 MB of
ES state) leave the api's memory flat: progress views read only the columns they send. When they read the
whole rows, the same load took the server from 226 MB to a 6.8 GB peak (tests/e2e/readers_load.py)."""

import pytest

from tests.e2e.readers_load import measure


@pytest.mark.slow
def test_memory_stays_flat_under_concurrent_readers_of_a_large_run(tmp_path):
    figures = measure(tmp_path, readers=8, streams=8, rounds=3)
    print(figures)  # shown with pytest -s
    assert not figures["errors"], figures["errors"]
    assert figures["rss_peak_mb"] - figures["rss_before_mb"] < 150, figures
