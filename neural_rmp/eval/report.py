"""The paper's Table 1 and Fig. 8 for several agents, gathered from their evaluation runs.

    python -m neural_rmp.eval.report --out docs/table1 expert=outputs/evaluate/A \\
        rmp=outputs/evaluate/B depth=outputs/evaluate/C controls=outputs/evaluate/D

Each LABEL=RUN names an ``evaluate.py`` run directory (its ``metrics.json``; with several
checkpoints the mean ± std one at the top and ``ckpt_0/`` for the pictures). The runs must cover
the same spaces with the same seed and episode count (the same episodes). Writes ``table.md``
(reached % / collision % per space and mean, then the means with Wilson 95 % intervals),
``report.json`` and ``compare_SPACE.png`` (the agents' trajectories side by side).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from neural_rmp.eval.metrics import table1_markdown
from neural_rmp.eval.trajectories import load_results
from neural_rmp.io import write_json, write_text


class ReportError(ValueError):
    """Runs that cannot be put in one table; the message names the run."""


def read_run(run: Path) -> dict:
    path = Path(run) / "metrics.json"
    try:
        return json.loads(path.read_text())
    except FileNotFoundError:
        raise ReportError(f"{path}: no metrics.json (is {run} an evaluate.py run directory?)"
                          ) from None
    except json.JSONDecodeError as exc:
        raise ReportError(f"{path}: not valid JSON ({exc})") from None


def gather(runs: dict[str, Path]) -> dict[str, dict]:
    """metrics.json of each labelled run, checked to cover the same episodes."""
    metrics = {label: read_run(run) for label, run in runs.items()}
    first_label, first = next(iter(metrics.items()))
    key = (list(first["spaces"]), first.get("seed"),
           [first["spaces"][s]["episodes"] // first["spaces"][s].get("runs", 1)
            for s in first["spaces"]])
    for label, m in metrics.items():
        other = (list(m["spaces"]), m.get("seed"),
                 [m["spaces"][s]["episodes"] // m["spaces"][s].get("runs", 1)
                  for s in m["spaces"]])
        if other != key:
            raise ReportError(f"{runs[label]}: its spaces, seed or episodes {other} differ from "
                              f"{runs[first_label]}'s {key}")
    return metrics


def intervals_markdown(metrics: dict[str, dict]) -> str:
    """Means over spaces with the pooled Wilson 95 % intervals (single runs) or ± std."""
    lines = ["| agent | reached % | collision % | stuck % | timeout % | SPL |",
             "|---|---|---|---|---|---|"]
    for label, m in metrics.items():
        mean = m["mean"]
        cells = []
        for k in ("reached", "collision", "stuck", "timeout"):
            if f"{k}_ci95" in mean:
                lo, hi = mean[f"{k}_ci95"]
                cells.append(f"{100 * mean[k]:.1f} [{100 * lo:.1f}, {100 * hi:.1f}]")
            else:
                cells.append(f"{100 * mean[k]:.1f} ± {100 * mean.get(f'{k}_std', 0.0):.1f}")
        cells.append(f"{mean['spl']:.3f}")
        lines.append(f"| {label} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def trajectory_file(run: Path, space: str) -> Path | None:
    for directory in (run, run / "ckpt_0"):
        path = directory / f"trajectories_{space}.npz"
        if path.is_file():
            return path
    return None


def build_report(runs: dict[str, Path], out: Path, max_episodes: int = 8) -> dict:
    """Write table.md, report.json and one comparison figure per space into ``out``."""
    from neural_rmp.config import compose
    from neural_rmp.rmp.vehicle import Vehicle
    from neural_rmp.sim.spaces import registry
    from neural_rmp.viz.trajectories import comparison_figure, save_figure

    runs = {label: Path(run) for label, run in runs.items()}
    metrics = gather(runs)
    first = next(iter(metrics.values()))
    text = ("# Closed loop on " + ", ".join(first["spaces"]) + "\n\n" + table1_markdown(metrics)
            + "\n" + intervals_markdown(metrics) + "\nRuns:\n\n"
            + "".join(f"- {label}: `{run}`\n" for label, run in runs.items()))
    out.mkdir(parents=True, exist_ok=True)
    known = registry()
    vehicle = first.get("vehicle", "minirccar")
    outline = Vehicle.from_config(compose("evaluate", [f"vehicle={vehicle}"]).vehicle).points
    figures = []
    for space in first["spaces"]:
        files = {label: trajectory_file(run, space) for label, run in runs.items()}
        if space not in known or any(f is None for f in files.values()):
            continue  # a ROS map run elsewhere, or runs made without plots
        agents = {label: load_results(f) for label, f in files.items()}
        figure = comparison_figure(known[space].floorplan, agents, outline, space, max_episodes)
        figures.append(str(save_figure(figure, out / f"compare_{space}.png")))
    text += "".join(f"\n![{Path(f).stem}]({Path(f).name})\n" for f in figures)
    write_text(out / "table.md", text)
    summary = {"runs": {label: str(run) for label, run in runs.items()},
               "mean": {label: m["mean"] for label, m in metrics.items()},
               "spaces": {label: {s: {k: v for k, v in d.items() if k != "rows"}
                                  for s, d in m["spaces"].items()}
                          for label, m in metrics.items()},
               "figures": figures}
    write_json(out / "report.json", summary)
    return summary


def parse_runs(items: list[str]) -> dict[str, Path]:
    runs = {}
    for item in items:
        label, sep, run = item.partition("=")
        if not sep or not label or not run:
            raise ReportError(f"{item!r}: give runs as LABEL=RUN_DIR")
        runs[label] = Path(run)
    return runs


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("runs", nargs="+", help="LABEL=RUN_DIR of evaluate.py runs")
    parser.add_argument("--out", type=Path, required=True, help="directory for the report")
    parser.add_argument("--episodes", type=int, default=8, help="trajectories drawn per panel")
    args = parser.parse_args(argv)
    try:
        build_report(parse_runs(args.runs), args.out, args.episodes)
    except (ReportError, ValueError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    print((args.out / "table.md").read_text())
    print(f"report: {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
