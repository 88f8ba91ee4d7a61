"""Navigation metrics, defined once: outcome fractions with Wilson intervals, and SPL."""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from neural_rmp.rollout import OUTCOMES, EpisodeResult


def wilson_interval(successes: int, trials: int, z: float = 1.959964) -> tuple[float, float]:
    """95 % Wilson score interval of a binomial fraction (robust near 0 and 1)."""
    if trials == 0:
        return (0.0, 1.0)
    p = successes / trials
    denom = 1.0 + z * z / trials
    centre = (p + z * z / (2 * trials)) / denom
    half = z * math.sqrt(p * (1 - p) / trials + z * z / (4 * trials * trials)) / denom
    return (max(0.0, centre - half), min(1.0, centre + half))


def mean_interval(values: Sequence[float], confidence: float = 0.95) -> tuple[float, float]:
    """Student-t interval of the mean of a few runs (e.g. training seeds): the spread between
    runs, which a pooled binomial interval leaves out. One run: (value, value)."""
    from scipy.stats import t

    x = np.asarray(values, dtype=float)
    if len(x) < 2:
        return (float(x.mean()), float(x.mean()))
    half = t.ppf(0.5 + confidence / 2, len(x) - 1) * x.std(ddof=1) / math.sqrt(len(x))
    return (float(x.mean() - half), float(x.mean() + half))


def summarise(results: Sequence[EpisodeResult], dt: float) -> dict:
    """Per-space summary: episodes, fraction and interval of each outcome, SPL, guarded steps
    (a learned agent's safe commands), rows."""
    n = len(results)
    out: dict = {"episodes": n}
    for outcome in OUTCOMES:
        k = sum(r.outcome == outcome for r in results)
        out[outcome] = k / n if n else 0.0
        out[f"{outcome}_ci95"] = list(wilson_interval(k, n))
    out["spl"] = float(np.mean([r.spl for r in results])) if n else 0.0
    reached = [r.steps * dt for r in results if r.outcome == "reached"]
    out["time_to_goal_s"] = float(np.mean(reached)) if reached else None
    out["guarded_steps"] = int(sum(r.guarded_steps for r in results))
    out["rows"] = [r.row(dt) for r in results]
    return out


def mean_over_spaces(spaces: dict[str, dict]) -> dict:
    """Unweighted mean over spaces of each fraction and SPL (the paper's 'mean' column), plus
    the pooled fractions with their intervals."""
    # summaries written before an outcome existed count none of it
    mean: dict = {k: float(np.mean([s.get(k, 0.0) for s in spaces.values()]))
                  for k in (*OUTCOMES, "spl")}
    total = sum(s["episodes"] for s in spaces.values())
    mean["episodes"] = total
    mean["guarded_steps"] = int(sum(s.get("guarded_steps", 0) for s in spaces.values()))
    for outcome in OUTCOMES:
        k = sum(round(s.get(outcome, 0.0) * s["episodes"]) for s in spaces.values())
        mean[f"{outcome}_ci95"] = list(wilson_interval(k, total))
    return mean


def aggregate_runs(runs: Sequence[dict]) -> dict:
    """Mean and sample standard deviation over runs (e.g. one checkpoint per training seed) of
    each space's and the mean's outcome fractions and SPL; the runs' own means are kept."""
    names = list(runs[0]["spaces"])
    for r in runs[1:]:
        if list(r["spaces"]) != names:
            raise ValueError(f"runs cover different spaces: {names} and {list(r['spaces'])}")

    def combine(items: list[dict]) -> dict:
        out: dict = {"runs": len(items), "episodes": sum(int(i["episodes"]) for i in items)}
        for key in (*OUTCOMES, "spl"):
            values = np.array([float(i.get(key, 0.0)) for i in items])
            out[key] = float(values.mean())
            out[f"{key}_std"] = float(values.std(ddof=1)) if len(values) > 1 else 0.0
        for key in OUTCOMES:
            counts = [round(float(i.get(key, 0.0)) * int(i["episodes"])) for i in items]
            out[f"{key}_pooled_ci95"] = list(wilson_interval(sum(counts), out["episodes"]))
            lo, hi = mean_interval([float(i.get(key, 0.0)) for i in items])
            out[f"{key}_runs_ci95"] = [max(0.0, lo), min(1.0, hi)]
        return out

    first = runs[0]
    return {**{k: first[k] for k in ("agent", "expert", "planner", "jacobian", "vehicle", "seed")
               if k in first},
            "checkpoints": [r.get("ckpt") for r in runs],
            "spaces": {n: combine([r["spaces"][n] for r in runs]) for n in names},
            "mean": combine([r["mean"] for r in runs]),
            "per_run_mean": [{k: r["mean"].get(k, 0.0) for k in (*OUTCOMES, "spl")}
                             for r in runs]}


def _cell(s: dict) -> str:
    if "reached_std" in s and s.get("runs", 1) > 1:
        return (f"{100 * s['reached']:.1f} ± {100 * s['reached_std']:.1f} / "
                f"{100 * s['collision']:.1f} ± {100 * s['collision_std']:.1f}")
    return f"{100 * s['reached']:.1f} / {100 * s['collision']:.1f}"


def table1_markdown(agents: dict[str, dict]) -> str:
    """The paper's Table 1: reached % / collision % per space and the mean, one row per agent."""
    names = list(next(iter(agents.values()))["spaces"])
    lines = ["| agent | " + " | ".join(names) + " | mean |",
             "|---|" + "---|" * (len(names) + 1)]
    for agent, metrics in agents.items():
        cells = [_cell(metrics["spaces"][n]) for n in names]
        cells.append(_cell(metrics["mean"]))
        lines.append(f"| {agent} | " + " | ".join(cells) + " |")
    lines += ["", "Cells: reached % / collision % (± the standard deviation over checkpoints "
              "where there are several); stuck and timeout make up the rest."]
    return "\n".join(lines) + "\n"
