"""A probe names the leaves it ran on by content, so its record survives the file being moved or replaced."""

import json

from services.experiments.paper_comparison.probe import DEFAULT_LEAVES, inputs_by_hash
from worker.controllers import artefact as art


def test_the_leaves_are_named_by_content_not_by_path_or_provenance(tmp_path):
    composite = art.load(DEFAULT_LEAVES)
    moved = tmp_path / "elsewhere.json"
    moved.write_bytes(DEFAULT_LEAVES.read_bytes())
    here, there = inputs_by_hash(DEFAULT_LEAVES, composite), inputs_by_hash(moved, art.load(moved))
    assert here == there and set(here["leaves_sha256"]) == {"exploration", "decomposition", "transportation"}

    doc = json.loads(DEFAULT_LEAVES.read_text())
    doc["children"][0]["provenance"] = {"run_id": "another"}
    relabelled = tmp_path / "relabelled.json"
    relabelled.write_text(json.dumps(doc))
    other = inputs_by_hash(relabelled, art.load(relabelled))
    assert other["leaves_sha256"] == here["leaves_sha256"] and other["file_sha256"] != here["file_sha256"]

    doc["children"][0]["genome"][0] = 0.0 if doc["children"][0]["genome"][0] else 0.5
    changed = tmp_path / "changed.json"
    changed.write_text(json.dumps(doc))
    leaves = inputs_by_hash(changed, art.load(changed))["leaves_sha256"]
    assert leaves["exploration"] != here["leaves_sha256"]["exploration"]
    assert leaves["transportation"] == here["leaves_sha256"]["transportation"]
