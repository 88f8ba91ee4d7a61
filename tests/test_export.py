"""ONNX export: parity with torch for every head, metadata, the trtexec fallback, bad files."""

from __future__ import annotations

import itertools
import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from omegaconf import open_dict

from neural_rmp.config import compose
from neural_rmp.deploy.export import export
from neural_rmp.runtime.model_file import ExportError, load_onnx, onnx_session, read_metadata

ROOT = Path(__file__).resolve().parents[1]
HEADS = ("rmp", "depth", "controls")


def export_cfg(tmp_path: Path, ckpt: Path, *overrides: str):
    cfg = compose("export", [f"ckpt={ckpt}", f"out={tmp_path / 'model.onnx'}", *overrides])
    with open_dict(cfg):
        cfg.output_dir = str(tmp_path)
    return cfg


@pytest.mark.parametrize("head", HEADS)
def test_onnx_parity_for_every_head(checkpoints, tmp_path, head):
    summary = export(export_cfg(tmp_path, checkpoints[head], "tensorrt.build=off"))
    p = summary["parity"]
    assert summary["parity_ok"] and p["frames"] > 10
    assert p["prediction_max_abs"] <= 1e-4 and p["controls_max_abs"] <= 1e-4
    meta = read_metadata(tmp_path / "model.onnx")
    assert meta["head"] == head and json.loads(meta["inputs"])[0] == "image"
    assert json.loads(meta["camera"])["width"] == 64 and "label_mean" in meta["normalisation"]
    session = onnx_session(tmp_path / "model.onnx")
    names = [i.name for i in session.get_inputs()]
    assert names == ["image", "waypoint", "local_velocity", "yaw_rate"]
    for batch in (1, 5):  # the batch is dynamic
        feeds = {"image": np.zeros((batch, 3, 64, 64), np.uint8),
                 "waypoint": np.ones((batch, 2), np.float32),
                 "local_velocity": np.zeros((batch, 2), np.float32),
                 "yaw_rate": np.zeros(batch, np.float32)}
        out = session.run(["prediction"], feeds)[0]
        assert out.shape[0] == batch and np.isfinite(out).all()
    # no TensorRT on this machine: the trtexec command, as a script next to the ONNX file
    script = (tmp_path / "model.build_engine.sh").read_text()
    assert "trtexec --onnx=model.onnx --saveEngine=model.engine" in script and "--fp16" in script
    assert "--minShapes=image:1x3x64x64,waypoint:1x2" in script
    assert "maxShapes=image:32x3x64x64" in summary["trtexec"]
    # the script runs trtexec from the PATH (else JetPack's /usr/src/tensorrt/bin), in its folder
    fake = tmp_path / "bin" / "trtexec"
    fake.parent.mkdir()
    fake.write_text('#!/bin/sh\necho "$(pwd) $*" > "$0.args"\n')
    fake.chmod(0o755)
    env = {**os.environ, "PATH": f"{fake.parent}:{os.environ['PATH']}"}
    ran = subprocess.run(["bash", str(tmp_path / "model.build_engine.sh")], cwd="/", env=env,
                         capture_output=True, text=True, timeout=60)
    assert ran.returncode == 0, ran.stderr
    args = (tmp_path / "bin" / "trtexec.args").read_text()
    assert args.startswith(f"{tmp_path} --onnx=model.onnx --saveEngine=model.engine")


def test_float_image_input_for_older_tensorrt(checkpoints, tmp_path):
    summary = export(export_cfg(tmp_path, checkpoints["rmp"], "image_input=float32",
                                "tensorrt.build=off", "parity.frames=8"))
    assert summary["parity_ok"]
    session = onnx_session(tmp_path / "model.onnx")
    assert session.get_inputs()[0].type == "tensor(float)"


def test_export_command_and_bad_files(checkpoints, tmp_path):
    result = subprocess.run([sys.executable, "export_tensorrt.py", f"ckpt={checkpoints['depth']}",
                             f"out={tmp_path / 'd.onnx'}", "parity.frames=16",
                             f"hydra.run.dir={tmp_path / 'run'}"],
                            cwd=ROOT, capture_output=True, text=True, timeout=600)
    assert result.returncode == 0, result.stderr[-2000:]
    assert "within the tolerances" in result.stdout
    assert "tensorrt: not available here; on the target run" in result.stdout
    assert json.loads((tmp_path / "d.export.json").read_text())["head"] == "depth"
    with pytest.raises(ExportError, match="does not exist"):
        load_onnx(tmp_path / "none.onnx")
    broken = tmp_path / "broken.onnx"
    broken.write_bytes((tmp_path / "d.onnx").read_bytes()[:3000])
    with pytest.raises(ExportError, match=r"broken\.onnx: not a valid ONNX model"):
        load_onnx(broken)
    missing = subprocess.run([sys.executable, "export_tensorrt.py",
                              f"ckpt={tmp_path / 'nope.ckpt'}",
                              f"hydra.run.dir={tmp_path / 'run2'}"],
                             cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert missing.returncode == 2 and "nope.ckpt: checkpoint does not exist" in missing.stderr
    assert "Traceback" not in missing.stderr


def test_exported_model_closed_loop_equals_torch(checkpoints, tmp_path):
    from neural_rmp.eval.closed_loop import evaluate

    export(export_cfg(tmp_path, checkpoints["rmp"], "tensorrt.build=off", "parity.frames=0"))
    rows = {}
    for name, source in (("torch", checkpoints["rmp"]), ("onnx", tmp_path / "model.onnx")):
        cfg = compose("evaluate", ["agent=rmp", f"ckpt={source}", "spaces=[home_h1]",
                                   "episodes=4", "rollout.max_steps=60", "plot_episodes=0"])
        with open_dict(cfg):
            cfg.output_dir = str(tmp_path / name)
        rows[name] = evaluate(cfg)["spaces"]["home_h1"]["rows"]
    assert [r["outcome"] for r in rows["onnx"]] == [r["outcome"] for r in rows["torch"]]
    for a, b in zip(rows["onnx"], rows["torch"], strict=True):
        assert a["time_s"] == b["time_s"]
        assert abs(a["travelled_m"] - b["travelled_m"]) < 1e-3


def drive_toward_goal(onnx: Path, steps: int = 30, ahead: float = 2.0):
    """The runtime controller of ``onnx`` alone closes the loop in home_h1 (camera → ONNX →
    solve → speed/steering commands, which the car tracks: speed and steering set to the
    commands each period, the pose integrated with the Ackermann yaw rate) toward a goal
    ``ahead`` m in front of the start; (distances to the goal after each step, controller)."""
    from neural_rmp.rmp.ackermann import yaw_rate
    from neural_rmp.runtime.controller import Controller
    from neural_rmp.sim.spaces import registry
    from neural_rmp.sim.world.sensors import Camera, CameraParams
    from neural_rmp.sim.world.world import World

    dt = 0.1
    ctl = Controller.from_file(onnx, rate_hz=1 / dt)
    space = registry()["home_h1"]
    free = space.floorplan.cell_to_world(np.argwhere(space.floorplan.grid == 0))
    x, y = (float(v) for v in free[len(free) // 2])
    theta, speed, steering = 0.0, 0.0, 0.0
    goal = np.array([x + ahead, y])
    distances = []
    with World.from_space(space) as world:
        camera = Camera(world, CameraParams(**ctl.camera))
        for _ in range(steps):
            image = camera.render(x, y, theta)
            dx, dy = goal[0] - x, goal[1] - y
            c, s = np.cos(theta), np.sin(theta)
            waypoint = np.array([c * dx + s * dy, -s * dx + c * dy])  # robot frame
            omega = float(yaw_rate(np.asarray(speed), np.asarray(steering),
                                   ctl.vehicle.wheelbase))
            command = ctl.step(image, speed, steering, omega, waypoint)
            assert not command.safe, command.reason
            assert abs(command.steering) <= ctl.vehicle.steering_limit + 1e-12
            speed, steering = command
            omega = float(yaw_rate(np.asarray(speed), np.asarray(steering),
                                   ctl.vehicle.wheelbase))
            theta += omega * dt
            x, y = x + speed * np.cos(theta) * dt, y + speed * np.sin(theta) * dt
            distances.append(float(np.hypot(goal[0] - x, goal[1] - y)))
    return distances, ctl


def test_runtime_controller_drives_a_smoke_episode(exported):
    """The smoke rmp head (one epoch on a few episodes) through the controller: every command
    trusted, within the steering limit, timed."""
    distances, ctl = drive_toward_goal(exported, steps=20)
    timing = ctl.timing.summary()
    assert ctl.timing.steps == 20 and timing["step"]["mean_ms"] > 0
    assert timing["network"]["mean_ms"] < 100  # a 64² smoke network on one CPU thread
    assert np.isfinite(distances).all()


def test_runtime_controller_drives_an_exported_head_toward_its_goal(structured):
    """The exported structured rmp head through the runtime controller alone: from rest, 2 m
    from the goal, it closes at least 0.5 m in 3 s (wrong frames, signs or a solve that
    ignores the waypoint would not)."""
    distances, ctl = drive_toward_goal(structured["onnx"])
    assert ctl.faults.total() == 0
    assert distances[-1] < 1.5, distances
    assert all(b <= a + 1e-9 for a, b in itertools.pairwise(distances))


def test_controller_bad_files(tmp_path):
    from neural_rmp.runtime.controller import Controller

    with pytest.raises(ExportError, match="does not exist"):
        Controller.from_file(tmp_path / "none.onnx")
    with pytest.raises(ExportError, match="engine does not exist"):
        Controller.from_file(tmp_path / "none.engine")
    import onnx
    from onnx import TensorProto, helper

    graph = helper.make_graph([helper.make_node("Identity", ["x"], ["y"])], "g",
                              [helper.make_tensor_value_info("x", TensorProto.FLOAT, [1])],
                              [helper.make_tensor_value_info("y", TensorProto.FLOAT, [1])])
    onnx.save(helper.make_model(graph), tmp_path / "foreign.onnx")
    with pytest.raises(ExportError, match="without neural_rmp metadata"):
        Controller.from_file(tmp_path / "foreign.onnx")
