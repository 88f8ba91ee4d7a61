"""The paper's Table 1 and Fig. 8 for several agents, gathered from their evaluation runs.

    python -m neural_rmp.eval.report --out docs/table1 expert=outputs/evaluate/A \\
        rmp=outputs/evaluate/B depth=outputs/evaluate/C controls=outputs/evaluate/D

Each LABEL=RUN names an ``evaluate.py`` run directory (its ``metrics.json``; with several
checkpoints the mean ± std one at the top and ``ckpt_0/`` for the pictures), or several
separated by commas, LABEL=RUN_A,RUN_B,RUN_C (e.g. one per training seed, evaluated apart),
whose metrics are combined into mean ± std (the pictures are RUN_A's). The runs must cover
the same spaces with the same seed and episode count (the same episodes). Writes ``table.md``
(reached % / collision % per space and mean, then the means with Wilson 95 % intervals),
``report.json``, ``outcomes.png`` (each agent's reached and collision shares with their
intervals and seeds) and ``compare_SPACE.png`` (the agents' trajectories side by side).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from neural_rmp.config import one_line
from neural_rmp.eval.metrics import aggregate_runs, table1_markdown, wilson_interval
from neural_rmp.eval.trajectories import load_results
from neural_rmp.io import save_figure, write_json, write_text
from neural_rmp.viz.outcomes import OutcomeRow, outcomes_figure


class ReportError(ValueError):
    """Runs that cannot be put in one table; the message names the run."""


def read_run(run: Path) -> dict:
    """A run's metrics.json, or the summary.json that docs/eval keeps of it (no rows)."""
    path = Path(run) / "metrics.json"
    if not path.is_file() and (Path(run) / "summary.json").is_file():
        path = Path(run) / "summary.json"
    try:
        return json.loads(path.read_text())
    except FileNotFoundError:
        raise ReportError(f"{path}: no metrics.json or summary.json (is {run} an evaluate.py "
                          "run directory?)") from None
    except json.JSONDecodeError as exc:
        raise ReportError(f"{path}: not valid JSON ({exc})") from None


def read_runs(runs: list[Path]) -> dict:
    """One run's metrics, or the mean ± std of several runs' (same spaces, seed, episodes)."""
    if len(runs) == 1:
        return read_run(runs[0])
    parts = gather({str(run): [run] for run in runs})
    return aggregate_runs(list(parts.values()))


def gather(runs: dict[str, list[Path]]) -> dict[str, dict]:
    """metrics.json of each labelled run (list), checked to cover the same episodes."""
    metrics = {label: read_runs(parts) for label, parts in runs.items()}
    first_label, first = next(iter(metrics.items()))
    key = (list(first["spaces"]), first.get("seed"),
           [first["spaces"][s]["episodes"] // first["spaces"][s].get("runs", 1)
            for s in first["spaces"]])
    for label, m in metrics.items():
        other = (list(m["spaces"]), m.get("seed"),
                 [m["spaces"][s]["episodes"] // m["spaces"][s].get("runs", 1)
                  for s in m["spaces"]])
        if other != key:
            raise ReportError(f"{_name(runs[label])}: its spaces, seed or episodes {other} "
                              f"differ from {_name(runs[first_label])}'s {key}")
    return metrics


def _interval(values: list[float]) -> str:
    return f"[{100 * values[0]:.1f}, {100 * values[1]:.1f}]"


def intervals_markdown(metrics: dict[str, dict]) -> str:
    """Means over spaces with their 95 % intervals: a single run's Wilson interval over its
    episodes; for several runs the mean ± std, the Wilson interval of the pooled episodes and
    the Student-t interval of the runs' means (the one that counts the spread between seeds)."""
    lines = ["| agent | reached % | collision % | stuck % | timeout % | SPL |",
             "|---|---|---|---|---|---|"]
    for label, m in metrics.items():
        mean = m["mean"]
        cells = []
        for k in ("reached", "collision", "stuck", "timeout"):
            if f"{k}_ci95" in mean:
                cells.append(f"{100 * mean[k]:.1f} {_interval(mean[f'{k}_ci95'])}")
            else:
                cell = f"{100 * mean[k]:.1f} ± {100 * mean.get(f'{k}_std', 0.0):.1f}"
                if f"{k}_pooled_ci95" in mean:
                    cell += (f", pooled {_interval(mean[f'{k}_pooled_ci95'])}, "
                             f"seeds {_interval(mean[f'{k}_runs_ci95'])}")
                cells.append(cell)
        cells.append(f"{mean['spl']:.3f}")
        lines.append(f"| {label} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def outcome_rows(metrics: dict[str, dict], outcome: str) -> list[OutcomeRow]:
    """Each agent's mean share of ``outcome`` (reached, collision, ...) with its 95 % intervals:
    one run's Wilson interval, or for several runs the pooled Wilson interval, the Student-t
    interval of the runs' means and the runs' own means."""
    rows = []
    for label, m in metrics.items():
        mean = m["mean"]
        if f"{outcome}_pooled_ci95" in mean:
            rows.append(OutcomeRow(
                label, float(mean[outcome]), tuple(mean[f"{outcome}_pooled_ci95"]),
                tuple(float(r[outcome]) for r in m.get("per_run_mean", [])),
                tuple(mean[f"{outcome}_runs_ci95"])))
        else:  # a run stored without intervals: the Wilson interval of its counts
            interval = mean.get(f"{outcome}_ci95") or wilson_interval(
                round(float(mean[outcome]) * int(mean["episodes"])), int(mean["episodes"]))
            rows.append(OutcomeRow(label, float(mean[outcome]), tuple(interval)))
    return rows


def _name(parts: list[Path]) -> str:
    return ",".join(str(p) for p in parts)


def trajectory_file(run: Path, space: str) -> Path | None:
    for directory in (run, run / "ckpt_0"):
        path = directory / f"trajectories_{space}.npz"
        if path.is_file():
            return path
    return None


def build_report(runs: dict[str, Path | list[Path]], out: Path, max_episodes: int = 8) -> dict:
    """Write table.md, report.json and one comparison figure per space into ``out``; a label
    with a list of runs gets their mean ± std (see :func:`read_runs`)."""
    from neural_rmp.config import compose
    from neural_rmp.rmp.vehicle import Vehicle
    from neural_rmp.sim.spaces import named_spaces
    from neural_rmp.viz.trajectories import comparison_figure

    runs = {label: [Path(p) for p in (run if isinstance(run, list | tuple) else [run])]
            for label, run in runs.items()}
    metrics = gather(runs)
    first = next(iter(metrics.values()))
    text = ("# Closed loop on " + ", ".join(first["spaces"]) + "\n\n" + table1_markdown(metrics)
            + "\n" + intervals_markdown(metrics) + "\nRuns:\n\n"
            + "".join(f"- {label}: " + ", ".join(f"`{p}`" for p in parts) + "\n"
                      for label, parts in runs.items()))
    out.mkdir(parents=True, exist_ok=True)
    known = named_spaces()
    vehicle = first.get("vehicle", "minirccar")
    outline = Vehicle.from_config(compose("evaluate", [f"vehicle={vehicle}"]).vehicle).points
    figures = [str(save_figure(outcomes_figure(
        {"reached %": outcome_rows(metrics, "reached"),
         "collision %": outcome_rows(metrics, "collision")},
        "mean over " + ", ".join(first["spaces"])), out / "outcomes.png"))]
    for space in first["spaces"]:
        files = {label: trajectory_file(parts[0], space) for label, parts in runs.items()}
        if space not in known or any(f is None for f in files.values()):
            continue  # a ROS map run elsewhere, or runs made without plots
        agents = {label: load_results(f) for label, f in files.items()}
        figure = comparison_figure(known[space].floorplan, agents, outline, space, max_episodes)
        figures.append(str(save_figure(figure, out / f"compare_{space}.png")))
    text += "".join(f"\n![{Path(f).stem}]({Path(f).name})\n" for f in figures)
    write_text(out / "table.md", text)
    summary = {"runs": {label: [str(p) for p in parts] for label, parts in runs.items()},
               "mean": {label: m["mean"] for label, m in metrics.items()},
               "spaces": {label: {s: {k: v for k, v in d.items() if k != "rows"}
                                  for s, d in m["spaces"].items()}
                          for label, m in metrics.items()},
               "figures": figures}
    write_json(out / "report.json", summary)
    return summary


def parse_runs(items: list[str]) -> dict[str, list[Path]]:
    runs = {}
    for item in items:
        label, sep, run = item.partition("=")
        parts = [p for p in run.split(",") if p]
        if not sep or not label or not parts:
            raise ReportError(f"{item!r}: give runs as LABEL=RUN_DIR or LABEL=RUN_A,RUN_B")
        runs[label] = [Path(p) for p in parts]
    return runs


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("runs", nargs="+", help="LABEL=RUN_DIR of evaluate.py runs "
                        "(LABEL=RUN_A,RUN_B,...: their mean ± std)")
    parser.add_argument("--out", type=Path, required=True, help="directory for the report")
    parser.add_argument("--episodes", type=int, default=8, help="trajectories drawn per panel")
    args = parser.parse_args(argv)
    try:
        build_report(parse_runs(args.runs), args.out, args.episodes)
    except (ReportError, ValueError) as exc:
        print(f"error: {one_line(exc)}", file=sys.stderr)
        return 2
    print((args.out / "table.md").read_text())
    print(f"report: {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
