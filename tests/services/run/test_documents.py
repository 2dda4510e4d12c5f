"""Experiment documents: the paper's six arms as shipped files that are the built-in arms bit for bit, a
60-robot world that runs, and a bad document refused in one line that names the bad element's path."""

import copy
from pathlib import Path

import numpy as np
import pytest
import yaml

from services.run.documents.compile import DocumentSpec, paper_document
from services.run.documents.parse import from_dict, load_source, source_of
from services.run.evaluators import LocalEvaluator
from services.run.experiment import ExperimentSpec
from services.run.pipeline import run_experiment
from tests.helpers import swarmevo
from worker.errors import ConfigError

ROOT = Path(__file__).resolve().parents[3]
PAPER = ROOT / "experiments" / "paper"
ARMS = [(e, f) for e in ("composite", "single-a", "single-b") for f in ("F1", "F2")]
OVERRIDES = [
    {},
    {"lam": 40, "mu": 8, "heldout": 3},
    {
        "allocation_lam": 100,
        "allocation_episodes": 1,
        "generations": 30,
        "allocation_generations": 17,
        "collision_weight": 0.5,
        "steps_subtask": 700,
        "steps_full": 900,
        "strategy": "cma",
        "common_layouts": False,
    },
]
TINY = {"steps_subtask": 60, "steps_full": 80}


@pytest.mark.parametrize("experiment, fitness", ARMS)
def test_each_shipped_paper_document_is_its_built_in_arm(experiment, fitness):
    source = load_source(PAPER / f"{experiment}-{fitness}.yaml")
    expected = paper_document(experiment, fitness)
    assert {k: v for k, v in source.items() if k != "description"} == expected
    for preset in ("smoke", "small", "paper"):
        for overrides in OVERRIDES:
            doc = DocumentSpec.make(source, preset, 1234, overrides)
            arm = ExperimentSpec.make(experiment, fitness, preset, 1234, overrides)
            assert doc.stages() == arm.stages() and doc.world_steps() == arm.world_steps()
            assert (doc.experiment, doc.fitness, doc.world) == (arm.experiment, arm.fitness, arm.world)


@pytest.mark.parametrize("experiment, fitness", [("composite", "F2"), ("single-b", "F1")])
def test_a_paper_document_evolves_the_bits_of_its_built_in_arm(experiment, fitness):
    source = load_source(PAPER / f"{experiment}-{fitness}.yaml")
    mine = run_experiment(DocumentSpec.make(source, "smoke", 7, TINY), LocalEvaluator())
    theirs = run_experiment(ExperimentSpec.make(experiment, fitness, "smoke", 7, TINY), LocalEvaluator())
    assert set(mine) == set(theirs)
    for stage, outcome in theirs.items():
        assert np.array_equal(mine[stage].champion.genome, outcome.champion.genome), stage
        assert mine[stage].heldout == outcome.heldout
        assert [r.best for r in mine[stage].history] == [r.best for r in outcome.history]
    top = "allocation" if experiment == "composite" else experiment
    recorded = mine[top].champion.provenance["experiment"]
    assert recorded["document_name"] == source["name"] and "document" not in recorded  # by name and hash
    assert recorded["document_sha256"] == DocumentSpec.make(source, "smoke", 7, TINY).sha256


def test_the_60_robot_example_evolves_in_its_own_world():
    source = load_source(ROOT / "experiments" / "examples" / "swarm-60.yaml")
    spec = DocumentSpec.make(source, "smoke", 3, TINY)
    assert spec.world.n_robots == 60 and spec.world.arena_width == 85.0
    outcomes = run_experiment(spec, LocalEvaluator())
    held = outcomes["allocation"].heldout
    # every robot-step is in one of the three subtasks: 60 robots × the episode's 80 steps
    assert held["steps_exploration"] + held["steps_decomposition"] + held["steps_transportation"] == 60 * 80


def test_a_document_trains_under_the_conditions_of_its_world():
    source = _composite()
    source["world"] = {
        "failures": 3,
        "failure_step": 10,
        "failures_first": True,
        "sensor_noise": 0.05,
        "actuator_noise": 0.1,
    }
    spec = DocumentSpec.make(source, "smoke", 3, TINY)
    w = spec.world
    assert (w.failures, w.failure_step, w.failures_first, w.sensor_noise, w.actuator_noise) == (3, 10, True, 0.05, 0.1)
    outcomes = run_experiment(spec, LocalEvaluator())
    recorded = outcomes["allocation"].champion.provenance["world"]  # where it was evolved, for playback
    assert recorded == source["world"]


def _composite() -> dict:
    return copy.deepcopy(paper_document("composite", "F2"))


def _bad(change) -> dict:
    doc = _composite()
    change(doc)
    return doc


def _set(path, value):
    def change(doc):
        at = doc
        for key in path[:-1]:
            at = at[key]
        at[path[-1]] = value

    return change


def _delete(path):
    def change(doc):
        at = doc
        for key in path[:-1]:
            at = at[key]
        del at[path[-1]]

    return change


def _cycle(doc):
    doc["tree"]["children"][1]["training"]["otherwise"] = "transportation"
    doc["tree"]["children"][2]["training"]["otherwise"] = "decomposition"


def _deeper(doc):
    leaves = doc["tree"]["children"]
    doc["tree"]["children"] = [
        leaves[0],
        {"name": "handling", "kind": "arbitrator", "fitness": "F2", "children": leaves[1:]},
    ]


BAD = [
    (_set(["tree", "children", 0, "netwrk"], {}), "tree.children[0].netwrk", "unknown field; known: name, kind"),
    (
        _set(["tree", "children", 1, "fitness"], "F_xy"),
        "tree.children[1].fitness",
        "unknown term 'F_xy'; known: F_ex, F_de, F_tr, F1, F2",
    ),
    (_delete(["tree", "children", 2, "fitness"]), "tree.children[2].fitness", "is missing"),
    (
        _set(["tree", "children", 0, "network", "inputs", 1], "ir9"),
        "tree.children[0].network.inputs[1]",
        "unknown input 'ir9'; known: ir0",
    ),
    (_cycle, "tree.children[1].training.otherwise", "a cycle: decomposition → transportation → decomposition"),
    (
        _set(["tree", "children", 1, "training", "otherwise"], "allocation"),
        "tree.children[1].training.otherwise",
        "a cycle: decomposition → allocation → decomposition",
    ),
    (
        _set(["tree", "children", 1, "training", "otherwise"], "pushing"),
        "tree.children[1].training.otherwise",
        "'pushing' is not another node of this tree",
    ),
    (
        _set(["tree", "training"], {"drives": "package_in_view", "otherwise": "exploration"}),
        "tree.training",
        "the root drives always",
    ),
    (_set(["world"], {"n_packages": 200}), "world.n_packages", "the objects cannot be placed"),
    (_set(["world"], {"n_robots": 900}), "world.n_robots", "cannot be placed without overlap"),
    (_set(["world"], {"arena_widht": 90.0}), "world.arena_widht", "unknown field"),
    (_set(["world"], {"decomp_center": [50.0]}), "world.decomp_center", "must be a list of 2 numbers"),
    (
        _set(["tree", "network"], {"hidden": 10, "outputs": 2}),
        "tree.network.outputs",
        "one output per child (3), got 2",
    ),
    (
        _set(["tree", "children", 2, "network", "outputs"], 3),
        "tree.children[2].network.outputs",
        "whose gripper is 'always' has 2 outputs",
    ),
    (
        _set(["tree", "children", 1, "name"], "exploration"),
        "tree.children[1].name",
        "'exploration' is already the name of tree.children[0]",
    ),
    (
        _set(["tree", "children", 0, "evolution"], {"lam": 0}),
        "tree.children[0].evolution.lam",
        "must be an integer in 1..1000",
    ),
    (
        _set(["tree", "children", 0, "evolution"], {"mu": 9, "lam": 4}),
        "tree.children[0].evolution.lam",
        "must be at least mu (9)",
    ),
    (_set(["preset"], []), "preset", "must be one of"),
    (_set(["tree", "children", 1, "fitness"], {"term": []}), "tree.children[1].fitness.term", "unknown term"),
    (_set(["tree", "children", 1, "gripper"], []), "tree.children[1].gripper", "must be one of"),
    (_set(["world"], {"arena_width": 10**400}), "world.arena_width", "must be a number"),
    (_set(["world"], {"n_packages": 10**20}), "world.n_packages", "must be an integer in 0..500"),
    (_set(["world"], []), "world", "must be a mapping, got list"),
    (_set(["world"], {"failures_first": 1}), "world.failures_first", "must be true or false"),
    (_set(["world"], {"failures": 40}), "world.failures", "40 robots cannot fail in a swarm of 30"),
    (_set(["world"], {"sensor_noise": 20}), "world.sensor_noise", "must be a σ in [0, 10.0]"),
    (_set(["name"], "../escape"), "name", "must be 1 to 64 letters"),
    (
        _set(["tree", "children", 1, "fitness"], {"term": "F_de", "collision_weight": 1.0}),
        "tree.children[1].fitness.collision_weight",
        "applies to F_ex only",
    ),
    (_set(["format"], "swarmevo.experiment/9"), "format", "must be 'swarmevo.experiment/1'"),
    (
        _set(["tree", "fitness"], {"sum": {"sum_d_ir": 1.0, "happiness": 2.0}}),
        "tree.fitness.sum.happiness",
        "unknown field; known: resources_collected",
    ),
    (_set(["tree", "fitness"], {"sum": {}}), "tree.fitness.sum", "needs at least one term"),
    (_set(["tree", "fitness"], {"sum": {"sum_d_ir": "a lot"}}), "tree.fitness.sum.sum_d_ir", "must be a finite number"),
    (
        _set(["tree", "children", 0, "gripper"], "output"),
        "tree.children[0].network.outputs",
        "whose gripper is 'output' has 3 outputs",
    ),
    (_set(["tree", "children", 0, "name"], "scout"), "tree.children[0].task", "is missing: a leaf not named"),
    (_set(["tree", "children", 0, "task"], "flying"), "tree.children[0].task", "must be one of"),
    (_set(["tree", "task"], "exploration"), "tree.task", "belongs to a leaf"),
]


@pytest.mark.parametrize("change, field, message", BAD, ids=[b[1] + ":" + b[2][:20] for b in BAD])
def test_a_bad_document_is_refused_naming_the_path_of_the_bad_element(change, field, message):
    with pytest.raises(ConfigError) as info:
        DocumentSpec.make(_bad(change))
    assert info.value.field == field and message in info.value.message, str(info.value)


def test_text_that_is_not_a_document_is_refused_in_one_line():
    with pytest.raises(ConfigError, match="not valid YAML or JSON at line 3, column 7: expected ','"):
        source_of("tree:\n  name: [1, 2\n  kind: leaf\n")
    with pytest.raises(ConfigError, match="YAML aliases are not allowed"):
        source_of("a: &x [1, 2]\nb: *x\n")
    with pytest.raises(ConfigError, match="larger than an experiment document may be"):
        source_of("#" * (300 * 1024))
    with pytest.raises(ConfigError, match="must be a mapping, got list"):
        from_dict(yaml.safe_load("[1, 2]"))
    with pytest.raises(ConfigError, match="nested too deeply"):
        source_of("a: " + "[" * 5000 + "]" * 5000)
    doc = _composite()
    deep = doc["tree"]
    for level in range(8):  # nine levels of arbitrators: one more than a tree may have
        deep["children"][1] = {
            "name": f"a{level}",
            "kind": "arbitrator",
            "fitness": "F2",
            "children": [
                copy.deepcopy(doc["tree"]["children"][0]) | {"name": f"e{level}", "task": "exploration"},
                deep["children"][1],
            ],
        }
        deep = deep["children"][1]
    with pytest.raises(ConfigError, match="deeper than a tree may be"):
        from_dict(doc)


def test_evolve_takes_a_document_and_refuses_a_bad_one_in_one_line(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text(yaml.safe_dump(_bad(_set(["tree", "children", 1, "fitness"], "F_xy"))))
    out = swarmevo("evolve", str(bad), "--preset", "smoke", "--out", str(tmp_path / "out"))
    assert out.returncode == 2 and not (tmp_path / "out").exists()
    assert out.stderr.strip().count("\n") == 0 and "tree.children[1].fitness: unknown term 'F_xy'" in out.stderr
    from services.cli import build_parser
    from services.cli.local import spec_from_args

    with pytest.raises(ConfigError, match="not both"):
        spec_from_args(
            build_parser().parse_args(
                ["evolve", str(PAPER / "single-a-F2.yaml"), "--experiment", "single-a", "--out", "o"]
            )
        )
    with pytest.raises(ConfigError, match="missing: --experiment, --fitness, --preset, --seed"):
        spec_from_args(build_parser().parse_args(["evolve", "--out", "o"]))

    good = swarmevo(
        "evolve",
        str(PAPER / "single-a-F2.yaml"),
        "--preset",
        "smoke",
        "--seed",
        "4",
        "--workers",
        "1",
        "--set",
        "steps_full=60",
        "--out",
        str(tmp_path / "run"),
    )
    assert good.returncode == 0, good.stderr
    kept = load_source(tmp_path / "run" / "experiment.json")
    assert kept == load_source(PAPER / "single-a-F2.yaml")


def test_the_checked_in_schema_is_the_served_one_and_accepts_every_shipped_document():
    import json

    import jsonschema

    from services.run.documents.schema import experiment_schema, schema_text

    assert (ROOT / "experiments" / "schema.json").read_text() == schema_text(), (
        "regenerate: python -m services.run.documents.schema > experiments/schema.json"
    )
    validator = jsonschema.Draft202012Validator(experiment_schema())
    for path in sorted((ROOT / "experiments").rglob("*.yaml")):
        validator.validate(load_source(path))
    for change, field, _ in BAD:
        doc = _bad(change)
        if not validator.is_valid(doc):  # what the schema can say, it says; parse.py says the rest
            continue
        assert field.endswith(
            (
                "otherwise",
                "lam",
                "name",
                "tree",
                "training",
                "network",
                "task",
                "world.n_packages",
                "world.arena_width",
                "world.n_robots",
                "world.failures",
                "world.sensor_noise",
                "outputs",
            )
        ), field
    assert json.loads(schema_text())["properties"]["format"] == {"const": "swarmevo.experiment/1"}


def test_the_depth_2_example_evolves_an_arbitrator_over_an_arbitrator_that_plays_back(tmp_path):
    from worker.controllers import artefact as art
    from worker.controllers.swarm import controller_from_artefact
    from worker.episode import run_episode
    from worker.sim.world import World

    source = load_source(ROOT / "experiments" / "examples" / "depth-2.yaml")
    spec = DocumentSpec.make(source, "smoke", 5, TINY)
    plans = {p.stage: p for p in spec.stages()}
    assert list(plans) == ["exploration", "decomposition", "transportation", "handling", "allocation"]
    assert plans["handling"].needs == ("decomposition", "transportation", "exploration")
    # the paper's leaves are the paper's stages, so they evolve the bits (and take the cache keys) of composite-F2's
    assert all(plans[s].node is None for s in ("exploration", "decomposition", "transportation"))
    paper = {p.stage: p for p in ExperimentSpec.make("composite", "F2", "smoke", 5, TINY).stages()}
    assert all(plans[s] == paper[s] for s in ("exploration", "decomposition", "transportation"))
    outcomes = run_experiment(spec, LocalEvaluator())
    top = outcomes["allocation"].champion
    assert top.kind == "composite" and [c.task for c in top.children] == ["exploration", "allocation"]
    handling = top.children[1]
    assert [c.task for c in handling.children] == ["decomposition", "transportation"]
    assert np.array_equal(handling.genome, outcomes["handling"].champion.genome)
    assert np.array_equal(handling.children[1].genome, outcomes["transportation"].champion.genome)
    # the artefact round-trips and drives a swarm on its own, as `simulate` and replays run it
    path = tmp_path / "depth-2.json"
    art.save(top, path)
    world = World(spec.world)
    episode = run_episode(world, controller_from_artefact(art.load(path), world.config.n_robots), 123, 80)
    assert episode.steps_exploration + episode.steps_decomposition + episode.steps_transportation == 30 * 80
    assert outcomes["allocation"].heldout["seeds"] and np.isfinite(outcomes["handling"].heldout["fitness"])


def test_experiment_compare_refuses_documents_it_cannot_compare_in_one_line(tmp_path):
    twice = swarmevo(
        "experiment",
        "compare",
        str(PAPER / "composite-F2.yaml"),
        str(PAPER / "composite-F2.yaml"),
        "--preset",
        "smoke",
        "--out",
        str(tmp_path / "out"),
    )
    assert twice.returncode == 2 and "two documents are named 'composite-F2'" in twice.stderr


def test_a_champion_carries_its_world_and_plays_back_in_it(tmp_path):
    from services.playback.replays import replay
    from services.playback.simulation import EpisodeRequest, simulate
    from worker.controllers import artefact as art

    source = load_source(ROOT / "experiments" / "examples" / "swarm-60.yaml")
    spec = DocumentSpec.make(source, "smoke", 3, {**TINY, "generations": 1})
    single = DocumentSpec.make(
        {**paper_document("single-a", "F2", preset="smoke"), "world": source["world"]},
        "smoke",
        3,
        {**TINY, "generations": 1},
    )
    champion = run_experiment(single, LocalEvaluator())["single-a"].champion
    assert champion.provenance["world"]["n_robots"] == 60 and champion.provenance["world"] == spec.document.world
    path = tmp_path / "single-a-60.json"
    art.save(champion, path)
    result, _ = simulate(EpisodeRequest(seed=9, steps=50, controller=path))
    assert result.steps_exploration + result.steps_decomposition + result.steps_transportation == 0  # a single net
    assert art.evolved_world(art.load(path)).n_robots == 60
    steps, metrics, frames = replay(path.read_text(), 9, 50, 25)
    assert len(frames["frames"][0]["robots"]) == 60  # the replay rebuilt the 60-robot world
    paper = run_experiment(
        ExperimentSpec.make("single-a", "F2", "smoke", 3, {**TINY, "generations": 1}), LocalEvaluator()
    )["single-a"].champion
    assert paper.provenance["world"] == {} and art.evolved_world(paper).n_robots == 30


def test_a_weighted_sum_of_accounting_terms_is_a_fitness_and_f2_is_one():
    from worker.fitness import fitness_function
    from worker.sim.metrics import EpisodeResult

    doc = _composite()
    doc["tree"]["fitness"] = {"sum": {"sum_d_ir": 1.0, "coverage": 0.1, "sum_d_rp": 0.1}}  # F2, written out
    spec = DocumentSpec.make(doc, "smoke", 2, TINY)
    plan = spec.stages()[-1]
    assert plan.fitness == "sum:coverage=0.1,sum_d_ir=1.0,sum_d_rp=0.1" and plan.node is None  # still the paper's tree
    r = EpisodeResult(6000, 3, 1, 41.5, 12, 17.25, 4.5, 0, 0, 1, 2, 3)
    assert fitness_function(plan.fitness)(r) == 0.1 * 41.5 + 1.0 * 17.25 + 0.1 * 4.5
    outcome = run_experiment(spec, LocalEvaluator())["allocation"]
    assert np.isfinite(outcome.heldout["fitness"])


def test_a_leaf_of_its_own_reads_the_inputs_it_names(tmp_path):
    from worker.controllers import artefact as art
    from worker.controllers.swarm import controller_from_artefact
    from worker.episode import run_episode
    from worker.sim.world import World

    doc = _composite()
    scout = {
        "name": "scout",
        "kind": "leaf",
        "task": "exploration",
        "fitness": "F_ex",
        "gripper": "never",
        "network": {"inputs": [f"ir{k}" for k in range(8)], "hidden": 4},
    }
    doc["tree"]["children"][0] = scout
    for leaf in doc["tree"]["children"][1:]:
        leaf["training"]["otherwise"] = "scout"
    spec = DocumentSpec.make(doc, "smoke", 8, TINY)
    plans = {p.stage: p for p in spec.stages()}
    assert plans["scout"].node.inputs == tuple(scout["network"]["inputs"]) and plans["scout"].key >= 64
    assert plans["decomposition"].node.otherwise == "scout"  # trained beside the scout, not the paper's explorer
    outcomes = run_experiment(spec, LocalEvaluator())
    leaf = outcomes["scout"].champion
    assert leaf.task == "exploration" and leaf.inputs == tuple(scout["network"]["inputs"]) and leaf.hidden == 4
    path = tmp_path / "scouting.json"
    art.save(outcomes["allocation"].champion, path)
    loaded = art.load(path)
    assert loaded.children[0].inputs == leaf.inputs
    world = World()
    episode = run_episode(world, controller_from_artefact(loaded, 30), 5, 60)
    assert episode.steps == 60


@pytest.mark.slow
def test_a_paper_document_evolves_a_small_stage_bit_for_bit():
    from services.run.pipeline import run_stage

    overrides = {"generations": 1, "heldout": 1, "mu": 2, "lam": 6, "episodes": 1}  # small's 1500-step episodes
    doc = DocumentSpec.make(load_source(PAPER / "composite-F2.yaml"), "small", 3000, overrides)
    arm = ExperimentSpec.make("composite", "F2", "small", 3000, overrides)
    mine = run_stage(doc, doc.stages()[0], {}, LocalEvaluator())
    theirs = run_stage(arm, arm.stages()[0], {}, LocalEvaluator())
    assert mine.stage == theirs.stage == "exploration"
    assert np.array_equal(mine.champion.genome, theirs.champion.genome) and mine.heldout == theirs.heldout
    assert [r.best for r in mine.history] == [r.best for r in theirs.history]


def test_values_no_document_can_carry_are_one_line():
    with pytest.raises(ConfigError, match="holds a value that cannot be read"):
        source_of("format: swarmevo.experiment/1\nseed: " + "9" * 5000 + "\n")
    doc = _composite()
    doc["world"] = {"arena_height": 1e9}
    with pytest.raises(ConfigError, match="world.arena_height: must be a number of at most 1000"):
        DocumentSpec.make(doc)
    doc["world"] = {
        "bollard_spacing": 0.004,
        "bollard_radius": 0.001,
        "resource_radius": 0.001,
        "robot_radius": 0.001,
        "package_side": 0.01,
    }
    with pytest.raises(ConfigError, match="world.bollard_spacing"):
        DocumentSpec.make(doc)
    dated = yaml.safe_load("2024-01-01: x")
    with pytest.raises(ConfigError):
        DocumentSpec.make({**_composite(), "description": "", **{"name": "ok"}} | {"world": dated})
