"""Table 1 as a picture: each agent's reached and collision shares with their 95 % intervals.

One panel per outcome, one row per agent. The marker is the mean over the holdout episodes
(over training seeds where there are several); the thick bar is the Wilson interval of the
pooled episodes; the thin bar, for several seeds, the Student-t interval of the seeds' means
(the spread between trainings); the small open circles are the seeds' own means.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field


@dataclass(frozen=True)
class OutcomeRow:
    """One agent's share of one outcome, all as fractions in [0, 1]."""

    label: str
    mean: float
    pooled: tuple[float, float]                  # Wilson 95 % interval over the episodes
    seeds: tuple[float, ...] = field(default=())  # each training seed's mean; () for one run
    seeds_interval: tuple[float, float] | None = None  # Student-t 95 % over the seeds' means


def outcomes_figure(panels: dict[str, Sequence[OutcomeRow]], title: str = ""):
    """One panel per entry (panel title → rows, the same agents in each), x in percent
    (matplotlib Figure). The first row is drawn at the top."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    if not panels or not all(panels.values()):
        raise ValueError("outcomes_figure needs at least one panel with at least one row")
    n_rows = max(len(rows) for rows in panels.values())
    fig, axes = plt.subplots(1, len(panels), figsize=(4.6 * len(panels), 1.5 + 0.42 * n_rows),
                             sharey=True, squeeze=False)
    for ax, (panel, rows) in zip(axes[0], panels.items(), strict=True):
        for i, row in enumerate(rows):
            y = len(rows) - 1 - i
            colour = f"C{i % 10}"
            if row.seeds_interval is not None:
                ax.hlines(y, 100 * row.seeds_interval[0], 100 * row.seeds_interval[1],
                          colors=colour, linewidth=1.2, alpha=0.6, gid="seeds_interval")
            ax.hlines(y, 100 * row.pooled[0], 100 * row.pooled[1], colors=colour,
                      linewidth=5.0, alpha=0.8, gid="pooled")
            ax.plot([100 * row.mean], [y], marker="D", color="black", markersize=5,
                    linestyle="none", gid="mean")
            if row.seeds:
                ax.plot([100 * s for s in row.seeds], [y] * len(row.seeds), marker="o",
                        markerfacecolor="none", markeredgecolor=colour, markersize=6,
                        linestyle="none", gid="seeds")
        ax.set_yticks(range(len(rows)), [r.label for r in reversed(rows)], fontsize=8)
        ax.set_ylim(-0.6, len(rows) - 0.4)
        ax.set_title(panel, fontsize=10)
        ax.set_xlabel("% of episodes")
        ax.grid(axis="x", alpha=0.3)
    key = ("◆ mean, thick bar: Wilson 95 % of the pooled episodes, "
           "thin bar: Student-t 95 % of the seeds' means, ○ each seed")
    fig.suptitle(f"{title}\n{key}" if title else key, fontsize=9)
    fig.tight_layout()
    return fig
