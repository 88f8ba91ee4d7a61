"""The expert against the authors' figures (docs/reference.md, "Integration") and the two Jacobians
side by
side.

    python benchmarks/reference_checks.py [--quick] [--json PATH]

1. minirccar, expert=reference, goal 30 m ahead, from rest, integrated alone (no simulator):
   first v̇ and the speed after 1, 2, 5, 10, 20 s against the authors' code.
2. Goal 3 m behind (0.5 m to the left): the reversing speed the authors report (≈ −0.45 m/s).
3. The scripted scenarios with `reference` and `exact` Jacobians, both vehicles: outcome, time.
"""

from __future__ import annotations

import common
import numpy as np

from neural_rmp.config import compose
from neural_rmp.rmp import CarState, Expert, integrate
from neural_rmp.scripted import builtin_scenarios, run_scenario

AUTHORS = {"first_accel": 0.292, "speed": {1: 0.253, 2: 0.435, 5: 0.727, 10: 0.867, 20: 0.898},
           "reverse_speed": -0.45}


def drive(expert: Expert, goal: tuple[float, float], steps: int) -> tuple[float, np.ndarray]:
    state = CarState.at_rest()
    target = np.array([goal])
    speeds, first = [], None
    for _ in range(steps):
        decision = expert.solve_state(state, None, state.to_robot_frame(target)[0])
        first = float(decision.controls[0]) if first is None else first
        state = integrate(state, decision.controls, expert.vehicle, 0.1)
        speeds.append(float(state.speed))
    return first, np.array(speeds)


def main() -> None:
    args = common.parser(__doc__.splitlines()[0]).parse_args()
    results: dict = {"command": common.command_line()}
    ref = Expert.from_config(compose("main", ["expert=reference"]))
    first, speeds = drive(ref, (30.0, 0.0), 200)
    rows = [["first v̇ (m/s²)", f"{AUTHORS['first_accel']:.3f}", f"{first:.4f}",
             f"{100 * (first / AUTHORS['first_accel'] - 1):+.2f} %"]]
    results["speed_profile"] = {"first_accel": first, "speed": {}}
    for t, authors in AUTHORS["speed"].items():
        ours = speeds[round(t / 0.1) - 1]
        results["speed_profile"]["speed"][t] = ours
        rows.append([f"speed at {t} s (m/s)", f"{authors:.3f}", f"{ours:.4f}",
                     f"{100 * (ours / authors - 1):+.2f} %"])
    _, back = drive(ref, (-3.0, 0.5), 150)
    results["reverse_min_speed"] = float(back.min())
    rows.append(["min speed, goal behind", f"≈{AUTHORS['reverse_speed']:.2f}",
                 f"{back.min():.3f}", "—"])
    print("minirccar, expert=reference, integrated alone (docs/reference.md, 'Integration')")
    common.print_table(["quantity", "authors", "neural_rmp", "difference"], rows)

    rows = []
    results["scenarios"] = {}
    for vehicle in ("minirccar", "rccar"):
        for mode in ("reference", "exact"):
            expert = Expert.from_config(compose("main", [f"vehicle={vehicle}", "expert=reference",
                                                         f"expert.jacobian={mode}"]))
            for name, scenario in builtin_scenarios().items():
                run = run_scenario(expert, scenario, max_steps=300 if args.quick else 800)
                key = f"{vehicle}/{mode}/{name}"
                results["scenarios"][key] = {"outcome": run.outcome, "time_s": run.duration * 0.1}
                rows.append([vehicle, mode, name, run.outcome, f"{run.duration * 0.1:.1f}"])
    print("\nscripted scenarios (python -m neural_rmp shows them as a picture)")
    common.print_table(["vehicle", "jacobian", "scenario", "outcome", "time (s)"], rows)
    common.write_json(args.json, results)


if __name__ == "__main__":
    main()
