"""Configs: every docs/reference.md parameter is a key with its value; bad values fail at load."""

from __future__ import annotations

import numpy as np
import pytest

from neural_rmp.config import ConfigError, compose
from neural_rmp.rmp import Expert, ExpertParams, Vehicle


def test_minirccar_and_reference_expert_values():
    expert = Expert.from_config(compose("main", ["expert=reference"]))
    v, p = expert.vehicle, expert.params
    assert (v.wheelbase, v.steering_limit, v.steering_rate_limit, v.speed_cap) == \
        (0.16, 0.36, 3.2, None)
    assert v.laser_mount == (0.08, 0.0)
    assert v.radius == pytest.approx(0.18)
    assert v.points.shape == (12, 2)
    np.testing.assert_allclose(v.points[[0, 1, 6, 11]], [[0.18, 0], [0.13, 0.08], [-0.13, 0],
                                                         [0.13, -0.08]])
    assert v.goal_mask.nonzero()[0].tolist() == [0, 1, 11]
    assert v.obstacle_mask.nonzero()[0].tolist() == [0, 1, 2, 3, 4, 8, 9, 10, 11]
    assert v.obstacle_gain.tolist() == [25.0] + [1.0] * 11
    assert v.accel_gain[[0, 1, 11]].tolist() == [0.5, 3.0, 3.0]
    assert (v.obstacle_repel_gain, v.head_gain, v.head_damping) == (0.2, 1.5, 5.0)
    assert p == ExpertParams()  # the dataclass defaults are the authors' values too
    assert p.jacobian == "reference"


def test_rccar_values():
    v = Expert.from_config(compose("main", ["vehicle=rccar"])).vehicle
    assert v.wheelbase == 0.32 and v.laser_mount == (0.16, 0.0)
    assert v.points[:, 0].min() == -0.26 and v.points[:, 0].max() == 0.36
    assert np.abs(v.points[:, 1]).max() == 0.165
    assert v.radius == pytest.approx(0.36)
    assert v.accel_gain[[1, 11]].tolist() == [2.5, 2.5]
    assert (v.obstacle_repel_gain, v.head_gain, v.head_damping) == (0.16, 1.8, 10.0)


def test_default_expert_composes_from_reference():
    cfg = compose("main", [])
    assert cfg.expert.name == "default"
    assert cfg.vehicle.name == "minirccar"
    default = ExpertParams.from_config(cfg.expert)
    reference = ExpertParams.from_config(compose("main", ["expert=reference"]).expert)
    # Inherited unchanged from reference.yaml ...
    assert (default.goal_epsilon, default.obstacle_metric_decay, default.jacobian) == \
        (reference.goal_epsilon, reference.obstacle_metric_decay, reference.jacobian)
    # ... overridden in default.yaml: a quicker goal pull at the same terminal speed α/β.
    assert default.goal_attraction_gain > reference.goal_attraction_gain
    assert default.goal_attraction_gain / default.goal_damping == pytest.approx(
        reference.goal_attraction_gain / reference.goal_damping)
    assert reference.reverse_speed_limit is None and default.reverse_speed_limit > 0


@pytest.mark.parametrize("override,key", [
    ("vehicle.steering_limit=0", "vehicle.steering_limit"),
    ("vehicle.steering_limit=-0.3", "vehicle.steering_limit"),
    ("vehicle.wheelbase=-1", "vehicle.wheelbase"),
    ("vehicle.gains.obstacle_repel_gain=-0.2", "vehicle.gains.obstacle_repel_gain"),
    ("vehicle.speed_cap=0", "vehicle.speed_cap"),
    ("vehicle.control_points.3=[0.0,0.08,true]", "vehicle.control_points[3]"),
    ("vehicle.control_points.0=[0.18,0.0,true,true,-25.0,0.5]", "vehicle.control_points[0]"),
    ("vehicle.control_points=[[0,0,1,1,1,1]]", "vehicle.control_points"),
    ("vehicle.laser_mount=[0.08]", "vehicle.laser_mount"),
    ("vehicle.head_index=12", "vehicle.head_index"),
    ("expert.goal_damping=-0.2", "expert.goal_damping"),
    ("expert.goal_attraction_gain=abc", "expert.goal_attraction_gain"),
    ("expert.jacobian=wrong", "expert.jacobian"),
    ("expert.rcond=0", "expert.rcond"),
    ("~expert.obstacle_damping", "expert.obstacle_damping"),
    ("+expert.extra_rmps.x={_target_:neural_rmp.rmp.leaves.SpeedLimitRMP,points:[0,12],"
     "max_speed:0.5}", "expert.extra_rmps.x.points"),
    ("+expert.extra_rmps.x={_target_:neural_rmp.rmp.leaves.SpeedLimitRMP,points:[0],"
     "max_speed:-1}", "expert.extra_rmps.x"),
    ("+expert.extra_rmps.x={_target_:no.such.Leaf,points:[0]}", "expert.extra_rmps.x"),
    ("+expert.extra_rmps.x={_target_:collections.OrderedDict}", "expert.extra_rmps.x"),
    ("+expert.extra_rmps.x={points:[0]}", "expert.extra_rmps.x"),
])
def test_invalid_values_fail_at_load_naming_the_key(override, key):
    cfg = compose("main", [override])
    with pytest.raises(ConfigError) as info:
        Expert.from_config(cfg)
    message = str(info.value)
    assert f"config key {key} " in message
    assert ".yaml" in message  # names the file


def test_vehicle_from_plain_mapping_names_origin():
    with pytest.raises(ConfigError, match=r"vehicle.control_points is missing \(in my.yaml"):
        Vehicle.from_config({"name": "x"}, origin="my.yaml")


def test_an_expert_config_saved_before_the_closing_metric_still_builds():
    """A checkpoint's or exported model's expert node from before obstacle_closing_floor/speed
    existed builds with the paper's metric (floor 1: the behaviour it was made with); any other
    missing key is still one clear error."""
    from omegaconf import OmegaConf

    from neural_rmp.agents.behaviour import ExpertBehaviour
    from neural_rmp.rmp.expert_params import ExpertParams

    node = OmegaConf.to_container(compose("main", ["expert=building"]).expert)
    old = {k: v for k, v in node.items() if not k.startswith("obstacle_closing_")}
    params = ExpertParams.from_config(old)
    assert params.obstacle_closing_floor == 1.0
    assert ExpertBehaviour.from_config(old).brake_guard == 1.0
    assert ExpertParams.from_config(node).obstacle_closing_floor == 0.2
    del old["goal_damping"]
    with pytest.raises(ConfigError, match=r"expert\.goal_damping is missing"):
        ExpertParams.from_config(old)


@pytest.mark.parametrize("overrides, head, base", [
    ([], "rmp", "rmp"),
    (["model=rmp", "model.net.rmp_form=obstacle"], "rmp_obstacle", "rmp"),
    (["model=rmp_obstacle"], "rmp_obstacle", "rmp_obstacle"),
    (["model=depth", "model.net.depth_sector=all"], "depth_all", "depth"),
    (["model=depth_all"], "depth_all", "depth_all"),
    (["model=controls", "model.net.depth_sector=all"], "controls", "controls"),  # depth only
])
def test_the_head_is_read_the_same_from_a_composed_or_saved_config(overrides, head, base):
    """The composed config, the plain mapping an exported model stores, and a saved config from
    before the variant keys existed all name the same head (the old one the base head); the
    older spellings (rmp_form, depth_sector) map onto the heads."""
    from omegaconf import OmegaConf

    from neural_rmp import heads

    cfg = compose("train", overrides)
    plain = {"model": OmegaConf.to_container(cfg.model, resolve=True)}
    assert heads.from_config(cfg).name == head
    assert heads.from_config(plain).name == head
    assert heads.from_file(base, plain).name == head  # an exported file names its head so
    for key in ("rmp_form", "depth_sector"):
        plain["model"]["net"].pop(key, None)
    assert heads.from_config(plain).name == base


def test_an_unknown_head_or_variant_is_one_config_error():
    from neural_rmp import heads

    with pytest.raises(ConfigError, match=r"unknown head 'radar'; registered heads: rmp, "
                                          r"rmp_obstacle, depth, depth_all, controls"):
        heads.from_config(compose("train", ["model.net.head=radar"]))
    with pytest.raises(ConfigError, match=r"model.net.rmp_form must be one of full, obstacle"):
        heads.from_config(compose("train", ["model.net.rmp_form=half"]))
