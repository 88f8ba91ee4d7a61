"""Simulation speed: laser scans, closed-loop expert steps, camera frames, evaluation episodes.

    python benchmarks/rollout.py [--quick] [--json PATH]

One core, planner=default, unless a row names 2 threads (numba threads over the cars on 2
cores, rollout.threads=2). Closed-loop car-steps include the laser scan, the waypoint choice,
the expert solve, the integration and the footprint collision test. Targets (issue 3):
≥ 20,000 50-beam scans/s batched; ≥ 2,000 single-car steps/s and ≥ 50,000 batched car-steps/s
(the authors' full step: 177 steps/s); frames/s at 64² and 224²; episodes per minute of the
200 × 5 holdout evaluation; seconds of a manoeuvre search (rollout.recovery=maneuver) that
finds nothing, its whole budget of expansions (the worst case of a recovery).
"""

from __future__ import annotations

import os

import common

ALL_CORES = os.sched_getaffinity(0)
os.environ.setdefault("NUMBA_NUM_THREADS", str(len(ALL_CORES)))  # numba's pool: every core
CORE = common.pin_one_core()

import time  # noqa: E402

import numpy as np  # noqa: E402

from neural_rmp.agents.behaviour import ExpertBehaviour  # noqa: E402
from neural_rmp.agents.expert_agent import ExpertAgent  # noqa: E402
from neural_rmp.config import LABELLING_EXPERT, compose  # noqa: E402
from neural_rmp.rmp import CarState, Expert  # noqa: E402
from neural_rmp.rollout import Rollout, RolloutParams  # noqa: E402
from neural_rmp.sim.maps.floorplan import OCCUPIED  # noqa: E402
from neural_rmp.sim.planning.episodes import sample_episodes  # noqa: E402
from neural_rmp.sim.planning.maneuver import ManeuverParams  # noqa: E402
from neural_rmp.sim.planning.planner import Planner, PlannerParams  # noqa: E402
from neural_rmp.sim.spaces import registry  # noqa: E402
from neural_rmp.sim.world.sensors import Camera, CameraParams, Laser, LaserParams  # noqa: E402
from neural_rmp.sim.world.world import World  # noqa: E402

SPACE = "office_h1"


def random_cars(planner: Planner, n: int, seed: int = 0) -> CarState:
    rng = np.random.default_rng(seed)
    cells = np.argwhere(planner.clearance > 0.3)
    xy = planner.floorplan.cell_to_world(cells[rng.integers(len(cells), size=n)])
    return CarState.at_rest(xy[:, 0], xy[:, 1], rng.uniform(0, 2 * np.pi, n))


def closed_loop_rate(world, overrides: list[str], cars: int, steps: int,
                     threads: int = 1) -> float:
    """Car-steps/s of the expert (config ``overrides``) driving ``cars`` cars for ``steps``
    steps; with threads > 1 the process may use that many cores while it runs."""
    cfg = compose("evaluate", [*LABELLING_EXPERT, *overrides])
    planner = Planner(world.floorplan, PlannerParams.from_config(cfg.planner))
    expert = Expert.from_config(cfg)
    episodes = sample_episodes(SPACE, planner, cars, 7, expert.vehicle.radius + 0.02)
    rollout = Rollout(world, planner, expert.vehicle, Laser(world, expert.vehicle.laser_mount),
                      RolloutParams(max_steps=steps, record=False, threads=threads,
                                    recovery=cfg.rollout.recovery,
                                    stuck_time=(cfg.rollout.stuck_time
                                                if cfg.rollout.recovery != "none" else 1e9)))
    agent = ExpertAgent(expert, world, behaviour=ExpertBehaviour.from_config(cfg.expert))
    pinned = os.sched_getaffinity(0)
    if threads > 1:
        os.sched_setaffinity(0, set(sorted(ALL_CORES)[:threads]))
    try:
        rollout.run(agent, episodes[:2])  # warm-up (compilation)
        best = 0.0
        for _ in range(5):  # the best of five: this VM's neighbours slow single runs
            start = time.perf_counter()
            results = rollout.run(agent, episodes)
            best = max(best, sum(r.steps for r in results) / (time.perf_counter() - start))
    finally:
        os.sched_setaffinity(0, pinned)
    return best


def failing_maneuver_search_seconds(world, planner: Planner, repeats: int) -> float:
    """Seconds (best of ``repeats``) of one manoeuvre search that spends its whole budget: a car
    in the open, its target on an occupied cell (no plan can end there)."""
    cfg = compose("evaluate", ["expert=building", "rollout.recovery=maneuver"])
    expert = Expert.from_config(cfg)
    rollout = Rollout(world, planner, expert.vehicle, Laser(world, expert.vehicle.laser_mount),
                      RolloutParams.from_config(cfg.rollout))
    search = rollout.maneuver_planner()
    car = random_cars(planner, 1, seed=3)
    plan = planner.floorplan
    walls = plan.cell_to_world(np.argwhere(plan.grid == OCCUPIED))
    far = walls[np.argmax(np.hypot(walls[:, 0] - car.x[0], walls[:, 1] - car.y[0]))]
    target = np.array([far[0], far[1], 0.0])
    best = np.inf
    for _ in range(repeats + 1):  # the first run compiles
        start = time.perf_counter()
        assert search.plan(car, target) is None
        best = min(best, time.perf_counter() - start)
    return best


CLOSED_LOOP = (  # JSON key, label, overrides, cars, threads
    ("reference_1", "expert=reference", ["expert=reference"], 1, 1),
    ("default_1", "expert=default", [], 1, 1),
    ("default_1_recovery", "expert=default, rollout.recovery=backup_replan",
     ["rollout.recovery=backup_replan"], 1, 1),
    ("default_1_recovery_guard", "expert=default, rollout.recovery=backup_replan, "
     "expert.brake_guard=1.0",
     ["rollout.recovery=backup_replan", "expert.brake_guard=1.0"], 1, 1),
    ("building_1_recovery", "expert=building, rollout.recovery=backup_replan (the settings for "
     "maps: the guard, the closing-speed metric and the scan read as surfaces)",
     ["expert=building", "rollout.recovery=backup_replan"], 1, 1),
    ("building_1_maneuver", "expert=building, rollout.recovery=maneuver (planned manoeuvres)",
     ["expert=building", "rollout.recovery=maneuver"], 1, 1),
    ("reference_256", "expert=reference", ["expert=reference"], 256, 1),
    ("default_256", "expert=default", [], 256, 1),
    ("default_arrays_256", "expert=default, array form (expert.backend=numba), no cutoff",
     ["expert.backend=numba", "expert.obstacle_cutoff=null"], 256, 1),
    ("default_stride4_256", "expert=default, planner.waypoint_stride=4",
     ["planner.waypoint_stride=4"], 256, 1),
    ("default_256_2threads", "expert=default, 2 threads", [], 256, 2),
    ("default_stride4_256_2threads", "expert=default, planner.waypoint_stride=4, 2 threads",
     ["planner.waypoint_stride=4"], 256, 2),
)


def main() -> None:
    args = common.parser(__doc__.splitlines()[0]).parse_args()
    quick = args.quick
    space = registry()[SPACE]
    planner = Planner(space.floorplan, PlannerParams.from_config(compose("evaluate").planner))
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
        for key, label, overrides, cars, threads in CLOSED_LOOP:
            if threads > len(ALL_CORES):
                continue
            rate = closed_loop_rate(world, overrides, cars, steps, threads)
            results[f"car_steps_per_s_{key}"] = rate
            target = "≥ 2,000" if cars == 1 else "≥ 50,000"
            rows.append([f"closed-loop car-steps/s, {cars} car(s), {label}", f"{rate:,.0f}",
                         target])
        seconds = failing_maneuver_search_seconds(world, planner, 1 if quick else 3)
        results["maneuver_search_failing_s"] = seconds
        budget = ManeuverParams().max_expansions
        rows.append([f"manoeuvre search finding nothing ({budget:,} expansions), s",
                     f"{seconds:.2f}", "—"])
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
    cfg = compose("evaluate", [*LABELLING_EXPERT, f"episodes={episodes}", "plot_episodes=0",
                               "output_dir=/tmp/x"])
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
