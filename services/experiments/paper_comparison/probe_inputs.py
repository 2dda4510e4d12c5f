"""Name an earlier probe's leaves by content, after the fact, once a file passes a check against its record.

    python -m services.experiments.paper_comparison.probe_inputs RECORD [RECORD ...]
        (--leaves FILE | --comparison FOLDER --run NAME --out FILE)

The first probes (docs/results/small/probes/) recorded only the path of their leaves file, and those paths
are gone. A probe's rule-allocation result depends on its leaves alone (the hand-written arbitrator over
them, on the probe's report layouts, for 6000 steps), so FILE is taken for a record's leaves only when its
leaves under the rule allocation give that result again, exactly. That is a check, not a proof (other
leaves could give the same two means); the record says which check it passed. The record then gains
``inputs`` (FILE's content hashes, as ``probe.py`` records them) and ``inputs_attributed`` (FILE's path in
the repository, and the check); nothing else in it changes. A record whose inputs ``probe.py`` recorded
when it ran is refused, and no record is written unless every one passes. ``--comparison FOLDER --run
NAME`` first writes that run's composite champion from FOLDER/comparison.db (read only) to FILE, so that
the leaves are a file of the checkout.
"""

from __future__ import annotations

import argparse
import json
import sqlite3
from pathlib import Path

from services.experiments.paper_comparison.probe import inputs_by_hash
from services.experiments.paper_comparison.run import collected_and_unpacked, evaluate_on_layouts, report_seeds
from worker.controllers import artefact as art
from worker.names import Experiment, Stage

ROOT = Path(__file__).resolve().parents[3]
STEPS = 6000  # a probe's report episodes (probe.py)


class AttributionError(ValueError):
    """A record that FILE cannot be shown to be the leaves of, and why."""


def export_champion(folder: Path, run: str, out: Path) -> Path:
    """The composite champion of the run named ``run`` in ``folder``'s database, written to ``out`` as stored."""
    db = sqlite3.connect((folder / "comparison.db").resolve().as_uri() + "?mode=ro", uri=True)
    try:
        row = db.execute(
            "SELECT a.document FROM champions c JOIN runs r ON r.id = c.run_id "
            "JOIN artefacts a ON a.sha256 = c.artefact_sha256 WHERE r.name = ? AND c.experiment = ? "
            "AND c.stage = ?",
            (run, Experiment.COMPOSITE.value, Stage.ALLOCATION.value),
        ).fetchone()
    finally:
        db.close()
    if row is None:
        raise AttributionError(f"{folder}: no composite champion of a run named {run!r}")
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(row[0])
    return out


def rule_result(leaves: Path) -> dict:
    composite = art.load(leaves)
    if composite.kind != Experiment.COMPOSITE:
        raise AttributionError(f"{leaves}: not a composite artefact, so it has no leaves")
    c, u = collected_and_unpacked(evaluate_on_layouts(composite, report_seeds(), STEPS, rule_allocation=True))
    return {"collected": c, "unpacked": u}


def attributed(record: Path, inputs: dict, attribution: dict, result: dict) -> dict:
    """``record``'s document with ``inputs`` (the leaves' hashes) and ``attribution``, if ``result`` (the
    leaves' rule allocation) is its own; nothing is written."""
    doc = json.loads(record.read_text())
    if doc.get("rule_allocation") != result:
        raise AttributionError(
            f"{record}: its rule allocation is {doc.get('rule_allocation')}, {attribution['file']}'s leaves give "
            f"{result}: not its leaves"
        )
    if "inputs" in doc and "inputs_attributed" not in doc:
        raise AttributionError(f"{record}: its inputs were recorded when the probe ran; they are kept")
    if "inputs" in doc and (doc["inputs"] or {}).get("leaves_sha256") != inputs["leaves_sha256"]:
        raise AttributionError(f"{record}: it already names other leaves by hash")
    return {**doc, "inputs": inputs, "inputs_attributed": attribution}


def attribute(records: list[Path], leaves: Path, result: dict) -> list[dict]:
    """Every record attributed to ``leaves``, or none: all are checked before any is written. The leaves are
    read and hashed once, for all the records."""
    inputs = inputs_by_hash(leaves, art.load(leaves))
    where = leaves.resolve()
    attribution = {
        "file": str(where.relative_to(ROOT)) if where.is_relative_to(ROOT) else str(where),
        "check": "the file's leaves under the rule allocation give this record's rule_allocation again, on "
        f"the same {len(report_seeds())} report layouts and {STEPS} steps",
    }
    docs = [attributed(r, inputs, attribution, result) for r in records]
    for record, doc in zip(records, docs, strict=True):
        record.write_text(json.dumps(doc, indent=2))
    return docs


if __name__ == "__main__":
    p = argparse.ArgumentParser(prog="python -m services.experiments.paper_comparison.probe_inputs")
    p.add_argument("records", nargs="+", type=Path, metavar="RECORD")
    p.add_argument("--leaves", type=Path, help="a composite artefact file (written first with --comparison)")
    p.add_argument("--comparison", type=Path, help="a comparison folder whose run's champion to write to --leaves")
    p.add_argument("--run", help="the run's name in --comparison, e.g. composite-F2-trial1")
    a = p.parse_args()
    if a.leaves is None or (a.comparison is None) != (a.run is None):
        p.error("give --leaves FILE, and with --comparison FOLDER also --run NAME")
    try:
        if a.comparison is not None:
            export_champion(a.comparison, a.run, a.leaves)
        result = rule_result(a.leaves)
        attribute(a.records, a.leaves, result)
    except AttributionError as e:
        raise SystemExit(f"probe_inputs: {e}") from None
    for record in a.records:
        print(f"{record}: inputs attributed to {a.leaves} (rule allocation {result})")
