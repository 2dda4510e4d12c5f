"""CITATION.cff is a valid Citation File Format 1.2.0 file (the format's own schema, kept in
tests/fixtures/), of this version of swarmevo, citing the paper it implements, and the README says so."""

import json
from pathlib import Path

import jsonschema
import yaml

from worker.version import SWARMEVO_VERSION

ROOT = Path(__file__).resolve().parents[1]
DOI = "10.1007/s10015-018-0466-6"


def _citation() -> dict:
    return yaml.safe_load((ROOT / "CITATION.cff").read_text(encoding="utf-8"))


def test_the_citation_file_is_valid_cff():
    schema = json.loads((ROOT / "tests" / "fixtures" / "citation-file-format-1.2.0.schema.json").read_text())
    jsonschema.Draft7Validator(schema).validate(_citation())


def test_a_broken_citation_file_is_caught():  # the check above can fail
    schema = json.loads((ROOT / "tests" / "fixtures" / "citation-file-format-1.2.0.schema.json").read_text())
    broken = {**_citation(), "references": [{"type": "article", "title": "no authors"}]}
    assert not jsonschema.Draft7Validator(schema).is_valid(broken)


def test_it_cites_this_version_and_the_paper():
    cff = _citation()
    assert cff["version"] == SWARMEVO_VERSION and cff["license"] == "Apache-2.0"
    (paper,) = cff["references"]
    assert paper["doi"] == DOI and paper["journal"] == "Artificial Life and Robotics"


def test_the_readme_says_how_to_cite_both():
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    cite = readme[readme.index("## How to cite") :].split("\n## ")[0]
    assert "CITATION.cff" in cite and DOI in cite and "swarmevo --version" in cite
