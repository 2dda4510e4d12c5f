import json

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from worker.controllers import artefact as art
from worker.controllers.tasks import TASKS
from worker.errors import ArtefactError, SensorVersionError


def _doc(base="exploration", **changes):
    task = base
    spec = TASKS[task]
    n = art.ElmanShape(len(spec.inputs), spec.hidden, spec.outputs).n_genes
    doc = {
        "format": art.FORMAT,
        "sensors": art.SENSORS,
        "kind": "elman",
        "task": task,
        "inputs": list(spec.inputs),
        "hidden": spec.hidden,
        "outputs": spec.outputs,
        "genome": [0.1] * n,
        "sigma": 0.05,
        "provenance": {"run_id": "r1"},
    }
    doc.update(changes)
    return doc


def _composite():
    children = [_doc(base=t) for t in ("exploration", "decomposition", "transportation")]
    n = art.ElmanShape(6, 10, 3).n_genes
    return {
        "format": art.FORMAT,
        "sensors": art.SENSORS,
        "kind": "composite",
        "task": "allocation",
        "inputs": ["n_resources", "n_packages", "n_robots", "prev_out0", "prev_out1", "prev_out2"],
        "hidden": 10,
        "outputs": 3,
        "genome": [0.0] * n,
        "sigma": 0.05,
        "children": children,
        "provenance": {},
    }


@pytest.mark.parametrize(
    "changes, field",
    [
        ({"format": "swarmevo.controller/2"}, "format"),
        ({"sensors": 1}, "sensors"),
        ({"kind": "lstm"}, "kind"),
        ({"task": "flying"}, "task"),
        ({"genome": [0.1] * 231}, "genome"),
        ({"genome": [0.1] * 231 + [1.5]}, "genome"),
        ({"genome": [0.1] * 231 + ["x"]}, "genome"),
        ({"inputs": ["ir0", "warp"]}, "inputs"),
        ({"inputs": ["ir0", "ir0"]}, "inputs"),
        ({"inputs": []}, "inputs"),
        ({"inputs": ["ir0"]}, "genome"),  # any observations by name; the genome must fit them
        ({"outputs": 3}, "outputs"),
        ({"hidden": 0}, "hidden"),
        ({"sigma": -1.0}, "sigma"),
        ({"provenance": []}, "provenance"),
    ],
)
def test_malformed_artefacts_name_the_field(changes, field):
    with pytest.raises(ArtefactError) as info:
        art.from_dict(_doc(**changes))
    assert info.value.field == field


def test_a_v1_artefact_is_refused_with_the_reason():
    """SPEC v2 changed the observation; a v1 controller (no ``sensors`` field) must not be silently reinterpreted."""
    for doc in (_doc(), _composite()):
        v1 = dict(doc)
        del v1["sensors"]
        with pytest.raises(SensorVersionError, match="SPEC v1") as info:
            art.from_dict(v1)
        assert info.value.field == "sensors"
    nested = _composite()
    del nested["children"][1]["sensors"]
    with pytest.raises(SensorVersionError) as info:
        art.from_dict(nested)
    assert info.value.field == "children[1].sensors"
    assert json.loads(art.from_dict(_doc()).to_json())["sensors"] == 2


def test_nan_in_the_json_text_is_refused():
    text = json.dumps(_doc()).replace("0.1", "NaN", 1)
    with pytest.raises(ArtefactError, match="NaN"):
        art.loads(text)


def test_not_json_and_not_an_object():
    with pytest.raises(ArtefactError, match="JSON"):
        art.loads("{")
    with pytest.raises(ArtefactError, match="object"):
        art.loads("[1, 2]")


def test_composite_children_are_validated_with_their_path():
    doc = _composite()
    doc["children"][1]["genome"] = [0.0]
    with pytest.raises(ArtefactError) as info:
        art.from_dict(doc)
    assert info.value.field == "children[1].genome"
    doc = _composite()
    doc["outputs"] = 2
    with pytest.raises(ArtefactError, match="outputs"):
        art.from_dict(doc)


_genes = st.floats(min_value=-1.0, max_value=1.0, allow_nan=False, width=64)


@settings(max_examples=40, deadline=None)
@given(
    task=st.sampled_from(["exploration", "decomposition", "transportation", "single-a", "single-b"]),
    data=st.data(),
    sigma=st.floats(min_value=1e-4, max_value=0.2),
)
def test_round_trip_is_exact(task, data, sigma):
    spec = TASKS[task]
    n = art.ElmanShape(len(spec.inputs), spec.hidden, spec.outputs).n_genes
    genome = np.array(data.draw(st.lists(_genes, min_size=n, max_size=n)))
    a = art.elman_artefact(task, genome, sigma, {"seed": 3, "fitness": 1.5})
    b = art.loads(a.to_json())
    assert a == b
    assert b.genome.tobytes() == genome.tobytes()  # every bit of every weight survives


def test_composite_round_trip(tmp_path):
    a = art.from_dict(_composite())
    path = tmp_path / "c.json"
    art.save(a, path)
    assert art.load(path) == a
    assert [c.task for c in a.children] == ["exploration", "decomposition", "transportation"]
