"""Learned closed loop: car-steps/s of the two-view rmp head on holdout spaces and a large map.

    python benchmarks/learned_rollout.py [--quick] [--json PATH]

The network is ``experiment=cpu model=rmp``'s (front + rear views at 64², untrained: the speed
does not depend on the weights), driving through the same learned driver as ``evaluate.py``,
one network call for all cars of a step, on one core (torch and numba single-threaded). A
car-step is everything ``evaluate.py`` does per car and step: both views rendered, the network,
the head's solve, the waypoint, the integration and the footprint test.

Rows: each holdout space; the 60 m × 60 m SLAM-style office map (``benchmarks/large_map.py``,
0.10 m cells) with ``rollout.view_culling`` off, on and auto (merged bodies), side by side in one
run; the ratio of the large map's cost per car-step to the holdout spaces' mean; the two
cores of ``evaluate.py n_jobs=2`` (one space per process, each pinned to its own core); and
the renderers' ceiling: both views rendered and nothing else, per car on one core, for
pybullet's TinyRenderer (what the data and every head use) and its EGL renderer (software
OpenGL where the host has no GPU; its images differ from TinyRenderer's), each in its own
process. Twice a one-core rendering rate bounds what two cores can drive.
"""

from __future__ import annotations

import os

import common

ALL_CORES = sorted(os.sched_getaffinity(0))
CORE = common.pin_one_core()
CORE_ID = min(os.sched_getaffinity(0))
os.environ.setdefault("NUMBA_NUM_THREADS", "1")

import multiprocessing  # noqa: E402
import time  # noqa: E402

HOLDOUT = ("home_h1", "home_h2", "office_h1", "office_h2", "hall_h1")


def benchmark_episodes(space_name: str, cars: int, **scene_overrides):
    """The space ``space_name``, its evaluation Scene (``scene_overrides`` passed on) and the
    ``cars`` benchmark episodes every row drives or renders from (seed 7)."""
    from neural_rmp.config import compose
    from neural_rmp.scene import Scene
    from neural_rmp.sim.planning.episodes import sample_episodes
    from neural_rmp.sim.spaces import resolve_spaces

    space = resolve_spaces([space_name])[0]
    scene = Scene.from_config(compose("evaluate"), space, record=False, **scene_overrides)
    radius = scene.expert.vehicle.radius + 0.02
    return space, scene, sample_episodes(space.name, scene.planner, cars, 7, radius)


def steps_per_second(space_name: str, cars: int, steps: int, culling: str = "auto") -> dict:
    """Car-steps/s of the untrained two-view rmp head driving ``cars`` cars for up to
    ``steps`` steps in space ``space_name`` (a name or a ROS map YAML) on this process's core."""
    import torch

    from neural_rmp.config import compose
    from neural_rmp.models.build import build_net
    from neural_rmp.models.driver import learned_driver, open_network
    from neural_rmp.sim.world.sensors import CameraParams

    torch.set_num_threads(1)
    torch.manual_seed(0)
    cfg = compose("train", ["experiment=cpu", "model=rmp"])
    net = build_net(cfg).eval()
    network = open_network(net, cfg)
    space, scene, episodes = benchmark_episodes(space_name, cars, max_steps=steps,
                                                view_culling=culling)
    with scene.open(camera=CameraParams(**cfg.data.camera)) as world:
        agent = learned_driver(network, world.expert, scene.rollout_params.dt)
        world.rollout.run(agent, episodes[:2])  # warm-up: compilation, first renders
        start = time.perf_counter()
        results = world.rollout.run(agent, episodes)
        elapsed = time.perf_counter() - start
        bodies = len(world.world.static_bodies)
    done = sum(r.steps for r in results)
    return {"space": space.name, "culling": culling, "bodies": bodies, "car_steps": done,
            "seconds": elapsed, "car_steps_per_s": done / elapsed}


def render_rate(job: tuple[str, str, int]) -> dict:
    """Cars/s for which both 64² views are rendered (nothing else) in ``space_name`` with
    ``renderer`` (tiny | egl), at the start poses of ``cars`` benchmark episodes, on one core."""
    space_name, renderer, cars = job
    os.sched_setaffinity(0, {CORE_ID})
    from neural_rmp.config import compose
    from neural_rmp.sim.world.sensors import CameraParams

    camera = dict(compose("train", ["experiment=cpu", "model=rmp"]).data.camera)
    camera["renderer"] = renderer
    space, scene, episodes = benchmark_episodes(space_name, cars)
    poses = [e.start for e in episodes]
    with scene.open(camera=CameraParams(**camera)) as world:
        cam = world.camera
        used = cam.renderer_name
        rate = common.rate(lambda: [cam.render(*pose) for pose in poses], len(poses), 1.0, 3)
    return {"space": space.name, "asked": renderer, "renderer": used, "cars_rendered_per_s": rate}


def renderer_ceiling(cars: int) -> list[dict]:
    """:func:`render_rate` of every holdout space for both renderers, each in a fresh process
    (loading the EGL plugin changes the pybullet process)."""
    jobs = [(space, renderer, cars) for renderer in ("tiny", "egl") for space in HOLDOUT]
    ctx = multiprocessing.get_context("spawn")
    rows = []
    for job in jobs:
        with ctx.Pool(1) as pool:
            rows.append(pool.apply(render_rate, (job,)))
    return rows


def _pinned(job: tuple[int, list[str], int, int]) -> list[dict]:
    core, spaces, cars, steps = job
    os.sched_setaffinity(0, {core})
    return [steps_per_second(space, cars, steps) for space in spaces]


def two_cores(cars: int, steps: int) -> float:
    """Car-steps/s of the holdout spaces driven by two processes at once, one core each, the
    spaces split between them as evaluate.py's n_jobs=2 splits them: the car-steps of both
    over the longer of the two processes' driving times (building the worlds and networks
    left out, as in the one-core rows)."""
    cores = ALL_CORES[:2]
    jobs = [(cores[k], list(HOLDOUT[k::2]), cars, steps) for k in range(2)]
    with multiprocessing.get_context("spawn").Pool(2) as pool:
        per_process = pool.map(_pinned, jobs, chunksize=1)
    driving = max(sum(r["seconds"] for r in rows) for rows in per_process)
    return sum(r["car_steps"] for rows in per_process for r in rows) / driving


def main() -> None:
    args = common.parser(__doc__.splitlines()[0]).parse_args()
    cars, steps = (8, 30) if args.quick else (24, 80)
    from large_map import large_slam_map

    large = str(large_slam_map())
    results: dict = {"command": common.command_line(), "pinning": CORE,
                     "env": common.environment(), "cars": cars, "steps": steps, "rows": []}
    table = []
    holdout = []
    for space in HOLDOUT:
        row = steps_per_second(space, cars, steps)
        holdout.append(row)
        table.append([space, row["bodies"], "auto", f"{row['car_steps_per_s']:,.0f}"])
    large_rows = {}
    for culling in ("off", "on", "auto"):
        row = steps_per_second(large, cars, steps, culling)
        large_rows[culling] = row
        table.append([row["space"], row["bodies"], culling, f"{row['car_steps_per_s']:,.0f}"])
    results["rows"] = holdout + list(large_rows.values())
    holdout_cost = sum(r["seconds"] for r in holdout) / sum(r["car_steps"] for r in holdout)
    for culling, row in large_rows.items():
        ratio = (row["seconds"] / row["car_steps"]) / holdout_cost
        results[f"large_map_cost_ratio_{culling}"] = ratio
        table.append([f"large map / holdout cost per car-step, view_culling={culling}", "", "",
                      f"{ratio:.2f}× (target ≤ 2×)"])
    results["holdout_car_steps_per_s_1core"] = 1.0 / holdout_cost
    if len(ALL_CORES) >= 2:
        rate = two_cores(cars, steps)
        results["holdout_car_steps_per_s_2cores"] = rate
        table.append(["holdout, 2 processes on 2 cores", "", "auto",
                      f"{rate:,.0f} (target ≥ 1,500)"])
    ceiling = renderer_ceiling(cars)
    results["render_rows"] = ceiling
    for renderer in ("tiny", "egl"):
        rows = [r for r in ceiling if r["asked"] == r["renderer"] == renderer]
        if not rows:  # EGL did not load: the camera fell back to TinyRenderer
            continue
        one_core = len(rows) / sum(1.0 / r["cars_rendered_per_s"] for r in rows)
        results[f"render_only_cars_per_s_1core_{renderer}"] = one_core
        table.append([f"holdout, both views rendered only ({renderer}), 1 core", "", "auto",
                      f"{one_core:,.0f} (2 cores at most {2 * one_core:,.0f})"])
    print(f"learned closed loop, two-view rmp head at 64², {cars} cars × ≤ {steps} steps, {CORE}")
    common.print_table(["space", "bodies", "view_culling", "car-steps/s"], table)
    common.write_json(args.json, results)


if __name__ == "__main__":
    main()
