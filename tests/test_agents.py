"""Learned agents: checkpoint loading, each head driving a smoke checkpoint, the rmp agent fed
the expert's labels, evaluate.py with one or several checkpoints."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import torch
from omegaconf import open_dict

from neural_rmp import heads
from neural_rmp.agents.behaviour import ExpertBehaviour
from neural_rmp.agents.expert_agent import ExpertAgent
from neural_rmp.agents.learned import LearnedAgent
from neural_rmp.config import ConfigError, compose
from neural_rmp.eval.closed_loop import evaluate
from neural_rmp.models.checkpoint import CheckpointError, load_network
from neural_rmp.models.predictor import TorchPredictor
from neural_rmp.rmp import Expert
from neural_rmp.rmp.packed import pack_rmp
from neural_rmp.rollout import Rollout, RolloutParams
from neural_rmp.sim.planning.episodes import sample_episodes
from neural_rmp.sim.planning.planner import Planner
from neural_rmp.sim.spaces import registry
from neural_rmp.sim.world.sensors import Camera, CameraParams, Laser, LaserParams
from neural_rmp.sim.world.world import World

ROOT = Path(__file__).resolve().parents[1]
HEADS = ("rmp", "depth", "controls")


def test_loaded_network_equals_the_trained_one(checkpoints):
    loaded = load_network(checkpoints["rmp"])
    trained = checkpoints["rmp_module"].net.eval()
    assert loaded.cfg.model.name == "rmp" and loaded.epoch == 0
    batch = {"image": torch.randint(0, 255, (3, 3, 64, 64), dtype=torch.uint8),
             "waypoint": torch.randn(3, 2), "local_velocity": torch.randn(3, 2),
             "yaw_rate": torch.randn(3)}
    with torch.no_grad():
        torch.testing.assert_close(loaded.net(batch), trained(batch), rtol=0, atol=0)


def test_bad_checkpoints_are_one_clear_error(checkpoints, tmp_path):
    with pytest.raises(CheckpointError, match="does not exist"):
        load_network(tmp_path / "none.ckpt")
    truncated = tmp_path / "run" / "checkpoints" / "cut.ckpt"
    truncated.parent.mkdir(parents=True)
    truncated.write_bytes(checkpoints["rmp"].read_bytes()[:5000])
    with pytest.raises(CheckpointError, match=r"cut\.ckpt: not a readable checkpoint"):
        load_network(truncated)
    state = torch.load(checkpoints["rmp"], map_location="cpu", weights_only=False)
    state["state_dict"]["net.label_mean"][0, 0] = float("nan")
    poisoned = tmp_path / "nan.ckpt"
    torch.save(state, poisoned)
    with pytest.raises(CheckpointError, match=r"nan\.ckpt: non-finite values in label_mean"):
        load_network(poisoned)
    cfg = compose("evaluate", ["agent=depth", f"ckpt={checkpoints['rmp']}", "spaces=[home_h1]",
                               "episodes=1"])
    with open_dict(cfg):
        cfg.output_dir = str(tmp_path / "eval")
    with pytest.raises(ConfigError, match="holds the rmp head"):
        evaluate(cfg)


def drive(head_or_agent, checkpoint: Path | None, steps: int = 40):
    """Three short episodes in home_h1; returns (results, agent)."""
    expert = Expert.from_config(compose("evaluate", []))
    space = registry()["home_h1"]
    planner = Planner(space.floorplan)
    episodes = sample_episodes(space.name, planner, 3, 0, expert.vehicle.radius + 0.05)
    with World.from_space(space) as world:
        laser = Laser(world, expert.vehicle.laser_mount, LaserParams())
        rollout = Rollout(world, planner, expert.vehicle, laser, RolloutParams(max_steps=steps),
                          Camera(world, CameraParams(64, 64)))
        if checkpoint is None:
            agent = head_or_agent(expert, world)
        else:
            net = load_network(checkpoint).net
            agent = LearnedAgent(TorchPredictor(net), net.head, expert, laser.params.angles,
                                 expert.vehicle.laser_mount)
        return rollout.run(agent, episodes), agent


@pytest.mark.parametrize("head", HEADS)
def test_each_agent_drives_a_smoke_checkpoint(checkpoints, head):
    """Each head's network closes the loop, deterministically, and each episode's outcome
    matches where its trajectory ended."""
    results, agent = drive(head, checkpoints[head])
    again, _ = drive(head, checkpoints[head])
    expert = agent.expert
    assert len(results) == 3 and agent.guarded.sum() == 0  # no step needed the safe command
    for r, s in zip(results, again, strict=True):
        np.testing.assert_array_equal(r.poses, s.poses)  # the same network drives the same way
        assert len(r.poses) == r.steps + 1
        step = np.hypot(*np.diff(r.poses[:, :2], axis=0).T)
        assert r.travelled == pytest.approx(step.sum())
        end = r.poses[-1, :2]
        at_goal = np.hypot(*(end - np.asarray(r.spec.goal))) < 1.5 * expert.vehicle.radius
        assert (r.outcome == "reached") == at_goal
        if r.outcome == "collision":
            assert np.allclose(r.collision_at, end)
        else:
            assert r.collision_at is None
        if r.outcome == "timeout":
            assert r.steps == 40
    assert any(r.travelled > 0.0 for r in results)  # the predicted commands moved the cars


class ExpertLabelsAgent(LearnedAgent):
    """The rmp agent with the network replaced by the expert's own RMP labels."""

    def __init__(self, expert: Expert, world: World) -> None:
        params = LaserParams()
        self.teacher = ExpertAgent(expert, world, RolloutParams().dt, params.fov_min,
                                   params.fov_step, params.beams)
        self.predictor, self.spec, self.metric = None, heads.get("rmp"), "raw"
        self.head = self.spec.name
        self.expert = expert
        self._cos = self._sin = self.mount = None  # no scan: the rmp head
        self.obstacle_rmps = self.sensor = None  # the prediction alone
        self.expert_controls: list[np.ndarray] = []
        self.own_controls: list[np.ndarray] = []

    def reset(self, cars: int) -> None:
        self.teacher.reset(cars)

    def act(self, obs) -> np.ndarray:
        controls = self.teacher.act(obs)
        inputs = self.teacher.last  # what the expert saw: its RMPs are the rmp head's labels
        decision = self.expert.solve_state(obs.state, inputs.obstacles, inputs.waypoint,
                                           inputs.mask)
        predicted = pack_rmp(decision.accel, decision.metric)
        own = self.controls_from_prediction(obs, predicted)
        self.expert_controls.append(controls)
        self.own_controls.append(own)
        return own


def test_rmp_agent_fed_the_experts_labels_reproduces_its_controls():
    results, agent = drive(ExpertLabelsAgent, None, steps=120)
    assert sum(len(c) for c in agent.own_controls) > 100
    for mine, theirs in zip(agent.own_controls, agent.expert_controls, strict=True):
        np.testing.assert_allclose(mine, theirs, rtol=1e-12, atol=1e-12)
    assert any(r.travelled > 0.3 for r in results)


def test_psd_metric_projection_of_the_rmp_head(rng):
    from neural_rmp.rmp.algebra import project_psd

    expert = Expert.from_config(compose("evaluate"))
    b, points = 64, expert.vehicle.num_points
    accel = rng.normal(size=(b, points, 2))
    factor = rng.normal(size=(b, points, 2, 2))
    psd = factor @ np.swapaxes(factor, -1, -2)
    odometry = (rng.uniform(-0.3, 0.3, b), rng.normal(0, 0.3, b), rng.normal(0, 0.3, (b, 2)),
                rng.normal(0, 2, (b, 2)), None)
    def controls(metric, mode):
        return heads.solve(heads.get("rmp"), expert, pack_rmp(accel, metric), *odometry,
                           metric=mode)
    # PSD predictions: projecting changes nothing
    np.testing.assert_allclose(controls(psd, "psd"), controls(psd, "raw"), atol=1e-9)
    # indefinite ones: the projection is what the solve sees
    indefinite = psd - 2.0 * np.eye(2)
    np.testing.assert_allclose(controls(indefinite, "psd"),
                               controls(project_psd(indefinite), "raw"), atol=1e-9)
    assert not np.allclose(controls(indefinite, "psd"), controls(indefinite, "raw"))
    with pytest.raises(ConfigError, match="rmp_metric must be raw or psd"):
        evaluate(compose("evaluate", ["agent=rmp", "ckpt=x.ckpt", "rmp_metric=clip",
                                      "output_dir=/tmp/unused"]))


def test_evaluate_learned_agent_with_several_checkpoints(checkpoints, tmp_path):
    ckpt = checkpoints["controls"]
    result = subprocess.run(
        [sys.executable, "evaluate.py", "agent=controls", f"ckpt=[{ckpt},{ckpt}]",
         "spaces=[home_h1]", "episodes=3", "rollout.max_steps=40", "plot_episodes=2",
         f"hydra.run.dir={tmp_path / 'eval'}"],
        cwd=ROOT, capture_output=True, text=True, timeout=600)
    assert result.returncode == 0, result.stderr[-2000:]
    out = tmp_path / "eval"
    single = json.loads((out / "ckpt_0" / "metrics.json").read_text())
    assert single["ckpt"] == str(ckpt.resolve()) and single["agent"] == "controls"
    combined = json.loads((out / "metrics.json").read_text())
    space = combined["spaces"]["home_h1"]
    assert space["runs"] == 2 and space["episodes"] == 6
    # the same checkpoint twice: equal runs, zero spread
    assert space["reached"] == single["spaces"]["home_h1"]["reached"]
    assert space["collision_std"] == 0.0
    assert "±" in (out / "table.md").read_text()
    assert (out / "ckpt_1" / "trajectories_home_h1.png").read_bytes()[:4] == b"\x89PNG"


def test_rmp_agent_film_and_fig10_pictures(checkpoints, tmp_path):
    import cv2

    cfg = compose("evaluate", ["agent=rmp", f"ckpt={checkpoints['rmp']}", "spaces=[home_h1]",
                               "episodes=2", "rollout.max_steps=25", "video_episodes=1"])
    with open_dict(cfg):
        cfg.output_dir = str(tmp_path / "film")
    metrics = evaluate(cfg)
    film = tmp_path / "film" / "film_home_h1_0.mp4"
    import imageio_ffmpeg

    reader = imageio_ffmpeg.read_frames(str(film))
    meta = next(reader)
    reader.close()
    assert meta["codec"].startswith("h264") and meta["pix_fmt"].startswith("yuv420p")
    head = film.read_bytes()[:4096]
    assert b"ftyp" in head[:16] and b"moov" in head  # fast start: the index before the data
    video = cv2.VideoCapture(str(film))
    frames = int(video.get(cv2.CAP_PROP_FRAME_COUNT))
    ok, first = video.read()
    video.release()
    steps = round(metrics["spaces"]["home_h1"]["rows"][0]["time_s"] / 0.1)
    assert ok and first.shape[0] > 200 and frames == steps
    assert (tmp_path / "film" / "rmps_home_h1.png").read_bytes()[:4] == b"\x89PNG"
    assert not list((tmp_path / "film").glob(".*.mp4"))  # no temporary left behind


def test_extra_rmps_added_to_predicted_rmps_equal_the_expert_with_them(rng):
    """The paper's 'adjust behaviour without retraining': RMPs labelled by the plain expert,
    combined at run time with a config leaf, give the controls of the expert that has it."""
    slow = ("+expert.extra_rmps.slow={_target_:neural_rmp.rmp.leaves.SpeedLimitRMP,"
            "points:[0,1,11],max_speed:0.3}")
    plain = Expert.from_config(compose("evaluate", []))
    with_leaf = Expert.from_config(compose("evaluate", [slow]))
    n = 64
    steering = rng.uniform(-0.3, 0.3, n)
    yaw_rate = rng.uniform(-1, 1, n)
    velocity = np.stack((rng.uniform(-0.6, 0.9, n), rng.uniform(-0.1, 0.1, n)), -1)
    obstacles = rng.uniform(-3, 3, (n, 50, 2))
    waypoint = rng.uniform(-4, 4, (n, 2))
    labels = plain.solve(steering, yaw_rate, velocity, obstacles, waypoint)
    accel, metric = with_leaf.add_extra_rmps(labels.accel, labels.metric, yaw_rate, velocity,
                                             waypoint)
    controls, _ = with_leaf.controls_from_rmps(accel, metric, steering, yaw_rate, velocity)
    expected = with_leaf.solve(steering, yaw_rate, velocity, obstacles, waypoint).controls
    np.testing.assert_allclose(controls, expected, rtol=1e-9, atol=1e-9)
    fast = np.abs(velocity[:, 0]) > 0.5  # the limit changed something where it applies
    assert not np.allclose(controls[fast], labels.controls[fast])
    same, _ = plain.add_extra_rmps(labels.accel, labels.metric, yaw_rate, velocity, waypoint)
    assert same is labels.accel  # no extra RMPs: untouched


def test_learned_agent_escape_hands_the_network_the_escape_waypoint():
    """Standing still facing its waypoint for escape_after s, the agent is given a waypoint
    behind it (the expert's deadlock escape), then the path's waypoint again."""
    from neural_rmp.rmp import CarState
    from neural_rmp.rollout import Observation

    cfg = compose("evaluate", ["expert.rear_sensing=none"])
    expert = Expert.from_config(cfg)
    behaviour = ExpertBehaviour.from_config(cfg.expert)
    seen = []

    def predictor(batch):
        seen.append(batch["waypoint"].copy())
        return np.zeros((len(batch["waypoint"]), 2))  # a controls head that never moves

    params = LaserParams()
    agent = LearnedAgent(predictor, "controls", expert, params.angles,
                         expert.vehicle.laser_mount,
                         escape=ExpertAgent(expert, None, 0.1, params.fov_min, params.fov_step,
                                            params.beams, behaviour))
    agent.reset(1)
    state = CarState.at_rest(np.zeros(1), np.zeros(1), np.zeros(1))
    ahead = np.array([[3.0, 0.5]])
    for _ in range(int(behaviour.escape_after / 0.1) + 5):
        agent.act(Observation(state, np.full((1, 50), 5.0), np.zeros((1, 50, 2)), ahead,
                              np.zeros((1, 64, 64, 3), np.uint8), np.array([0])))
    assert np.allclose(seen[0], ahead)  # first the path's waypoint
    assert seen[-1][0, 0] < 0  # then the escape target behind the car
