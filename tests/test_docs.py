"""The documentation: the site builds with --strict (a broken link, a missing anchor or a page missing from
the nav fails it), its HTTP reference has every operation the api serves, and the README stays the first
five minutes' page, with every link of it pointing at a file of the checkout."""

import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
MKDOCS = Path(sys.executable).with_name("mkdocs")


def _build(root: Path, site: Path) -> subprocess.CompletedProcess:
    return subprocess.run(
        [str(MKDOCS), "build", "--strict", "-f", str(root / "mkdocs.yml"), "-d", str(site)],
        capture_output=True,
        text=True,
        cwd=root,
        timeout=300,
        env={"PATH": "/usr/bin:/bin", "PYTHONPATH": str(ROOT), "NO_MKDOCS_2_WARNING": "1", "HOME": str(site.parent)},
    )


@pytest.fixture(scope="module")
def site(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("docs") / "site"
    built = _build(ROOT, out)
    assert built.returncode == 0, built.stdout + built.stderr
    return out


def test_the_site_builds_strictly_with_every_page_of_the_nav(site):
    for page in (
        "index",
        "tour",
        "guide/cli",
        "guide/experiments",
        "guide/service",
        "guide/results",
        "deployment",
        "speed",
        "http",
    ):
        assert (site / page / "index.html" if page != "index" else site / "index.html").is_file(), page


def test_the_http_reference_lists_every_operation_the_api_serves(site):
    from docs.hooks.http_reference import _openapi

    page = (site / "http" / "index.html").read_text()
    ids = [op["operationId"] for methods in _openapi()["paths"].values() for op in methods.values()]
    assert len(ids) >= 25
    missing = [i for i in ids if f'id="{i}"' not in page]
    assert not missing, missing


@pytest.fixture(scope="module")
def copy_of_the_docs(tmp_path_factory) -> Path:
    """The site's sources, copied whole (but the databases), and shown to build as they are."""
    copy = tmp_path_factory.mktemp("tree")
    shutil.copy(ROOT / "mkdocs.yml", copy / "mkdocs.yml")
    shutil.copytree(ROOT / "docs", copy / "docs", ignore=shutil.ignore_patterns("*.db", "*.db-*"))
    built = _build(copy, copy.parent / "control-site")
    assert built.returncode == 0, built.stdout + built.stderr
    return copy


@pytest.mark.parametrize(
    "broken",
    ["[the guide](guide/no-such-page.md)", "[a section](speed.md#no-such-section)"],
)
def test_a_broken_link_fails_the_build(copy_of_the_docs, tmp_path, broken):
    index = copy_of_the_docs / "docs" / "index.md"
    kept = index.read_text()
    index.write_text(kept + f"\nSee {broken}.\n")
    try:
        built = _build(copy_of_the_docs, tmp_path / "site")
    finally:
        index.write_text(kept)
    assert built.returncode != 0
    out = built.stdout + built.stderr
    assert [line for line in out.splitlines() if line.startswith("WARNING") and "no-such" in line], out


def test_the_readme_is_short_and_its_links_are_files_of_the_checkout():
    text = (ROOT / "README.md").read_text()
    assert len(text.splitlines()) < 150
    assert text.splitlines()[3:5] == [
        "make run     # set up .venv, serve the api + coordinator + local Ray on http://127.0.0.1:8000 with a demo run",
        "make test    # set up .venv and run the whole test suite",
    ]
    targets = [t for t in re.findall(r"\]\(([^)#]+)\)", text) if not t.startswith("http")]
    assert targets and not [t for t in targets if not (ROOT / t).exists()]
