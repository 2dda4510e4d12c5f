"""A newcomer's first five minutes, in a real headless Chromium against ``serve --demo`` (what ``make run``
starts) on a fresh database: the start page, the demo run that says what it is, the reference champions, a
replay of the composite one that collects resources, and the report.

With ``SWARMEVO_SCREENSHOTS=DIR`` the pages are saved there as PNGs, with ``timings.json``: the seconds from
starting the server to each page (docs/first-five-minutes/ holds such a set).
"""

import json
import os
import re
import time
from pathlib import Path

import httpx
import pytest

from services.run.references import shipped_files
from tests.e2e.test_dashboard import CHROMIUM, dashboard


@pytest.mark.slow
@pytest.mark.skipif(not Path(CHROMIUM).exists(), reason="Debian's chromium is not installed (make test installs it)")
def test_a_newcomer_finds_the_demo_the_reference_champions_a_working_replay_and_the_report(tmp_path):
    from playwright.sync_api import expect

    shots = Path(os.environ.get("SWARMEVO_SCREENSHOTS") or tmp_path / "shots")
    shots.mkdir(parents=True, exist_ok=True)
    timings: dict[str, float] = {}
    t0 = time.monotonic()

    def page_shot(page, name):
        page.screenshot(path=str(shots / f"{name}.png"), full_page=True)
        timings[name] = round(time.monotonic() - t0, 1)

    with dashboard(tmp_path, "--demo") as (base, page, browser, errors):
        # 1. the start page: what the project does, and the three ways in
        expect(page.locator("#start-here")).to_contain_text("swarm of 30 foraging robots")
        expect(page.locator("#start-demo")).to_have_attribute("href", re.compile(r"#/runs/[0-9a-f-]{36}"))
        expect(page.locator("#start-curl")).to_contain_text(f"{base}/api/v1/runs")
        page_shot(page, "1-start")

        # 2. the demo run says it is a smoke-sized demo, and what the small preset would take here
        page.click("#start-demo")
        expect(page.locator("#run-note")).to_contain_text("smoke-sized demo run", timeout=30_000)
        expect(page.locator("#run-note")).to_contain_text(
            re.compile(r"takes\s+about [0-9.]+ h on this machine"), timeout=60_000
        )
        page_shot(page, "2-demo-run")

        # 3. the reference champions, beside whatever the demo has made so far
        page.click("#nav-champions")
        rows = page.locator("#champions-table tbody tr", has_text="reference: small preset")
        expect(rows).to_have_count(len(shipped_files()))
        page_shot(page, "3-champions")

        # 4. a replay of the composite reference collects resources, its robots switching subtasks
        rows.filter(has_text="allocation").filter(has_text="F2").locator(".replay-link").click()
        page.fill("#replay-form input[name=steps]", "3000")
        page.click("#replay-run")
        expect(page.locator("#replay-status")).to_contain_text("episode: collected", timeout=120_000)
        collected = int(re.search(r"episode: collected (\d+)", page.locator("#replay-status").inner_text()).group(1))
        assert collected > 0
        page.wait_for_timeout(1500)  # let the animation run
        page_shot(page, "4-replay")

        # 5. the report the reference champions come from
        page.goto(base + "/")
        href = page.locator("#start-report").get_attribute("href")
        assert "The paper's comparison" in httpx.get(base + href, timeout=10).text
        page.goto(base + href)
        page_shot(page, "5-report")
    (shots / "timings.json").write_text(json.dumps(timings, indent=1) + "\n")
