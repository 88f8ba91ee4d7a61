"""The main job on the embedded default: ``python -m neural_rmp``, the whole pipeline.

Into the Hydra run directory (``outputs/DATE/TIME``): the expert drives the scripted scenarios
(``scenarios.png``); a small expert dataset is generated (``data/demo``, kept for re-runs); the
configured heads are trained (``train/HEAD``); the expert and the heads drive the same
closed-loop episodes on holdout spaces (``evaluation/AGENT``, Table 1 and comparison figures in
``report/``); each head is exported to ONNX with its parity check (``export/``).
``summary.json`` collects the numbers, paths and stage times. ``stages=[...]`` picks stages
(see :mod:`neural_rmp.pipeline`); a bad config or input exits 2 with one line.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import hydra
from omegaconf import DictConfig, OmegaConf
from tqdm import tqdm

from neural_rmp.config import ConfigError, config_dir, one_line
from neural_rmp.io import write_json
from neural_rmp.ranges import check_ranges
from neural_rmp.rmp import Expert
from neural_rmp.scripted import builtin_scenarios, run_scenario


def run(cfg: DictConfig) -> dict:
    """The configured stages; returns the summary that is also written to disk."""
    from neural_rmp.pipeline import PipelineState, check_stages, run_stages, where_lines

    check_ranges(cfg, "main")
    OmegaConf.resolve(cfg)  # the run directory is fixed before the stages compose their configs
    stages = check_stages(cfg)
    out_dir = Path(cfg.output_dir)
    state = PipelineState(out_dir)
    summary = state.summary

    def write(s: dict) -> None:
        write_json(out_dir / "summary.json", s)

    if "scenarios" in stages:
        started = time.perf_counter()
        summary.update(scenarios(cfg, out_dir))
        state.seconds["scenarios"] = round(time.perf_counter() - started, 1)
        summary["seconds"] = dict(state.seconds)
        write(summary)
    run_stages(cfg, stages, state, write)
    print("\n".join(where_lines(state)))
    return summary


def scenarios(cfg: DictConfig, out_dir: Path) -> dict:
    """Drive the configured scripted scenarios; scenarios.png and their outcomes."""
    from neural_rmp.io import save_figure
    from neural_rmp.viz.trajectories import scenario_figure

    expert = Expert.from_config(cfg)
    known = builtin_scenarios()
    unknown = [name for name in cfg.scenarios if name not in known]
    if unknown:
        raise ConfigError(f"config key scenarios names unknown scenario(s) {unknown}; "
                          f"known: {sorted(known)}")
    runs = []
    for name in tqdm(list(cfg.scenarios), desc="scripted scenarios", unit="scenario"):
        runs.append(run_scenario(expert, known[name], dt=float(cfg.dt),
                                 max_steps=int(cfg.max_steps)))
    title = (f"expert={expert.params.name} (jacobian={expert.params.jacobian}), "
             f"vehicle={expert.vehicle.name}")
    figure = save_figure(scenario_figure(runs, expert.vehicle.points, title),
                         out_dir / "scenarios.png")
    summary = {
        "expert": expert.params.name,
        "jacobian": expert.params.jacobian,
        "vehicle": expert.vehicle.name,
        "scenarios": {
            r.scenario.name: {"outcome": r.outcome, "time_s": round(r.duration * cfg.dt, 2),
                              "min_speed": round(float(r.speed.min()), 3),
                              "max_speed": round(float(r.speed.max()), 3)}
            for r in runs
        },
        "figure": figure.name,
    }
    print(f"{'scenario':<14}{'outcome':<11}{'time (s)':>9}{'min v':>8}{'max v':>8}")
    for name, row in summary["scenarios"].items():
        print(f"{name:<14}{row['outcome']:<11}{row['time_s']:>9.1f}"
              f"{row['min_speed']:>8.2f}{row['max_speed']:>8.2f}")
    print(f"figure: {figure}")
    return summary


@hydra.main(config_path=str(config_dir()), config_name="main", version_base="1.3")
def _hydra_main(cfg: DictConfig) -> None:
    from neural_rmp.pipeline import pipeline_errors

    started = time.perf_counter()
    try:
        run(cfg)
    except pipeline_errors() as exc:  # one clear line, no traceback
        print(f"error: {one_line(exc)}", file=sys.stderr)
        sys.exit(2)
    print(f"done in {time.perf_counter() - started:.1f} s")


def main() -> None:
    """Console entry point (``neural-rmp``); a config error exits with code 2."""
    _hydra_main()


if __name__ == "__main__":
    main()
