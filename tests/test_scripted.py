"""Scripted scenarios and the main job, end to end."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from neural_rmp.scripted import builtin_scenarios, run_scenario, scan_obstacles
from neural_rmp.sim.world.sensors import LaserParams
from tests.conftest import make_expert

REPO = Path(__file__).resolve().parents[1]


def test_laser_geometry_matches_reference(reference_expert):
    laser = LaserParams()
    assert laser.angles.size == 50
    assert np.rad2deg(laser.angles[[0, -1]]) == pytest.approx([-120.0, 115.2])
    # A car facing a wall 1 m ahead of its laser sees it at 1 m straight ahead.
    from neural_rmp.geometry2d import Shapes2D
    from neural_rmp.rmp import CarState

    wall = Shapes2D(np.array([[[1.08, -50.0], [1.08, 50.0]]]))
    points = scan_obstacles(reference_expert, CarState.at_rest(), wall, laser)
    ahead = np.argmin(np.abs(laser.angles))
    np.testing.assert_allclose(points[ahead], [1.08, 0.0], atol=1e-9)
    np.testing.assert_allclose(points[:, 0][np.abs(laser.angles) < np.pi / 2], 1.08, atol=1e-9)


def test_facing_wall_backs_up_turns_and_reaches(reference_expert):
    """The paper's Fig. 5: facing a wall, goal behind an obstacle — back up, turn, reach."""
    run = run_scenario(reference_expert, builtin_scenarios()["facing_wall"])
    assert run.outcome == "reached"
    assert run.controls[0, 0] < 0 and run.speed.min() < -0.15  # backs up first
    reversing = np.flatnonzero(run.speed < -0.05)
    assert np.abs(run.steering[reversing]).max() > 0.3  # steers while reversing
    assert run.speed[-1] > 0.3  # then drives forward to the goal


@pytest.mark.parametrize("name", sorted(builtin_scenarios()))
def test_every_scenario_is_solved_without_collision(name, reference_expert):
    run = run_scenario(reference_expert, builtin_scenarios()[name], max_steps=600)
    assert run.outcome == "reached", run.outcome


def test_collision_is_detected():
    from neural_rmp.geometry2d import Shapes2D
    from neural_rmp.scripted import Scenario

    wall = Shapes2D(np.array([[[2.0, -1.0], [2.0, 1.0]]]))
    scenario = Scenario("wall", wall, (0.0, 0.0, 0.0), np.array([[5.0, 0.0]]))
    # With obstacle RMPs switched off the car drives into the wall; with them it stops short.
    blind = make_expert("vehicle.gains.obstacle_repel_gain=0", "expert.obstacle_metric_scale=0")
    run = run_scenario(blind, scenario, max_steps=100)
    assert run.outcome == "collision"
    assert run.collision_at[0] == pytest.approx(2.0 - 0.18, abs=0.1)  # head at the wall
    seeing = run_scenario(make_expert(), scenario, max_steps=100)
    assert seeing.outcome == "timeout" and seeing.poses[:, 0].max() < 2.0 - 0.18


def _gap_in_a_wall(width: float):
    """A 0.3 m thick wall across a room at x = 2 m with one gap of ``width`` m centred on y = 0."""
    from neural_rmp.geometry2d import Shapes2D

    h = width / 2
    wall = np.array([[[2.0, -3.0], [2.0, -h]], [[2.0, h], [2.0, 3.0]], [[2.3, -3.0], [2.3, -h]],
                     [[2.3, h], [2.3, 3.0]], [[2.0, -h], [2.3, -h]], [[2.0, h], [2.3, h]]])
    return Shapes2D(np.concatenate((Shapes2D.box(-2.0, -3.0, 6.0, 3.0), wall)), np.zeros((0, 3)))


def test_closing_metric_threads_gaps_the_distance_metric_stops_before():
    """expert.obstacle_closing_floor: through a 0.55 m gap (3.4 car widths) from 15 starts 1.5–2 m
    before it, off-axis and turned, the default expert with the closing-speed metric reaches the
    goal behind the wall every time without contact; with the metric of distance alone it stalls
    before the gap (or backs into the room blind) in some of them."""
    from neural_rmp.scripted import Scenario

    waypoints = np.array([[2.15, 0.0], [4.5, 0.0]])  # the gap's middle, then beyond the wall
    starts = [(0.0, y, th) for y in (-1.0, -0.4, 0.0, 0.5, 1.2) for th in (0.0, 0.6, -0.6)]
    outcomes = {}
    for floor in (1.0, 0.2):
        expert = make_expert("expert=default", f"expert.obstacle_closing_floor={floor}")
        outcomes[floor] = [run_scenario(expert, Scenario("gap", _gap_in_a_wall(0.55), start,
                                                         waypoints, switch_distance=0.3),
                                        max_steps=400).outcome for start in starts]
    assert outcomes[0.2] == ["reached"] * len(starts)
    assert outcomes[1.0].count("timeout") >= 3


def _bent_throat(width: float):
    """A room whose top wall (y = width / 2) and a box's top edge (y = −width / 2, from x = 0)
    leave a throat ``width`` m wide and 4 m long, entered from the room below-left on a bend —
    the mouth of an alley that a 0.10 m SLAM map draws narrower than the room it leads to."""
    from neural_rmp.geometry2d import Shapes2D

    h = width / 2
    return Shapes2D(np.concatenate((Shapes2D.box(-4.0, -4.0, 4.0, h),
                                    Shapes2D.box(0.0, -2.0, 4.0, -h))), np.zeros((0, 3)))


def test_building_expert_threads_a_bent_throat():
    """expert=building (closing metric, blind sector cast on the map): into a 0.5 m throat (0.17 m
    to spare per side) that the car must turn into at its mouth, from 6 starts below-left of it,
    it reaches the far end every time without contact; the default expert (distance metric
    alone) stalls at the mouth or touches its corner in most of them."""
    from neural_rmp.scripted import Scenario

    waypoints = np.array([[-0.4, -0.05], [2.5, 0.0]])  # the mouth, then 2.5 m into the throat
    starts = [(-2.0, -2.5, th) for th in (0.6, 0.9, 1.2)] + \
        [(-2.5, -1.0, th) for th in (0.0, 0.4)] + [(-1.0, -3.0, 1.4)]
    outcomes = {}
    for name in ("building", "default"):
        expert = make_expert(f"expert={name}")
        outcomes[name] = [run_scenario(expert, Scenario("throat", _bent_throat(0.5), start,
                                                        waypoints, switch_distance=0.3),
                                       max_steps=600).outcome for start in starts]
    assert outcomes["building"] == ["reached"] * len(starts)
    assert outcomes["default"].count("reached") <= 2


def test_main_job_writes_plot_and_summary(tmp_path):
    out = tmp_path / "run"
    result = subprocess.run(
        [sys.executable, "-m", "neural_rmp", f"hydra.run.dir={out}",
         "scenarios=[goal_ahead,facing_wall]", "max_steps=300", "evaluation.episodes=4",
         "evaluation.spaces=[home_h1]", "stages=[scenarios,evaluate]"],
        cwd=REPO, capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stderr
    summary = json.loads((out / "summary.json").read_text())
    assert set(summary["scenarios"]) == {"goal_ahead", "facing_wall"}
    assert summary["scenarios"]["facing_wall"]["outcome"] == "reached"
    png = (out / "scenarios.png").read_bytes()
    assert png[:8] == b"\x89PNG\r\n\x1a\n" and len(png) > 10_000
    assert not list(out.glob(".*.tmp"))  # atomic writes leave no temporary files
    metrics_path = out / "evaluation" / "expert" / "metrics.json"
    reached = json.loads(metrics_path.read_text())["mean"]["reached"]
    assert summary["evaluation"]["expert"]["reached"] == reached
    assert reached >= 0.75  # the default expert in home_h1 (seed 0): 4 of 4 measured
    assert set(summary["seconds"]) == {"scenarios", "evaluate"}  # only the stages asked for
    metrics = json.loads((out / "evaluation" / "expert" / "metrics.json").read_text())
    assert metrics["spaces"]["home_h1"]["episodes"] == 4


def test_main_job_bad_config_is_one_clear_line(tmp_path):
    result = subprocess.run(
        [sys.executable, "-m", "neural_rmp", f"hydra.run.dir={tmp_path}",
         "vehicle.steering_limit=-1"], cwd=REPO, capture_output=True, text=True, timeout=300)
    assert result.returncode == 2
    lines = result.stderr.strip().splitlines()
    assert lines[-1].startswith("error: config key vehicle.steering_limit must be a number > 0")
    assert "Traceback" not in result.stderr
    result = subprocess.run(
        [sys.executable, "-m", "neural_rmp", f"hydra.run.dir={tmp_path}", "scenarios=[nope]"],
        cwd=REPO, capture_output=True, text=True, timeout=300)
    assert result.returncode == 2 and "unknown scenario" in result.stderr


def test_export_without_a_checkpoint_says_what_is_missing(tmp_path):
    result = subprocess.run([sys.executable, "export_tensorrt.py",
                             f"hydra.run.dir={tmp_path}"], cwd=REPO,
                            capture_output=True, text=True, timeout=120)
    assert result.returncode == 2
    assert "config key ckpt: give the checkpoint to export" in result.stderr
    assert "Traceback" not in result.stderr
