"""learned_brake_guard: a learned command's forward speed capped by the laser scan ahead, as
expert.brake_guard caps the expert's — a network that drives straight at a wall stops short of
it instead of meeting it."""

from __future__ import annotations

import math

import numpy as np
import pytest

from neural_rmp import heads
from neural_rmp.agents.learned import LearnedAgent
from neural_rmp.config import compose
from neural_rmp.scene import Scene
from neural_rmp.sim.planning.episodes import EpisodeSpec
from tests.test_recovery import two_ways

START, GOAL = (2.0, 3.0, 0.0), (2.0, 7.0)  # facing east, the wall at x = 3.95 m 1.9 m ahead


class FullAhead(LearnedAgent):
    """A controls-head network that always predicts 1.5 m/s² forwards, wheels straight; it needs
    no camera."""

    needs_images = False

    def predict(self, obs):
        return np.tile([1.5, 0.0], (len(obs.state.speed), 1))


def _drive(tmp_path, guard: float | None):
    space = two_ways(tmp_path)
    cfg = compose("evaluate", ["rollout.max_steps=80", "rollout.recovery=none"])
    scene = Scene.from_config(cfg, space)
    path = scene.planner.plan(np.array(START[:2]), np.array(GOAL))
    agent = FullAhead(None, heads.get("controls"), scene.expert, np.zeros(1),
                      scene.expert.vehicle.laser_mount, brake_guard=guard)
    with scene.open() as world:
        [result] = world.rollout.run(agent, [EpisodeSpec(START, GOAL, path)])
    return scene, result


def test_without_the_guard_the_network_drives_into_the_wall(tmp_path):
    _, result = _drive(tmp_path, None)
    assert result.outcome == "collision"


@pytest.mark.parametrize("decel", [0.5, 1.0])
def test_with_the_guard_it_stops_short_of_the_wall_and_comes_to_rest(tmp_path, decel):
    """Its front stops short of the wall, near it (the guard keeps 5 cm; a command acts on
    the position a step late), and it stands there at rest."""
    scene, result = _drive(tmp_path, decel)
    assert result.outcome == "timeout"  # neither collided nor moved on
    last = result.poses[-1]
    front = last[0] + scene.expert.vehicle.front * math.cos(last[2])
    assert 3.95 - 0.15 < front < 3.95
    np.testing.assert_allclose(result.poses[-5:], np.tile(last, (5, 1)), atol=1e-9)
    assert abs(last[1] - START[1]) < 1e-6  # wheels straight: it kept its line


def test_a_guard_that_is_no_deceleration_is_refused():
    with pytest.raises(ValueError, match="brake_guard"):
        LearnedAgent(None, heads.get("controls"), None, np.zeros(1), (0.0, 0.0), brake_guard=0.0)
