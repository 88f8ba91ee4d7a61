"""Expert solve rate: one car, and batches of 1…1024 cars, 50 obstacle points each, one core.

    python benchmarks/expert.py [--quick] [--json PATH]

Rows: the authors' expert (9 control points with obstacle RMPs) with both Jacobians, each with
the fused backend (the default: the whole decision compiled per car) and the array form with
compiled obstacle sums (numba), the all-numpy array form for comparison, and the default expert
(obstacle RMPs on all 12 points; its 2.5 m obstacle cutoff), fused and as arrays.
A "solve" is the whole expert decision: 12 control points × 50 obstacle points of leaf RMPs,
the per-point combine, the Jacobians and the pull-back solve (what the authors' solver does in
1.15 ms, 872 solves/s, on one core of the development machine: docs/reference.md, "Reported figures
to compare with").
Targets: ≥ 5,000 single-car solves/s; ≥ 100,000 car-solves/s batched.
"""

from __future__ import annotations

import common

CORE = common.pin_one_core()

import numpy as np  # noqa: E402

from neural_rmp.config import compose  # noqa: E402
from neural_rmp.rmp import Expert  # noqa: E402

# docs/reference.md, "Reported figures to compare with": measured by the project on this machine
# kind
AUTHORS_SOLVES_PER_S = 872.0
BATCHES = (1, 4, 16, 64, 256, 1024)


def inputs(batch: int, seed: int = 0) -> tuple:
    """Realistic inputs: a 50-beam scan of a room (2–6 m), goal waypoints, moving cars."""
    rng = np.random.default_rng(seed)
    angles = np.deg2rad(-120.0 + 4.8 * np.arange(50))
    ranges = rng.uniform(0.3, 6.0, size=(batch, 50))
    obstacles = np.stack((0.08 + ranges * np.cos(angles), ranges * np.sin(angles)), axis=-1)
    steering = rng.uniform(-0.36, 0.36, batch)
    yaw = rng.normal(0.0, 1.0, batch)
    velocity = np.stack((rng.uniform(-0.5, 1.0, batch), np.zeros(batch)), axis=-1)
    waypoint = rng.uniform(-5.0, 5.0, size=(batch, 2))
    return steering, yaw, velocity, obstacles, waypoint


def main() -> None:
    args = common.parser(__doc__.splitlines()[0]).parse_args()
    min_time, repeats = (0.2, 3) if args.quick else (1.0, 5)
    results = {"command": common.command_line(), "pinning": CORE, "env": common.environment(),
               "authors_single_car_solves_per_s": AUTHORS_SOLVES_PER_S, "modes": {}}
    rows = []
    for name, mode, backend in (("reference", "reference", "fused"),
                                ("reference", "reference", "numba"),
                                ("reference", "exact", "fused"),
                                ("reference", "exact", "numba"),
                                ("reference", "reference", "numpy"),
                                ("default", "reference", "fused"),
                                ("default", "reference", "numba")):
        expert = Expert.from_config(compose("main", [f"expert={name}", f"expert.jacobian={mode}",
                                                     f"expert.backend={backend}"]))
        one_car = tuple(x[0] for x in inputs(1))
        single = common.rate(lambda e=expert, a=one_car: e.solve(*a), 1, min_time, repeats)
        batched = {}
        for b in BATCHES:
            batch_args = inputs(b)
            batched[b] = common.rate(lambda e=expert, a=batch_args: e.solve(*a), b, min_time,
                                     repeats)
        results["modes"][f"{name}/{mode}/{backend}"] = {"single_car_solves_per_s": single,
                                                        "batched_car_solves_per_s": batched}
        rows.append([name, mode, backend, "1 (unbatched)", f"{single:,.0f}", f"{1e6 / single:.0f}",
                     f"{single / AUTHORS_SOLVES_PER_S:.1f}x"])
        rows += [[name, mode, backend, b, f"{r:,.0f}", f"{1e6 * b / r:.0f}",
                  f"{r / AUTHORS_SOLVES_PER_S:.0f}x"] for b, r in batched.items()]
    print(f"expert solves, 12 control points x 50 obstacle points, {CORE}")
    common.print_table(["expert", "jacobian", "backend", "cars/call", "car-solves/s",
                        "us/call", "vs authors"], rows)
    print(f"targets: single >= 5,000/s, batched >= 100,000/s; authors: {AUTHORS_SOLVES_PER_S:.0f}"
          "/s single (docs/reference.md, 'Reported figures to compare with'; not re-measured here)")
    common.write_json(args.json, results)


if __name__ == "__main__":
    main()
