"""A probe names the leaves it ran on by content, so its record survives the file being moved or replaced."""

import json

import pytest

from services.experiments.paper_comparison.probe import DEFAULT_LEAVES, inputs_by_hash
from services.experiments.paper_comparison.probe_inputs import AttributionError, attribute, export_champion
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


PROBES = DEFAULT_LEAVES.parents[1]
ROOT = PROBES.parents[3]


def test_every_committed_probe_names_leaves_of_the_checkout_by_content():
    records = sorted(PROBES.glob("*.json"))
    assert len(records) == 5
    for record in records:
        doc = json.loads(record.read_text())
        leaves = ROOT / doc["inputs_attributed"]["file"]
        assert leaves.parent == PROBES / "leaves", record
        assert doc["inputs"] == inputs_by_hash(leaves, art.load(leaves)), record


def test_a_file_is_attributed_only_where_its_rule_allocation_is_the_records(tmp_path):
    record = tmp_path / "probe.json"
    original = {"leaves": "/gone/composite.json", "rule_allocation": {"collected": 14.55, "unpacked": 1.4}, "seed": 7}
    record.write_text(json.dumps(original, indent=2))
    twin = tmp_path / "twin.json"
    twin.write_text(json.dumps({**original, "rule_allocation": {"collected": 9.15, "unpacked": 0.9}}))
    with pytest.raises(AttributionError, match="twin.json.*not its leaves"):
        attribute([record, twin], DEFAULT_LEAVES, {"collected": 14.55, "unpacked": 1.4})
    assert json.loads(record.read_text()) == original  # none is written unless every one passes

    (doc,) = attribute([record], DEFAULT_LEAVES, {"collected": 14.55, "unpacked": 1.4})
    assert doc["inputs"] == inputs_by_hash(DEFAULT_LEAVES, art.load(DEFAULT_LEAVES))
    assert doc["inputs_attributed"]["file"] == "docs/results/small/probes/leaves/composite-F2-trial0.json"
    assert {k: doc[k] for k in original} == original and json.loads(record.read_text()) == doc

    other = PROBES / "leaves" / "composite-F2-trial1.json"
    with pytest.raises(AttributionError, match="already names other leaves"):
        attribute([record], other, {"collected": 14.55, "unpacked": 1.4})
    ran = tmp_path / "ran.json"  # a probe that recorded its inputs itself keeps them
    ran.write_text(json.dumps({**original, "inputs": doc["inputs"]}))
    with pytest.raises(AttributionError, match="recorded when the probe ran"):
        attribute([ran], DEFAULT_LEAVES, {"collected": 14.55, "unpacked": 1.4})


def test_a_runs_champion_is_written_as_stored_and_an_unknown_run_is_refused(tmp_path):
    folder = ROOT / "docs" / "results" / "small" / "runs-f2"
    out = export_champion(folder, "composite-F2-trial0", tmp_path / "leaves.json")
    assert out.read_bytes() == DEFAULT_LEAVES.read_bytes()
    with pytest.raises(AttributionError, match="no composite champion of a run named 'single-a-F2-trial0'"):
        export_champion(folder, "single-a-F2-trial0", tmp_path / "x.json")
