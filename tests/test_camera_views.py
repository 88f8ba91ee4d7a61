"""Camera views side by side (``data.camera.views``): rendering, the shared backbone, two-view
shards through training, export and the car's runtime, and the errors for a wrong camera."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from omegaconf import open_dict

from neural_rmp.camera_views import camera_image_shape, view_yaws
from neural_rmp.config import ConfigError, compose
from neural_rmp.data.dataset import dataset_from_config
from neural_rmp.data.generate import generate
from neural_rmp.data.shards import ShardError
from neural_rmp.models.network import NavigationNet
from neural_rmp.sim.spaces import registry
from neural_rmp.sim.world.sensors import Camera, CameraParams
from neural_rmp.sim.world.world import World

TWO_VIEWS = "data.camera.views=[front,rear]"


def test_the_rear_view_is_what_the_front_view_sees_with_the_car_turned_round():
    """Every view looks from the one mount: the rear view is the front view of a car turned
    round about that mount point (and the left view of one turned a quarter)."""
    space = registry()["home_01"]
    free = space.floorplan.cell_to_world(np.argwhere(space.floorplan.grid == 0))
    x, y = free[len(free) // 3]
    theta = 0.4
    params = CameraParams()
    eye = np.array([x, y]) + params.mount_x * np.array([np.cos(theta), np.sin(theta)])

    def car_at(heading: float) -> tuple[float, float, float]:
        """The pose of a car heading ``heading`` whose camera mount is at ``eye``."""
        back = eye - params.mount_x * np.array([np.cos(heading), np.sin(heading)])
        return float(back[0]), float(back[1]), heading

    with World.from_space(space) as world:
        both = Camera(world, CameraParams(views=("front", "rear"))).render(x, y, theta)
        front = Camera(world, params)
        ahead, behind = front.render(x, y, theta), front.render(*car_at(theta + np.pi))
        left = Camera(world, CameraParams(views=("left",))).render(x, y, theta)
        turned = front.render(*car_at(theta + np.pi / 2))
    assert both.shape == (64, 128, 3)
    np.testing.assert_array_equal(both[:, :64], ahead)
    np.testing.assert_array_equal(both[:, 64:], behind)
    assert not np.array_equal(ahead, behind)
    np.testing.assert_array_equal(left, turned)


def test_views_are_named_or_given_in_degrees_and_an_unknown_one_is_an_error():
    assert view_yaws(["front", "rear", 45]) == (0.0, 180.0, 45.0)
    assert camera_image_shape({"height": 64, "width": 64, "views": ["front", "rear"]}) == \
        (64, 128, 3)
    assert camera_image_shape({"height": 48, "width": 64}) == (48, 64, 3)
    with pytest.raises(ValueError, match="'up' must be one of front, left, rear, right"):
        CameraParams(views=("front", "up"))
    with pytest.raises(ConfigError, match=r"data\.camera"):
        generate(compose("generate", ["data=tiny", "data.camera.views=[front,up]"]))


def test_one_backbone_is_shared_over_the_views_and_their_order_matters():
    torch.manual_seed(0)
    net = NavigationNet("controls", views=2).eval()
    a, b = torch.rand(2, 3, 64, 64), torch.rand(2, 3, 64, 64)
    with torch.no_grad():
        joint = net.image_features(torch.cat((a, b), dim=-1))
        apart = torch.cat((net.backbone(a), net.backbone(b)), dim=-1)
        torch.testing.assert_close(joint, apart)
        swapped = net.image_features(torch.cat((b, a), dim=-1))
    assert not torch.allclose(joint, swapped)
    assert net.project.in_features == 2 * 512  # both views' features, then the 512 projection
    with pytest.raises(ValueError, match="does not split into 3 views"):
        NavigationNet("controls", views=3).image_features(torch.rand(1, 3, 64, 64))


@pytest.fixture(scope="module")
def two_view_run(tmp_path_factory):
    """Two-view smoke data and a one-epoch rmp network trained on it."""
    from neural_rmp.training.run import train

    root = tmp_path_factory.mktemp("views")
    data = [f"data.dir={root / 'data'}", TWO_VIEWS]
    generate(compose("train", ["experiment=smoke", *data]))
    cfg = compose("train", ["experiment=smoke", "model=rmp", *data, "trainer.max_epochs=1",
                            "dagger=off", f"paths.runs_dir={root / 'runs'}"])
    with open_dict(cfg):
        cfg.output_dir = str(root / "runs" / "rmp")
    _, objects = train(cfg)
    return root, objects["checkpoints"] / "last.ckpt"


def test_two_view_shards_train_and_a_wrong_camera_is_one_clear_error(two_view_run):
    root, ckpt = two_view_run
    cfg = compose("train", ["experiment=smoke", f"data.dir={root / 'data'}", TWO_VIEWS])
    dataset = dataset_from_config(cfg, augment=False)
    assert dataset.read([0])["images"].shape == (1, 64, 128, 3)
    assert ckpt.is_file()
    one_view = compose("train", ["experiment=smoke", f"data.dir={root / 'data'}"])
    with pytest.raises(ShardError, match=r"images are \[64, 128, 3\] but data.camera"):
        dataset_from_config(one_view, augment=False)
    with pytest.raises(ShardError, match="holds images"):  # generating into it with one view
        generate(one_view)


def test_a_two_view_network_exports_and_the_runtime_takes_both_views(two_view_run, tmp_path):
    from neural_rmp.deploy.export import export
    from neural_rmp.runtime.controller import Controller

    _, ckpt = two_view_run
    cfg = compose("export", [f"ckpt={ckpt}", f"out={tmp_path / 'model.onnx'}",
                             "tensorrt.build=off"])
    with open_dict(cfg):
        cfg.output_dir = str(tmp_path)
    summary = export(cfg)
    assert summary["parity_ok"] and summary["parity"]["frames"] > 10
    assert summary["parity"]["controls_max_abs"] <= 1e-4
    ctl = Controller.from_file(tmp_path / "model.onnx", rate_hz=10.0)
    assert list(ctl.camera["views"]) == ["front", "rear"]
    space = registry()["home_h1"]
    free = space.floorplan.cell_to_world(np.argwhere(space.floorplan.grid == 0))
    x, y = free[len(free) // 2]
    with World.from_space(space) as world:
        image = Camera(world, CameraParams(**ctl.camera)).render(x, y, 0.0)
    speed, steering = ctl.step(image, 0.0, 0.0, 0.0, np.array([1.5, 0.0]))
    assert np.isfinite([speed, steering]).all()
    assert ctl.check_inputs(image[:, :64], 0.0, 0.0, 0.0, np.array([1.5, 0.0]), None, 0.0) \
        == "input: camera image is uint8[64, 64, 3], expected uint8[64, 128, 3]"
