"""evaluate.py end to end, the rollout's termination rules, and the paper's Fig. 5 in pybullet."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from neural_rmp.agents.expert_agent import ExpertAgent
from neural_rmp.config import compose
from neural_rmp.eval.metrics import wilson_interval
from neural_rmp.rollout import Rollout, RolloutParams
from neural_rmp.sim.maps.floorplan import FREE, OCCUPIED, Floorplan
from neural_rmp.sim.maps.layout import Box, Layout
from neural_rmp.sim.maps.rosmap import write_ros_map
from neural_rmp.sim.planning.episodes import EpisodeSpec
from neural_rmp.sim.planning.planner import Planner, PlannerParams
from neural_rmp.sim.world.sensors import Laser
from neural_rmp.sim.world.world import World
from tests.conftest import make_expert

REPO = Path(__file__).resolve().parents[1]


def run_evaluate(tmp_path, *overrides, check=True):
    result = subprocess.run([sys.executable, "evaluate.py", f"hydra.run.dir={tmp_path}",
                             *overrides], cwd=REPO, capture_output=True, text=True, timeout=600)
    if check:
        assert result.returncode == 0, result.stderr[-2000:]
    return result


def test_evaluate_writes_metrics_table_and_figures(tmp_path):
    grid = np.full((60, 100), FREE)
    grid[[0, -1], :] = OCCUPIED
    grid[:, [0, -1]] = OCCUPIED
    grid[20:60, 50] = OCCUPIED  # a wall with a passage at the bottom
    map_yaml = write_ros_map(Floorplan(grid, 0.05), tmp_path / "maps" / "lab.yaml")
    run_evaluate(tmp_path / "run", f"spaces=[home_h1,{map_yaml}]", "episodes=6", "seed=3")
    metrics = json.loads((tmp_path / "run" / "metrics.json").read_text())
    assert metrics["agent"] == "expert" and set(metrics["spaces"]) == {"home_h1", "lab"}
    assert (metrics["expert"], metrics["recovery"]) == ("building", "maneuver")
    for space in metrics["spaces"].values():
        assert space["episodes"] == 6 and len(space["rows"]) == 6
        total = sum(space[k] for k in ("reached", "collision", "stuck", "timeout"))
        assert total == pytest.approx(1.0)
        lo, hi = space["reached_ci95"]
        assert 0.0 <= lo <= space["reached"] <= hi <= 1.0
        assert all(row["path_length_m"] >= 3.0 for row in space["rows"])
    table = (tmp_path / "run" / "table.md").read_text()
    assert "| expert (building, planner default, recovery maneuver) |" in table
    for name in ("home_h1", "lab"):
        assert (tmp_path / "run" / f"trajectories_{name}.png").read_bytes()[:4] == b"\x89PNG"
    # Same seed, same episodes and outcomes.
    run_evaluate(tmp_path / "again", f"spaces=[home_h1,{map_yaml}]", "episodes=6", "seed=3")
    again = json.loads((tmp_path / "again" / "metrics.json").read_text())
    assert again["spaces"]["lab"]["rows"] == metrics["spaces"]["lab"]["rows"]


def test_agent_choice_selects_its_expert_and_recovery():
    """agent=expert drives as for a building's map; the learned heads keep the paper's
    protocol; an override on the command line wins over the agent's choice."""
    cfg = compose("evaluate", [])
    assert (cfg.agent, cfg.expert.name, cfg.rollout.recovery) == ("expert", "building", "maneuver")
    for head in ("rmp", "depth", "controls"):
        cfg = compose("evaluate", [f"agent={head}"])
        assert (cfg.agent, cfg.expert.name, cfg.rollout.recovery) == (head, "default", "none")
    cfg = compose("evaluate", ["agent=expert", "expert=reference", "rollout.recovery=none"])
    assert (cfg.expert.name, cfg.rollout.recovery) == ("reference", "none")


@pytest.mark.parametrize("override,message", [
    ("spaces=[kitchen_9]", "unknown space 'kitchen_9'"),
    ("spaces=[/nowhere/map.yaml]", "does not exist"),
    ("agent=rmp", "needs ckpt=PATH"),
    ("ckpt=/nowhere/x.ckpt", "ckpt is for the learned agents"),
    ("expert.rear_sensing=radar", "expert.rear_sensing"),
    ("planner.waypoint_stride=0", "planner.waypoint_stride"),
    ("rollout.threads=0", "rollout.threads"),
])
def test_evaluate_bad_input_is_one_clear_error(tmp_path, override, message):
    result = run_evaluate(tmp_path, override, "episodes=2", check=False)
    assert result.returncode == 2
    assert message in result.stderr and "Traceback" not in result.stderr


def test_wilson_interval():
    lo, hi = wilson_interval(0, 200)
    assert lo == 0.0 and 0.015 < hi < 0.02
    lo, hi = wilson_interval(190, 200)
    assert lo < 0.95 < hi


def fig5_world() -> tuple[World, Planner]:
    """A room; the car faces a wall 0.37 m ahead; the goal hides behind a box to its left."""
    walls = [Box(2.0, -0.05, 4.2, 0.1), Box(2.0, 4.05, 4.2, 0.1), Box(-0.05, 2.0, 0.1, 4.2),
             Box(4.05, 2.0, 0.1, 4.2), Box(2.0, 2.2, 1.0, 0.5, 0.0, 1.0, "furniture")]
    layout = Layout((0.0, 0.0, 4.0, 4.0), walls)
    plan = layout.rasterise(0.05, name="fig5")
    return World(plan, walls, [], name="fig5"), Planner(plan)


@pytest.mark.parametrize("expert_name", ["reference", "default"])
def test_fig5_backs_up_turns_and_reaches_without_collision(expert_name):
    expert = make_expert(f"expert={expert_name}")
    world, planner = fig5_world()
    with world:
        start, goal = (3.45, 1.0, 0.0), (2.0, 3.2)
        path = planner.plan(np.array(start[:2]), np.array(goal))
        rollout = Rollout(world, planner, expert.vehicle, Laser(world, expert.vehicle.laser_mount),
                          RolloutParams(max_steps=600))
        (result,) = rollout.run(ExpertAgent(expert, world), [EpisodeSpec(start, goal, path)])
    assert result.outcome == "reached", result.outcome
    assert result.min_speed < -0.05  # it backed up first
    headings = result.poses[:, 2]
    assert np.ptp(headings) > np.pi / 2  # and turned
    limit = expert.params.reverse_speed_limit
    if limit is not None:  # the default expert: never faster backwards than its limit
        assert result.min_speed >= -limit - 1e-9


def test_collision_stops_the_car_and_stuck_is_detected():
    world, planner = fig5_world()
    with world:
        laser = Laser(world, (0.08, 0.0))
        params = RolloutParams(max_steps=300, stuck_time=3.0)
        # Blind to obstacles, a car drives straight into the box (its face at x = 1.5 m).
        blind = make_expert("expert=reference", "vehicle.gains.obstacle_repel_gain=0",
                            "expert.obstacle_metric_scale=0")
        planner.params = type(planner.params)(visibility_clearance=-1.0)  # sees through it
        line = np.stack((np.linspace(0.5, 3.5, 61), np.full(61, 2.2)), -1)  # through the box
        spec = EpisodeSpec((0.5, 2.2, 0.0), (3.5, 2.2), line)
        (hit,) = Rollout(world, planner, blind.vehicle, laser, params).run(
            ExpertAgent(blind, world), [spec])
        assert hit.outcome == "collision"
        assert hit.collision_at[0] == pytest.approx(1.5 - 0.18, abs=0.1)
        assert hit.poses[-1, 0] < 1.5  # stopped at the first contact
        # Without goal attraction nothing moves: stuck after stuck_time.
        idle = make_expert("expert=reference", "expert.goal_attraction_gain=0")
        (stuck,) = Rollout(world, planner, idle.vehicle, laser, params).run(
            ExpertAgent(idle, world), [spec])
        assert stuck.outcome == "stuck" and 30 <= stuck.steps <= 31


@pytest.mark.slow  # three evaluations of two spaces: about 35 s on 2 cores
def test_spaces_in_parallel_match_sequential(tmp_path):
    run_evaluate(tmp_path / "seq", "spaces=[home_h1,hall_h1]", "episodes=3", "plot_episodes=0")
    run_evaluate(tmp_path / "par", "spaces=[home_h1,hall_h1]", "episodes=3", "plot_episodes=0",
                 "n_jobs=2")
    seq = json.loads((tmp_path / "seq" / "metrics.json").read_text())
    par = json.loads((tmp_path / "par" / "metrics.json").read_text())
    assert seq["spaces"] == par["spaces"]


def test_refilling_cars_gives_the_same_episodes_as_all_at_once():
    from neural_rmp.sim.planning.episodes import sample_episodes
    from neural_rmp.sim.spaces import registry

    space = registry()["home_01"]
    expert = make_expert("expert=default")
    planner = Planner(space.floorplan)
    episodes = sample_episodes(space.name, planner, 7, 3, expert.vehicle.radius + 0.05)
    with World.from_space(space) as world:
        rollout = Rollout(world, planner, expert.vehicle, Laser(world, expert.vehicle.laser_mount),
                          RolloutParams(max_steps=150))
        together = rollout.run(ExpertAgent(expert, world), episodes)
        refilled = rollout.run(ExpertAgent(expert, world), episodes, max_active=2)
    assert {r.outcome for r in together} >= {"timeout"}  # some hit the 150-step limit
    for a, b in zip(together, refilled, strict=True):
        assert (a.outcome, a.steps) == (b.outcome, b.steps)
        np.testing.assert_array_equal(a.poses, b.poses)


def test_threads_split_the_cars_without_changing_a_bit():
    from neural_rmp.sim.planning.episodes import sample_episodes
    from neural_rmp.sim.spaces import registry

    space = registry()["office_h1"]
    expert = make_expert("expert=default")
    planner = Planner(space.floorplan, PlannerParams(visibility_clearance=0.3))
    episodes = sample_episodes(space.name, planner, 9, 5, expert.vehicle.radius + 0.05)
    runs = []
    with World.from_space(space) as world:
        for threads in (1, 2):
            rollout = Rollout(world, planner, expert.vehicle,
                              Laser(world, expert.vehicle.laser_mount),
                              RolloutParams(max_steps=120, threads=threads))
            runs.append(rollout.run(ExpertAgent(expert, world), episodes))
    for a, b in zip(*runs, strict=True):
        assert (a.outcome, a.steps) == (b.outcome, b.steps)
        np.testing.assert_array_equal(a.poses, b.poses)
    with pytest.raises(ValueError, match=r"rollout\.threads"):
        RolloutParams(threads=0)


def test_start_headings_share_starts_and_goals_and_face_as_named():
    """uniform, path and behind draw the same starts and goals; path faces along the first
    0.5 m of the planned path, behind within 45° of the reverse of it."""
    from neural_rmp.sim.planning.episodes import sample_episodes
    from neural_rmp.sim.spaces import registry

    expert = make_expert()
    space = registry()["office_h1"]
    planner = Planner(space.floorplan)
    runs = {h: sample_episodes(space.name, planner, 40, 5, expert.vehicle.radius + 0.05,
                               heading=h) for h in ("uniform", "path", "behind")}
    offsets = []
    for k in range(40):
        u, p, b = (runs[h][k] for h in ("uniform", "path", "behind"))
        assert u.start[:2] == p.start[:2] == b.start[:2] and u.goal == p.goal == b.goal
        ahead = p.path[min(10, len(p.path) - 1)] - p.path[0]
        along = np.arctan2(ahead[1], ahead[0])
        assert abs(np.angle(np.exp(1j * (p.start[2] - along)))) < 1e-9
        off = abs(np.angle(np.exp(1j * (b.start[2] - along))))
        assert np.pi * 3 / 4 - 1e-9 <= off <= np.pi  # facing away: within 45° of the reverse
        offsets.append(off)
    assert np.std(offsets) > 0.1  # jittered, not all exactly reversed
