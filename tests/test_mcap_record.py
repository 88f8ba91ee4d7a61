"""evaluate.py record=mcap: each recorded episode as a ROS 2 bag in MCAP storage, read back
with rosbags (as ros2 bag play would) and with the mcap library (as Foxglove reads the file)."""

from __future__ import annotations

import json

import cv2
import numpy as np
import pytest
from rosbags.rosbag2 import Reader

from neural_rmp.config import ConfigError, compose
from neural_rmp.eval.closed_loop import evaluate
from neural_rmp.ros2.messages import typestore
from neural_rmp.sim.spaces import resolve_spaces
from neural_rmp.viz.mcap_episode import TOPICS


def test_record_mcap_writes_the_episode_as_a_bag_foxglove_reads(checkpoints, tmp_path):
    out = tmp_path / "eval"
    cfg = compose("evaluate", ["agent=rmp", f"ckpt={checkpoints['rmp']}", "spaces=[home_h1]",
                               "episodes=1", "rollout.max_steps=25", "plot_episodes=0",
                               "record=mcap", "n_jobs=1", f"output_dir={out}"])
    metrics = evaluate(cfg)
    steps = round(metrics["spaces"]["home_h1"]["rows"][0]["time_s"] / 0.1)
    bag = out / "episode_home_h1_0"
    assert not list(out.glob("*.mp4"))  # record=mcap alone: no film
    store = typestore()
    with Reader(bag) as reader:
        counts = {c.topic: c.msgcount for c in reader.connections}
        assert set(counts) == set(TOPICS)
        messages = {}
        for conn, stamp, raw in reader.messages():
            messages.setdefault(conn.topic, []).append(
                (stamp, store.deserialize_cdr(raw, conn.msgtype)))
    assert counts["/map"] == counts["/plan"] == 1 and counts["/tf"] == steps
    for topic in ("/odom", "/scan", "/camera/image/compressed", "/drive", "/rmp/predicted",
                  "/rmp/expert"):
        assert counts[topic] == steps, topic
    stamps = np.array([s for s, _ in messages["/tf"]]) / 1e9
    np.testing.assert_allclose(np.diff(stamps), 0.1, atol=1e-6)  # simulated time, dt apart

    # the map is the space's grid; the car starts where the episode does
    [space] = resolve_spaces(["home_h1"])
    grid = messages["/map"][0][1]
    assert (grid.info.width, grid.info.height) == space.floorplan.grid.shape[::-1]
    np.testing.assert_array_equal(grid.data.reshape(space.floorplan.grid.shape),
                                  space.floorplan.grid)
    origin = grid.info.origin.position
    assert (origin.x, origin.y) == pytest.approx(space.floorplan.origin[:2], abs=1e-12)
    assert grid.info.resolution == pytest.approx(space.floorplan.resolution)
    first = messages["/tf"][0][1].transforms[0].transform
    start = json.loads((out / "metrics.json").read_text())["spaces"]["home_h1"]["rows"][0]
    assert first.translation.x == pytest.approx(start["start"][0], abs=1e-3)
    assert first.translation.y == pytest.approx(start["start"][1], abs=1e-3)
    # the scan is the rollout's: the laser cast again at the recorded first pose
    from neural_rmp.rmp import CarState
    from neural_rmp.scene import Scene

    scan = messages["/scan"][0][1]
    assert len(scan.ranges) == 50 and scan.angle_min == pytest.approx(np.deg2rad(-120))
    yaw = 2 * np.arctan2(first.rotation.z, first.rotation.w)
    with Scene.from_config(cfg, space).open() as world:
        cast = world.laser.ranges(CarState.at_rest(np.array([first.translation.x]),
                                                   np.array([first.translation.y]),
                                                   np.array([yaw])))
    np.testing.assert_allclose(scan.ranges, cast[0], rtol=1e-6, atol=1e-5)
    # the camera and the RMPs: the trained camera, 12 control points
    image = cv2.imdecode(messages["/camera/image/compressed"][0][1].data, cv2.IMREAD_COLOR)
    assert image.shape[2] == 3 and image.shape[0] == 64
    for topic in ("/rmp/predicted", "/rmp/expert"):
        markers = messages[topic][0][1].markers
        assert sorted({m.ns for m in markers}) == [f"{topic[5:]}/accel", f"{topic[5:]}/metric"]
        assert len(markers) == 24
        assert all(m.scale.x > 0 and m.scale.y > 0 for m in markers if m.type == 3)
    drive = messages["/drive"][3][1].drive
    assert np.isfinite(drive.acceleration) and np.isfinite(drive.steering_angle_velocity)

    # a standalone MCAP file with the ROS 2 schemas, as Foxglove opens it
    from mcap.reader import make_reader

    [mcap_file] = bag.glob("*.mcap")
    with open(mcap_file, "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        schemas = {s.name for s in summary.schemas.values()}
        channels = {c.topic for c in summary.channels.values()}
        per_channel = {summary.channels[k].topic: n for k, n in
                       summary.statistics.channel_message_counts.items()}
    assert channels == set(TOPICS) and per_channel == counts
    assert {"visualization_msgs/msg/MarkerArray", "nav_msgs/msg/OccupancyGrid",
            "tf2_msgs/msg/TFMessage"} <= schemas


def test_record_must_name_a_format():
    with pytest.raises(ConfigError, match="config key record must be one of mp4, mcap, both"):
        evaluate(compose("evaluate", ["record=avi", "output_dir=/tmp/unused"]))
