"""Simulation speed: laser scans, closed-loop expert steps, camera frames, evaluation episodes.

    python benchmarks/rollout.py [--quick] [--json PATH]

One core, planner=default. Closed-loop car-steps include the laser scan, the waypoint choice,
the expert solve, the integration and the footprint collision test. Targets (issue 3):
≥ 20,000 50-beam scans/s batched; ≥ 2,000 single-car steps/s and ≥ 50,000 batched car-steps/s
(the authors' full step: 177 steps/s); frames/s at 64² and 224²; episodes per minute of the
200 × 5 holdout evaluation.
"""

from __future__ import annotations

import common

CORE = common.pin_one_core()

import time  # noqa: E402

import numpy as np  # noqa: E402

from neural_rmp.agents.expert_agent import ExpertAgent  # noqa: E402
from neural_rmp.config import compose  # noqa: E402
from neural_rmp.eval.closed_loop import planner_params  # noqa: E402
from neural_rmp.rmp import CarState, Expert  # noqa: E402
from neural_rmp.rollout import Rollout, RolloutParams  # noqa: E402
from neural_rmp.sim.episodes import sample_episodes  # noqa: E402
from neural_rmp.sim.planner import Planner  # noqa: E402
from neural_rmp.sim.sensors import Camera, CameraParams, Laser, LaserParams  # noqa: E402
from neural_rmp.sim.spaces import registry  # noqa: E402
from neural_rmp.sim.world import World  # noqa: E402

SPACE = "office_h1"


def random_cars(planner: Planner, n: int, seed: int = 0) -> CarState:
    rng = np.random.default_rng(seed)
    cells = np.argwhere(planner.clearance > 0.3)
    xy = planner.floorplan.cell_to_world(cells[rng.integers(len(cells), size=n)])
    return CarState.at_rest(xy[:, 0], xy[:, 1], rng.uniform(0, 2 * np.pi, n))


def closed_loop_rate(world, planner, expert_name: str, cars: int, steps: int) -> float:
    expert = Expert.from_config(compose("main", [f"expert={expert_name}"]))
    episodes = sample_episodes(SPACE, planner, cars, 7, expert.vehicle.radius + 0.02)
    rollout = Rollout(world, planner, expert.vehicle, Laser(world, expert.vehicle.laser_mount),
                      RolloutParams(max_steps=steps, record=False, stuck_time=1e9))
    agent = ExpertAgent(expert, world)
    rollout.run(agent, episodes[:1])  # warm-up (compilation)
    start = time.perf_counter()
    results = rollout.run(agent, episodes)
    elapsed = time.perf_counter() - start
    return sum(r.steps for r in results) / elapsed


def main() -> None:
    args = common.parser(__doc__.splitlines()[0]).parse_args()
    quick = args.quick
    space = registry()[SPACE]
    planner = Planner(space.floorplan, planner_params(compose("evaluate").planner))
    results: dict = {"command": common.command_line(), "pinning": CORE, "space": SPACE,
                     "env": common.environment()}
    rows = []
    with World.from_space(space) as world:
        for backend in ("analytic", "pybullet"):
            laser = Laser(world, (0.08, 0.0), LaserParams(backend=backend))
            cars = random_cars(planner, 256)
            rate = common.rate(lambda la=laser, c=cars: la.ranges(c), 256, 0.3 if quick else 1.0,
                               3)
            results[f"scans_per_s_{backend}"] = rate
            rows.append([f"laser scans/s, 256 cars, {backend}", f"{rate:,.0f}", "≥ 20,000"])
        steps = 50 if quick else 200
        for expert_name in ("reference", "default"):
            for cars in (1, 256):
                rate = closed_loop_rate(world, planner, expert_name, cars, steps)
                results[f"car_steps_per_s_{expert_name}_{cars}"] = rate
                target = "≥ 2,000" if cars == 1 else "≥ 50,000"
                rows.append([f"closed-loop car-steps/s, {cars} car(s), expert={expert_name}",
                             f"{rate:,.0f}", target])
        for size in (64, 224):
            camera = Camera(world, CameraParams(size, size))
            cars = random_cars(planner, 8)
            rate = common.rate(lambda cam=camera, c=cars: cam.render_batch(c), 8,
                               0.3 if quick else 1.0, 3)
            results[f"frames_per_s_{size}"] = rate
            rows.append([f"camera frames/s, {size}x{size}, TinyRenderer", f"{rate:,.0f}", "—"])
    from omegaconf import open_dict

    from neural_rmp.eval.closed_loop import evaluate

    episodes = 20 if quick else 200
    cfg = compose("evaluate", [f"episodes={episodes}", "plot_episodes=0", "output_dir=/tmp/x"])
    with open_dict(cfg):
        cfg.output_dir = str(common.Path("/tmp") / "neural_rmp_bench_eval")
    start = time.perf_counter()
    evaluate(cfg)
    minutes = (time.perf_counter() - start) / 60
    results["holdout_episodes_per_minute"] = 5 * episodes / minutes
    rows.append([f"evaluation episodes/min ({episodes} × 5 holdout, expert=default)",
                 f"{5 * episodes / minutes:,.0f}", "—"])
    print(f"simulation speed in {SPACE}, {CORE}")
    common.print_table(["quantity", "measured", "target"], rows)
    common.write_json(args.json, results)


if __name__ == "__main__":
    main()
