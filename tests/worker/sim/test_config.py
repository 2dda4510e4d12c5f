import pytest

from worker.errors import ConfigError, PlacementError
from worker.seeding import generator
from worker.sim.config import WorldConfig, replace_config
from worker.sim.layout import sample_layout


def test_defaults_follow_the_spec():
    c = WorldConfig()
    assert (c.n_robots, c.n_resources, c.n_packages, c.resources_per_package) == (30, 10, 5, 7)
    assert c.dt == 0.02 and c.max_wheel_speed == 5.0 and c.ir_range == 2.0 and c.camera_range == 8.0
    assert c.bollard_ys[0] == 0.5 and c.bollard_ys[-1] == 39.5 and len(c.bollard_ys) == 40
    assert c.gap_between_bollards == pytest.approx(0.8)


@pytest.mark.parametrize(
    "field, value",
    [
        ("n_robots", -1),
        ("n_resources", -3),
        ("n_packages", 2.5),
        ("dt", 0.0),
        ("robot_radius", float("nan")),
        ("package_side", 0.5),  # a package that fits through the entrance
        ("bollard_spacing", 0.6),  # a robot cannot pass
        ("drive_force", 40.0),  # one robot could move a package
        ("package_ground_force", 45.0),  # two robots could not
        ("decomp_center", (58.0, 20.0)),
        ("resource_x", (5.0, 30.0)),
        ("n_robots", 2000),
        ("ir_count", 4),
    ],
)
def test_impossible_config_names_the_field(field, value):
    with pytest.raises(ConfigError) as info:
        WorldConfig(**{field: value})
    assert info.value.field == field
    assert field in str(info.value)


def test_unknown_override_is_named():
    with pytest.raises(ConfigError, match="n_robot"):
        replace_config(WorldConfig(), n_robot=3)


def test_objects_that_cannot_be_placed_raise_placement_error():
    c = WorldConfig(n_packages=40, placement_attempts=2000)
    with pytest.raises(PlacementError) as info:
        sample_layout(c, generator(0))
    assert info.value.field == "n_packages"


def test_field_errors_survive_pickling():
    import pickle

    from worker.errors import ArtefactError

    err = pickle.loads(pickle.dumps(ArtefactError("genome", "too short")))
    assert err.field == "genome" and str(err) == "genome: too short"
