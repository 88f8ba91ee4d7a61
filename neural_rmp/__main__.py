"""The main job on the embedded default: ``python -m neural_rmp``.

Today it drives the expert through the scripted scenarios (no simulator) and writes, into the
Hydra run directory, ``scenarios.png`` (trajectories, speed and steering) and ``summary.json``;
then it evaluates the expert in closed loop on a few holdout spaces in pybullet (the
``evaluate.py`` protocol, a short run) into ``evaluation/``. Later issues grow it into the
whole pipeline (data, training, evaluation of the learned agents, export).
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import hydra
from omegaconf import DictConfig
from tqdm import tqdm

from neural_rmp.config import ConfigError, config_dir
from neural_rmp.io import write_json
from neural_rmp.rmp import Expert
from neural_rmp.scripted import builtin_scenarios, run_scenario


def run(cfg: DictConfig) -> dict:
    """Drive the configured scenarios; returns the summary that is also written to disk."""
    from neural_rmp.viz.trajectories import save_figure, scenario_figure

    expert = Expert.from_config(cfg)
    known = builtin_scenarios()
    unknown = [name for name in cfg.scenarios if name not in known]
    if unknown:
        raise ConfigError(f"config key scenarios names unknown scenario(s) {unknown}; "
                          f"known: {sorted(known)}")
    out_dir = Path(cfg.output_dir)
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
    write_json(out_dir / "summary.json", summary)
    print(f"{'scenario':<14}{'outcome':<11}{'time (s)':>9}{'min v':>8}{'max v':>8}")
    for name, row in summary["scenarios"].items():
        print(f"{name:<14}{row['outcome']:<11}{row['time_s']:>9.1f}"
              f"{row['min_speed']:>8.2f}{row['max_speed']:>8.2f}")
    print(f"figure: {figure}\nsummary: {out_dir / 'summary.json'}")
    if cfg.evaluation.spaces:
        summary["evaluation"] = closed_loop(cfg, out_dir / "evaluation")
        write_json(out_dir / "summary.json", summary)
    return summary


def closed_loop(cfg: DictConfig, out_dir: Path) -> dict:
    """A short evaluate.py run of the same expert and vehicle; returns its mean metrics."""
    from neural_rmp.config import compose
    from neural_rmp.eval.closed_loop import evaluate

    spaces = ",".join(str(s) for s in cfg.evaluation.spaces)
    overrides = [f"vehicle={cfg.vehicle.name}", f"expert={cfg.expert.name}",
                 f"episodes={int(cfg.evaluation.episodes)}", f"spaces=[{spaces}]",
                 f"output_dir={out_dir}", *cfg.evaluation.overrides]
    metrics = evaluate(compose("evaluate", overrides))
    for name, s in metrics["spaces"].items():
        print(f"closed loop {name:<10} reached {100 * s['reached']:5.1f} %  collision "
              f"{100 * s['collision']:5.1f} %  ({s['episodes']} episodes)")
    print(f"evaluation: {out_dir} (metrics.json, table.md, trajectories_*.png)")
    return {k: metrics["mean"][k] for k in ("reached", "collision", "stuck", "spl")}


@hydra.main(config_path=str(config_dir()), config_name="main", version_base="1.3")
def _hydra_main(cfg: DictConfig) -> None:
    started = time.perf_counter()
    try:
        run(cfg)
    except ConfigError as exc:  # one clear line, no traceback
        print(f"error: {exc}", file=sys.stderr)
        sys.exit(2)
    print(f"done in {time.perf_counter() - started:.1f} s")


def main() -> None:
    """Console entry point (``neural-rmp``); a config error exits with code 2."""
    _hydra_main()


if __name__ == "__main__":
    main()
