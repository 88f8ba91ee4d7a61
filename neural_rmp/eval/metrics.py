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


def summarise(results: Sequence[EpisodeResult], dt: float) -> dict:
    """Per-space summary: episodes, fraction and interval of each outcome, SPL, rows."""
    n = len(results)
    out: dict = {"episodes": n}
    for outcome in OUTCOMES:
        k = sum(r.outcome == outcome for r in results)
        out[outcome] = k / n if n else 0.0
        out[f"{outcome}_ci95"] = list(wilson_interval(k, n))
    out["spl"] = float(np.mean([r.spl for r in results])) if n else 0.0
    reached = [r.steps * dt for r in results if r.outcome == "reached"]
    out["time_to_goal_s"] = float(np.mean(reached)) if reached else None
    out["rows"] = [r.row(dt) for r in results]
    return out


def mean_over_spaces(spaces: dict[str, dict]) -> dict:
    """Unweighted mean over spaces of each fraction and SPL (the paper's 'mean' column), plus
    the pooled fractions with their intervals."""
    mean: dict = {k: float(np.mean([s[k] for s in spaces.values()])) for k in (*OUTCOMES, "spl")}
    total = sum(s["episodes"] for s in spaces.values())
    mean["episodes"] = total
    for outcome in OUTCOMES:
        k = sum(round(s[outcome] * s["episodes"]) for s in spaces.values())
        mean[f"{outcome}_ci95"] = list(wilson_interval(k, total))
    return mean


def table1_markdown(agents: dict[str, dict]) -> str:
    """The paper's Table 1: reached % / collision % per space and the mean, one row per agent."""
    names = list(next(iter(agents.values()))["spaces"])
    lines = ["| agent | " + " | ".join(names) + " | mean |",
             "|---|" + "---|" * (len(names) + 1)]
    for agent, metrics in agents.items():
        cells = [f"{100 * s['reached']:.1f} / {100 * s['collision']:.1f}"
                 for s in (metrics["spaces"][n] for n in names)]
        m = metrics["mean"]
        cells.append(f"{100 * m['reached']:.1f} / {100 * m['collision']:.1f}")
        lines.append(f"| {agent} | " + " | ".join(cells) + " |")
    lines += ["", "Cells: reached % / collision %; stuck and timeout make up the rest."]
    return "\n".join(lines) + "\n"
