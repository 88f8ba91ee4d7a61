"""ROS map_server maps: round trip, origin and row order, modes, and bad input."""

from __future__ import annotations

import cv2
import numpy as np
import pytest
import yaml

from neural_rmp.sim.maps.floorplan import FREE, OCCUPIED, UNKNOWN, Floorplan, FloorplanError
from neural_rmp.sim.maps.rosmap import read_ros_map, write_ros_map


def sample_plan(rng) -> Floorplan:
    grid = rng.choice([FREE, OCCUPIED, UNKNOWN], size=(37, 53), p=[0.6, 0.3, 0.1])
    return Floorplan(grid, 0.05, (-1.25, 3.5, 0.0), name="sample")


@pytest.mark.parametrize("fmt", ["pgm", "png"])
def test_write_then_read_is_identical(tmp_path, rng, fmt):
    plan = sample_plan(rng)
    path = write_ros_map(plan, tmp_path / "m.yaml", image_format=fmt)
    back = read_ros_map(path)
    np.testing.assert_array_equal(back.grid, plan.grid)
    assert back.resolution == plan.resolution and back.origin == plan.origin
    assert back.name == "m" and str(path) in back.source
    assert sorted(p.name for p in tmp_path.iterdir()) == [f"m.{fmt}", "m.yaml"]


def test_origin_is_the_lower_left_pixel_and_rows_flip(tmp_path):
    # An image with one black pixel in its bottom-left corner and one in its top-right.
    image = np.full((4, 6), 254, dtype=np.uint8)
    image[3, 0] = 0
    image[0, 5] = 0
    cv2.imwrite(str(tmp_path / "m.pgm"), image)
    (tmp_path / "m.yaml").write_text(yaml.safe_dump({
        "image": "m.pgm", "resolution": 0.5, "origin": [10.0, 20.0, 0.0], "negate": 0,
        "occupied_thresh": 0.65, "free_thresh": 0.196}))
    plan = read_ros_map(tmp_path / "m.yaml")
    assert plan.grid[0, 0] == OCCUPIED and plan.grid[3, 5] == OCCUPIED
    assert not plan.is_free(np.array([10.25, 20.25]))  # world (x, y) of the lower-left pixel
    assert not plan.is_free(np.array([12.75, 21.75]))  # the top-right pixel
    assert plan.is_free(np.array([10.75, 20.25]))
    np.testing.assert_allclose(plan.cell_to_world(np.array([0, 0])), [10.25, 20.25])
    np.testing.assert_array_equal(plan.world_to_cell(np.array([12.9, 21.9])), [3, 5])
    assert not plan.is_free(np.array([13.1, 21.0]))  # outside the grid
    assert plan.extent == (10.0, 13.0, 20.0, 22.0)
    assert plan.free_area == pytest.approx(22 * 0.25)


def test_negate_colour_and_modes(tmp_path):
    # negate: white means occupied. A colour PNG is averaged over its channels.
    image = np.zeros((2, 3, 3), dtype=np.uint8)
    image[0, 0] = (255, 255, 255)
    image[1, 2] = (120, 130, 140)  # grey 130: p = 0.51 -> unknown
    cv2.imwrite(str(tmp_path / "c.png"), image)
    meta = {"image": "c.png", "resolution": 0.1, "origin": [0, 0, 0], "negate": 1,
            "occupied_thresh": 0.65, "free_thresh": 0.196}
    (tmp_path / "c.yaml").write_text(yaml.safe_dump(meta))
    plan = read_ros_map(tmp_path / "c.yaml")
    assert plan.grid[1, 0] == OCCUPIED  # image row 0 is the top row
    assert plan.grid[0, 2] == UNKNOWN
    assert plan.grid[0, 0] == FREE
    raw = np.array([[0, 100, 255]], dtype=np.uint8)
    cv2.imwrite(str(tmp_path / "r.pgm"), np.vstack([raw, raw]))
    (tmp_path / "r.yaml").write_text(yaml.safe_dump({**meta, "image": "r.pgm", "mode": "raw"}))
    np.testing.assert_array_equal(read_ros_map(tmp_path / "r.yaml").grid[0],
                                  [FREE, OCCUPIED, UNKNOWN])


@pytest.mark.parametrize("change,message", [
    ({"resolution": None}, "missing key(s) resolution"),
    ({"origin": None}, "missing key(s) origin"),
    ({"image": "nope.pgm"}, "nope.pgm (key image) does not exist"),
    ({"resolution": -0.05}, "key resolution must be > 0"),
    ({"origin": [0, 0]}, "key origin must be [x, y, yaw]"),
    ({"negate": 2}, "key negate must be 0 or 1"),
    ({"free_thresh": 0.9}, "need 0 <= free_thresh <= occupied_thresh"),
    ({"mode": "fancy"}, "key mode must be one of"),
])
def test_bad_map_yaml_is_one_clear_error(tmp_path, rng, change, message):
    path = write_ros_map(sample_plan(rng), tmp_path / "m.yaml")
    meta = yaml.safe_load(path.read_text())
    for key, value in change.items():
        if value is None:
            del meta[key]
        else:
            meta[key] = value
    path.write_text(yaml.safe_dump(meta))
    with pytest.raises(FloorplanError) as info:
        read_ros_map(path)
    assert str(path) in str(info.value) and message in str(info.value)


def test_unreadable_files(tmp_path):
    with pytest.raises(FloorplanError, match="does not exist"):
        read_ros_map(tmp_path / "none.yaml")
    (tmp_path / "bad.yaml").write_text("image: [unclosed")
    with pytest.raises(FloorplanError, match="not valid YAML"):
        read_ros_map(tmp_path / "bad.yaml")
    (tmp_path / "junk.pgm").write_bytes(b"not an image")
    (tmp_path / "j.yaml").write_text(yaml.safe_dump({
        "image": "junk.pgm", "resolution": 0.05, "origin": [0, 0, 0], "negate": 0,
        "occupied_thresh": 0.65, "free_thresh": 0.196}))
    with pytest.raises(FloorplanError, match="could not be decoded"):
        read_ros_map(tmp_path / "j.yaml")


def test_floorplan_validation():
    with pytest.raises(FloorplanError, match="grid values"):
        Floorplan(np.full((3, 3), 7), 0.05)
    with pytest.raises(FloorplanError, match="resolution must be > 0"):
        Floorplan(np.zeros((3, 3)), 0.0)
    with pytest.raises(FloorplanError, match="2-D"):
        Floorplan(np.zeros(5), 0.05)


def test_rotated_origin_transforms_round_trip(rng):
    plan = Floorplan(np.zeros((10, 10)), 0.1, (1.0, 2.0, 0.3))
    cells = rng.integers(0, 10, size=(20, 2))
    np.testing.assert_array_equal(plan.world_to_cell(plan.cell_to_world(cells)), cells)
