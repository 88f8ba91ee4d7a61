"""ROS bags of a real drive (written here with rosbags, in both ROS 2 storage formats) into the log
format and expert-labelled shards, then fine-tuning; broken bags are one clear error."""

from __future__ import annotations

import math
import subprocess
import sys
from pathlib import Path

import cv2
import numpy as np
import pytest
from omegaconf import open_dict
from rosbags.rosbag2 import StoragePlugin, Writer

from neural_rmp.config import compose
from neural_rmp.data.bags import BagTopics, import_bag, typestore
from neural_rmp.data.logs import LogError, read_log
from neural_rmp.data.shards import check_shard, read_manifest
from neural_rmp.sim.world.sensors import LaserParams
from neural_rmp.training.run import train

ROOT = Path(__file__).resolve().parents[1]
STORE = typestore()
SPEED = 0.5  # m/s, straight along world x
FRAMES = 30  # at 10 Hz


def msg(name: str, **fields):
    return STORE.types[name](**fields)


def header(t: float, frame: str = "base_link"):
    return msg("std_msgs/msg/Header", stamp=msg("builtin_interfaces/msg/Time", sec=int(t),
                                                 nanosec=round((t % 1) * 1e9)),
               frame_id=frame)


def picture(t: float, h: int = 48, w: int = 64) -> np.ndarray:
    """An RGB test image: a red left half, a blue right half, brightness moving with t."""
    image = np.zeros((h, w, 3), np.uint8)
    image[:, : w // 2, 0] = 200
    image[:, w // 2:, 2] = 120 + int(50 * math.sin(t))
    return image


def raw_image(t: float, encoding: str = "rgb8"):
    rgb = picture(t)
    pixels = rgb[..., ::-1] if encoding == "bgr8" else rgb
    h, w, _ = pixels.shape
    return msg("sensor_msgs/msg/Image", header=header(t), height=h, width=w, encoding=encoding,
               is_bigendian=0, step=w * 3, data=np.ascontiguousarray(pixels).reshape(-1))


def jpeg_image(t: float, data: np.ndarray | None = None):
    if data is None:
        _, encoded = cv2.imencode(".jpg", picture(t)[..., ::-1])
        data = encoded.reshape(-1)
    return msg("sensor_msgs/msg/CompressedImage", header=header(t), format="jpeg", data=data)


def scan_range(bearing: np.ndarray) -> np.ndarray:
    return 2.0 + np.cos(bearing)


def laser_scan(t: float, beams: int, angle_min: float, increment: float):
    bearings = angle_min + increment * np.arange(beams)
    ranges = scan_range(bearings).astype(np.float32)
    blind = np.abs(np.angle(np.exp(1j * (bearings - math.radians(90))))) < math.radians(12)
    ranges[blind] = np.inf  # nothing returned there
    ranges[::17] = np.nan  # dropouts
    return msg("sensor_msgs/msg/LaserScan", header=header(t, "laser"), angle_min=angle_min,
               angle_max=float(bearings[-1]), angle_increment=increment, time_increment=0.0,
               scan_time=0.1, range_min=0.05, range_max=30.0, ranges=ranges,
               intensities=np.zeros(0, np.float32))


def odometry(t: float):
    point = msg("geometry_msgs/msg/Point", x=SPEED * t, y=0.0, z=0.0)
    quat = msg("geometry_msgs/msg/Quaternion", x=0.0, y=0.0, z=0.0, w=1.0)
    pose = msg("geometry_msgs/msg/PoseWithCovariance",
               pose=msg("geometry_msgs/msg/Pose", position=point, orientation=quat),
               covariance=np.zeros(36))
    vec = "geometry_msgs/msg/Vector3"
    twist = msg("geometry_msgs/msg/TwistWithCovariance",
                twist=msg("geometry_msgs/msg/Twist", linear=msg(vec, x=SPEED, y=0.0, z=0.0),
                          angular=msg(vec, x=0.0, y=0.0, z=0.1)), covariance=np.zeros(36))
    return msg("nav_msgs/msg/Odometry", header=header(t, "odom"), child_frame_id="base_link",
               pose=pose, twist=twist)


def ackermann(t: float, steering: float):
    drive = msg("ackermann_msgs/msg/AckermannDrive", steering_angle=steering,
                steering_angle_velocity=0.0, speed=SPEED, acceleration=0.0, jerk=0.0)
    return msg("ackermann_msgs/msg/AckermannDriveStamped", header=header(t), drive=drive)


def twist_command(speed: float, omega: float):
    vec = "geometry_msgs/msg/Vector3"
    return msg("geometry_msgs/msg/Twist", linear=msg(vec, x=speed, y=0.0, z=0.0),
               angular=msg(vec, x=0.0, y=0.0, z=omega))


def pose_stamped(t: float, x: float, y: float):
    point = msg("geometry_msgs/msg/Point", x=x, y=y, z=0.0)
    quat = msg("geometry_msgs/msg/Quaternion", x=0.0, y=0.0, z=0.0, w=1.0)
    return msg("geometry_msgs/msg/PoseStamped", header=header(t, "map"),
               pose=msg("geometry_msgs/msg/Pose", position=point, orientation=quat))


def straight_path(t: float):
    return msg("nav_msgs/msg/Path", header=header(t, "map"),
               poses=[pose_stamped(t, x, 0.0) for x in np.arange(0.0, 20.0, 0.25)])


def write_bag(path: Path, storage: StoragePlugin, streams: dict[str, tuple[str, list]]) -> Path:
    """A ROS 2 bag of ``streams``: topic -> (message type, [(time s, message), ...])."""
    with Writer(path, version=9, storage_plugin=storage) as writer:
        for topic, (msgtype, messages) in streams.items():
            connection = writer.add_connection(topic, msgtype, typestore=STORE)
            for t, message in messages:
                writer.write(connection, int(t * 1e9),
                             STORE.serialize_cdr(message, msgtype))
    return path


TIMES = [1.0 + 0.1 * k for k in range(FRAMES)]


def ackermann_bag(path: Path, storage: StoragePlugin = StoragePlugin.SQLITE3,
                  drop_odom: bool = False) -> Path:
    """One raw rgb8 camera, a 360-beam full-circle scan, odometry, Ackermann commands, a path;
    the odometry silent for 0.5 s from t = 2 s."""
    odom = [(t, odometry(t)) for t in TIMES if not 2.0 <= t < 2.5]
    streams = {
        "/camera/image_raw": ("sensor_msgs/msg/Image", [(t, raw_image(t)) for t in TIMES]),
        "/scan": ("sensor_msgs/msg/LaserScan",
                  [(t, laser_scan(t, 360, -math.pi, math.radians(1.0))) for t in TIMES]),
        "/drive": ("ackermann_msgs/msg/AckermannDriveStamped",
                   [(t - 0.01, ackermann(t - 0.01, 0.1)) for t in TIMES]),
        "/plan": ("nav_msgs/msg/Path", [(TIMES[0], straight_path(TIMES[0]))]),
    }
    if not drop_odom:
        streams["/odom"] = ("nav_msgs/msg/Odometry", odom)
    return write_bag(path, storage, streams)


def import_cfg(*more: str):
    return compose("train", ["experiment=finetune", "init_from=unused",
                             "expert.rear_sensing=memory", *more])


@pytest.mark.parametrize("storage", [StoragePlugin.SQLITE3, StoragePlugin.MCAP])
def test_a_bag_imports_into_a_log_with_the_configured_sensors(tmp_path, storage):
    bag = ackermann_bag(tmp_path / f"drive_{storage.name.lower()}", storage)
    cfg = import_cfg(f"data.dir={tmp_path / 'out'}")
    topics = BagTopics(path="/plan")
    log, dropped = import_bag(bag, cfg, tmp_path / "out", topics)
    data = read_log(log)
    assert dropped == {"/odom": 5}  # 2.0, 2.1, ..., 2.4 s had no odometry within 50 ms
    assert len(data["images"]) == FRAMES - 5 and data["dt"] == pytest.approx(0.1)
    assert data["images"].shape[1:] == (64, 64, 3)
    image = data["images"][0].astype(int)  # red on the left, blue on the right, resized
    assert image[:, :28, 0].mean() > 180 and image[:, 36:, 2].mean() > 100
    assert image[:, :28, 2].mean() < 20
    laser = LaserParams(**cfg.laser)
    scan = data["scan"][0]
    seen = np.abs(np.angle(np.exp(1j * (laser.angles - math.radians(90))))) > math.radians(16)
    np.testing.assert_allclose(scan[seen], scan_range(laser.angles[seen]), atol=0.05)
    blind = np.abs(np.angle(np.exp(1j * (laser.angles - math.radians(90))))) < math.radians(9)
    assert blind.any() and (scan[blind] == laser.max_range).all()
    np.testing.assert_allclose(data["steering"], 0.1, atol=1e-6)
    np.testing.assert_allclose(data["speed"], SPEED)
    np.testing.assert_allclose(data["yaw_rate"], 0.1, atol=1e-6)
    # the straight path's point planner.lookahead m ahead, in the robot frame
    lookahead = float(cfg.planner.lookahead)
    np.testing.assert_allclose(data["waypoint"], [[lookahead, 0.0]] * len(data["waypoint"]),
                               atol=0.26)
    np.testing.assert_allclose(data["pose"][:, 0], SPEED * np.array(
        [t for t in TIMES if not 2.0 <= t < 2.5]), atol=1e-6)
    manifest = read_manifest(tmp_path / "out")
    (record,) = manifest.values()
    assert check_shard(tmp_path / "out" / record.file, record) == FRAMES - 5


def test_two_cameras_a_clockwise_scan_twist_commands_and_a_goal(tmp_path):
    """A compressed JPEG front camera and a bgr8 rear camera as the two views, a clockwise
    200° scan of 401 beams, a Twist command (the steering through the kinematics, held while
    the car stands) and a goal pose."""
    times = TIMES[:12]
    wheelbase = float(compose("train", []).vehicle.wheelbase)
    commands = [(t, twist_command(SPEED if k < 8 else 0.0, 0.2 if k < 8 else 0.0))
                for k, t in enumerate(times)]
    bag = write_bag(tmp_path / "two_views", StoragePlugin.MCAP, {
        "/front/compressed": ("sensor_msgs/msg/CompressedImage",
                              [(t, jpeg_image(t)) for t in times]),
        "/rear/image": ("sensor_msgs/msg/Image", [(t, raw_image(t, "bgr8")) for t in times]),
        "/scan": ("sensor_msgs/msg/LaserScan",
                  [(t, laser_scan(t, 401, math.radians(100), -math.radians(0.5)))
                   for t in times]),
        "/odom": ("nav_msgs/msg/Odometry", [(t, odometry(t)) for t in times]),
        "/cmd_vel": ("geometry_msgs/msg/Twist", commands),
        "/goal_pose": ("geometry_msgs/msg/PoseStamped", [(times[0], pose_stamped(times[0],
                                                                                 10.0, 2.0))]),
    })
    cfg = import_cfg("data.camera.views=[front,rear]", f"data.dir={tmp_path / 'out'}")
    topics = BagTopics(cameras=("/front/compressed", "/rear/image"), drive=None,
                       twist="/cmd_vel", path=None, goal="/goal_pose")
    log, dropped = import_bag(bag, cfg, tmp_path / "out", topics)
    data = read_log(log)
    assert not dropped and len(data["images"]) == len(times)
    assert data["images"].shape[1:] == (64, 128, 3)
    for view in (data["images"][0][:, :64].astype(int), data["images"][0][:, 64:].astype(int)):
        assert view[:, :28, 0].mean() > 170 and view[:, :28, 2].mean() < 30  # RGB, not BGR
    laser = LaserParams(**cfg.laser)
    seen = np.abs(np.angle(np.exp(1j * (laser.angles - math.radians(90))))) > math.radians(16)
    inside = seen & (np.abs(laser.angles) < math.radians(97))
    np.testing.assert_allclose(data["scan"][0][inside], scan_range(laser.angles[inside]),
                               atol=0.05)
    outside = np.abs(laser.angles) > math.radians(103)  # the scan's 200° do not reach
    assert outside.any() and (data["scan"][0][outside] == laser.max_range).all()
    expected = math.atan(wheelbase * 0.2 / SPEED)
    np.testing.assert_allclose(data["steering"][:8], expected, atol=1e-6)
    np.testing.assert_allclose(data["steering"][8:], expected, atol=1e-6)  # held when still
    x = SPEED * np.asarray(times)
    np.testing.assert_allclose(data["waypoint"], np.stack([10.0 - x, np.full_like(x, 2.0)], 1),
                               atol=1e-6)


def test_fine_tuning_on_an_imported_bag(tmp_path, checkpoints):
    out = tmp_path / "finetune"
    cfg = import_cfg(f"data.dir={out}")
    import_bag(ackermann_bag(tmp_path / "drive"), cfg, out)
    tune = compose("train", ["experiment=finetune", "expert.rear_sensing=memory",
                             f"init_from={checkpoints['rmp']}", f"data.dir={out}",
                             f"paths.runs_dir={tmp_path / 'runs'}", "trainer.max_epochs=1",
                             "data.loader.num_workers=0", "data.loader.val_fraction=0.0",
                             "callbacks.closed_loop.enabled=false"])
    with open_dict(tune):
        tune.output_dir = str(tmp_path / "runs" / "tuned")
    metrics, objects = train(tune)
    assert objects["trainer"].global_step > 0 and np.isfinite(metrics["train/loss_epoch"])
    assert objects["module"].net.stats_ready  # the checkpoint's normalisation, kept


def test_broken_bags_are_one_clear_error_and_write_nothing(tmp_path):
    cfg = import_cfg()
    no_odom = ackermann_bag(tmp_path / "no_odom", drop_odom=True)
    with pytest.raises(LogError, match=r"no_odom: no /odom topic; the bag has: /camera/image_raw "
                                       r"\[Image\], /drive \[AckermannDriveStamped\]"):
        import_bag(no_odom, cfg, tmp_path / "out")
    garbage = np.frombuffer(b"not a jpeg at all", np.uint8)
    corrupt = write_bag(tmp_path / "corrupt", StoragePlugin.SQLITE3, {
        "/camera/image_raw": ("sensor_msgs/msg/CompressedImage",
                              [(t, jpeg_image(t, garbage)) for t in TIMES[:3]]),
        "/scan": ("sensor_msgs/msg/LaserScan",
                  [(t, laser_scan(t, 360, -math.pi, math.radians(1.0))) for t in TIMES[:3]]),
        "/odom": ("nav_msgs/msg/Odometry", [(t, odometry(t)) for t in TIMES[:3]]),
        "/drive": ("ackermann_msgs/msg/AckermannDriveStamped",
                   [(t, ackermann(t, 0.0)) for t in TIMES[:3]]),
        "/plan": ("nav_msgs/msg/Path", [(TIMES[0], straight_path(TIMES[0]))])})
    with pytest.raises(LogError, match=r"corrupt: /camera/image_raw at 1\.000 s: a jpeg image "
                                       r"that cannot be decoded"):
        import_bag(corrupt, cfg, tmp_path / "out")
    (tmp_path / "not_a_bag.db3").write_bytes(b"\x00" * 100)
    with pytest.raises(LogError, match=r"not_a_bag\.db3: not a readable ROS bag"):
        import_bag(tmp_path / "not_a_bag.db3", cfg, tmp_path / "out")
    assert not (tmp_path / "out").exists()
    done = subprocess.run([sys.executable, "-m", "neural_rmp.data.bags", "import-bag",
                           str(no_odom), "--out", str(tmp_path / "cli")], cwd=ROOT,
                          capture_output=True, text=True, timeout=120)
    errors = [line for line in done.stderr.splitlines() if line.startswith("error:")]
    assert done.returncode == 2 and len(errors) == 1 and "no /odom topic" in errors[0]
    assert not (tmp_path / "cli").exists()
