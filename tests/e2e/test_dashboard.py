"""The dashboard in a real headless Chromium (Debian's, driven by Playwright) against a real server:
load the page, submit a smoke run from it, watch it complete, open a replay, check the canvas is drawn."""

import shutil
from contextlib import contextmanager
from pathlib import Path

import httpx
import pytest

from tests.e2e.processes import BIN, Processes, api_healthy, free_port, wait_until

CHROMIUM = shutil.which("chromium") or "/usr/bin/chromium"
ARGS = [
    "--headless=new",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
]


@contextmanager
def dashboard(tmp_path, *flags: str):
    """A real server (``serve`` with ``flags``, one worker, a fresh database) and a page of Debian's Chromium
    on its dashboard; no page error may have happened by the end."""
    from playwright.sync_api import sync_playwright

    port = free_port()
    base = f"http://127.0.0.1:{port}"
    procs = Processes(tmp_path)
    try:
        procs.start(
            "serve",
            [
                str(BIN / "swarmevo"),
                "serve",
                *flags,
                "--database-url",
                f"sqlite:///{tmp_path / 'd.db'}",
                "--port",
                str(port),
                "--workers",
                "1",
            ],
        )
        wait_until(lambda: api_healthy(base + "/api/v1"), 60, 0.3, "the server")
        with sync_playwright() as p:
            browser = p.chromium.launch(executable_path=CHROMIUM, args=ARGS, headless=True)
            page = browser.new_page(viewport={"width": 1280, "height": 900})
            errors: list[str] = []
            page.on("pageerror", lambda e: errors.append(str(e)))
            page.goto(base + "/")
            yield base, page, browser, errors
            browser.close()
        assert not errors, errors
    finally:
        procs.stop()


@pytest.mark.slow
@pytest.mark.skipif(not Path(CHROMIUM).exists(), reason="Debian's chromium is not installed (make test installs it)")
def test_submit_watch_and_replay_in_the_browser(tmp_path):
    from playwright.sync_api import expect

    with dashboard(tmp_path) as (base, page, browser, errors):
        expect(page.locator("h1")).to_have_text("swarmevo")
        page.select_option("#submit-form select[name=experiment]", "composite")
        page.fill("#submit-form input[name=seed]", "4")
        page.click("#submit-run")
        page.wait_for_url("**/#/runs/*")
        expect(page.locator("#run-summary .status")).to_have_text("SUCCEEDED", timeout=180_000)
        expect(page.locator("#charts figure")).to_have_count(4, timeout=30_000)  # a curve per stage
        expect(page.locator("#run-champions tbody tr")).to_have_count(4, timeout=30_000)
        page.screenshot(path=str(tmp_path / "run.png"))

        page.click("#nav-champions")
        expect(page.locator("#champions-table tbody tr").first).to_be_visible()
        page.select_option("#champion-filter select[name=task]", "allocation")
        expect(page.locator("#champions-table tbody tr")).to_have_count(1)
        page.click("#champions-table .replay-link")
        page.fill("#replay-form input[name=seed]", "7")
        page.fill("#replay-form input[name=steps]", "300")
        page.click("#replay-run")
        expect(page.locator("#replay-status")).to_contain_text("t =", timeout=60_000)
        # Not blank: many pixels differ from the background, and the robots' colours are there.
        stats = page.evaluate("""() => {
            const c = document.querySelector('#arena');
            const d = c.getContext('2d').getImageData(0, 0, c.width, c.height).data;
            let drawn = 0; const colours = new Set();
            for (let i = 0; i < d.length; i += 4) {
                if (!(d[i] === 250 && d[i+1] === 250 && d[i+2] === 247)) drawn++;
                colours.add(d[i] + ',' + d[i+1] + ',' + d[i+2]);
            }
            return {drawn, colours: colours.size, frames: Number(c.dataset.frames)};
        }""")
        assert stats["drawn"] > 20_000 and stats["colours"] > 5 and stats["frames"] == 31, stats
        page.screenshot(path=str(tmp_path / "replay.png"))
        with page.expect_download(timeout=120_000) as download:  # the same episode as a video file
            page.click("#replay-video")
        video = tmp_path / download.value.suggested_filename
        download.value.save_as(video)
        import imageio.v3 as iio

        assert video.name.endswith("-seed-7.mp4") and iio.imread(video, index=None, plugin="FFMPEG").shape[0] == 31
        page.goto(base + "/#/champions")
        page.wait_for_timeout(500)
        page.screenshot(path=str(tmp_path / "champions.png"))
        # A run's page names the preset values it overrides.
        body = {
            "experiment": "single-a",
            "fitness": "F1",
            "seed": 5,
            "overrides": {"generations": 1, "lam": 2, "mu": 1, "collision_weight": 0.5},
        }
        run = httpx.post(base + "/api/v1/runs", json=body).json()
        page.goto(base + f"/#/runs/{run['id']}")
        expect(page.locator("#run-title")).to_contain_text("(smoke: collision_weight 0.5, generations 1")


@pytest.mark.slow
@pytest.mark.skipif(not Path(CHROMIUM).exists(), reason="Debian's chromium is not installed (make test installs it)")
def test_overrides_in_the_form_and_runs_side_by_side(tmp_path):
    """A run submitted from the form with preset overrides, a second one over HTTP; both chosen in the runs list
    and compared: one chart per stage with a curve per run (uPlot: axes with ticks, a legend, values on hover)
    and their champions in one table."""
    from playwright.sync_api import expect

    with dashboard(tmp_path) as (base, page, browser, errors):
        page.select_option("#submit-form select[name=experiment]", "single-a")
        page.fill("#submit-form input[name=name]", "from the form")
        page.click("#submit-overrides summary")
        page.fill("#submit-form input[name=generations]", "3")
        page.fill("#submit-form input[name=lam]", "3")
        page.select_option("#submit-form select[name=strategy]", "cma")
        page.fill("#submit-form input[name=sigma0]", "0.25")  # not CMA-ES's own 0.3
        page.fill("#submit-form input[name=f2_bootstrap]", "0.2")
        page.click("#submit-run")
        page.wait_for_url("**/#/runs/*")
        expect(page.locator("#run-title")).to_contain_text(
            "(smoke: f2_bootstrap 0.2, generations 3, lam 3, sigma0 0.25, strategy cma"
        )
        expect(page.locator("#run-summary .status")).to_have_text("SUCCEEDED", timeout=180_000)
        expect(page.locator("#charts figure .u-legend")).to_have_count(1, timeout=30_000)  # uPlot drew it

        body = {
            "experiment": "single-a",
            "fitness": "F2",
            "seed": 2,
            "name": "over http",
            "overrides": {"generations": 3, "lam": 3},
        }
        second = httpx.post(base + "/api/v1/runs", json=body).json()
        wait_until(
            lambda: httpx.get(f"{base}/api/v1/runs/{second['id']}").json()["status"] == "SUCCEEDED",
            180,
            0.5,
            "the second run",
        )

        page.goto(base + "/#/runs")
        expect(page.locator("#runs-table input.pick")).to_have_count(2, timeout=10_000)
        expect(page.locator("#compare-runs")).to_be_disabled()
        for box in page.locator("#runs-table input.pick").all():
            box.check()
        page.click("#compare-runs")
        page.wait_for_url("**/#/compare/*")
        chart = page.locator("#compare-charts figure[data-stage=single-a]")
        expect(chart).to_have_count(1, timeout=30_000)
        legend = chart.locator(".u-legend")
        for label in ("from the form best", "from the form mean", "over http best", "over http mean"):
            expect(legend).to_contain_text(label)
        assert chart.locator(".u-axis").count() >= 2  # an x and a y axis, with their ticks
        box = chart.locator(".u-over").bounding_box()
        page.mouse.move(box["x"] + box["width"] * 0.9, box["y"] + box["height"] / 2)
        values = chart.locator(".u-legend .u-series .u-value").all_inner_texts()
        assert any(any(ch.isdigit() for ch in v) for v in values[1:]), values  # hover shows the values
        expect(page.locator("#compare-champions tbody tr")).to_have_count(2)
        expect(page.locator("#compare-champions")).to_contain_text("over http")
        page.screenshot(path=str(tmp_path / "compare.png"))


XSS = '<img src=x onerror="window.__xss=1">'


@pytest.mark.slow
@pytest.mark.skipif(not Path(CHROMIUM).exists(), reason="Debian's chromium is not installed (make test installs it)")
def test_strings_from_the_api_are_shown_literally_and_run_no_script(tmp_path):
    import json
    import sqlite3
    import subprocess

    from playwright.sync_api import expect

    from tests.e2e.processes import ROOT, environment

    db = tmp_path / "d.db"
    shipped = ROOT / "docs" / "results" / "small" / "champions" / "composite-F2.json"
    subprocess.run(
        [str(BIN / "swarmevo"), "champions", "import", str(shipped), "--database-url", f"sqlite:///{db}"],
        check=True,
        env=environment(),
        capture_output=True,
    )
    conn = sqlite3.connect(db)  # hostile fields, as a database may hold them
    conn.execute("update champions set experiment = ?, final_fitness = ?, stage = ?", (XSS, XSS, XSS))
    spec = json.loads(conn.execute("select spec from runs").fetchone()[0])
    spec["reference"].update(preset=XSS, trials=XSS, report=XSS, overrides={XSS: XSS})
    conn.execute("update runs set spec = ?, name = ?", (json.dumps(spec), XSS))
    conn.commit()
    conn.close()
    with dashboard(tmp_path) as (base, page, browser, errors):
        r = httpx.post(
            f"{base}/api/v1/runs", json={"experiment": "single-a", "fitness": "F2", "preset": "smoke", "name": XSS}
        )
        assert r.status_code == 201, r.text
        run_id = r.json()["id"]
        expect(page.locator("#runs-table tbody tr")).to_have_count(2, timeout=10_000)
        expect(page.locator("#runs-table tbody").get_by_text(XSS).first).to_be_visible()
        page.goto(f"{base}/#/runs/{run_id}")
        expect(page.locator("#run-title")).to_contain_text(XSS)
        from services.run.documents.compile import paper_document

        document = {**paper_document("single-b", "F1", preset="smoke"), "description": XSS}
        d = httpx.post(f"{base}/api/v1/runs", json=document)
        assert d.status_code == 201, d.text
        page.goto(f"{base}/#/runs/{d.json()['id']}")
        expect(page.locator("#run-document summary")).to_contain_text("single-b-F1")
        page.locator("#run-document summary").click()
        expect(page.locator("#run-document pre")).to_contain_text('"kind": "leaf"')
        expect(page.locator("#run-document pre")).to_contain_text(XSS.split('"')[0])  # shown as text
        page.goto(f"{base}/#/champions")
        expect(page.locator("#champions-table tbody").get_by_text(XSS).first).to_be_visible(timeout=10_000)
        expect(page.locator("#champions-table .reference")).to_contain_text(XSS)
        page.goto(f"{base}/#/compare/{run_id},{run_id}")
        page.wait_for_timeout(1000)
        assert page.evaluate("() => window.__xss") is None
        assert page.evaluate("() => document.querySelectorAll('#view img').length") == 0


@pytest.mark.slow
@pytest.mark.skipif(not Path(CHROMIUM).exists(), reason="Debian's chromium is not installed (make test installs it)")
def test_an_analysis_from_the_champions_page_shows_its_cells_and_plots(tmp_path):
    from playwright.sync_api import expect

    from tests.helpers import swarmevo

    imported = swarmevo("champions", "import", "--shipped", "--database-url", f"sqlite:///{tmp_path / 'd.db'}")
    assert imported.returncode == 0, imported.stderr
    with dashboard(tmp_path) as (base, page, browser, errors):
        expect(page.locator("#runs-table")).to_be_visible()
        page.wait_for_timeout(2500)  # a poll of /runs has come back: without --demo no demo run is linked
        expect(page.locator("#start-demo")).to_be_hidden()
        page.click("#nav-champions")
        page.select_option("#champion-filter select[name=task]", "single-b")
        page.locator("#champions-table .analyse-link").first.click()
        page.wait_for_url("**/#/analyses/new/*")
        page.fill("#analysis-form input[name=robots]", "10 30")
        page.fill("#analysis-form input[name=failures]", "0 3")
        page.fill("#analysis-form input[name=layouts]", "2")
        page.fill("#analysis-form input[name=steps]", "60")
        page.click("#submit-analysis")
        page.wait_for_url("**/#/analyses/*-*")
        expect(page.locator("#analysis-summary .status")).to_have_text("SUCCEEDED", timeout=180_000)
        expect(page.locator("#analysis-cells tbody tr")).to_have_count(4)
        expect(page.locator("#analysis-cells tbody tr").first).to_contain_text("(own)")
        expect(page.locator("#analysis-plots img")).to_have_count(2)  # robots and failures
        page.wait_for_function(
            "() => [...document.querySelectorAll('#analysis-plots img')]"
            ".every((i) => i.complete && i.naturalWidth > 500)"
        )
        page.screenshot(path=str(tmp_path / "analysis-view.png"), full_page=True)
        page.click("#nav-analyses")
        expect(page.locator("#analyses-table tbody tr")).to_have_count(1)
        expect(page.locator("#analyses-table .status")).to_have_text("SUCCEEDED")
        page.screenshot(path=str(tmp_path / "analysis.png"))
